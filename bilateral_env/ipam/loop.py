"""004 Fig. 2's control loop at 500 Hz: one loop for the env, the therapist's recording and the report.

Each tick: the orthosis forces 0F and the robots' orthosis positions are read; eq. 4 (J^T IK, warm
started) estimates the arm coordinates q from those positions, as iPAM does; eq. 6 maps 0F to the
joint forces qF = J^T(q) 0F; eq. 5 moves the demand q_d = q_p + x; the demand is bounded to safe
limits (004 III.C.2; every tick that bounds it is logged); FK (eq. 2) gives the orthosis targets,
each UR5's IK its joint targets, and MuJoCo steps once. The watchdog checks every tick
(watchdog.py); a stop changes how the demand moves, never the physics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .arm_model import joint_forces, jt_ik
from .control import admittance_tick
from .physics import IpamPhysics
from .watchdog import HARD, PATIENT, RUN, SOFT, WatchdogConfig, check_events, min_jerk, soft_stop_velocity


@dataclass
class LoopState:
    """The controller's state between ticks (all arm-coordinate arrays (6,), robots (12,))."""

    x: np.ndarray                  # eq. 5's deviation of the demand from the prescribed movement
    q_est: np.ndarray              # eq. 4's estimate of the arm coordinates
    q_demand: np.ndarray
    v_demand: np.ndarray           # the demand's velocity over the last tick
    robot_cmd: np.ndarray          # the UR5s' joint targets
    mode: int = RUN
    reason: str | None = None
    stop_ticks: int = 0            # ticks since the stop began
    stop_from: np.ndarray = field(default_factory=lambda: np.zeros(6))
    patient_request: bool = False
    done: bool = False             # the stop has completed (held at zero velocity / at rest / frozen)
    tick: int = 0

    @classmethod
    def start(cls, physics: IpamPhysics) -> LoopState:
        q0 = physics.start_q.copy()
        return cls(np.zeros(6), q0.copy(), q0.copy(), np.zeros(6), physics.q_robot_seed.copy())


class TickLog(NamedTuple):
    """Per tick of a period: (n, 6) arm coordinates unless named otherwise."""

    q_true: np.ndarray         # MuJoCo's arm coordinates (ground truth)
    q_est: np.ndarray          # eq. 4's estimate
    q_demand: np.ndarray
    q_prescribed: np.ndarray
    joint_force: np.ndarray    # qF (eq. 6)
    force: np.ndarray          # 0F (6,) per tick, world
    ik_residual: np.ndarray    # (n,) m
    robot_cmd: np.ndarray      # (n, 12)
    bounded: np.ndarray        # (n,) the demand was bounded this tick
    mode: np.ndarray           # (n,) watchdog.MODES index


def concat_logs(*logs: TickLog | None) -> TickLog:
    """One log of consecutive periods (None entries skipped)."""
    logs = [log for log in logs if log is not None]
    return TickLog(*(np.concatenate(fields) for fields in zip(*logs)))


@dataclass(frozen=True)
class LoopParams:
    """What the loop needs besides the physics (from ipam.yaml)."""

    h: float
    ik_gain: float
    ik_tol: float
    ik_iters: int
    demand_lo: np.ndarray
    demand_hi: np.ndarray
    watchdog: WatchdogConfig
    soft_speed: np.ndarray
    demand_speed: np.ndarray       # the bound on the demand's speed, below soft_speed (m/s | rad/s)
    soft_decel: np.ndarray
    robot_qd_limit: np.ndarray
    rest_q: np.ndarray
    patient_stop_duration: float
    watchdog_on: bool = True


def loop_params(physics: IpamPhysics, watchdog_on: bool = True) -> LoopParams:
    cfg = physics.cfg
    lo, hi = cfg.control.demand_bounds()
    wd = cfg.watchdog
    speed = np.tile(np.asarray(physics.ur5.joint_speed_limit, float), 2)
    return LoopParams(h=physics.dt, ik_gain=cfg.control.ik_gain, ik_tol=cfg.control.ik_tol,
                      ik_iters=cfg.control.ik_iters_per_tick, demand_lo=lo, demand_hi=hi, watchdog=wd,
                      soft_speed=wd.per_joint(wd.soft_speed), soft_decel=wd.per_joint(wd.soft_decel),
                      demand_speed=cfg.control.demand_speed_fraction * wd.per_joint(wd.soft_speed),
                      robot_qd_limit=speed, rest_q=cfg.arm.rest_q, patient_stop_duration=cfg.patient_stop.duration,
                      watchdog_on=watchdog_on)


