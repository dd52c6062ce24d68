"""004 Fig. 2's control loop at 500 Hz: one loop for the env, the therapist's recording and the report.

Each tick: the orthosis forces 0F and the robots' orthosis positions are read; eq. 4 estimates the arm
coordinates q from those positions, as iPAM does (its fixed point, by Newton steps warm-started from
the last estimate: arm_model.newton_ik_into); eq. 6 maps 0F to the joint forces qF = J^T(q) 0F; eq. 5 moves
the demand q_d = q_p + x; the demand is bounded to safe limits and speeds (004 III.C.2; every tick
that bounds it is logged); FK (eq. 2) gives the orthosis targets, each UR5's IK its joint targets,
and MuJoCo steps once. The watchdog checks every tick (watchdog.py); a stop changes how the demand
moves, never the physics.

The controller's tick is one compiled kernel (control_tick) on named records; Python keeps only
the loop around it and mj_step, so a period costs little more than its physics. The tick's kernels
are inlined (numba's inline="always", here and in arm_model, control, watchdog and robots): a
compiled call that takes the records increfs and decrefs every array in them, and the tick made a
dozen such calls (measured: 5.3-5.5 us a tick in isolation, 3.3-4.5 us with control_tick and its callees
inlined; the results are bit-equal).
"""

from __future__ import annotations

import functools
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import mujoco
import numpy as np
from numba import njit

from ..mujoco_c import call_model_data
from ..robots import serial_chain_ik, ur_analytic_ik_rotated
from .arm_model import N_JOINTS, NewtonWork, arm_frames, newton_ik_into, newton_work
from .control import admittance_joint
from .physics import IpamPhysics
from .watchdog import (
    EVENT_MODES,
    HARD,
    NO_EVENT,
    PATIENT,
    PATIENT_REQUEST,
    RUN,
    SOFT,
    WatchdogConfig,
    WatchdogLimits,
    check_events,
    event_reason,
    min_jerk,
    soft_stop_velocity,
    watchdog_limits,
)

EQUALITY = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)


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
    _arrays: StateArrays | None = field(default=None, repr=False, compare=False)   # arrays()' last

    @classmethod
    def start(cls, physics: IpamPhysics) -> LoopState:
        q0 = physics.start_q.copy()
        return cls(np.zeros(6), q0.copy(), q0.copy(), np.zeros(6), physics.q_robot_seed.copy())

    def arrays(self) -> StateArrays:
        """The state as the compiled tick takes it (the arrays themselves, updated in place); made again
        only where a field was replaced since the last call (it runs every env step)."""
        st = self._arrays
        if st is None or any(getattr(self, name) is not a for name, a in zip(STATE_ARRAYS, st)):
            for name in STATE_ARRAYS:
                setattr(self, name, float_array(getattr(self, name), (None,)))
            st = self._arrays = StateArrays(*(getattr(self, name) for name in STATE_ARRAYS), np.empty(4, np.int64))
        st.flags[:] = (self.mode, self.stop_ticks, self.patient_request, self.done)   # MODE .. DONE
        return st

    def take(self, st: StateArrays) -> None:
        """The integers back from the compiled tick's flags (the arrays are this state's own)."""
        flags = st.flags.tolist()   # Python ints in one call
        self.mode, self.stop_ticks = flags[MODE], flags[STOP_TICKS]
        self.patient_request, self.done = bool(flags[PATIENT_FLAG]), bool(flags[DONE])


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


LOG_LAYOUT = (((6,), float), ((6,), float), ((6,), float), ((6,), float), ((6,), float), ((6,), float), ((), float),
              ((12,), float), ((), np.bool_), ((), np.int64))   # TickLog's fields in order: (shape per tick, dtype)


@functools.cache
def _log_shapes(n: int) -> tuple[tuple[tuple[int, ...], type], ...]:
    """LOG_LAYOUT's (shape, dtype) for n ticks, built once per n (run_ticks runs every env step)."""
    return tuple(((n, *shape), dtype) for shape, dtype in LOG_LAYOUT)


