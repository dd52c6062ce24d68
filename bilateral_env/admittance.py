"""Discrete-time admittance: M dp'' + B dp' + K dp = f, integrated exactly over one loop period.

Sign convention: 000 eq. (2) reads f = -(M^-1 dp'' + dB dp' + dK p); but Fig. 8(c) shows the robot
yielding in the direction of the patient's force, so we use the standard admittance
M dp'' + B dp' + K dp = f_human (DESIGN.md), and M as the robot's apparent mass (000 eq. 5).

The force is held constant over the period (zero-order hold, as the 10 Hz loop of 000 II.C samples
it) and the linear ODE is solved exactly with a matrix exponential, so the integration is stable for
any gains: no numerical damping or blow-up whatever a policy chooses. State x = [dp, dv],
x' = A x + G f with A = [[0, I], [-M^-1 K, -M^-1 B]], G = [0; M^-1]; the augmented exponential
expm([[A, G], [0, 0]] h) gives the transition and the input matrix (kernels.zoh_step and
zoh_transition: a scaling-and-squaring Taylor series, 12 terms at norm <= 0.25, which beats
scipy.linalg.expm's BLAS-threaded Pade path on 9 x 9 matrices; tests hold it to scipy's expm).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import ConfigError, bounds, config_path, from_mapping, load_yaml


@dataclass(frozen=True)
class AdmittanceConfig:
    """configs/admittance.yaml: nominal gains and the action's denormalisation (000 Fig. 3)."""

    damping_nominal: float = field(metadata=bounds(0.0, 5000.0, open_lo=True))
    damping_scale: float = field(metadata=bounds(0.0, 5000.0))
    damping_min: float = field(metadata=bounds(0.0, 5000.0, open_lo=True))
    stiffness_nominal: float = field(metadata=bounds(0.0, 50000.0))
    stiffness_scale: float = field(metadata=bounds(0.0, 50000.0))
    mass_scale: float = field(metadata=bounds(0.0, 100.0, open_lo=True))

    @classmethod
    def load(cls, path: str | Path | None = None) -> AdmittanceConfig:
        cfg = from_mapping(cls, load_yaml(path or config_path("admittance.yaml")), "admittance.yaml")
        # The whole action range must keep B >= B_min > 0 and K >= 0, so no gain is ever clamped.
        if cfg.damping_nominal - cfg.damping_scale < cfg.damping_min:
            raise ConfigError("admittance.yaml: damping_nominal - damping_scale must be >= damping_min "
                              f"({cfg.damping_nominal} - {cfg.damping_scale} < {cfg.damping_min})")
        if cfg.stiffness_nominal - cfg.stiffness_scale < 0:
            raise ConfigError("admittance.yaml: stiffness_nominal - stiffness_scale must be >= 0 "
                              f"({cfg.stiffness_nominal} - {cfg.stiffness_scale} < 0)")
        return cfg

    def gains(self, u_damping: np.ndarray, u_stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Denormalise U in [-1, 1] into B and K (delta B, delta K as changes to B0, K0; DESIGN.md)."""
        return (self.damping_nominal + self.damping_scale * u_damping,
                self.stiffness_nominal + self.stiffness_scale * u_stiffness)
