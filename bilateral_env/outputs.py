"""What one step returns, assembled from the env's state: the signals that the reward, the observation
and the info read; the score's errors of the step; the observation (layout.py); the patient's ground
truth for the info. Free functions of the physics' readouts and the controller's arrays."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numba import njit

from . import layout, score
from .series import MM_PER_M


def step_signals(physics, mirror, intended_master_frame: np.ndarray, tick: int,
                 force_true: np.ndarray) -> dict[str, np.ndarray]:
    """The step's readouts for reward, observation and info (master's frame where named so); ``tick``
    the patient's neural tick, ``force_true`` the handles' true forces."""
    handles = physics.handle_positions()
    k = min(tick, len(intended_master_frame) - 1)
    velocity = physics.handle_velocity.copy()
    velocity[1] = mirror.vector_to_master(velocity[1])
    return {"master": handles[0], "slave": handles[1], "slave_mapped": mirror.to_master(handles[1]),
            "intended": intended_master_frame[k].copy(), "velocity": velocity, "force": force_true.copy(), "tick": k}


def handle_history_after(history: np.ndarray | None, signals: dict[str, np.ndarray], step: int) -> np.ndarray:
    """The last 4 post-step handle positions (master's frame), (4, 2, 3) oldest first, after step ``step``
    (1 the first; ``history`` the previous step's, shifted in place). The first sample stands for the ones
    before it, as score.backward_jerk pads the episode's series, so the summed jerk reward equals the
    episode score's term exactly."""
    if step == 1:
        history = np.empty((4, 2, 3))
    else:
        history[:-1] = history[1:]
    history[-1, 0], history[-1, 1] = signals["master"], signals["slave_mapped"]
    if step == 1:
        history[:-1] = history[-1]
    return history


def step_errors(signals: dict[str, np.ndarray], handle_history: np.ndarray, reference: np.ndarray | None,
                dt: float, handle_weights: tuple[float, float], force_comfort: float | None) -> dict[str, float]:
    """The score's errors of this step in physical units: score.step_errors of one step, with the jerk of
    score.last_jerk, in one compiled call (:func:`step_error_values`; tests/test_metrics.py holds the two
    equal, to the bit on this NumPy build). ValueError for an input of the wrong shape (the compiled
    call does not check its indices)."""
    history = np.asarray(handle_history, np.float64)
    _check_shapes(master=(signals["master"], (3,)), slave_mapped=(signals["slave_mapped"], (3,)),
                  intended=(signals["intended"], (2, 3)), force=(signals["force"], (2, 3)),
                  handle_history=(history, (4, 2, 3)),
                  reference=(_NO_REFERENCE if reference is None else reference, (3,)))
    out = np.empty(len(STEP_ERROR_KEYS))
    step_error_values(master=signals["master"], slave_mapped=signals["slave_mapped"], intended=signals["intended"],
                      force=signals["force"], reference=_NO_REFERENCE if reference is None else reference,
                      has_reference=reference is not None, history=history, dt3=dt ** 3,
                      w_master=handle_weights[0], w_slave=handle_weights[1],
                      force_comfort=math.inf if force_comfort is None else force_comfort, out=out)
    errors = dict(zip(STEP_ERROR_KEYS, out.tolist()))
    if force_comfort is None:
        del errors["force_above"]
    return errors


def _check_shapes(**named: tuple[np.ndarray, tuple[int, ...]]) -> None:
    for name, (value, shape) in named.items():
        if np.shape(value) != shape:
            raise ValueError(f"step_errors: {name} must have shape {shape}, got {np.shape(value)}")


STEP_ERROR_KEYS = (*score.ERROR_TERMS, "force_above")
_NO_REFERENCE = np.zeros(3)


@njit(cache=True)
def _norm3(x0: float, x1: float, x2: float) -> float:
    # (x0^2 + x2^2) + x1^2: the order in which NumPy's einsum sums a 3-vector on this build (series.vector_norm;
    # its two-lane SIMD kernel pairs x0 with x2), so that the step's errors equal score.step_errors' bit for bit
    # here and the rollouts their fingerprints; a build that pairs the lanes otherwise differs in the last bit.
    return math.sqrt((x0 * x0 + x2 * x2) + x1 * x1)


@njit(cache=True)
def _norm_of_difference(a, b) -> float:
    return _norm3(a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True)
def step_error_values(master, slave_mapped, intended, force, reference, has_reference, history, dt3, w_master,
                      w_slave, force_comfort, out):
    """score.step_errors of one step into ``out`` (STEP_ERROR_KEYS): positions (3,) and (2, 3) as there,
    ``history`` (4, 2, 3) the last four handle positions oldest first (handle_history_after), ``dt3`` the
    period cubed; ``force_comfort`` inf for a score without one. The jerk is score.backward_jerk's third
    difference, each operation in its order."""
    jerk = np.empty(2)
    for r in range(2):
        d = (history[3, r] - 3 * history[2, r] + 3 * history[1, r] - history[0, r]) / dt3
        jerk[r] = _norm3(d[0], d[1], d[2])
    intention = (_norm_of_difference(intended[0], master), _norm_of_difference(intended[1], slave_mapped))
    pushes = (_norm3(force[0, 0], force[0, 1], force[0, 2]), _norm3(force[1, 0], force[1, 1], force[1, 2]))
    tracking = 0.0
    if has_reference:
        tracking = w_master * _norm_of_difference(reference, master) + w_slave * _norm_of_difference(reference,
                                                                                                    slave_mapped)
    out[0] = tracking * MM_PER_M
    out[1] = (w_master * intention[0] + w_slave * intention[1]) * MM_PER_M
    out[2] = _norm_of_difference(master, slave_mapped) * MM_PER_M
    out[3] = w_master * pushes[0] + w_slave * pushes[1]
    out[4] = w_master * jerk[0] + w_slave * jerk[1]
    above = (1.0 if pushes[0] > force_comfort else 0.0, 1.0 if pushes[1] > force_comfort else 0.0)
    out[5] = w_master * above[0] + w_slave * above[1]


def no_errors(force_comfort: float | None) -> dict[str, float]:
    """The errors of a step whose state is not finite: none, so no reward is earned."""
    errors = dict.fromkeys(score.ERROR_TERMS, 0.0)
    if force_comfort is not None:
        errors["force_above"] = 0.0
    return errors


def observation(obs_layout: layout.ObservationLayout, role_fields: Mapping[str, np.ndarray],
                extra_fields: Mapping[str, np.ndarray], step: int, n_nominal: int) -> np.ndarray:
    """The layout's observation, written field by field into a fresh float32 array (a copy):
    ``role_fields`` (2, 3) per layout.ROLE_FIELDS name, ``extra_fields`` (2, 3) per extra field."""
    assert tuple(role_fields) == layout.ROLE_FIELDS, tuple(role_fields)
    obs = np.empty(obs_layout.size, np.float32)
    per_role = obs[:layout.PHASE_SLICE.start].reshape(2, -1)   # (2, 21) in layout.ROLE_FIELDS order
    for j, field in enumerate(role_fields.values()):
        per_role[:, 3 * j:3 * j + 3] = field
    phase = 2 * np.pi * step / max(n_nominal, 1)
    obs[layout.PHASE_SLICE] = (math.sin(phase), math.cos(phase), step / n_nominal)
    for field in obs_layout.extra_fields:
        for r, role in enumerate(layout.ROLES):
            obs[obs_layout.slice(role, field)] = extra_fields[field][r]
    return obs


def ground_truth(intention, behaviour, tick: int) -> dict[str, np.ndarray]:
    """The patient's ground truth at neural tick ``tick``: intention.PHASES codes; effort, capacity and
    spasm level per arm."""
    return {"phase": intention.phase[tick].copy(), "effort": behaviour.effort[tick].copy(),
            "capacity": behaviour.capacity[tick].copy(), "spasm": behaviour.spasm[tick].copy()}


def spastic_truth(state, tick: int) -> dict[str, np.ndarray]:
    """The spastic patient's state per arm (spasticity.SpasticState) after neural tick ``tick``, the
    oracle's to read."""
    k = max(min(tick, len(state.stretch_hist)) - 1, 0)
    return {"reflex": state.reflex.copy(), "end_range": state.end_range.copy(), "clonus": state.held > 0.0,
            "drive": state.drive.copy(), "tone": state.tone.copy(), "stretch": state.stretch_hist[k, :, 0].copy()}