def concat_logs(*logs: TickLog | None) -> TickLog:
    """One log of consecutive periods (None entries skipped)."""
    logs = [log for log in logs if log is not None]
    return TickLog(*(np.concatenate(fields) for fields in zip(*logs)))


@dataclass(frozen=True, eq=False)   # eq=False: hashed by identity, a key of run_ticks' entry cache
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

    @functools.cached_property
    def compiled(self) -> TickParams:
        """These parameters as the compiled tick reads them, built once (run_ticks runs every env step)."""
        return tick_params(self)

    @functools.cached_property
    def period_entries(self) -> weakref.WeakKeyDictionary:
        """run_period's compiled entry per physics these parameters ran with, beside the records it was
        compiled for (run_ticks' period_entry)."""
        return weakref.WeakKeyDictionary()

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()   # the compiled entries are this process's; they are resolved again
        state.pop("period_entries", None)
        return state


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


class TickParams(NamedTuple):
    """LoopParams as the compiled tick reads them (SI per joint)."""

    h: float
    ik_tol: float
    ik_iters: int
    demand_lo: np.ndarray
    demand_hi: np.ndarray
    demand_speed: np.ndarray
    soft_decel: np.ndarray
    rest_q: np.ndarray
    patient_stop_duration: float
    watchdog_on: bool
    limits: WatchdogLimits


class StateArrays(NamedTuple):
    """LoopState's arrays, updated in place by the compiled tick; ``flags`` holds its integers
    (mode, stop_ticks, patient_request, done)."""

    x: np.ndarray
    q_est: np.ndarray
    q_demand: np.ndarray
    v_demand: np.ndarray
    robot_cmd: np.ndarray
    stop_from: np.ndarray
    flags: np.ndarray


MODE, STOP_TICKS, PATIENT_FLAG, DONE = range(4)
STATE_ARRAYS = StateArrays._fields[:-1]   # LoopState's arrays, in StateArrays' order


def tick_params(params: LoopParams) -> TickParams:
    return TickParams(params.h, params.ik_tol, params.ik_iters, params.demand_lo, params.demand_hi,
                      params.demand_speed, params.soft_decel, params.rest_q, params.patient_stop_duration,
                      params.watchdog_on, watchdog_limits(params.watchdog, params.robot_qd_limit))


@njit(cache=True, inline='always')
def bounded_demand(raw, q_demand, params):
    """004 III.C.2's bounded demand: within the safe range, and moving no faster than
    ``demand_speed`` from the last demand. A change of gains moves eq. 5's equilibrium x = qF / k at
    once (from low to high stiffness the demand would snap back to q_p at x k / c, hundreds of deg/s);
    the bound makes that a slew the watchdog's soft speed limit accepts."""
    out = np.empty_like(q_demand)
    for j in range(out.shape[0]):
        out[j] = _bounded_joint(raw[j], q_demand[j], params, j)
    return out


@njit(cache=True, inline='always')
def _bounded_joint(raw, q_demand, params, j):
    """bounded_demand of joint j, on scalars (the tick's, without an array)."""
    q = np.minimum(np.maximum(raw, params.demand_lo[j]), params.demand_hi[j])
    step = params.demand_speed[j] * params.h
    return q_demand + np.minimum(np.maximum(q - q_demand, -step), step)


@njit(cache=True, inline='always')
def _orthosis_forces(efc_type, efc_id, efc_force, cuffs, out):
    """0F of 004 eq. 6 (6,): each cuff's connect-constraint rows; the constraint's force acts on the
    arm's site (its first object) as +f, so the robot's orthosis takes -f."""
    for r in range(2):
        n = 0
        for row in range(efc_force.shape[0]):
            if efc_type[row] == EQUALITY and efc_id[row] == cuffs[r] and n < 3:
                out[3 * r + n] = -efc_force[row]
                n += 1


