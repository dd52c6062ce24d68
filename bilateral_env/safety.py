"""The watchdog: a protective stop on force, speed, workspace, joint limits or simulator instability.

It checks every physics substep of a loop period (the substep loop records them in buffers and the
scan is compiled), and the stop takes effect at the end of that period: within 100 ms at the 10 Hz
loop, inside the UR safety system's 250 ms detection time (docs/reference.md). Like paper 004's hard
shutdown, a stop ends the episode whatever the policy does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit

from .arm import shoulder_angles
from .config import bounds, config_path, from_mapping, load_yaml

# The checks, in the order the scan takes them at one substep.
CHECK_NAMES = ("force", "handle_speed", "workspace", "robot_joint_limit", "robot_joint_speed", "affected_arm_rom")
CHECK_HAS_VALUE = (True, True, True, False, False, False)


@dataclass(frozen=True)
class SafetyConfig:
    force_limit: float = field(metadata=bounds(1.0, 1000.0))
    handle_speed_limit: float = field(metadata=bounds(0.01, 5.0))
    min_hand_distance: float = field(metadata=bounds(0.0, 0.5))
    max_reach_fraction: float = field(metadata=bounds(0.3, 1.0))
    joint_margin: float = field(metadata=bounds(0.0, 0.5))
    affected_rom_fraction: float = field(metadata=bounds(0.1, 1.0))
    rom_joints: tuple[int, ...] = field(metadata=bounds(0, 6))
    stop_on_mujoco_warning: bool

    @classmethod
    def load(cls, path: str | Path | None = None) -> SafetyConfig:
        return from_mapping(cls, load_yaml(path or config_path("safety.yaml")), "safety.yaml")


class Limits(NamedTuple):
    """One scene's limits, as the compiled scan reads them (a named record: fields cannot be swapped)."""

    force: float                    # N, on either handle
    speed: float                    # m/s, either handle
    hand_distance_lo: np.ndarray    # (2,) m, handle to its shoulder
    hand_distance_hi: np.ndarray    # (2,)
    robot_q_lo: np.ndarray          # (12,) rad, both robots
    robot_q_hi: np.ndarray          # (12,)
    robot_qd: np.ndarray            # (12,) rad/s
    affected_q_lo: np.ndarray       # (7,) rad, the affected arm in 002 Table 1's angles
    affected_q_hi: np.ndarray       # (7,)
    shoulders: np.ndarray           # (2, 3) world, the centres of the workspace spheres
    affected_side: float            # side sign of the affected arm (arm.py)
    dt: float                       # s between samples (the physics timestep)


def scene_limits(cfg: SafetyConfig, robot_q_range: tuple[np.ndarray, np.ndarray], robot_qd: np.ndarray,
                 arm_range_deg: np.ndarray, reach: float, shoulders: np.ndarray, affected_side: float,
                 dt: float) -> Limits:
    """The watchdog's limits for one scene: the robots' joint ranges (less the margin) and speeds,
    the hands within [min distance, reach fraction] of their shoulders, the affected arm within its
    range-of-motion fraction on the guarded joints (``rom_joints``; the others unguarded)."""
    lo, hi = np.deg2rad(np.asarray(arm_range_deg, float)).T
    centre, half = (lo + hi) / 2, (hi - lo) / 2 * cfg.affected_rom_fraction
    half[np.setdiff1d(np.arange(len(half)), cfg.rom_joints)] = np.inf
    f64 = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731 - the scan's dtype
    return Limits(force=float(cfg.force_limit), speed=float(cfg.handle_speed_limit),
                  hand_distance_lo=np.full(2, cfg.min_hand_distance),
                  hand_distance_hi=np.full(2, reach * cfg.max_reach_fraction),
                  robot_q_lo=f64(robot_q_range[0] + cfg.joint_margin),
                  robot_q_hi=f64(robot_q_range[1] - cfg.joint_margin),
                  robot_qd=f64(robot_qd), affected_q_lo=f64(centre - half), affected_q_hi=f64(centre + half),
                  shoulders=f64(shoulders), affected_side=float(affected_side), dt=float(dt))


