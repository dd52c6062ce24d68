"""The watchdog: a protective stop on force, speed, workspace, joint limits or simulator instability.

It checks every physics substep of a loop period (the env records them in buffers and the check is
vectorised), and the stop takes effect at the end of that period: within 100 ms at the 10 Hz loop,
inside the UR safety system's 250 ms detection time (REFERENCE.md). Like paper 004's hard shutdown,
a stop ends the episode whatever the policy does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import bounds, config_path, from_mapping, load_yaml
from .kernels import CHECK_HAS_VALUE, CHECK_NAMES, all_finite, watchdog_scan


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


@dataclass(frozen=True)
class Limits:
    """Per-scene limits derived from the config (arrays broadcast against the substep buffers)."""

    force: float
    speed: float
    hand_distance: tuple[np.ndarray, np.ndarray]   # (min, max) per arm
    robot_q: tuple[np.ndarray, np.ndarray]         # (lo, hi) for the 12 robot joints
    robot_qd: np.ndarray                           # speed limit of the 12 robot joints
    affected_q: tuple[np.ndarray, np.ndarray]      # (lo, hi) for the affected arm's 7 joints


def watchdog_arguments(limits: Limits, shoulders: np.ndarray, affected_side: float, dt: float) -> tuple:
    """The scene's limits as kernels.watchdog_scan / measure_period take them (after the buffers)."""
    (lo, hi), (qlo, qhi), (alo, ahi) = limits.hand_distance, limits.robot_q, limits.affected_q
    arrays = (lo, hi, qlo, qhi, limits.robot_qd, alo, ahi)
    return (np.ascontiguousarray(shoulders, dtype=float), float(affected_side), float(dt), float(limits.force),
            float(limits.speed), *(np.ascontiguousarray(a, dtype=float) for a in arrays))


def first_violation(limits: Limits, *, force: np.ndarray, handle_pos: np.ndarray, shoulders: np.ndarray,
                    robot_q: np.ndarray, robot_qd: np.ndarray, affected_posture: np.ndarray, affected_side: float,
                    dt: float) -> str | None:
    """The first limit broken in a buffer of substeps, as a reason string, or None.

    Shapes: force (n, 2, 3) world N; handle_pos (n + 1, 2, 3), the previous period's last position
    first, so that the handle speed of every substep is a finite difference; shoulders (2, 3);
    robot_q/qd (n, 12); affected_posture (n, 8), the affected arm's postures (arm.py), whose 002
    angles are held to the range of motion. Compiled (kernels.watchdog_scan).
    """
    shoulders, side, dt, *limit_args = watchdog_arguments(limits, shoulders, affected_side, dt)
    substep, check, value = watchdog_scan(force, handle_pos, shoulders, robot_q, robot_qd, affected_posture, side,
                                          dt, *limit_args)
    return describe_violation(substep, check, value)


def describe_violation(substep: int, check: int, value: float) -> str | None:
    """The reason string of a kernels.watchdog_scan result, e.g. "force (141) at substep 6"; None if clear."""
    if substep < 0:
        return None
    detail = f" ({value:.3g})" if CHECK_HAS_VALUE[check] else ""
    return f"{CHECK_NAMES[check]}{detail} at substep {substep}"


def instability(qpos: np.ndarray, qvel: np.ndarray, warnings: np.ndarray, stop_on_warning: bool) -> str | None:
    """Simulator instability: non-finite state, or any MuJoCo warning counter raised this period."""
    if not all_finite(qpos, qvel):
        return "simulator_instability (non-finite state)"
    if stop_on_warning and warnings.any():   # counters, never negative
        return f"simulator_instability (MuJoCo warnings {np.flatnonzero(warnings).tolist()})"
    return None