@njit(cache=True, inline='always')
def _all_finite(a):
    for v in a:   # noqa: SIM110 (numba compiles no generator expression)
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True, inline='always')
def _max_change(q, last):
    m = 0.0
    for i in range(q.shape[0]):
        m = max(m, abs(q[i] - last[i]))
    return m


@njit(cache=True, inline='always')
def _move_robot_targets(q_arm, cmd, arm, rik):
    """Both UR5s' joint targets ``cmd`` (12,), from the last ones, moved to put their orthosis centres at
    FK(q_arm) (004 eq. 2): the closed form on the branches of the last targets, else one Newton step
    from them."""
    _, _, p_upper, p_lower = arm_frames(q_arm, arm)
    for r in range(2):
        last, target = cmd[6 * r:6 * r + 6], p_upper if r == 0 else p_lower
        q, exact = ur_analytic_ik_rotated(rik.upper_joint6_R if r == 0 else rik.lower_joint6_R, target, last,
                                          rik.upper_geometry if r == 0 else rik.lower_geometry)
        if not exact or _max_change(q, last) > rik.max_jump:
            q, _ = serial_chain_ik(last, rik.tool_R, np.array(target), rik.upper if r == 0 else rik.lower, rik.iters,
                                   rik.tol, rik.damping, rik.max_step)
        last[:] = q


@njit(cache=True, inline='always')
def _next_demand(st, q_p, c, k, q_force, params, q_run):
    """The demand of this tick by mode: eq. 5 bounded (run; written into q_run), the soft stop's ramp,
    the patient stop's minimum-jerk path to rest, or held (hard). Returns (q_new, bounded)."""
    mode, h = st.flags[MODE], params.h
    if mode == RUN:   # admittance_tick, then bounded_demand, per joint: no temporaries in the tick
        bounded = False
        for j in range(q_run.shape[0]):
            st.x[j] = admittance_joint(st.x[j], q_force[j], c[j], k[j], h)
            raw = q_p[j] + st.x[j]
            q_run[j] = _bounded_joint(raw, st.q_demand[j], params, j)
            bounded |= q_run[j] != raw
        return q_run, bounded
    if mode == SOFT:
        v = soft_stop_velocity(st.v_demand, params.soft_decel, h)
        st.flags[DONE] = not np.any(v)
        return st.q_demand + v * h, False
    if mode == PATIENT:
        s = (st.flags[STOP_TICKS] + 1) * h / params.patient_stop_duration
        st.flags[DONE] = s >= 1.0
        return min_jerk(st.stop_from, params.rest_q, s), False
    return st.q_demand.copy(), False