@njit(cache=True)
def watchdog_scan(force, handle_pos, robot_q, robot_qd, affected_posture, limits):
    """The first substep at which any limit is broken: (substep, check, value) or (-1, -1, 0).

    ``force`` (n, 2, 3) the patient's tared push on each handle; ``handle_pos`` (n + 1, 2, 3) with the
    previous period's last position first, so the speed of substep t is |p[t + 1] - p[t]| / dt;
    ``robot_q``/``robot_qd`` (n, 12); ``affected_posture`` (n, 8) (arm.py). At one substep the checks
    are taken in CHECK_NAMES order; the value is the largest over the arms (force, speed, distance).
    """
    n = force.shape[0]
    angles = np.empty(3)
    shoulders = limits.shoulders
    for t in range(n):
        peak_force, peak_speed, far, out_of_range = 0.0, 0.0, 0.0, False
        for r in range(2):
            fr = math.sqrt(force[t, r, 0] ** 2 + force[t, r, 1] ** 2 + force[t, r, 2] ** 2)
            peak_force = max(peak_force, fr)
            dx = handle_pos[t + 1, r, 0] - handle_pos[t, r, 0]
            dy = handle_pos[t + 1, r, 1] - handle_pos[t, r, 1]
            dz = handle_pos[t + 1, r, 2] - handle_pos[t, r, 2]
            peak_speed = max(peak_speed, math.sqrt(dx * dx + dy * dy + dz * dz) / limits.dt)
            sx = handle_pos[t + 1, r, 0] - shoulders[r, 0]
            sy = handle_pos[t + 1, r, 1] - shoulders[r, 1]
            sz = handle_pos[t + 1, r, 2] - shoulders[r, 2]
            dist = math.sqrt(sx * sx + sy * sy + sz * sz)
            far = max(far, dist)
            out_of_range |= dist < limits.hand_distance_lo[r] or dist > limits.hand_distance_hi[r]
        if peak_force > limits.force:
            return t, 0, peak_force
        if peak_speed > limits.speed:
            return t, 1, peak_speed
        if out_of_range:
            return t, 2, far
        for j in range(robot_q.shape[1]):
            if robot_q[t, j] < limits.robot_q_lo[j] or robot_q[t, j] > limits.robot_q_hi[j]:
                return t, 3, 0.0
        for j in range(robot_qd.shape[1]):
            if abs(robot_qd[t, j]) > limits.robot_qd[j]:
                return t, 4, 0.0
        shoulder_angles(affected_posture[t], limits.affected_side, angles)
        for j in range(7):
            a = angles[j] if j < 3 else affected_posture[t, 1 + j]
            if a < limits.affected_q_lo[j] or a > limits.affected_q_hi[j]:
                return t, 5, 0.0
    return -1, -1, 0.0


def describe_violation(substep: int, check: int, value: float) -> str | None:
    """The reason string of a watchdog_scan result, e.g. "force (141) at substep 6"; None if clear."""
    if substep < 0:
        return None
    detail = f" ({value:.3g})" if CHECK_HAS_VALUE[check] else ""
    return f"{CHECK_NAMES[check]}{detail} at substep {substep}"


@njit(cache=True)
def all_finite(a, b):
    """Whether every entry of both arrays is finite."""
    for x in a:
        if not math.isfinite(x):
            return False
    for x in b:  # noqa: SIM110 - numba compiles this loop, not a generator in all()
        if not math.isfinite(x):
            return False
    return True


def instability(qpos: np.ndarray, qvel: np.ndarray, warnings: np.ndarray, stop_on_warning: bool) -> str | None:
    """Simulator instability: non-finite state, or any MuJoCo warning counter raised this period."""
    if not all_finite(qpos, qvel):
        return "simulator_instability (non-finite state)"
    if stop_on_warning and warnings.any():   # counters, never negative
        return f"simulator_instability (MuJoCo warnings {np.flatnonzero(warnings).tolist()})"
    return None
