"""004 III.C's safeguards: the watchdog's soft and hard shutdowns and the patient's stop.

- Hard (critical events: an orthosis force beyond the hard limit, a robot joint beyond its speed
  limit, a non-finite state): an immediate shutdown. The robots' joint targets are frozen at their
  measured positions in the tick of the event, so the velocity command is zero at once (004: "hard
  immediate shutdown"; the emergency stop that cuts power is not simulated).
- Soft (non-critical events: an orthosis force beyond the soft limit, a demand faster than the soft
  speed limit, an eq. 4 residual showing the orthoses moved on the arm): a controlled shutdown. The
  admittance is frozen and the demand's velocity is ramped to zero at no more than the deceleration
  limit per joint, then held.
- The patient's stop (004 III.C.3's user-stop switch): the demand returns smoothly (minimum jerk,
  ``patient_stop.duration``) from where it is to the rest posture (on the support pad), then holds.

The stop profiles are plain functions of the demand's state, tested on their own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from ..config import ConfigError, bounds
from .arm_model import JOINTS, PRISMATIC

MODES = ("run", "soft_stop", "hard_stop", "patient_stop")
RUN, SOFT, HARD, PATIENT = range(4)


@dataclass(frozen=True)
class WatchdogConfig:
    """ipam.yaml ``watchdog``."""

    soft_force: float = field(metadata=bounds(1.0, 1000.0))     # N per orthosis: soft shutdown
    hard_force: float = field(metadata=bounds(1.0, 1000.0))     # N per orthosis: hard shutdown
    soft_speed: tuple[float, float] = field(metadata=bounds(0.0, 1000.0, open_lo=True))   # demand: m/s, deg/s
    soft_decel: tuple[float, float] = field(metadata=bounds(0.0, 1e4, open_lo=True))      # m/s^2, deg/s^2
    ik_residual: float = field(metadata=bounds(0.0, 1.0, open_lo=True))                   # m
    robot_speed_fraction: float = field(metadata=bounds(0.1, 1.0))   # of the UR5's joint speed limits

    def __post_init__(self) -> None:
        if not self.soft_force < self.hard_force:
            raise ConfigError("ipam.yaml: watchdog.soft_force must be below hard_force")

    def per_joint(self, pair: tuple[float, float]) -> np.ndarray:
        """(translations, rotations) -> per joint: m/s or rad/s (given in deg in the YAML)."""
        return np.where(PRISMATIC, pair[0], np.deg2rad(pair[1]))


@dataclass(frozen=True)
class PatientStopConfig:
    duration: float = field(metadata=bounds(0.2, 20.0))   # s, from the stop to the rest posture


@njit(cache=True)
def soft_stop_velocity(v: np.ndarray, decel: np.ndarray, h: float) -> np.ndarray:
    """One tick of the soft stop: each joint's demand velocity moves toward 0 by at most decel h."""
    return np.sign(v) * np.maximum(np.abs(v) - decel * h, 0.0)


@njit(cache=True)
def min_jerk(start: np.ndarray, end: np.ndarray, s: float) -> np.ndarray:
    """The minimum-jerk path (Flash & Hogan) from start to end at phase s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return start + (end - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)


# The watchdog's events, most critical first (check_events' order); EVENT_MODES[event] is its stop.
NO_EVENT, NON_FINITE, HARD_FORCE, ROBOT_SPEED, SOFT_FORCE, DEMAND_SPEED, IK_RESIDUAL, PATIENT_REQUEST = range(8)
EVENT_MODES = (RUN, HARD, HARD, HARD, SOFT, SOFT, SOFT, PATIENT)


class WatchdogLimits(NamedTuple):
    """The limits as the compiled check reads them, SI per joint (WatchdogConfig's, resolved)."""

    soft_force: float          # N per orthosis
    hard_force: float
    soft_speed: np.ndarray     # (6,) the demand: m/s | rad/s
    ik_residual: float         # m
    robot_qd_max: np.ndarray   # (12,) rad/s: the fraction of the UR5s' limits


def watchdog_limits(cfg: WatchdogConfig, robot_qd_limit: np.ndarray) -> WatchdogLimits:
    return WatchdogLimits(float(cfg.soft_force), float(cfg.hard_force), cfg.per_joint(cfg.soft_speed),
                          float(cfg.ik_residual), cfg.robot_speed_fraction * np.asarray(robot_qd_limit, float))


@njit(cache=True, inline='always')
def check_events(force, demand_velocity, ik_residual, robot_qd, finite, limits):
    """(event, joint, value) of one tick's signals, the most critical first: value is what exceeded its
    limit (N, rad/s, m/s | rad/s, m); joint is -1 where none applies. NO_EVENT when all hold."""
    peak = max(math.sqrt(force[0] ** 2 + force[1] ** 2 + force[2] ** 2),
               math.sqrt(force[3] ** 2 + force[4] ** 2 + force[5] ** 2))
    if not finite:
        return NON_FINITE, -1, 0.0
    if peak > limits.hard_force:
        return HARD_FORCE, -1, peak
    for j in range(robot_qd.shape[0]):
        if abs(robot_qd[j]) > limits.robot_qd_max[j]:
            return ROBOT_SPEED, j, abs(robot_qd[j])
    if peak > limits.soft_force:
        return SOFT_FORCE, -1, peak
    for j in range(demand_velocity.shape[0]):
        if abs(demand_velocity[j]) > limits.soft_speed[j]:
            return DEMAND_SPEED, j, abs(demand_velocity[j])
    if ik_residual > limits.ik_residual:
        return IK_RESIDUAL, -1, ik_residual
    return NO_EVENT, -1, 0.0


def event_reason(event: int, joint: int, value: float, limits: WatchdogLimits) -> str:
    """The stop's reason: the quantity, its value, its limit and unit."""
    if event == NON_FINITE:
        return "non-finite state"
    if event in (HARD_FORCE, SOFT_FORCE):
        limit = limits.hard_force if event == HARD_FORCE else limits.soft_force
        return f"orthosis force {value:.1f} N > {limit:g} N"
    if event == ROBOT_SPEED:
        return f"robot joint {joint} speed {value:.3g} rad/s > {limits.robot_qd_max[joint]:.3g} rad/s"
    if event == DEMAND_SPEED:
        return demand_speed_reason(joint, value, float(limits.soft_speed[joint]))
    if event == IK_RESIDUAL:
        return (f"orthosis positions inconsistent with the arm model (eq. 4 residual {value:.3g} m "
                f"> {limits.ik_residual:g} m)")
    if event == PATIENT_REQUEST:
        return "patient stop"
    raise ValueError(f"no reason for event {event}")


def demand_speed_reason(joint: int, velocity: float, limit: float) -> str:
    """The soft stop's reason for a demand too fast, in the YAML's units (m/s | deg/s)."""
    if PRISMATIC[joint]:
        return f"demand speed of {JOINTS[joint]} {abs(velocity):.3g} m/s > {limit:.3g} m/s"
    return f"demand speed of {JOINTS[joint]} {np.rad2deg(abs(velocity)):.3g} deg/s > {np.rad2deg(limit):.3g} deg/s"