@njit(cache=True, inline='always')
def control_tick(i, efc_type, efc_id, efc_force, qpos, qvel, ctrl, site_xpos, idx, q_p, c, k, arm, rik, params,
                 st, log, work):
    """One 500 Hz tick of the controller up to the robots' joint targets (written to ``ctrl``); fills
    row i of ``log`` but q_true (run_period's, after the tick's mj_step), with ``work``'s arrays
    (TickWork) as its temporaries. Returns the watchdog's (event, joint, value), NO_EVENT when none
    began this tick."""
    force, p_robot = log.force[i], work.p_robot
    _orthosis_forces(efc_type, efc_id, efc_force, idx.cuffs, force)
    for r in range(2):
        p_robot[3 * r:3 * r + 3] = site_xpos[idx.orthosis_sites[r]]
    # eq. 4 warm-started from the last estimate moved by the last tick's demand change (the robots
    # moved the arm by about that much): the iteration then only corrects what the arm did itself.
    q_est, q_force = log.q_est[i], log.joint_force[i]   # the log's rows as buffers: q_est is the seed
    for j in range(6):
        q_est[j] = st.q_est[j] + st.v_demand[j] * params.h
    residual, _ = newton_ik_into(p_robot, q_est, arm, params.ik_tol, params.ik_iters, work.newton)
    st.q_est[:] = q_est
    J = work.newton.J   # at q_est
    for j in range(6):   # eq. 6: qF = J^T(q) 0F (arm_model.joint_forces, with eq. 4's last J)
        s = 0.0
        for r in range(6):
            s += J[r, j] * force[r]
        q_force[j] = s
    event, joint, value = NO_EVENT, -1, 0.0
    if st.flags[MODE] == RUN:
        if params.watchdog_on:
            finite = _all_finite(qpos) and _all_finite(qvel)
            event, joint, value = check_events(force, st.v_demand, residual, qvel[idx.robot_dof], finite,
                                               params.limits)
        if event == NO_EVENT and st.flags[PATIENT_FLAG]:
            event = PATIENT_REQUEST
        if event != NO_EVENT:
            st.flags[MODE], st.flags[STOP_TICKS] = EVENT_MODES[event], 0
            st.stop_from[:] = st.q_demand
            if EVENT_MODES[event] == HARD:   # immediate: the targets freeze where the robots are
                st.robot_cmd[:] = qpos[idx.robot_qpos]
                st.flags[DONE] = 1
    mode = st.flags[MODE]
    q_new, bounded = _next_demand(st, q_p, c, k, q_force, params, work.q_run)
    if mode != RUN:
        st.flags[STOP_TICKS] += 1
    if mode == HARD:
        st.v_demand[:] = 0.0
    else:
        for j in range(6):
            st.v_demand[j] = (q_new[j] - st.q_demand[j]) / params.h
        _move_robot_targets(q_new, st.robot_cmd, arm, rik)
    st.q_demand[:] = q_new
    ctrl[idx.actuators] = st.robot_cmd
    log.q_demand[i] = q_new
    log.ik_residual[i], log.robot_cmd[i], log.bounded[i], log.mode[i] = residual, st.robot_cmd, bounded, mode
    return event, joint, value


@njit(cache=True, inline='always')
def _constraint_rows(raw, n):
    """The first n rows of efc_type, efc_id, efc_force, read through mjData's pointers (rawdata.py);
    the cuffs' equality rows come first (MuJoCo orders equality constraints before all others)."""
    t = (raw.pointers[raw.efc_type] - raw.arena_address) // 4
    j = (raw.pointers[raw.efc_id] - raw.arena_address) // 4
    f = (raw.pointers[raw.efc_force] - raw.arena_address) // 8
    return raw.arena_i32[t:t + n], raw.arena_i32[j:j + n], raw.arena_f64[f:f + n]


CUFF_ROWS = 6   # two connect constraints, three rows each


class TickWork(NamedTuple):
    """control_tick's temporaries, made once per run_period call (an allocation each per tick was a
    fifth of the compiled tick's cost)."""

    newton: NewtonWork   # eq. 4's Newton iteration (newton_ik_into); its J is eq. 6's
    p_robot: np.ndarray  # (6,) the robots' orthosis centres
    q_run: np.ndarray    # (6,) the run mode's demand (_next_demand)


@njit(cache=True)
def run_period(n, step_address, model_address, data_address, raw, qpos, qvel, ctrl, site_xpos, idx, prescribed, c, k,
               arm, rik, params, st, log, first):
    """Ticks first .. first + n - 1 of ``log``, each control_tick, mj_step, then q_true. Returns (tick, event,
    joint, value) of the stop that began (tick -1: none), or tick -2 where the cuffs' constraint rows
    were not where expected."""
    work = TickWork(newton_work(np.empty((6, 6))), np.empty(6), np.empty(6))
    for i in range(first, first + n):
        efc_type, efc_id, efc_force = _constraint_rows(raw, CUFF_ROWS)
        for r in range(2):
            if efc_type[3 * r] != EQUALITY or efc_id[3 * r] != idx.cuffs[r] or efc_id[3 * r + 2] != idx.cuffs[r]:
                return -2, NO_EVENT, -1, 0.0
        event, joint, value = control_tick(i, efc_type, efc_id, efc_force, qpos, qvel, ctrl, site_xpos, idx,
                                           prescribed[i], c, k, arm, rik, params, st, log, work)
        call_model_data(step_address, model_address, data_address)
        for j in range(6):   # the state the next tick reads (qpos[idx.arm_qpos], without an array)
            log.q_true[i, j] = qpos[idx.arm_qpos[j]]
        if event != NO_EVENT:
            return i, event, joint, value
    return -1, NO_EVENT, -1, 0.0


