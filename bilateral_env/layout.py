"""The observation and action layouts, named in one place (STYLE.md point 3).

Arms are ordered (master, slave); axes (x, y, z) of the patient frame (x forward, y left, z up).
Slave quantities in the observation are mapped into the master's exercise frame through the mirror map
(see :mod:`bilateral_env.protocols`), so that one scheduler rule means the same thing on both arms.

Action (12 values in [-1, 1]): the normalised fuzzy output U for delta B and delta K (000 Fig. 3),
``action.reshape(2, 2, 3)[arm, gain, axis]`` with gain 0 = delta B, 1 = delta K.

Observation (45 values), per arm (21 values each, master first)::

    force      3  filtered handle force, N (000 Fig. 3 input f)
    dforce     3  its time derivative, N/s (input of EC)
    dp         3  admittance trajectory change delta p, m (000 eq. 1)
    dp_dot     3  its rate, m/s
    track_err  3  desired minus measured handle position, m
    damping    3  current B per axis, N s/m
    stiffness  3  current K per axis, N/m

followed by the phase block (3 values): sin and cos of the exercise phase, and t / T.
"""

from __future__ import annotations

import numpy as np

ROLES = ("master", "slave")   # the robots' roles; the patient's arms are unaffected / affected
ARMS = ROLES
AXES = ("x", "y", "z")
GAINS = ("damping", "stiffness")

N_ARMS = len(ARMS)
N_AXES = len(AXES)
ACTION_SIZE = N_ARMS * len(GAINS) * N_AXES  # 12

ARM_FIELDS = ("force", "dforce", "dp", "dp_dot", "track_err", "damping", "stiffness")
ARM_OBS_SIZE = len(ARM_FIELDS) * N_AXES  # 21
PHASE_FIELDS = ("phase_sin", "phase_cos", "progress")
OBS_SIZE = N_ARMS * ARM_OBS_SIZE + len(PHASE_FIELDS)  # 45


def obs_slice(arm: str, field: str) -> slice:
    """Slice of ``field`` (one of ARM_FIELDS) of ``arm`` (one of ARMS) in the flat observation."""
    a = ARMS.index(arm)
    f = ARM_FIELDS.index(field)
    start = a * ARM_OBS_SIZE + f * N_AXES
    return slice(start, start + N_AXES)


PHASE_SLICE = slice(N_ARMS * ARM_OBS_SIZE, OBS_SIZE)


def obs_field(obs: np.ndarray, field: str) -> np.ndarray:
    """``field`` of both arms, shape ``obs.shape[:-1] + (2, 3)``; works on a batch of observations."""
    obs = np.asarray(obs)
    if obs.shape[-1] != OBS_SIZE:
        raise ValueError(f"observation has {obs.shape[-1]} values, the layout has {OBS_SIZE}")
    return np.stack([obs[..., obs_slice(arm, field)] for arm in ARMS], axis=-2)


def action_from_gains(u_damping: np.ndarray, u_stiffness: np.ndarray) -> np.ndarray:
    """Flat action from normalised outputs of shape (..., 2 arms, 3 axes) for delta B and delta K."""
    u_damping = np.asarray(u_damping, dtype=np.float64)
    u_stiffness = np.asarray(u_stiffness, dtype=np.float64)
    if u_damping.shape[-2:] != (N_ARMS, N_AXES) or u_stiffness.shape != u_damping.shape:
        raise ValueError(f"expected matching shapes (..., {N_ARMS}, {N_AXES}), got "
                         f"{u_damping.shape} and {u_stiffness.shape}")
    stacked = np.stack([u_damping, u_stiffness], axis=-2)  # (..., arm, gain, axis)
    return stacked.reshape(*u_damping.shape[:-2], ACTION_SIZE)


def gains_from_action(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`action_from_gains`: (u_damping, u_stiffness), each (..., 2, 3)."""
    action = np.asarray(action)
    if action.shape[-1] != ACTION_SIZE:
        raise ValueError(f"action has {action.shape[-1]} values, the layout has {ACTION_SIZE}")
    a = action.reshape(*action.shape[:-1], N_ARMS, len(GAINS), N_AXES)
    return a[..., 0, :], a[..., 1, :]


def side_sign(role: str) -> float:
    """-1 for the master's (right) side, +1 for the slave's (left) side (the world's y axis points left)."""
    return -1.0 if role == "master" else 1.0
