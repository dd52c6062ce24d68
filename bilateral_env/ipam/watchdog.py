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

from dataclasses import dataclass, field

import numpy as np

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


def soft_stop_velocity(v: np.ndarray, decel: np.ndarray, h: float) -> np.ndarray:
    """One tick of the soft stop: each joint's demand velocity moves toward 0 by at most decel h."""
    return np.sign(v) * np.maximum(np.abs(v) - decel * h, 0.0)


def min_jerk(start: np.ndarray, end: np.ndarray, s: float) -> np.ndarray:
    """The minimum-jerk path (Flash & Hogan) from start to end at phase s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return start + (end - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def check_events(force: np.ndarray, demand_velocity: np.ndarray, ik_residual: float, robot_qd: np.ndarray,
                 robot_qd_limit: np.ndarray, finite: bool, cfg: WatchdogConfig,
                 soft_speed: np.ndarray) -> tuple[int, str | None]:
    """(mode, reason) of one tick's signals: HARD for critical events, SOFT for non-critical, RUN."""
    peak = max(float(np.linalg.norm(force[:3])), float(np.linalg.norm(force[3:])))
    if not finite:
        return HARD, "non-finite state"
    if peak > cfg.hard_force:
        return HARD, f"orthosis force {peak:.1f} N > {cfg.hard_force:g} N"
    fast = np.flatnonzero(np.abs(robot_qd) > cfg.robot_speed_fraction * robot_qd_limit)
    if fast.size:
        j = int(fast[0])
        return HARD, (f"robot joint {j} speed {abs(robot_qd[j]):.3g} rad/s > "
                      f"{cfg.robot_speed_fraction * robot_qd_limit[j]:.3g} rad/s")
    if peak > cfg.soft_force:
        return SOFT, f"orthosis force {peak:.1f} N > {cfg.soft_force:g} N"
    quick = np.flatnonzero(np.abs(demand_velocity) > soft_speed)
    if quick.size:
        return SOFT, demand_speed_reason(int(quick[0]), float(demand_velocity[quick[0]]), float(soft_speed[quick[0]]))
    if ik_residual > cfg.ik_residual:
        return SOFT, (f"orthosis positions inconsistent with the arm model (eq. 4 residual {ik_residual:.3g} m "
                      f"> {cfg.ik_residual:g} m)")
    return RUN, None


def demand_speed_reason(joint: int, velocity: float, limit: float) -> str:
    """The soft stop's reason for a demand too fast, in the YAML's units (m/s | deg/s)."""
    if PRISMATIC[joint]:
        return f"demand speed of {JOINTS[joint]} {abs(velocity):.3g} m/s > {limit:.3g} m/s"
    return f"demand speed of {JOINTS[joint]} {np.rad2deg(abs(velocity)):.3g} deg/s > {np.rad2deg(limit):.3g} deg/s"
