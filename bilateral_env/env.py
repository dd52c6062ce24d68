"""The Gymnasium env: paper 000's bilateral rehabilitation system with a simulated patient.

One ``step`` is one high-level loop (10 Hz, 000 II.C) of 50 physics substeps at the 500 Hz servo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from . import kernels, layout, metrics
from .config import ConfigError, replace_checked
from .patient import PatientConfig, PatientModel, active_deviation, subject_rng
from .protocols import desired_trajectory, get_protocol, mirror_map
from .safety import Limits, describe_violation, instability, watchdog_arguments
from .scene import ARM_JOINTS, ARM_RANGES_DEG, HANDLE_ROT_WORLD, ROLES, shoulder_position, side_sign
from .servo import draw_latencies
from .trajectories import arc_angle, arc_duration, arc_point, square_duration, square_path
from .world import (
    Configs,
    Indices,
    arm_reach,
    build_world,
    default_configs,
    solve_arm_posture,
    subject_arm,
)

SERVO_RATES = (500.0, 125.0)  # Hz: e-Series RTDE, CB3 servoj (REFERENCE.md)
SETTLE_TIME = 0.3             # s of physics at reset before the sensors are tared
IK_ITERS, IK_TOL = 6, 1e-9    # per-step IK: a few warm-started Newton steps to 1e-9 (m, rad) of pose error
IK_DAMPING, IK_MAX_STEP = 1e-6, 0.3   # as RobotKinematics.ik (pinocchio's example)
EXPM_TERMS = 12               # Taylor terms of the admittance's matrix exponential (kernels.zoh_transition)
PLANE_AXES = {"sagittal": (0, 2), "horizontal": (0, 1), "frontal": (1, 2)}


@dataclass(frozen=True)
class EnvOptions:
    """Seed-independent keyword arguments of the env, validated like a config."""

    protocol: str
    exercise: str
    subject: str
    stage: int
    master: str
    control_rate: float
    servo_rate: float


class BilateralRehabEnv(gym.Env):
    """Bilateral upper-limb rehabilitation with two UR arms and a simulated patient (paper 000).

    The master robot (UR10 by default) holds the patient's unaffected hand, the slave (UR5) the
    affected hand. Each runs an admittance M dp'' + B dp' + K dp = f on its handle force; the desired
    trajectory is DT = RT + dp_master + dp_slave (000 eq. 7), the master tracks DT and the slave tracks
    DT through the exercise's mirror map. The policy schedules B and K (the fuzzy baseline of 000 II.B
    is one such policy).

    ## Arguments
    - ``protocol``: "passive", "active", "self_mimic" or "self_cooperative" (set by the env id).
    - ``exercise``: "flexion" or "abduction" (passive, active); "square" (self).
    - ``subject``: an id of configs/subjects.yaml ("S1".."S10" of 000 Table 3, "P50M" of 004 Table V).
    - ``stage``: Brunnstrom stage 5, 6 or 7 of the affected arm (default: the protocol's, 000 Table 2).
    - ``master``: "ur10" (default) or "ur5"; the other robot is the slave.
    - ``patient``: overrides of configs/patient.yaml, e.g. ``{"reaction_delay": 0.2}``; nested keys
      as nested dicts. Validated: a misspelt key or out-of-range value raises ConfigError.
    - ``control_rate``: high-level loop rate, Hz (default 10); ``servo_rate``: 500 or 125 Hz.
    - ``render_mode``: None, "rgb_array" or "human".

    ## Action
    12 values in [-1, 1]: the normalised delta B and delta K per arm and axis (layout.py). The env
    denormalises them (configs/admittance.yaml); NaN, inf, out-of-range or mis-shaped actions raise
    ValueError. In the self protocols there is no reference to spring back to, so K has no effect.

    ## Observation
    45 float32 values (layout.py): per arm force, its derivative, admittance state, tracking error and
    gains; then the exercise phase. A copy, sharing no memory with MjData.

    ## Rewards
    ``info["reward_<term>"]`` for the terms of bilateral_env.metrics.TERMS (tracking, master_slave,
    intention, effort, smoothness, safety), summing exactly to the reward; an episode's rewards sum
    to the benchmark's composite score (configs/score.yaml).

    ## Episode end
    Truncation only through ``max_episode_steps`` at registration (the exercise's length); termination
    only by the safety watchdog, with the reason in ``info["safety_stop"]``.

    ## Version History
    - v0: initial release. Later in v0, the same model compiled (bilateral_env/kernels.py): rollouts
      move at the IK tolerance (episode scores by < 1e-8), and a workspace stop's reason names the
      substep it tripped at (it named the next one); no episode ends at another step.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, protocol: str = "active", exercise: str | None = None, subject: str = "S5",
                 stage: int | None = None, master: str = "ur10", patient: dict[str, Any] | None = None,
                 control_rate: float = 10.0, servo_rate: float = 500.0, render_mode: str | None = None,
                 configs: Configs | None = None):
        self.protocol = get_protocol(protocol)
        self.options = self._validated_options(protocol, exercise, subject, stage, master, control_rate,
                                               servo_rate)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.configs = configs or default_configs()
        self.patient_cfg = self._patient_config(self.configs.patient, patient or {})
        self.score_cfg = metrics.load_score_config()
        self._build()
        self.observation_space = spaces.Box(-np.inf, np.inf, (layout.OBS_SIZE,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (layout.ACTION_SIZE,), np.float32)
        self._renderer = None
        self._viewer = None

    # ------------------------------------------------------------------------------------ set-up
    def _validated_options(self, protocol, exercise, subject, stage, master, control_rate, servo_rate):
        exercise = exercise or self.protocol.exercises[0]
        if exercise not in self.protocol.exercises:
            raise ValueError(f"exercise {exercise!r} is not part of the {protocol} protocol; "
                             f"valid exercises are {list(self.protocol.exercises)}")
        stage = self.protocol.default_stage if stage is None else stage
        if stage not in (5, 6, 7):
            raise ValueError(f"stage must be a Brunnstrom stage 5, 6 or 7 (000 Table 2), got {stage!r}")
        if master not in ("ur10", "ur5"):
            raise ValueError(f"master must be 'ur10' or 'ur5', got {master!r}")
        if servo_rate not in SERVO_RATES:
            raise ValueError(f"servo_rate must be one of {SERVO_RATES} Hz, got {servo_rate!r}")
        if not (isinstance(control_rate, int | float) and 0 < control_rate <= 100):
            raise ValueError(f"control_rate must be in (0, 100] Hz, got {control_rate!r}")
        return EnvOptions(protocol, exercise, subject, int(stage), master, float(control_rate),
                          float(servo_rate))

    @staticmethod
    def _patient_config(base: PatientConfig, overrides: dict[str, Any]) -> PatientConfig:
        if not isinstance(overrides, dict):
            raise ConfigError(f"patient: expected a mapping of overrides, got {type(overrides).__name__}")
        nested = {}
        for key, value in overrides.items():
            current = getattr(base, key, None)
            if isinstance(value, dict) and current is not None and hasattr(current, "__dataclass_fields__"):
                nested[key] = replace_checked(current, value, f"patient.{key}")
            elif key == "stages" and isinstance(value, dict):
                stages = dict(base.stages)
                for stage, fields in value.items():
                    stages[str(stage)] = replace_checked(base.stage(int(stage)), fields, f"patient.stages.{stage}")
                nested[key] = stages
            else:
                nested[key] = value
        return replace_checked(base, nested, "patient")

    def _timing(self) -> None:
        phys = self.configs.physics
        self.dt = 1.0 / self.options.control_rate
        self.n_substeps = self._integer_ratio(self.dt, phys.timestep, "control period", "physics timestep")
        self.servo_hold = self._integer_ratio(1.0 / self.options.servo_rate, phys.timestep, "servo period",
                                              "physics timestep")
        self.neural_hold = self._integer_ratio(1.0 / self.patient_cfg.neural_rate, phys.timestep,
                                               "patient neural period", "physics timestep")
        if self.n_substeps % self.neural_hold:
            raise ValueError("the control period must be a whole number of patient neural periods")

    @staticmethod
    def _integer_ratio(long: float, short: float, long_name: str, short_name: str) -> int:
        ratio = long / short
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"the {long_name} ({long} s) must be a whole number of {short_name}s ({short} s)")
        return int(round(ratio))

    def _build(self) -> None:
        cfg, opts = self.configs, self.options
        self._timing()
        self.arm = subject_arm(cfg, opts.subject)
        slave = "ur5" if opts.master == "ur10" else "ur10"
        self.affected = self.patient_cfg.stage(opts.stage)
        self.arm_profiles = (self.patient_cfg.unaffected, self.affected)
        self.model, self.kin = build_world(cfg, master=opts.master, slave=slave, master_arm=self.arm,
                                           slave_arm=self.arm, stage_support=self.affected.gravity_support)
        self.data = mujoco.MjData(self.model)
        self.idx = Indices(self.model)
        self.shoulders = np.stack([shoulder_position(self.arm, r) for r in ROLES])
        self.mirror = mirror_map(self.protocol, self.shoulders[0], self.shoulders[1])
        self._exercise_paths()
        self._initial_state()
        self._limits = self._safety_limits()
        self._watchdog_args = watchdog_arguments(self._limits, self.shoulders, side_sign(ROLES[1]),
                                                 self.configs.physics.timestep)
        self._act_adr = np.array([self.model.actuator_actadr[a] for a in self.idx.actuators])
        self._sides = np.array([side_sign(r) for r in ROLES])
        self._buffers()

    def _buffers(self) -> None:
        """Scratch arrays the compiled kernels fill in place each step (kernels.py)."""
        n = self.n_substeps
        self._sens_buf = np.empty((n, self.model.nsensordata))
        self._force_buf = np.empty((n, 2, 3))
        self._pos_buf = np.empty((n + 1, 2, 3))
        cutoff, h = self.patient_cfg.sensor.filter_cutoff, self.configs.physics.timestep
        self._filter_alpha = 1.0 - math.exp(-2 * math.pi * cutoff * h)   # first-order low-pass at the servo rate
        self._jac_buf, self._minv_q_buf = np.empty((2, 6, 6)), np.empty((2, 6, 6))
        self._base_rots = np.stack([self.kin[r].base_rot for r in ROLES])
        self._angles_buf = np.empty((2, 7))
        self._readouts = (np.empty((2, 3)), np.empty((2, 8)), np.empty((2, 7)), np.empty((2, 3, 7)),
                          np.empty((2, 2, 3)), np.empty((2, 3, 7)))   # hands, q, qd, jac, joints, jac_upper
        self._arm_root = np.array([self.model.body_rootid[self.model.site_bodyid[s]] for s in self.idx.hand_site])
        self._check_arm_chains()

    def _check_arm_chains(self) -> None:
        """kernels.arm_readouts takes each hand's Jacobian over its arm's 7 dofs and the upper arm's
        over the ball's 3: true while the arms hang from fixed bodies, as scene.py builds them."""
        model = self.model
        for r in range(2):
            body = model.site_bodyid[self.idx.hand_site[r]]
            dof = model.body_dofadr[body] + model.body_dofnum[body] - 1
            chain = []
            while dof >= 0:
                chain.append(dof)
                dof = model.dof_parentid[dof]
            upper = model.body_dofadr[self.idx.upper_body[r]] + np.arange(model.body_dofnum[self.idx.upper_body[r]])
            if sorted(chain) != sorted(self.idx.all_arm_dof[r]) or list(upper) != list(self.idx.all_arm_dof[r][:3]):
                raise ValueError(f"the {ROLES[r]} arm is not a fixed-base chain of its 7 dofs; the compiled "
                                 "Jacobians of kernels.arm_readouts would be wrong")

    def _exercise_paths(self) -> None:
        """Reference (RT) at the loop samples, and the path functions of the exercise (master frame)."""
        ex_cfg, opts = self.configs.exercises, self.options
        if self.protocol.has_reference:
            arc = ex_cfg.arc(opts.exercise)
            self.duration = arc_duration(arc, ex_cfg.turnaround_time)
            self.plane = arc.plane
        else:
            self.duration = square_duration(ex_cfg.square)
            self.plane = "frontal"
        self.n_nominal = int(math.ceil(self.duration * opts.control_rate - 1e-9))
        t_loop = np.arange(self.n_nominal + 1) * self.dt
        self.reference_path = self._reference_at(t_loop)

    def _reference_at(self, t: np.ndarray) -> np.ndarray:
        """RT for the master hand (world); for self protocols the fixed start point (no reference)."""
        ex_cfg = self.configs.exercises
        side = side_sign("master")
        if self.protocol.has_reference:
            arc = ex_cfg.arc(self.options.exercise)
            angle = arc_angle(t, arc, ex_cfg.turnaround_time)
            return self.shoulders[0] + arc_point(angle, arc.plane, ex_cfg.arc_radius, side)
        start = self.shoulders[0] + arc_point(np.zeros_like(t), "sagittal", ex_cfg.arc_radius, side)
        return start

    def _initial_state(self) -> None:
        """Robot and arm postures holding the handles at the exercise start, and the strap's rest pose."""
        model, data, idx = self.model, self.data, self.idx
        mujoco.mj_resetData(model, data)
        p_master = self.reference_path[0]
        targets = {"master": p_master, "slave": self.mirror.to_slave(p_master)}
        self.q_robot0 = {}
        for role in ROLES:
            robot_cfg = self.configs.robots.robot(self.kin[role].name)
            q, err = self.kin[role].ik(targets[role], HANDLE_ROT_WORLD, np.array(robot_cfg.home_q), iters=200)
            if err > 1e-8:
                raise ValueError(f"the {role} robot ({self.kin[role].name}) cannot reach the exercise start "
                                 f"{np.round(targets[role], 3)} (IK error {err:.2e})")
            self.q_robot0[role] = q
            data.qpos[idx.robot_qpos[role]] = q
        self.q_arm0 = {role: solve_arm_posture(model, data, idx, role, targets[role]) for role in ROLES}
        mujoco.mj_kinematics(model, data)
        for r in range(len(ROLES)):
            self._set_strap_rest_pose(r)
        self.qpos0 = data.qpos.copy()

    def _set_strap_rest_pose(self, r: int) -> None:
        """Weld relpose = the handle's pose in the hand frame now (the hand is strapped where it is)."""
        model, data, idx = self.model, self.data, self.idx
        eq = idx.strap[r]
        hand_body = model.eq_obj1id[eq]
        handle_body = model.eq_obj2id[eq]
        R_hand = data.xmat[hand_body].reshape(3, 3)
        R_handle = data.xmat[handle_body].reshape(3, 3)
        rel_pos = R_hand.T @ (data.xpos[handle_body] - data.xpos[hand_body])
        rel_quat = np.zeros(4)
        mujoco.mju_mat2Quat(rel_quat, (R_hand.T @ R_handle).ravel())
        model.eq_data[eq, 0:3] = 0.0
        model.eq_data[eq, 3:6] = rel_pos
        model.eq_data[eq, 6:10] = rel_quat

    def _safety_limits(self) -> Limits:
        s = self.configs.safety
        robot_names = [self.kin[r].name for r in ROLES]
        jlo = np.concatenate([self.kin[r].model.lowerPositionLimit for r in ROLES]) + s.joint_margin
        jhi = np.concatenate([self.kin[r].model.upperPositionLimit for r in ROLES]) - s.joint_margin
        qd = np.concatenate([self.configs.robots.robot(n).joint_speed_limit for n in robot_names])
        lo, hi = np.deg2rad(np.array([ARM_RANGES_DEG[j] for j in ARM_JOINTS])).T
        centre, half = (lo + hi) / 2, (hi - lo) / 2 * s.affected_rom_fraction
        unguarded = np.setdiff1d(np.arange(len(ARM_JOINTS)), s.rom_joints)
        half[unguarded] = np.inf
        reach = arm_reach(self.arm) * s.max_reach_fraction
        return Limits(force=s.force_limit, speed=s.handle_speed_limit,
                      hand_distance=(np.full(2, s.min_hand_distance), np.full(2, reach)),
                      robot_q=(jlo, jhi), robot_qd=np.asarray(qd), affected_q=(centre - half, centre + half))

    # ------------------------------------------------------------------------------ readouts
    def handle_positions(self) -> np.ndarray:
        """Measured grip centres of (master, slave), world frame, (2, 3) copy."""
        return self.data.site_xpos[self.idx.grip_site].copy()

    def hand_positions(self) -> np.ndarray:
        return self.data.site_xpos[self.idx.hand_site].copy()

    def arm_angles(self) -> np.ndarray:
        """Patient joint angles in 002 Table 1's order (unaffected, affected), (2, 7) (arm.py)."""
        kernels.arm_angles(self.data.qpos[self.idx.all_arm_qpos], self._sides, self._angles_buf)
        return self._angles_buf.copy()

    # ------------------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        data.qpos[:] = self.qpos0
        data.act[self._act_adr] = np.concatenate([self.q_robot0[r] for r in ROLES])
        mujoco.mj_forward(model, data)
        self._draw_episode_randomness()
        self._settle_and_tare()
        self._reset_controller_state()
        signals = self._signals()
        obs = self._observation(signals)
        self._last_obs = obs.copy()
        return obs, self._info(signals, stopped=None, terms=None)

    def _draw_episode_randomness(self) -> None:
        rng = self.np_random
        self.sensor_bias = rng.normal(0.0, self.patient_cfg.sensor.bias_std, (2, 3))
        self._intended_paths(rng)
        q_rest = np.stack([self.q_arm0[r] for r in ROLES])
        self.patient = PatientModel(self.patient_cfg, self.arm_profiles, self.neural_dt, q_rest,
                                    self.intended if self.voluntary else None, rng, len(self.neural_t) + 1,
                                    self.options.subject)

    def _intended_paths(self, rng: np.random.Generator) -> None:
        """The patient's intended hand paths at the neural rate, (n, 2, 3) world (ground truth)."""
        neural_dt = self.neural_dt = self.neural_hold * self.configs.physics.timestep
        n = int(round(self.duration / neural_dt)) + 2
        t = np.arange(n) * neural_dt
        p_master = self._reference_at(t)
        p_slave = p_master
        if self.protocol.patient_mode == "active":
            # Each hand departs from the reference on its own (the two arms do not push in unison),
            # with the subject's comfortable amplitude; in the master's frame.
            ia = self.patient_cfg.active_intention
            amplitude = subject_rng(self.options.subject).uniform(*ia.amplitude_range)
            p_master = p_master + active_deviation(t, ia, amplitude, PLANE_AXES[self.plane], rng)
            p_slave = p_slave + active_deviation(t, ia, amplitude, PLANE_AXES[self.plane], rng)
        elif self.protocol.patient_mode == "self":
            sq = self.configs.exercises.square
            p_master = p_slave = p_master + square_path(t, sq, side_sign("master"))
        self.intended = np.stack([p_master, self.mirror.to_slave(p_slave)], axis=1)
        self._intended_master_frame = np.stack([p_master, p_slave], axis=1)   # (n, 2, 3), the info's view
        self.neural_t = t
        self.voluntary = self.protocol.patient_mode != "passive"

    def _settle_and_tare(self) -> None:
        """Let the strapped arms settle at the start pose, then zero the sensors (standard practice)."""
        n = int(round(SETTLE_TIME / self.configs.physics.timestep))
        self.data.qfrc_applied[:] = 0.0
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
        self.tare = self._raw_handle_force()
        self.data.time = 0.0
        self.data.warning.number[:] = 0

    def _reset_controller_state(self) -> None:
        self.step_count = 0
        self.dp = np.zeros((2, 3))
        self.dv = np.zeros((2, 3))
        self.damping = np.full((2, 3), self.configs.admittance.damping_nominal)
        self.stiffness = np.full((2, 3), self._effective_stiffness(self.configs.admittance.stiffness_nominal))
        self.q_target = np.concatenate([self.data.qpos[self.idx.robot_qpos[r]] for r in ROLES])
        self._q_target_prev = self.q_target.copy()
        self.force_obs = np.zeros((2, 3))
        self.dforce_obs = np.zeros((2, 3))
        self.force_true = np.zeros((2, 3))
        self.desired = self.reference_path[0].copy()
        self.desired_history = [self.desired.copy()] * 4
        self.patient.hand_hist[:] = self.hand_positions()[None]
        self._handle_prev = self.handle_positions()
        self._handle_vel = np.zeros((2, 3))
        # The servo command ramps (servo.py): start, target and start time per robot.
        self._ramps = (self.q_target.reshape(2, 6).copy(), self.q_target.reshape(2, 6).copy(), np.zeros(2))
        self._filter_state = np.zeros((2, 3))
        self.data.act[self._act_adr] = self.q_target
        self.data.ctrl[self.idx.actuators] = 0.0

    def _effective_stiffness(self, k: np.ndarray | float) -> np.ndarray:
        """Self protocols have no reference to spring back to (DESIGN.md): K has no effect."""
        return np.zeros_like(np.asarray(k, float)) if not self.protocol.has_reference else np.asarray(k, float)

    # ------------------------------------------------------------------------------ step
    def _validated_action(self, action: Any) -> np.ndarray:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (layout.ACTION_SIZE,):
            raise ValueError(f"action must have shape ({layout.ACTION_SIZE},), got {a.shape}")
        if not np.abs(a).max() <= 1.0 + 1e-6:   # also False for NaN
            if not np.all(np.isfinite(a)):
                bad = np.flatnonzero(~np.isfinite(a)).tolist()
                raise ValueError(f"action has NaN or inf at indices {bad}")
            bad = np.flatnonzero(np.abs(a) > 1.0 + 1e-6).tolist()
            raise ValueError(f"action must lie in [-1, 1]; indices {bad} are outside: {a[bad]}")
        return a

    def step(self, action):
        if self.step_count >= self.n_nominal:
            raise ValueError(f"the {self.options.exercise!r} exercise is over after {self.n_nominal} steps; make "
                             f"this env with max_episode_steps={self.n_nominal} (the id registered for the "
                             "exercise does) and reset it")
        a = self._validated_action(action)
        u_b, u_k = layout.gains_from_action(a)
        damping, stiffness = self.configs.admittance.gains(u_b, u_k)
        self.damping, self.stiffness = damping, self._effective_stiffness(stiffness)
        self._admittance_update()
        k = self.step_count + 1
        anchor = self.reference_path[min(k, self.n_nominal)]
        self.desired = desired_trajectory(anchor, self.dp[0], self.dp[1])
        q_new = self._robot_targets(self.desired)
        stop = self._simulate(q_new)
        self.step_count = k
        # The first post-step DT stands for the samples before it, as metrics.desired_jerk pads the
        # episode's series, so the summed smoothness reward equals the episode score's term exactly.
        history = [self.desired.copy()] * 3 if k == 1 else self.desired_history[1:]
        self.desired_history = history + [self.desired.copy()]
        signals = self._signals()
        if stop is not None and stop.startswith("simulator_instability"):
            # The state is not finite: no reward is earned and the last valid observation is returned.
            terms = dict.fromkeys(metrics.TERMS, 0.0)
            obs = self._last_obs.copy()
        else:
            terms = self._reward_terms(signals, stopped=stop is not None)
            obs = self._observation(signals)
        reward = float(sum(terms.values()))
        self._last_obs = obs.copy()
        info = self._info(signals, stopped=stop, terms=terms)
        if self.render_mode == "human":
            self.render()
        return obs, reward, stop is not None, False, info

    def _admittance_update(self) -> None:
        """Integrate each arm's admittance over one period on the loop's force sample (000 eq. 2)."""
        J, Minv_q = self._jac_buf, self._minv_q_buf
        for r, role in enumerate(ROLES):
            J[r], Minv_q[r] = self.kin[role].inertia_terms(self.data.qpos[self.idx.robot_qpos[role]])
        self.dp, self.dv = kernels.admittance_period(J, Minv_q, self._base_rots, self.mirror.R,
                                                     self.configs.admittance.mass_scale, self.dp, self.dv,
                                                     self.force_obs, self.damping, self.stiffness, self.dt,
                                                     EXPM_TERMS)

    def _robot_targets(self, desired: np.ndarray) -> np.ndarray:
        """IK for the master at DT and the slave at DT through the mirror map (kernels.robot_targets)."""
        return kernels.robot_targets(desired, self.mirror.R, self.mirror.t, HANDLE_ROT_WORLD, self.q_target,
                                     self._q_target_prev, self.kin["master"].chain, self.kin["slave"].chain,
                                     IK_ITERS, IK_TOL, IK_DAMPING, IK_MAX_STEP)

    def _simulate(self, q_new: np.ndarray) -> str | None:
        """The physics substeps of one loop period and their sensing; returns the watchdog's stop reason.

        Each robot's new target arrives after its link latency (servo.py) and is ramped servoj-style;
        the patient acts at its neural rate; all sensors of every substep are recorded in one buffer for
        the sensor model and the watchdog (safety.py). One compiled call (kernels.simulate_period).
        """
        model, data, idx, patient = self.model, self.data, self.idx, self.patient
        arrivals = self._arrivals()
        noise = self.np_random.normal(0.0, self.patient_cfg.sensor.noise_std, (self.n_substeps, 2, 3))
        positions = self._pos_buf
        positions[0] = self._handle_prev
        period = (self.n_substeps, model.opt.timestep, self.step_count * self.dt, self.neural_hold, self.servo_hold,
                  (-self.step_count * self.n_substeps) % self.servo_hold)
        servo = (arrivals, q_new, *self._ramps, self.dt, data.act, data.ctrl, self._act_adr, idx.actuators)
        patient_args = (patient.h, data.qpos, data.qvel, data.site_xpos, data.xpos, data.cdof, data.subtree_com,
                        data.qfrc_applied, idx.all_arm_qpos, idx.all_arm_dof, idx.hand_site, idx.arm_chain,
                        self._arm_root, *self._readouts, *patient.arrays())
        measure = (idx.sens_force, idx.sens_ft_quat, idx.sens_grip_pos, idx.sens_robot_q, idx.sens_robot_qd,
                   idx.sens_arm_posture[1], self.tare, self.sensor_bias, noise, self._filter_alpha,
                   self._filter_state, self._force_buf, positions, self.mirror.R, *self._watchdog_args)
        ticks, measured, self.force_true, substep, check, value = kernels.simulate_period(
            (kernels.MJ_STEP, model._address, data._address, data.sensordata, self._sens_buf), period, servo,
            patient.tick, patient_args, measure)
        patient.tick += ticks
        self._q_target_prev, self.q_target = self.q_target, q_new
        self.dforce_obs = (measured - self.force_obs) / self.dt
        self.force_obs = measured
        self._handle_prev = positions[-1].copy()
        self._handle_vel = self._sens_buf[-1, idx.sens_grip_vel]
        reason = instability(data.qpos, data.qvel, data.warning.number, self.configs.safety.stop_on_mujoco_warning)
        return reason or describe_violation(substep, check, value)

    def _arrivals(self) -> np.ndarray:
        """Substep at which each robot's command of this period arrives (its link latency, servo.py)."""
        h = self.configs.physics.timestep
        latencies = draw_latencies(self.configs.physics.link, self.np_random)
        return np.array([min(int(math.ceil(latency / h - 1e-9)), self.n_substeps - 1) for latency in latencies])

    def _raw_handle_force(self) -> np.ndarray:
        """Patient force on each handle now, world frame (2, 3), untared (kernels.handle_forces).

        At rest the sensor's reading and the patient's push balance on the handle, less its weight and
        inertia, which the tare removes.
        """
        out = np.empty((1, 2, 3))
        kernels.handle_forces(self.data.sensordata[None], self.idx.sens_force, self.idx.sens_ft_quat, out)
        return out[0]

    # ------------------------------------------------------------------------------ outputs
    def _signals(self) -> dict[str, np.ndarray]:
        """The step's readouts for reward, observation and info (master's frame where named so)."""
        handles = self.handle_positions()
        k = min(self.patient.tick, len(self.intended) - 1)
        velocity = self._handle_vel.copy()
        velocity[1] = self.mirror.vector_to_master(velocity[1])
        return {"master": handles[0], "slave": handles[1], "slave_mapped": self.mirror.to_master(handles[1]),
                "intended": self._intended_master_frame[k].copy(), "velocity": velocity,
                "force": self.force_true.copy()}

    def _reward_terms(self, s: dict[str, np.ndarray], stopped: bool) -> dict[str, float]:
        sig = metrics.sample_signals(desired=self.desired, master=s["master"], slave_mapped=s["slave_mapped"],
                                     force=s["force"], intended=s["intended"], velocity=s["velocity"])
        p_t3, p_t2, p_t1, p_t = self.desired_history
        jerk = metrics.last_jerk(p_t, p_t1, p_t2, p_t3, self.dt)
        scalars = {k: float(v) for k, v in sig.items()}
        return metrics.step_reward_terms(self.score_cfg, n_nominal=self.n_nominal, jerk=jerk, stopped=stopped,
                                         **scalars)

    def _observation(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        """The layout.py observation, written field by field into a fresh float32 array (a copy)."""
        measured = np.stack([signals["master"], signals["slave_mapped"]])
        obs = np.empty(layout.OBS_SIZE, np.float32)
        per_arm = obs[:layout.PHASE_SLICE.start].reshape(2, -1)   # (2, 21) in layout.ARM_FIELDS order
        for j, field in enumerate((self.force_obs, self.dforce_obs, self.dp, self.dv, self.desired[None] - measured,
                                   self.damping, self.stiffness)):
            per_arm[:, 3 * j:3 * j + 3] = field
        phase = 2 * np.pi * self.step_count / max(self.n_nominal, 1)
        obs[layout.PHASE_SLICE] = (math.sin(phase), math.cos(phase), self.step_count / self.n_nominal)
        return obs

    def _info(self, s: dict[str, np.ndarray], stopped: str | None, terms: dict[str, float] | None) -> dict[str, Any]:
        k = min(self.step_count, self.n_nominal)
        info = {
            "time": self.step_count * self.dt,
            "reference": self.reference_path[k].copy() if self.protocol.has_reference else None,
            "desired": self.desired.copy(),
            "desired_slave": self.mirror.to_slave(self.desired),
            "master": s["master"], "slave": s["slave"], "slave_mapped": s["slave_mapped"],
            "force": s["force"], "force_measured": self.force_obs.copy(), "intended": s["intended"],
            "velocity": s["velocity"], "damping": self.damping.copy(), "stiffness": self.stiffness.copy(),
            "arm_q": self.arm_angles(), "safety_stop": stopped, "n_nominal": self.n_nominal,
        }
        if terms is not None:
            info.update({f"reward_{name}": value for name, value in terms.items()})
        return info

    # ------------------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = mujoco.Renderer(self.model, 480, 640)
            self._renderer.update_scene(self.data, camera="overview")
            return self._renderer.render().copy()
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer  # needs a display

                self._viewer = viewer.launch_passive(self.model, self.data)
            self._viewer.sync()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_viewer"] = None
        return state
