"""Discrete-time admittance: M dp'' + B dp' + K dp = f, integrated exactly over one loop period.

Sign convention: 000 eq. (2) reads f = -(M^-1 dp'' + dB dp' + dK p); but Fig. 8(c) shows the robot
yielding in the direction of the patient's force, so we use the standard admittance
M dp'' + B dp' + K dp = f_human (docs/design.md), and M as the robot's apparent mass (000 eq. 5).

The force is held constant over the period (zero-order hold, as the 10 Hz loop of 000 II.C samples
it) and the linear ODE is solved exactly with a matrix exponential, so the integration is stable for
any gains: no numerical damping or blow-up whatever a policy chooses. State x = [dp, dv],
x' = A x + G f with A = [[0, I], [-M^-1 K, -M^-1 B]], G = [0; M^-1]; the augmented exponential
expm([[A, G], [0, 0]] h) gives the transition and the input matrix (zoh_step and zoh_transition,
compiled: a scaling-and-squaring Taylor series, 12 terms at norm <= 0.25, which beats
scipy.linalg.expm's BLAS-threaded Pade path on 9 x 9 matrices; tests hold it to scipy's expm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from .algebra import matmul
from .config import ConfigError, bounds, config_path, from_mapping, load_yaml

EXPM_TERMS = 12   # Taylor terms of the exponential (zoh_transition): below 1e-16 at norm <= 0.25


@dataclass(frozen=True)
class AdmittanceConfig:
    """configs/admittance.yaml: the action's denormalisation into gains (gain authority) and B0, K0.

    U in [-1, 1] maps geometrically onto each gain's range, B = B_min (B_max / B_min)^((U + 1) / 2),
    so that equal steps of U are equal ratios of the gain: a scheduler has the same resolution on a
    compliant 50 N s/m as on a stiff 2000 N s/m (variable-impedance control spans decades). The whole
    range is positive: nothing is ever clamped.
    """

    damping_range: tuple[float, float] = field(metadata=bounds(0.0, 1e5, open_lo=True))     # N s/m
    stiffness_range: tuple[float, float] = field(metadata=bounds(0.0, 1e6, open_lo=True))   # N/m
    damping_nominal: float = field(metadata=bounds(0.0, 1e5, open_lo=True))    # B0 (000 II.B), reset gains
    stiffness_nominal: float = field(metadata=bounds(0.0, 1e6, open_lo=True))  # K0
    mass_scale: float = field(metadata=bounds(0.0, 100.0, open_lo=True))

    def __post_init__(self) -> None:
        for name, (lo, hi), nominal in (("damping", self.damping_range, self.damping_nominal),
                                        ("stiffness", self.stiffness_range, self.stiffness_nominal)):
            if not lo < hi:
                raise ConfigError(f"admittance.yaml: {name}_range must be increasing, got [{lo}, {hi}]")
            if not lo <= nominal <= hi:
                raise ConfigError(f"admittance.yaml: {name}_nominal {nominal} is outside {name}_range [{lo}, {hi}]")

    @classmethod
    def load(cls, path: str | Path | None = None) -> AdmittanceConfig:
        return from_mapping(cls, load_yaml(path or config_path("admittance.yaml")), "admittance.yaml")

    def gains(self, u_damping: np.ndarray, u_stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Denormalise U in [-1, 1] into B and K."""
        return _geometric(u_damping, self.damping_range), _geometric(u_stiffness, self.stiffness_range)

    def actions(self, damping: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The inverse of :meth:`gains`: (U_B, U_K) of gains B, K inside the ranges; ValueError outside."""
        return (_geometric_inverse(damping, self.damping_range, "damping"),
                _geometric_inverse(stiffness, self.stiffness_range, "stiffness"))


def _geometric(u: np.ndarray, bounds_: tuple[float, float]) -> np.ndarray:
    lo, hi = bounds_
    return lo * (hi / lo) ** ((np.asarray(u, float) + 1.0) / 2.0)


def _geometric_inverse(gain: np.ndarray, bounds_: tuple[float, float], name: str) -> np.ndarray:
    lo, hi = bounds_
    gain = np.asarray(gain, float)
    if np.any(gain < lo * (1 - 1e-12)) or np.any(gain > hi * (1 + 1e-12)):
        raise ValueError(f"{name} {gain} is outside the action's range [{lo}, {hi}]")
    return 2.0 * np.log(gain / lo) / np.log(hi / lo) - 1.0


class AdmittanceState:
    """Both arms' admittance displacement dp and its rate dv (2, 3), the slave's in the master's frame."""

    def __init__(self) -> None:
        self.dp = np.zeros((2, 3))
        self.dv = np.zeros((2, 3))

    def reset(self) -> None:
        self.dp = np.zeros((2, 3))
        self.dv = np.zeros((2, 3))

    def advance(self, inverse_mass: np.ndarray, mirror_R: np.ndarray, mass_scale: float, force: np.ndarray,
                damping: np.ndarray, stiffness: np.ndarray, h: float) -> None:
        """Integrate one period on the loop's force sample (000 eq. 2), held over the period, with each
        robot's inverse apparent mass at its handle (2, 3, 3), world axes (000 eq. 5)."""
        self.dp, self.dv = admittance_period(inverse_mass, mirror_R, mass_scale, self.dp, self.dv, force, damping,
                                             stiffness, h, EXPM_TERMS)


@njit(cache=True)
def zoh_transition(A, G, terms):
    """(Phi, Gamma) = the top rows of exp([[A, G], [0, 0]]) for a 6 x 6 A and 6 x 3 G, already scaled
    by the period: the zero-order-hold transition and input matrices. A scaling-and-squaring Taylor
    series (scaled to norm <= 0.25, where ``terms`` = 12 leave a relative truncation error below
    1e-16), using the block structure: the k-th power's top rows are [A^k, A^(k-1) G],
    and [Phi, Gamma]^2 = [Phi^2, Phi Gamma + Gamma]."""
    norm = 0.0
    for i in range(6):
        row = 0.0
        for j in range(6):
            row += abs(A[i, j])
        for j in range(3):
            row += abs(G[i, j])
        norm = max(norm, row)
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    scale = 2.0 ** squarings
    As, Gs = A / scale, G / scale
    Phi, Gamma = np.eye(6) + As, Gs.copy()
    term_A, next_A, next_G = As.copy(), np.empty((6, 6)), np.empty((6, 3))
    for k in range(2, terms + 1):
        matmul(term_A, As, next_A)
        matmul(term_A, Gs, next_G)
        for i in range(6):
            for j in range(6):
                term_A[i, j] = next_A[i, j] / k
                Phi[i, j] += term_A[i, j]
            for j in range(3):
                Gamma[i, j] += next_G[i, j] / k
    for _ in range(squarings):
        matmul(Phi, Gamma, next_G)
        matmul(Phi, Phi, next_A)
        Phi[:, :] = next_A
        Gamma += next_G
    return Phi, Gamma


@njit(cache=True)
def zoh_step(dp, dv, force, Minv, B, K, h, terms):
    """The exact ZOH step of a batch of arms (n, 3) given the inverse mass Minv (n, 3, 3):
    x' = A x + G f with A = [[0, I], [-M^-1 K, -M^-1 B]], G = [0; M^-1], exact over h."""
    n = dp.shape[0]
    dp_new, dv_new = np.empty_like(dp), np.empty_like(dv)
    A, G = np.zeros((6, 6)), np.zeros((6, 3))
    for r in range(n):
        for i in range(3):
            A[i, 3 + i] = h
            for j in range(3):
                A[3 + i, j] = -Minv[r, i, j] * K[r, j] * h
                A[3 + i, 3 + j] = -Minv[r, i, j] * B[r, j] * h
                G[3 + i, j] = Minv[r, i, j] * h
        Phi, Gamma = zoh_transition(A, G, terms)
        for i in range(6):
            s = 0.0
            for j in range(3):
                s += Phi[i, j] * dp[r, j] + Phi[i, 3 + j] * dv[r, j] + Gamma[i, j] * force[r, j]
            if i < 3:
                dp_new[r, i] = s
            else:
                dv_new[r, i - 3] = s
    return dp_new, dv_new


@njit(cache=True)
def admittance_period(Minv_world, mirror_R, mass_scale, dp, dv, force, B, K, h, terms):
    """Both arms' admittance over one period from each robot's inverse apparent mass at its handle,
    world axes (2, 3, 3; physics.Physics.inverse_apparent_masses): the slave's rotated into the
    master's frame (R Minv R^T with the mirror rotation), divided by the mass scale, then zoh_step.
    Returns (dp, dv) (2, 3)."""
    Minv = np.empty((2, 3, 3))
    Minv[0] = Minv_world[0]
    tmp = np.empty((3, 3))
    matmul(mirror_R, Minv_world[1], tmp)
    matmul(tmp, mirror_R.T, Minv[1])
    for r in range(2):
        for i in range(3):
            for j in range(3):
                Minv[r, i, j] /= mass_scale
    return zoh_step(dp, dv, force, Minv, B, K, h, terms)