def bounded_demand(raw: np.ndarray, q_demand: np.ndarray, params: LoopParams) -> np.ndarray:
    """004 III.C.2's bounded demand: within the safe range, and moving no faster than
    ``demand_speed`` from the last demand. A change of gains moves eq. 5's equilibrium x = qF / k at
    once (from low to high stiffness the demand would snap back to q_p at x k / c, hundreds of deg/s);
    the bound makes that a slew the watchdog's soft speed limit accepts."""
    q = np.minimum(np.maximum(raw, params.demand_lo), params.demand_hi)
    step = params.demand_speed * params.h
    return q_demand + np.minimum(np.maximum(q - q_demand, -step), step)


def run_ticks(physics: IpamPhysics, state: LoopState, params: LoopParams, prescribed: np.ndarray,
              damping: np.ndarray, stiffness: np.ndarray,
              external: Callable[[IpamPhysics, int], np.ndarray] | None = None) -> TickLog:
    """Run len(prescribed) ticks with gains (c, k) per joint; ``external(physics, tick)`` returns joint
    torques on the arm (the scripted therapist's hands), applied for that tick."""
    n = len(prescribed)
    log = {name: [] for name in TickLog._fields}
    arm = physics.arm
    for i in range(n):
        force = physics.orthosis_forces()
        # eq. 4 warm-started from the last estimate moved by the last tick's demand change (the robots
        # moved the arm by about that much): the iteration then only corrects what the arm did itself.
        seed = state.q_est + state.v_demand * params.h
        q_est, residual, _ = jt_ik(physics.robot_orthosis_positions(), seed, arm, params.ik_gain,
                                   params.ik_tol, params.ik_iters)
        state.q_est = q_est
        q_force = joint_forces(q_est, arm, force)
        if state.mode == RUN:
            mode, reason = RUN, None
            if params.watchdog_on:
                mode, reason = check_events(force, state.v_demand, residual, physics.robot_qd(),
                                            params.robot_qd_limit, physics.finite(), params.watchdog,
                                            params.soft_speed)
            if mode == RUN and state.patient_request:
                mode, reason = PATIENT, "patient stop"
            if mode != RUN:
                state.mode, state.reason, state.stop_ticks, state.stop_from = mode, reason, 0, state.q_demand.copy()
                if mode == HARD:   # immediate: the targets freeze where the robots are
                    state.robot_cmd = physics.robot_q()
                    state.done = True
        bounded = False
        if state.mode == RUN:
            state.x = admittance_tick(state.x, q_force, damping, stiffness, params.h)
            raw = prescribed[i] + state.x
            q_new = bounded_demand(raw, state.q_demand, params)
            bounded = bool(np.any(q_new != raw))
        elif state.mode == SOFT:
            v = soft_stop_velocity(state.v_demand, params.soft_decel, params.h)
            q_new = state.q_demand + v * params.h
            state.done = not np.any(v)
        elif state.mode == PATIENT:
            s = (state.stop_ticks + 1) * params.h / params.patient_stop_duration
            q_new = min_jerk(state.stop_from, params.rest_q, s)
            state.done = s >= 1.0
        else:
            q_new = state.q_demand
        if state.mode != RUN:
            state.stop_ticks += 1
        state.v_demand = (q_new - state.q_demand) / params.h if state.mode != HARD else np.zeros(6)
        state.q_demand = q_new
        if state.mode != HARD:
            state.robot_cmd = physics.robot_targets(q_new, state.robot_cmd)
        physics.set_robot_targets(state.robot_cmd)
        if external is not None:
            physics.apply_arm_torques(external(physics, state.tick))
        physics.step()
        state.tick += 1
        for name, value in (("q_true", physics.arm_q()), ("q_est", q_est), ("q_demand", q_new),
                            ("q_prescribed", prescribed[i]), ("joint_force", q_force), ("force", force),
                            ("ik_residual", residual), ("robot_cmd", state.robot_cmd.copy()), ("bounded", bounded),
                            ("mode", state.mode)):
            log[name].append(value)
    return TickLog(**{name: np.array(values) for name, values in log.items()})
