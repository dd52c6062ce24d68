"""What one step returns, assembled from the env's state: the signals that the reward, the observation
and the info read; the score's errors of the step; the observation (layout.py); the patient's ground
truth for the info. Free functions of the physics' readouts and the controller's arrays."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from . import layout, score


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


def handle_history_after(history: list[np.ndarray], signals: dict[str, np.ndarray], step: int) -> list[np.ndarray]:
    """The last 4 post-step handle positions (master's frame) after step ``step`` (1 the first). The first
    sample stands for the ones before it, as score.backward_jerk pads the episode's series, so the summed
    jerk reward equals the episode score's term exactly."""
    handles = np.stack([signals["master"], signals["slave_mapped"]])
    return ([handles] * 3 if step == 1 else history[1:]) + [handles]


def step_errors(signals: dict[str, np.ndarray], handle_history: list[np.ndarray], reference: np.ndarray | None,
                dt: float, handle_weights: tuple[float, float], force_comfort: float | None) -> dict[str, float]:
    """The score's errors of this step in physical units (score.step_errors)."""
    p_t3, p_t2, p_t1, p_t = handle_history
    jerk = [score.last_jerk(p_t[r], p_t1[r], p_t2[r], p_t3[r], dt) for r in range(2)]
    errors = score.step_errors(reference=reference, master=signals["master"], slave_mapped=signals["slave_mapped"],
                               intended=signals["intended"], force=signals["force"], jerk=jerk,
                               handle_weights=handle_weights, force_comfort=force_comfort)
    return {term: float(value) for term, value in errors.items()}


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
