"""The Gymnasium env of paper 004's system: one arm held by two UR5s, admittance in arm coordinates.

One ``step`` is one scheduler period (10 Hz) of 50 control ticks at 004's 500 Hz (loop.py).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from numba import njit

from ..rendering import OffscreenRenderer
from .arm_model import N_JOINTS, PRISMATIC, posture_degrees
from .loop import LoopState, TickLog, concat_logs, loop_params, run_ticks
from .movement import Movement
from .physics import IpamConfig, IpamPhysics, default_config, subject_arm
from .watchdog import MODES, RUN

ACTION_SIZE = 2 * N_JOINTS            # (damping u, stiffness u) per joint: action.reshape(2, 6)[gain, joint]
OBS_FIELDS = ("track_err", "joint_force", "deviation", "u_damping", "u_stiffness")
OBS_SIZE = len(OBS_FIELDS) * N_JOINTS + 3   # + sin, cos of the phase and t / T
ERROR_SCALE = np.where(PRISMATIC, 1000.0, 180.0 / math.pi)   # m -> mm, rad -> deg
STOP_COMPLETION_LIMIT = 30.0   # s: a stop profile that has not come to rest by then is a defect
STOP_COST = 50.0      # per forfeited step: above any step's tracking cost seen (deg + mm/10)
TRANSLATION_WEIGHT = 0.1   # 1 mm of shoulder translation error costs as 0.1 deg
COST_WEIGHTS = np.where(PRISMATIC, TRANSLATION_WEIGHT, 1.0)


OBS_SLICES = {name: slice(i * N_JOINTS, (i + 1) * N_JOINTS) for i, name in enumerate(OBS_FIELDS)}


def obs_slice(name: str) -> slice:
    return OBS_SLICES[name]


LAST_ROWS = ("q_true", "q_est", "q_demand", "q_prescribed", "joint_force", "force")   # of a TickLog
Q_EST, Q_PRESCRIBED, JOINT_FORCE = (LAST_ROWS.index(name) for name in ("q_est", "q_prescribed", "joint_force"))
TRACK_ERR, OBS_FORCE, DEVIATION, U_DAMPING, U_STIFFNESS = (OBS_SLICES[name].start for name in OBS_FIELDS)


@njit(cache=True)
def period_measures(q_true, q_est, q_demand, q_prescribed, joint_force, force, ik_residual, bounded):
    """A period's log (loop.TickLog; its LAST_ROWS fields, then ik_residual and bounded) summed up for the
    step's reward, observation and info in one compiled pass: (the RMS over ticks of the joint tracking
    error, deg for the rotations plus TRANSLATION_WEIGHT x mm for the translations; the largest eq. 4
    residual (NaN if any); the ticks whose demand was bounded; a copy of the last tick's LAST_ROWS,
    (6, 6)). As NumPy expressions and copies these were some twenty calls, each a few us after
    MuJoCo's period has evicted the interpreter's caches."""
    total, residual, n_bounded = 0.0, ik_residual[0], 0
    for i in range(q_true.shape[0]):
        s = 0.0
        for j in range(q_true.shape[1]):
            e = (q_true[i, j] - q_prescribed[i, j]) * ERROR_SCALE[j] * COST_WEIGHTS[j]
            s += e * e
        total += s
        if not ik_residual[i] <= residual:
            residual = ik_residual[i]
        n_bounded += bounded[i]
    last = np.empty((6, 6))
    for r, rows in enumerate((q_true, q_est, q_demand, q_prescribed, joint_force, force)):
        last[r] = rows[-1]
    return math.sqrt(total / q_true.shape[0]), residual, n_bounded, last


@njit(cache=True)
def _within(a, limit):
    """Every |a_i| <= limit (NaN compares False): one compiled pass for the valid case."""
    for v in a:   # noqa: SIM110 (numba compiles no generator expression)
        if not abs(v) <= limit:
            return False
    return True


@njit(cache=True)
def observation_of(last, x, u_damping, u_stiffness, phase_sin, phase_cos, progress):
    """The observation (OBS_FIELDS per joint, then sin, cos of the phase and t / T) from the last tick's
    LAST_ROWS (6, 6, period_measures'), eq. 5's x and the gains' u: one compiled call where the slice
    writes and the NumPy expression were seven calls, each a few us after MuJoCo's period."""
    obs = np.empty(OBS_SIZE, np.float32)
    for j in range(N_JOINTS):
        obs[TRACK_ERR + j] = last[Q_PRESCRIBED, j] - last[Q_EST, j]
        obs[OBS_FORCE + j] = last[JOINT_FORCE, j]
        obs[DEVIATION + j] = x[j]
        obs[U_DAMPING + j], obs[U_STIFFNESS + j] = u_damping[j], u_stiffness[j]
    obs[-3], obs[-2], obs[-1] = phase_sin, phase_cos, progress
    return obs


def validated_action(action) -> np.ndarray:
    """A float64 copy (12,) in [-1, 1]; NaN, inf, out-of-range or a wrong shape raise ValueError. No
    clipping."""
    a = np.array(action, dtype=np.float64)   # a copy: the env keeps it as u_damping, u_stiffness
    if a.shape != (ACTION_SIZE,):
        raise ValueError(f"action must have shape ({ACTION_SIZE},), got {a.shape}")
    if _within(a, 1.0 + 1e-6):
        return a
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action has NaN or inf at indices {np.flatnonzero(~np.isfinite(a)).tolist()}")
    bad = np.flatnonzero(np.abs(a) > 1.0 + 1e-6)
    if bad.size:
        raise ValueError(f"action must lie in [-1, 1]; indices {bad.tolist()} are outside: {a[bad]}")
    return a


class IpamEnv(gym.Env):
    """Paper 004's iPAM: a passive arm held at its upper-arm and forearm orthoses by two UR5s.

    The arm is 004 Table I's 6-DoF model (d1, d2, theta3-theta6) in MuJoCo; the controller runs 004's
    scheme at 500 Hz: eq. 4 estimates the arm coordinates from the robots' orthosis positions, eq. 6
    maps the orthosis forces to joint forces, eq. 5 moves the demand from the therapist-recorded
    movement q_p, and each UR5 servo-tracks FK(q_d) at its orthosis. The policy schedules eq. 5's
    per-joint damping c and stiffness k (Table IV's assistance levels are fixed actions).

    ## Arguments
    - ``subject``: the arm (subjects.yaml id, or "P05F"/"P95M" of ipam.yaml's percentile arms).
    - ``movement``: a movement.Movement or None for the committed hand-to-mouth recording.
    - ``patient_stop_time``: s after the start at which the patient presses the stop (None: never).
    - ``render_mode``: None or "rgb_array".

    ## Action
    12 values in [-1, 1], ``action.reshape(2, 6)[gain, joint]``, gain 0 = damping, 1 = stiffness,
    mapped geometrically onto ratios of Table IV's values (control.AssistanceConfig). NaN, inf or
    out-of-range values raise ValueError.

    ## Observation
    33 float32 values: per joint the tracking error q_p - q_est (m | rad, q_est from eq. 4), the joint
    force qF (N | N m), eq. 5's deviation x, the current gains as u; then sin, cos of the phase, t / T.

    ## Rewards
    ``reward_tracking``: minus the period's RMS joint tracking error of the true arm, deg for the
    rotations plus 0.1 x mm for the translations, over the movement's number of steps;
    ``reward_stop``: at a stop's end, minus STOP_COST per step not reached, over the same number.
    The two sum exactly to the reward.

    ## Episode end
    Truncation at the movement's end, by the env itself (``n_nominal`` steps, from the movement's
    length, so a ``movement=`` given to ``gym.make`` sets it; the ids register no ``max_episode_steps``);
    ``step`` before ``reset``, past the end or after a stop raises ``gymnasium.error.ResetNeeded``.
    Termination in the step in which a stop begins: that step runs the stop to its completion, hard (at
    once), soft (demand at rest) or the patient's (arm at the rest posture), so ``info["mode"]`` is
    "run" in every step that is not terminal and no action is ignored; ``info["stop"]`` names its
    kind and reason (quantity, value, limit and unit).

    ## Version History
    - v0: initial release (issue 16).
    - v1 (issue 23): the action's stiffness range for d1, d2 is [0.5, 1] of Table IV's (no longer 1 %);
      the demand's speed is bounded below the watchdog's soft limit (loop.bounded_demand); a stop
      terminates the step it begins in (run to completion there), and ``step`` after it raises
      ResetNeeded. All -1, all 0 and uniformly random actions complete hand-to-mouth on P50M, P05F and
      P95M (tests/test_ipam_learning.py); +-1 alternating every step can still end in a hard stop (a
      UR5 joint past its speed limit at about 2.3 s on P50M and P95M).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, subject: str = "P50M", movement: Movement | None = None,
                 patient_stop_time: float | None = None, render_mode: str | None = None,
                 config: IpamConfig | None = None):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        if patient_stop_time is not None and (isinstance(patient_stop_time, bool) or not (
                isinstance(patient_stop_time, int | float) and patient_stop_time >= 0)):
            raise ValueError(f"patient_stop_time must be None or >= 0 s, got {patient_stop_time!r}")
        self.render_mode = render_mode
        self.cfg = cfg = config or default_config()
        self.subject = subject
        self.movement = movement or Movement.load()
        self.patient_stop_time = patient_stop_time
        self.physics = IpamPhysics(cfg, percentile_or_subject_arm(cfg, subject), self.movement.q[0])
        ticks = cfg.control.control_rate / cfg.control.scheduler_rate
        if abs(ticks - round(ticks)) > 1e-9 or abs(self.physics.dt * cfg.control.control_rate - 1.0) > 1e-9:
            raise ValueError("the control rate must equal 1 / timestep and be a multiple of the scheduler rate")
        self.ticks_per_step = int(round(ticks))
        self.dt = self.ticks_per_step * self.physics.dt
        self.n_nominal = int(math.ceil(self.movement.duration / self.dt - 1e-9))
        # q_p at every tick of the nominal episode, interpolated once (step reads its period's rows)
        self._prescribed = self.movement.at(np.arange(1, self.n_nominal * self.ticks_per_step + 1) * self.physics.dt)
        # the loop's parameters, before the watchdog is armed (reset's start-up) and after; built once:
        # run_ticks resolves its compiled entry once per parameters and physics (loop.period_entry)
        self._startup_params = loop_params(self.physics, watchdog_on=False)
        self._armed_params = loop_params(self.physics)
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), np.float32)
        self._renderer = None

    # ------------------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        physics = self.physics
        physics.reset()
        self.state = LoopState.start(physics)
        self.u_damping, self.u_stiffness = np.zeros(N_JOINTS), np.ones(N_JOINTS)   # Table IV case 1
        self.gains = c, k = self.cfg.assistance.gains(self.u_damping, self.u_stiffness)
        settle = int(round(self.cfg.control.settle_time / physics.dt))
        # start-up: iPAM takes the arm's weight at the start posture before the watchdog is armed
        self.last_log = run_ticks(physics, self.state, self._startup_params,
                                  np.repeat(self.movement.q[:1], max(settle, 1), 0), c, k)
        self.state.tick = 0
        self.params = self._armed_params
        self.step_count = 0
        self.stop: dict[str, Any] | None = None
        self._measure_period()
        return self._observation(), self._info(None)

    # ------------------------------------------------------------------------------ step
    def step(self, action):
        self._check_episode_running()
        u = validated_action(action).reshape(2, N_JOINTS)
        self.u_damping, self.u_stiffness = u
        self.gains = c, k = self.cfg.assistance.action_gains(u)
        n = self.ticks_per_step
        # The press is seen by the next scheduler period (never before it happens: up to 100 ms after).
        if (self.patient_stop_time is not None
                and self.step_count * n * self.physics.dt >= self.patient_stop_time - 1e-12):
            self.state.patient_request = True
        log = run_ticks(self.physics, self.state, self.params,
                        self._prescribed[self.step_count * n:(self.step_count + 1) * n], c, k)
        if self.state.mode != RUN:   # the stop ends the episode in this step: run it to its completion
            log = concat_logs(log, self._complete_stop(c, k))
        self.last_log = log
        self.step_count += 1
        terminated = self.state.mode != RUN
        cost = self._measure_period()
        terms = {"tracking": -cost / self.n_nominal,
                 "stop": -STOP_COST * (self.n_nominal - self.step_count) / self.n_nominal if terminated else 0.0}
        if terminated:
            self.stop = {"kind": MODES[self.state.mode], "reason": self.state.reason,
                         "time": self.state.tick * self.physics.dt}
        info = self._info(terms)
        truncated = not terminated and self.step_count == self.n_nominal   # the movement's end
        return self._observation(), float(sum(terms.values())), bool(terminated), truncated, info

    def _check_episode_running(self) -> None:
        if getattr(self, "step_count", None) is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        if self.stop is not None:   # a protective stop is final until reset, as on the robots
            raise ResetNeeded(f"Cannot call env.step() after a {self.stop['kind']} ({self.stop['reason']}, "
                              f"terminated at step {self.step_count}); call env.reset()")
        if self.step_count >= self.n_nominal:
            raise ResetNeeded(f"the movement is over after {self.n_nominal} steps; call env.reset()")

    def _complete_stop(self, c: np.ndarray, k: np.ndarray) -> TickLog:
        """The ticks from the end of this period until the stop in progress completes (the demand at rest,
        at the rest posture or frozen); the stop profiles ignore the gains and the prescribed movement."""
        limit = int(math.ceil(STOP_COMPLETION_LIMIT / self.physics.dt))
        logs, ticks = [], 0
        while not self.state.done:
            if ticks >= limit:
                raise RuntimeError(f"the {MODES[self.state.mode]} did not complete within {STOP_COMPLETION_LIMIT} s")
            t = (self.state.tick + np.arange(1, self.ticks_per_step + 1)) * self.physics.dt
            logs.append(run_ticks(self.physics, self.state, self.params, self.movement.at(t), c, k))
            ticks += self.ticks_per_step
        return concat_logs(*logs) if logs else None

    # ------------------------------------------------------------------------------ outputs
    def _measure_period(self) -> float:
        """period_measures of the last log, kept for the observation and info; returns the tracking cost."""
        log = self.last_log
        cost, residual, bounded_ticks, last = period_measures(log.q_true, log.q_est, log.q_demand, log.q_prescribed,
                                                              log.joint_force, log.force, log.ik_residual, log.bounded)
        self._last_tick = dict(zip(LAST_ROWS, last))   # rows of one private copy
        self._last_rows = last
        self._period = (residual, bounded_ticks)
        return cost

    def _observation(self) -> np.ndarray:
        phase = 2 * math.pi * self.step_count / self.n_nominal
        return observation_of(self._last_rows, self.state.x, self.u_damping, self.u_stiffness, math.sin(phase),
                              math.cos(phase), self.step_count / self.n_nominal)

    def _info(self, terms: dict[str, float] | None) -> dict[str, Any]:
        last, (ik_residual, bounded_ticks) = self._last_tick, self._period
        c, k = self.gains[0].copy(), self.gains[1].copy()
        shoulder, elbow = posture_degrees(last["q_true"])
        info = {"time": self.step_count * self.dt, "q_true": last["q_true"], "q_est": last["q_est"],
                "q_demand": last["q_demand"], "q_prescribed": last["q_prescribed"],
                "joint_force": last["joint_force"], "orthosis_force": last["force"],
                "damping": c, "stiffness": k, "ik_residual": ik_residual,
                "demand_bounded_ticks": bounded_ticks, "mode": MODES[self.state.mode],
                "shoulder_flexion_deg": shoulder, "elbow_flexion_deg": elbow, "stop": self.stop}
        if terms is not None:
            info.update({f"reward_{name}": value for name, value in terms.items()})
        return info

    def render(self):
        if self.render_mode == "rgb_array":
            if self._renderer is None:   # the suite's framed camera, closed before the interpreter's teardown
                self._renderer = OffscreenRenderer(self.physics.model, self.physics.data)
            return self._renderer.render(self.physics.data)
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state


def percentile_or_subject_arm(cfg: IpamConfig, subject: str):
    """ipam.yaml's percentile arms first (P05F, P95M), then subjects.yaml."""
    from ..anthropometry import arm_geometry

    if subject in cfg.percentile_arms:
        return arm_geometry(cfg.percentile_arms[subject])
    return subject_arm(subject)


def table_iv_action(cfg: IpamConfig, case: int) -> np.ndarray:
    """The fixed action of a Table IV test case (control.case_assistance), c at Table IV's value."""
    from .control import case_assistance

    c, k = cfg.assistance.table_iv(case_assistance(case))
    u_c, u_k = cfg.assistance.actions(c, k)
    return np.concatenate([u_c, u_k]).astype(np.float32)
