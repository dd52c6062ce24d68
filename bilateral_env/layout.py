"""The observation and action layouts, named in one place (STYLE.md point 3).

The robots' roles are ordered (master, slave); axes (x, y, z) of the patient frame (x forward, y left, z up).
Slave quantities in the observation are mapped into the master's exercise frame through the mirror map
(see :mod:`bilateral_env.protocols`), so that one scheduler rule means the same thing on both robots.

Action (12 values in [-1, 1]): the normalised fuzzy output U for delta B and delta K (000 Fig. 3),
``action.reshape(2, 2, 3)[role, gain, axis]`` with gain 0 = delta B, 1 = delta K.

Observation (45 values), per robot role (21 values each, master first)::

    force      3  filtered handle force, N (000 Fig. 3 input f)
    dforce     3  its time derivative, N/s (input of EC)
    dp         3  admittance trajectory change delta p, m (000 eq. 1)
    dp_dot     3  its rate, m/s
    track_err  3  desired minus measured handle position, m
    damping    3  current B per axis, N s/m
    stiffness  3  current K per axis, N/m

followed by the phase block (3 values): sin and cos of the exercise phase, and t / T.

Observation v2 (63 values, the env's ``observation="v2"``): v1's 45 followed by, per role (9 each,
master first; bilateral_env/signal_history.py)::

    velocity    3  measured handle velocity, m/s (the slave's in the master's exercise frame)
    force_slow  3  the force low-passed over 1 s, N
    dforce_rms  3  the RMS of its rate over 1 s, N/s
"""

from __future__ import annotations

import numpy as np

ROLES = ("master", "slave")   # the robots' roles; the patient's arms are unaffected / affected
AXES = ("x", "y", "z")
GAINS = ("damping", "stiffness")

N_ROLES = len(ROLES)
N_AXES = len(AXES)
ACTION_SIZE = N_ROLES * len(GAINS) * N_AXES  # 12

ROLE_FIELDS = ("force", "dforce", "dp", "dp_dot", "track_err", "damping", "stiffness")
ROLE_OBS_SIZE = len(ROLE_FIELDS) * N_AXES  # 21
PHASE_FIELDS = ("phase_sin", "phase_cos", "progress")
OBS_SIZE = N_ROLES * ROLE_OBS_SIZE + len(PHASE_FIELDS)  # 45


def obs_slice(role: str, field: str) -> slice:
    """Slice of ``field`` (one of ROLE_FIELDS) of ``role`` (one of ROLES) in the flat observation."""
    a = ROLES.index(role)
    f = ROLE_FIELDS.index(field)
    start = a * ROLE_OBS_SIZE + f * N_AXES
    return slice(start, start + N_AXES)


PHASE_SLICE = slice(N_ROLES * ROLE_OBS_SIZE, OBS_SIZE)


class ObservationLayout:
    """One version of the flat observation: per-role blocks of ``role_fields`` (3 axes each), the phase
    block, then per-role blocks of ``extra_fields``; version v1 has no extra fields (the 45 above)."""

    def __init__(self, version: str, extra_fields: tuple[str, ...] = ()) -> None:
        self.version = version
        self.extra_fields = extra_fields
        self.size = OBS_SIZE + N_ROLES * len(extra_fields) * N_AXES

    def slice(self, role: str, field: str) -> slice:
        """Slice of ``field`` of ``role`` (one of ROLES) in this version's flat observation."""
        if field in ROLE_FIELDS:
            return obs_slice(role, field)
        if field not in self.extra_fields:
            raise ValueError(f"observation {self.version} has no field {field!r}; fields: "
                             f"{[*ROLE_FIELDS, *self.extra_fields]}")
        start = OBS_SIZE + (ROLES.index(role) * len(self.extra_fields) + self.extra_fields.index(field)) * N_AXES
        return slice(start, start + N_AXES)


OBSERVATIONS = {"v1": ObservationLayout("v1"),
                "v2": ObservationLayout("v2", ("velocity", "force_slow", "dforce_rms"))}


OBSERVATION_SIZES = tuple(o.size for o in OBSERVATIONS.values())


def observation_layout(version: str) -> ObservationLayout:
    if version not in OBSERVATIONS:
        raise ValueError(f"unknown observation version {version!r}; valid: {sorted(OBSERVATIONS)}")
    return OBSERVATIONS[version]


def obs_field(obs: np.ndarray, field: str) -> np.ndarray:
    """``field`` of both robots, shape ``obs.shape[:-1] + (2, 3)``; works on a batch of observations."""
    obs = np.asarray(obs)
    if obs.shape[-1] not in OBSERVATION_SIZES:   # every version begins with v1's fields
        raise ValueError(f"observation has {obs.shape[-1]} values, the layouts have {OBSERVATION_SIZES}")
    return np.stack([obs[..., obs_slice(role, field)] for role in ROLES], axis=-2)


def action_from_gains(u_damping: np.ndarray, u_stiffness: np.ndarray) -> np.ndarray:
    """Flat action from normalised outputs of shape (..., 2 arms, 3 axes) for delta B and delta K."""
    u_damping = np.asarray(u_damping, dtype=np.float64)
    u_stiffness = np.asarray(u_stiffness, dtype=np.float64)
    if u_damping.shape[-2:] != (N_ROLES, N_AXES) or u_stiffness.shape != u_damping.shape:
        raise ValueError(f"expected matching shapes (..., {N_ROLES}, {N_AXES}), got "
                         f"{u_damping.shape} and {u_stiffness.shape}")
    stacked = np.stack([u_damping, u_stiffness], axis=-2)  # (..., arm, gain, axis)
    return stacked.reshape(*u_damping.shape[:-2], ACTION_SIZE)


def gains_from_action(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`action_from_gains`: (u_damping, u_stiffness), each (..., 2, 3)."""
    action = np.asarray(action)
    if action.shape[-1] != ACTION_SIZE:
        raise ValueError(f"action has {action.shape[-1]} values, the layout has {ACTION_SIZE}")
    a = action.reshape(*action.shape[:-1], N_ROLES, len(GAINS), N_AXES)
    return a[..., 0, :], a[..., 1, :]


def side_sign(role: str) -> float:
    """-1 for the master's (right) side, +1 for the slave's (left) side (the world's y axis points left)."""
    return -1.0 if role == "master" else 1.0


def validated_action(action) -> np.ndarray:
    """The action as float64 (ACTION_SIZE,); NaN, inf, values outside [-1, 1] (beyond float32 rounding)
    or a wrong shape raise ValueError naming the indices. Nothing is clipped."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_SIZE,):
        raise ValueError(f"action must have shape ({ACTION_SIZE},), got {a.shape}")
    if not np.abs(a).max() <= 1.0 + 1e-6:   # also False for NaN
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a)).tolist()
            raise ValueError(f"action has NaN or inf at indices {bad}")
        bad = np.flatnonzero(np.abs(a) > 1.0 + 1e-6).tolist()
        raise ValueError(f"action must lie in [-1, 1]; indices {bad} are outside: {a[bad]}")
    return a
