"""Baseline gain schedulers, with the same ``predict`` protocol as a loaded Stable-Baselines3 model.

``predict(obs, state=None, episode_start=None, deterministic=True) -> (action, state)`` takes one flat
observation (``layout.OBS_SIZE``) or a batch ``(n, OBS_SIZE)`` and returns float32 actions
(``layout.ACTION_SIZE``, or ``(n, ACTION_SIZE)``) in [-1, 1]. The action is the normalised fuzzy
output U for delta B and delta K of each arm and axis (000 Fig. 3); the env denormalises it. The
policies read only the observation and hold no simulator.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bilateral_env.admittance import AdmittanceConfig
from bilateral_env.layout import ACTION_SIZE, OBS_SIZE, ROLES, action_from_gains, obs_field
from controllers.fuzzy import FuzzyConfig, FuzzyInference, InputRanges, push_inputs


def _batch_shape(obs: np.ndarray) -> tuple[int, ...]:
    if obs.shape[-1:] != (OBS_SIZE,):
        raise ValueError(f"observation must end in {OBS_SIZE} values, got shape {obs.shape}")
    return obs.shape[:-1]


def scheduler_inputs(force: np.ndarray, dforce: np.ndarray,
                     ranges: InputRanges) -> tuple[np.ndarray, np.ndarray]:
    """E and EC of each arm and axis from handle force (N) and its rate (N/s), shape (..., 2, 3).

    Stated assumption (configs/fuzzy.yaml): E = |f| / force_n and EC = sign(f) df/dt / dforce_n_per_s,
    so that Table 1 acts on the magnitude of the push and on whether it grows (EC > 0) or is
    released (EC < 0), the same for a push in +x as in -x.
    """
    arm_ranges = [getattr(ranges, arm) for arm in ROLES]
    force_n = np.array([[r.force_n] for r in arm_ranges])  # (2 arms, 1)
    dforce_n_per_s = np.array([[r.dforce_n_per_s] for r in arm_ranges])
    return push_inputs(force, dforce, force_n, dforce_n_per_s)


class FuzzyGainScheduler:
    """The fuzzy adaptive admittance of paper 000 (section II.B): one Table 1 rule base per arm and
    axis, from the handle force and its derivative to U, used for both delta B and delta K (the paper
    infers both from the same fuzzy system). A steady or growing push gives U < 0 (the robot yields),
    a release gives U > 0 (it stiffens back toward the reference), no force gives U = 0 (nominal gains).
    Input normalisation: :func:`scheduler_inputs`.
    """

    def __init__(self, config: FuzzyConfig | None = None, admittance: AdmittanceConfig | None = None) -> None:
        self.config = FuzzyConfig.load() if config is None else config
        self.admittance = AdmittanceConfig.load() if admittance is None else admittance
        self.inference = FuzzyInference(self.config)
        scales, adm = self.config.output_scales, self.admittance
        for sign in (-1.0, 1.0):   # the paper's whole output range must be actions (ValueError if not)
            adm.actions(adm.damping_nominal + sign * scales.damping, adm.stiffness_nominal + sign * scales.stiffness)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float64)
        e, ec = scheduler_inputs(obs_field(obs, "force"), obs_field(obs, "dforce"), self.config.input_ranges)
        u = self.inference.infer(e, ec)
        scales, adm = self.config.output_scales, self.admittance
        # 000 Fig. 3: delta B = U scale_B, delta K = U scale_K about B0, K0, then in the env's coordinates.
        u_b, u_k = adm.actions(adm.damping_nominal + scales.damping * np.clip(u, -1.0, 1.0),
                               adm.stiffness_nominal + scales.stiffness * np.clip(u, -1.0, 1.0))
        return np.clip(action_from_gains(u_b, u_k), -1.0, 1.0).astype(np.float32), state


class ConstantGains:
    """The same normalised gains (U_B, U_K) on every arm and axis, whatever the observation: fixed gains."""

    def __init__(self, u_damping: float, u_stiffness: float) -> None:
        for name, u in (("u_damping", u_damping), ("u_stiffness", u_stiffness)):
            if not -1.0 <= u <= 1.0:
                raise ValueError(f"{name} must be in [-1, 1], got {u}")
        self.u_damping, self.u_stiffness = float(u_damping), float(u_stiffness)
        self.action = action_from_gains(np.full((2, 3), self.u_damping),
                                        np.full((2, 3), self.u_stiffness)).astype(np.float32)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        batch = _batch_shape(np.asarray(obs))
        return np.broadcast_to(self.action, (*batch, ACTION_SIZE)).copy(), state


class ConstantActionPolicy(ConstantGains):
    """The same value for every entry of the action."""

    def __init__(self, value: float) -> None:
        if not -1.0 <= value <= 1.0:
            raise ValueError(f"action value must be in [-1, 1], got {value}")
        super().__init__(value, value)
        self.value = float(value)


class FixedGainAdmittance(ConstantGains):
    """The non-adaptive admittance of the paper: constant nominal B0 and K0 (configs/admittance.yaml)."""

    def __init__(self, admittance: AdmittanceConfig | None = None) -> None:
        adm = AdmittanceConfig.load() if admittance is None else admittance
        u_b, u_k = adm.actions(adm.damping_nominal, adm.stiffness_nominal)
        super().__init__(float(u_b), float(u_k))


class StiffPositionControl(ConstantActionPolicy):
    """U = +1 everywhere: the largest B and K the action bounds allow, so the robots follow the
    reference as rigidly as the admittance can (no patient cooperation)."""

    def __init__(self) -> None:
        super().__init__(1.0)


class LimpAdmittance(ConstantActionPolicy):
    """U = -1 everywhere: the lowest B and K of the action range (the robot yields to any push)."""

    def __init__(self) -> None:
        super().__init__(-1.0)


class NominalAction(ConstantActionPolicy):
    """U = 0 everywhere: the geometric middle of each gain range."""

    def __init__(self) -> None:
        super().__init__(0.0)