def float_array(a, shape: tuple[int | None, ...]) -> np.ndarray:
    """``a`` as run_period takes it: float64, C order, aligned and writable, of ``shape`` (None: any
    length on that axis; a copy only where ``a`` is not so). Its compiled entry is resolved once per
    params and physics (period_entry), which checks no type or size again: a wrong one would be read
    out of bounds, not refused, so it is refused here."""
    a = np.ascontiguousarray(a, dtype=float)
    if not (a.flags.writeable and a.flags.aligned):
        a = a.copy()
    if a.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, a.shape)):
        raise ValueError(f"expected an array of shape {tuple('n' if n is None else n for n in shape)}, "
                         f"got {a.shape}")
    return a


def period_entry(params: LoopParams, physics: IpamPhysics, args: tuple) -> Callable:
    """run_period's compiled entry for these arguments, resolved on the first call with this params and
    physics and then reused: numba's dispatcher types every argument on each call, and the records hold
    some ninety arrays and scalars (30 us a call, measured; the entry's own unboxing 7 us). The records
    are fixed for the physics' and the params' lives; run_ticks builds the rest with the same types on
    every call (float_array, the log, Python ints), so the first call's types hold for all."""
    cached = params.period_entries.get(physics)
    if cached is None or cached[1] is not physics.arm or cached[2] is not physics.robot_ik:   # records replaced
        cached = (run_period.compile(tuple(run_period.typeof_pyval(a) for a in args)), physics.arm, physics.robot_ik)
        params.period_entries[physics] = cached
    return cached[0]


def run_ticks(physics: IpamPhysics, state: LoopState, params: LoopParams, prescribed: np.ndarray,
              damping: np.ndarray, stiffness: np.ndarray,
              external: Callable[[IpamPhysics, int], np.ndarray] | None = None) -> TickLog:
    """Run len(prescribed) ticks with gains (c, k) per joint; ``external(physics, tick)`` returns joint
    torques on the arm (the scripted therapist's hands), applied for that tick (one compiled call per
    tick then; without it, one for the whole run up to a stop's first tick)."""
    prescribed = float_array(prescribed, (None, N_JOINTS))
    n = len(prescribed)
    # np.empty: each tick writes every field of its row (control_tick, then q_true), and run_period runs
    # all n ticks or raises
    log = TickLog(*[np.empty(shape, dtype) for shape, dtype in _log_shapes(n)])
    log.q_prescribed[:] = prescribed
    st, tp = state.arrays(), params.compiled
    fixed = (*physics.loop_data, prescribed, float_array(damping, (N_JOINTS,)), float_array(stiffness, (N_JOINTS,)),
             physics.arm,
             physics.robot_ik, tp, st, log)
    run = period_entry(params, physics, (n, *fixed, 0))
    i = 0
    while i < n:
        if external is not None:
            physics.apply_arm_torques(external(physics, state.tick))
        chunk = 1 if external is not None else n - i
        tick, event, joint, value = run(chunk, *fixed, i)
        if tick == -2:
            raise RuntimeError("the cuffs' constraint rows are not the first rows of mjData.efc_*")
        if event != NO_EVENT:
            state.reason = event_reason(event, joint, value, tp.limits)
        done = chunk if tick < 0 else tick - i + 1
        i, state.tick = i + done, state.tick + done
    state.take(st)
    return log
