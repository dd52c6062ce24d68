"""The Gymnasium env: paper 000's bilateral rehabilitation system with a simulated patient.

One ``step`` is one high-level loop (10 Hz, 000 II.C) of 50 physics substeps at the 500 Hz servo. The
env owns time, the admittance law and the policy's interface; the physics (physics.Physics) owns the
simulator, the protocol (protocols.py) what differs between the exercises.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from . import BRUNNSTROM_STAGES, layout, score
from .admittance import AdmittanceState
from .config import ConfigError, replace_checked
from .intention import fatigue_capacity, spasm_levels
from .patient import Behaviour, PatientConfig, PatientModel, spasm_dofs
from .physics import Configs, Physics, default_configs
from .protocols import BEHAVIOURS, Protocol, get_protocol
from .rendering import OffscreenRenderer, check_human_rendering
from .signal_history import ForceHistory
from .spasticity import empty_state, spastic_params
from .swivel import transmission_sign
from .training import TrainingSetup
from .trajectories import episode_steps, exercise_duration


@dataclass(frozen=True)
class EnvOptions:
    """Seed-independent keyword arguments of the env, validated like a config."""

    protocol: str
    exercise: str
    subject: str
    stage: int
    master: str
    behaviour: str
    control_rate: float
    servo_rate: float

    @staticmethod
    def validated(protocol: Protocol, exercise, subject, stage, master, behaviour, control_rate,
                  servo_rate) -> EnvOptions:
        exercise = exercise or protocol.exercises[0]
        if exercise not in protocol.exercises:
            raise ValueError(f"exercise {exercise!r} is not part of the {protocol.name} protocol; "
                             f"valid exercises are {list(protocol.exercises)}")
        stage = protocol.default_stage if stage is None else stage
        if stage not in BRUNNSTROM_STAGES:
            raise ValueError(f"stage must be a Brunnstrom stage {BRUNNSTROM_STAGES} (000 Table 2), got {stage!r}")
        if master not in ("ur10", "ur5"):
            raise ValueError(f"master must be 'ur10' or 'ur5', got {master!r}")
        if behaviour not in BEHAVIOURS:
            raise ValueError(f"behaviour must be one of {BEHAVIOURS}, got {behaviour!r}")
        if not (isinstance(control_rate, int | float) and 0 < control_rate <= 100):
            raise ValueError(f"control_rate must be in (0, 100] Hz, got {control_rate!r}")
        return EnvOptions(protocol.name, exercise, subject, int(stage), master, behaviour, float(control_rate),
                          float(servo_rate))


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
    - ``behaviour``: "paper" (v0 ids: the patient of 000's experiment), "adaptive" (v1 ids: rests and
      moves, holds, changes its target, has spasms and tires; intention.py) or "spastic" (v2 ids: the
      adaptive patient's schedule, keyed by the patient as well as the seed, with spasticity.py's
      stretch reflex, catch, clonus, muscle spasms, end range and contracture, tone decline and
      slacking, the watchdog guarding the affected arm's own range, and configs/score_v2.yaml).
    - ``patient``: overrides of configs/patient.yaml, e.g. ``{"reaction_delay": 0.2}``; nested keys
      as nested dicts. Validated: a misspelt key or out-of-range value raises ConfigError.
    - ``control_rate``: high-level loop rate, Hz (default 10); ``servo_rate``: 500 or 125 Hz.
    - ``mode``: "bilateral" (default) or "unilateral" (paper 002 section 3; passive and active only): the
      master robot holds the unaffected hand at rest, out of the loop, and the score's per-hand errors
      are the affected hand's (bilateral_env/training.py).
    - ``coupling``: c in [0, 1] (default 1, bilateral only): DT_master = RT + dp_m + c dp_s and DT_slave
      = RT + c dp_m + dp_s; c = 1 is 000 eq. 7. ``gravity_support``: s in [0, 1] (default 0), the share
      of the arm's weight not carried by the patient that the system compensates (002 2.3.4).
      ``session``: 1..12 sets both by 002's programme (1.0 falling 0.1 per session to 0).
    - ``observation``: "v1" (default, 45 values) or "v2" (63: v1 followed by each handle's measured
      velocity and a 1 s force history, layout.py; issue 21's learnability probe).
    - ``render_mode``: None, "rgb_array" (480 x 640 x 3 uint8 frames from a camera framed on both robots,
      both handles and the patient; headless, the first frame switches MuJoCo to OSMesa where no
      display exists and MUJOCO_GL is unset) or "human" (MuJoCo's viewer window; RuntimeError at
      construction where there is no display).

    ## Action
    12 values in [-1, 1]: the normalised delta B and delta K per arm and axis (layout.py). The env
    maps them geometrically onto B in [200, 3000] N s/m and K in [10, 5000] N/m (configs/admittance.yaml);
    NaN, inf, out-of-range or mis-shaped actions raise ValueError. In the self protocols there is no
    reference to spring back to, so K has no effect.

    ## Observation
    45 float32 values (layout.py): per arm force, its derivative, admittance state, tracking error and
    gains; then the exercise phase. A copy, sharing no memory with MjData. Unnormalised, in SI units
    (forces of tens of N beside gains of thousands): normalise them for learning, e.g. with SB3's
    VecNormalize as ``bilateral-bench train`` does.

    ## Rewards
    Minus the step's cost, a weighted sum of errors in physical units chosen per protocol family
    (configs/score.yaml), over the exercise's nominal length; a protective stop forfeits the steps not
    reached. ``info["reward_<term>"]`` for bilateral_env.score.TERMS (tracking, intention,
    master_slave, force, jerk, stop) sum exactly to the reward, and an episode's rewards to the
    benchmark's score; ``info["metric_<term>_<unit>"]`` are the step's errors (mm, N, m/s^3).

    ## Ground truth
    ``info["intended"]`` (both hands' intended positions, master frame), ``info["phase"]`` (per hand,
    intention.PHASES: rest, move, hold), ``info["effort"]``, ``info["capacity"]`` (fatigue) and
    ``info["spasm"]`` (per arm): what a privileged oracle reads; no policy observes them. The spastic
    patient adds, per arm (spasticity.SpasticState): ``reflex`` and ``end_range`` (N m), ``clonus``
    (bool), ``drive`` (what slacking left of the voluntary drive and weight support), ``tone`` and the
    shoulder's ``stretch`` (rad from the start, about the exercise's stretch axis).

    ## Starting state
    Deterministic: the handles at the reference's start, the patient's arms settled there at rest, the
    F/T sensors tared and the admittance at rest, so the reset observation and info are the same for
    every seed. The seed draws what follows: the sensors' bias (drift since the tare) and the patient's
    tremor and motor noise (every id); the intended path (the active protocols; with the adaptive
    patient also the self protocols); the spasms (the adaptive patient, at stages that have them);
    and, at every step, the command link's latencies and the sensors' noise.

    ## Episode end
    Truncation at the exercise's end, by the env itself: after ``n_nominal`` steps (the exercise's
    duration x ``control_rate``; ``bilateral_env.episode_steps``), so ``exercise=`` and ``control_rate=``
    given to ``gym.make`` set the length. The ids register no ``max_episode_steps``;
    ``gym.make(..., max_episode_steps=N)`` adds a TimeLimit that ends episodes earlier, never later
    (the exercise has no reference beyond its end). ``step`` past the end, or before the first
    ``reset``, raises ``gymnasium.error.ResetNeeded``. Termination only by the safety watchdog, with the
    reason in ``info["safety_stop"]``; the stop is final: ``step`` after it raises ``ResetNeeded``.

    ## Version History
    - v0: the paper's patient (``behaviour="paper"``), 000's experiment; stage variants
      (``-Stage5-v0`` ...); 002's training modes as keyword arguments (defaults bit-identical).
    - v1: the adaptive patient (``behaviour="adaptive"``): the benchmark's ids and score (issue 11).
    - v2: the spastic patient (``behaviour="spastic"``, issue 20) with score v2 (time above the comfort
      force; master-slave at 10 mm) and ``info["metric_force_above_frac"]``.
    - ``observation="v2"`` (opt-in): handle velocity, low-passed force and the RMS of the force rate.
    - Interface only, every version (issues 14, 23): truncation at the exercise's end by the env, no
      registered TimeLimit; ResetNeeded before the first reset, past the end and after a protective
      stop. The changes within v0 that moved rollouts by less than 1e-8 (the numba kernels, the
      compiled start pose) are in the git log.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, protocol: str = "active", exercise: str | None = None, subject: str = "S5",
                 stage: int | None = None, master: str = "ur10", patient: dict[str, Any] | None = None,
                 behaviour: str = "paper", control_rate: float = 10.0, servo_rate: float = 500.0,
                 mode: str = "bilateral", coupling: float | None = None, gravity_support: float | None = None,
                 session: int | None = None, render_mode: str | None = None, configs: Configs | None = None,
                 observation: str = "v1"):
        self.protocol = get_protocol(protocol)
        self.options = opts = EnvOptions.validated(self.protocol, exercise, subject, stage, master, behaviour,
                                                   control_rate, servo_rate)
        self.training = TrainingSetup.validated(mode, coupling, gravity_support, session, self.protocol.has_reference)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode {render_mode!r} is not one of {self.metadata['render_modes']}")
        if render_mode == "human":
            check_human_rendering()
        self.render_mode = render_mode
        self.configs = configs or default_configs()
        if patient and "spastic" in patient and opts.behaviour != "spastic":
            raise ConfigError(f"patient.spastic: the spastic patient's physiology applies to the v2 ids "
                              f"(behaviour='spastic'), this env's patient is {opts.behaviour!r}")
        self.patient_cfg = patient_config_with(self.configs.patient, patient or {})
        self.score_cfg = score.score_config_for(opts.behaviour)
        self.arm_profiles = (self.patient_cfg.unaffected, self.patient_cfg.stage(opts.stage))   # (unaffected, affected)
        self.physics = Physics(self.configs, subject=opts.subject, master=opts.master,
                               affected=self.patient_cfg.stage(opts.stage), patient_cfg=self.patient_cfg,
                               control_rate=opts.control_rate, servo_rate=opts.servo_rate,
                               system_support=self.training.gravity_support)
        self.dt = self.physics.dt
        self.mirror = self.protocol.mirror_map(*self.physics.shoulders)
        self.n_nominal = episode_steps(self.configs.exercises, opts.exercise, opts.control_rate)
        self.reference_path = self._reference_at(np.arange(self.n_nominal + 1) * self.dt)
        self.physics.place_at_start(self.reference_path[0], self.mirror.to_slave(self.reference_path[0]))
        self.admittance = AdmittanceState()
        self.obs_layout = layout.observation_layout(observation)   # ValueError for an unknown version
        self.force_history = ForceHistory(self.dt)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.obs_layout.size,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (layout.ACTION_SIZE,), np.float32)
        self.step_count: int | None = None   # None until the first reset
        self._renderer = None
        self._viewer = None

    @property
    def model(self):
        return self.physics.model

    @property
    def data(self):
        return self.physics.data

    def _reference_at(self, t: np.ndarray) -> np.ndarray:
        return self.protocol.reference_at(t, self.configs.exercises, self.options.exercise, self.physics.shoulders[0])

    # ------------------------------------------------------------------------------ reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        physics, rng = self.physics, self.np_random
        physics.reset()
        physics.sensors.draw_bias(rng)
        schedule = self._schedule_rng(rng)
        intended = self._draw_intention(schedule)
        self.behaviour = self._draw_behaviour(schedule, len(intended) + 1)
        self.patient = PatientModel(self.patient_cfg, self.arm_profiles, physics.neural_dt, physics.q_arm0,
                                    self.protocol.voluntary_path(intended), rng, len(intended) + 1,
                                    self.options.subject, self.behaviour, swivel_mirror=self._swivel_mirror(),
                                    spastic=self._spastic(len(intended) + 1))
        physics.settle_and_tare()
        self._start_controller()
        signals = self._signals()
        obs = self._observation(signals)
        self._last_obs = obs.copy()
        return obs, self._info(signals, stopped=None, terms=None)

    def _schedule_rng(self, rng: np.random.Generator) -> np.random.Generator:
        """The generator of the patient's schedule (intention, spasms). The spastic patient's depends on
        the patient as well as the seed (issue 20: a schedule fixed by the seed alone lets the exercise's
        clock give the patient's state away across subjects); the others' is the env's own."""
        if self.options.behaviour != "spastic":
            return rng
        return schedule_generator(int(rng.integers(2**63)), self.options.subject, self.options.stage)

    def _spastic(self, n_ticks: int):
        """The spastic physiology's records (spasticity.py) for the spastic patient, else None."""
        if self.options.behaviour != "spastic":
            return None
        cfg, physics = self.patient_cfg, self.physics
        plane = self.protocol.plane(self.configs.exercises, self.options.exercise)
        params = spastic_params(cfg.spastic, cfg.spastic_stage(self.options.stage), self.options.subject,
                                physics.neural_dt, int(round(cfg.reflex_delay / physics.neural_dt)),
                                physics.shoulders, physics.q_arm0, self.intended, plane, physics.sides)
        return params, empty_state(n_ticks)

    def _swivel_mirror(self) -> float:
        """What carries the unaffected arm's swivel to the affected arm's tone target (patient.yaml
        swivel_target): 002 2.3's transmission where the exercise mirrors the arms, else 0 (its start)."""
        if self.patient_cfg.passive.swivel_target != "transmitted":
            return 0.0
        return transmission_sign(self.mirror.R) or 0.0

    def _draw_intention(self, rng: np.random.Generator) -> np.ndarray:
        """The patient's intended hand paths at the neural rate, (n, 2, 3) world (ground truth); their
        master-frame view is kept for the info."""
        neural_dt = self.physics.neural_dt
        n = int(round(exercise_duration(self.configs.exercises, self.options.exercise) / neural_dt)) + 2
        t = np.arange(n) * neural_dt
        intention = self.protocol.intention(t, self._reference_at(t), self.configs.exercises, self.options.exercise,
                                            self.patient_cfg, self.options.subject, self.options.behaviour, rng)
        self.intention = self.training.intention(intention, self.reference_path[0])
        p_master, p_slave = self.intention.master, self.intention.slave
        self._intended_master_frame = np.stack([p_master, p_slave], axis=1)
        self.intended = np.stack([p_master, self.mirror.to_slave(p_slave)], axis=1)
        return self.intended

    def _draw_behaviour(self, rng: np.random.Generator, n_ticks: int) -> Behaviour:
        """The patient's drive per neural tick: the intention's effort; for the adaptive patient also the
        arms' fatigue and the affected arm's spasms (configs/patient.yaml); drawn after the intention."""
        effort = np.concatenate([self.intention.effort, self.intention.effort[-1:]])   # (n_ticks, 2)
        if self.options.behaviour == "paper":
            return Behaviour.none(n_ticks)._replace(effort=effort)
        # The adaptive (v1) and the spastic (v2) patient: fatigue and spasms.
        t = np.arange(n_ticks) * self.physics.neural_dt
        span = exercise_duration(self.configs.exercises, self.options.exercise)
        profiles = self.arm_profiles
        capacity = np.stack([fatigue_capacity(t, p.fatigue, span) for p in profiles], axis=1)
        spasm = np.stack([spasm_levels(t, p.spasm_rate, self.patient_cfg.spasm.duration, rng) for p in profiles], 1)
        dofs = np.stack([spasm_dofs(self.patient_cfg.spasm.pattern, p.spasm_torque, side)
                         for p, side in zip(profiles, self.physics.sides)])
        return Behaviour(effort, capacity, spasm, dofs)

    def _start_controller(self) -> None:
        nominal = self.configs.admittance
        self.step_count = 0
        self.stop_reason: str | None = None   # set by a protective stop; final until reset
        self.admittance.reset()
        self.damping = np.full((2, 3), nominal.damping_nominal)
        self.stiffness = np.full((2, 3), self.protocol.effective_stiffness(nominal.stiffness_nominal))
        self.q_target = self.physics.robot_q()
        self.q_target_previous = self.q_target.copy()
        self.force_obs = np.zeros((2, 3))
        self.dforce_obs = np.zeros((2, 3))
        self.force_true = np.zeros((2, 3))
        self.desired = np.stack([self.reference_path[0]] * 2)   # (master's, slave's before the mirror map)
        self.handle_history: list[np.ndarray] = []   # the last 4 post-step handle positions, master's frame
        self.force_history.reset()
        self.patient.start(self.physics.hand_positions())
        self.physics.start_servo(self.q_target)

    # ------------------------------------------------------------------------------ step
    def step(self, action):
        self._check_episode_running()
        a = layout.validated_action(action)
        damping, stiffness = self.configs.admittance.gains(*layout.gains_from_action(a))
        self.damping, self.stiffness = damping, self.protocol.effective_stiffness(stiffness)
        physics = self.physics
        # 000 eq. 2 on the loop's force sample, with each robot's apparent mass (000 eq. 5).
        self.admittance.advance(physics.inverse_apparent_masses(), self.mirror.R, self.configs.admittance.mass_scale,
                                self.force_obs, self.damping, self.stiffness, self.dt)
        k = self.step_count + 1
        dp = self.admittance.dp
        self.desired = self.training.desired(self.reference_path[min(k, self.n_nominal)], dp[0], dp[1],
                                             self.reference_path[0])
        q_new = physics.robot_targets(self.desired, self.mirror.R, self.mirror.t, self.q_target, self.q_target_previous)
        result = physics.simulate_period(q_new, self.step_count, self.patient, self.mirror.R, self.np_random)
        self.q_target_previous, self.q_target = self.q_target, q_new
        self.dforce_obs = (result.force_measured - self.force_obs) / self.dt
        self.force_obs, self.force_true, stop = result.force_measured, result.force_true, result.stop
        self.force_history.update(self.force_obs, self.dforce_obs)
        self.step_count, self.stop_reason = k, stop
        signals = self._signals()
        # The first post-step sample stands for the ones before it, as score.backward_jerk pads the
        # episode's series, so the summed jerk reward equals the episode score's term exactly.
        handles = np.stack([signals["master"], signals["slave_mapped"]])
        self.handle_history = ([handles] * 3 if k == 1 else self.handle_history[1:]) + [handles]
        if stop is not None and stop.startswith("simulator_instability"):
            # The state is not finite: no reward is earned and the last valid observation is returned.
            errors = dict.fromkeys(score.ERROR_TERMS, 0.0)
            if self.score_cfg.force_comfort_n is not None:
                errors["force_above"] = 0.0
            obs = self._last_obs.copy()
        else:
            errors = self._errors(signals)
            obs = self._observation(signals)
        terms = score.step_reward_terms(self.score_cfg, self.protocol.family, errors, n_nominal=self.n_nominal,
                                          step=k, stopped=stop is not None)
        reward = float(sum(terms.values()))
        self._last_obs = obs.copy()
        info = self._info(signals, stopped=stop, terms=terms)
        info.update({f"metric_{term}_{unit}": errors[term] for term, unit in score.ERROR_UNITS.items()})
        if "force_above" in errors:   # score v2: the hands' share above the comfort force
            info["metric_force_above_frac"] = errors["force_above"]
        if self.render_mode == "human":
            self.render()
        # The env's own time limit: the exercise's reference ends here, whatever kwargs set its length.
        truncated = k == self.n_nominal
        return obs, reward, stop is not None, truncated, info

    def _check_episode_running(self) -> None:
        if self.step_count is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        if self.stop_reason is not None:   # a protective stop is final until reset, as on the robots
            raise ResetNeeded(f"Cannot call env.step() after a protective stop ({self.stop_reason}, "
                              f"terminated at step {self.step_count}); call env.reset()")
        if self.step_count >= self.n_nominal:
            raise ResetNeeded(f"Cannot call env.step() after the episode's end: the {self.options.exercise!r} "
                              f"exercise ended after {self.n_nominal} steps (truncated); call env.reset()")

    # ------------------------------------------------------------------------------ outputs
    def _signals(self) -> dict[str, np.ndarray]:
        """The step's readouts for reward, observation and info (master's frame where named so)."""
        handles = self.physics.handle_positions()
        k = min(self.patient.tick, len(self.intended) - 1)
        velocity = self.physics.handle_velocity.copy()
        velocity[1] = self.mirror.vector_to_master(velocity[1])
        return {"master": handles[0], "slave": handles[1], "slave_mapped": self.mirror.to_master(handles[1]),
                "intended": self._intended_master_frame[k].copy(), "velocity": velocity,
                "force": self.force_true.copy(), "tick": k}

    def _errors(self, s: dict[str, np.ndarray]) -> dict[str, float]:
        """The score's errors of this step in physical units (score.step_errors)."""
        p_t3, p_t2, p_t1, p_t = self.handle_history
        jerk = [score.last_jerk(p_t[r], p_t1[r], p_t2[r], p_t3[r], self.dt) for r in range(2)]
        reference = self.protocol.reference_sample(self.reference_path, min(self.step_count, self.n_nominal))
        errors = score.step_errors(reference=reference, master=s["master"], slave_mapped=s["slave_mapped"],
                                     intended=s["intended"], force=s["force"], jerk=jerk,
                                     handle_weights=self.training.handle_weights(),
                                     force_comfort=self.score_cfg.force_comfort_n)
        return {term: float(value) for term, value in errors.items()}

    def _observation(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        """The layout.py observation, written field by field into a fresh float32 array (a copy)."""
        measured = np.stack([signals["master"], signals["slave_mapped"]])
        obs = np.empty(self.obs_layout.size, np.float32)
        per_role = obs[:layout.PHASE_SLICE.start].reshape(2, -1)   # (2, 21) in layout.ROLE_FIELDS order
        fields = (self.force_obs, self.dforce_obs, self.admittance.dp, self.admittance.dv,
                  self.desired - measured, self.damping, self.stiffness)
        for j, field in enumerate(fields):
            per_role[:, 3 * j:3 * j + 3] = field
        phase = 2 * np.pi * self.step_count / max(self.n_nominal, 1)
        obs[layout.PHASE_SLICE] = (math.sin(phase), math.cos(phase), self.step_count / self.n_nominal)
        extra = {"velocity": signals["velocity"], "force_slow": self.force_history.force_slow,
                 "dforce_rms": self.force_history.dforce_rms}
        for field in self.obs_layout.extra_fields:
            for r, role in enumerate(layout.ROLES):
                obs[self.obs_layout.slice(role, field)] = extra[field][r]
        return obs

    def _info(self, s: dict[str, np.ndarray], stopped: str | None, terms: dict[str, float] | None) -> dict[str, Any]:
        k = min(self.step_count, self.n_nominal)
        info = {
            "time": self.step_count * self.dt,
            "reference": self.protocol.reference_sample(self.reference_path, k),
            "desired": self.desired[0].copy(),
            "desired_slave": self.mirror.to_slave(self.desired[1]),
            "master": s["master"], "slave": s["slave"], "slave_mapped": s["slave_mapped"],
            "force": s["force"], "force_measured": self.force_obs.copy(), "intended": s["intended"],
            "velocity": s["velocity"], "damping": self.damping.copy(), "stiffness": self.stiffness.copy(),
            "arm_q": self.physics.arm_angles(), "safety_stop": stopped, "n_nominal": self.n_nominal,
            # the patient's ground truth (intention.PHASES; effort, capacity and spasm level per arm)
            "phase": self.intention.phase[s["tick"]].copy(), "effort": self.behaviour.effort[s["tick"]].copy(),
            "capacity": self.behaviour.capacity[s["tick"]].copy(), "spasm": self.behaviour.spasm[s["tick"]].copy(),
        }
        if self.options.behaviour == "spastic":
            info.update(self._spastic_truth())
        if terms is not None:
            info.update({f"reward_{name}": value for name, value in terms.items()})
        return info

    def _spastic_truth(self) -> dict[str, np.ndarray]:
        """The spastic patient's state per arm (spasticity.SpasticState), the oracle's to read."""
        s = self.patient.state.spastic
        k = max(min(self.patient.tick, len(s.stretch_hist)) - 1, 0)
        return {"reflex": s.reflex.copy(), "end_range": s.end_range.copy(), "clonus": s.held > 0.0,
                "drive": s.drive.copy(), "tone": s.tone.copy(), "stretch": s.stretch_hist[k, :, 0].copy()}

    # ------------------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = OffscreenRenderer(self.model, self.data, also=self._hand_paths())
            return self._renderer.render(self.data)
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer  # needs a display (checked at construction)

                self._viewer = viewer.launch_passive(self.model, self.data)
            self._viewer.sync()
        return None

    def _hand_paths(self) -> np.ndarray:
        """Where the hands go (world frame): both hands' reference and, once an episode is drawn, the
        patient's intended paths; the camera keeps them in view (a flexion raises the hands 0.47 m)."""
        paths = [self.reference_path, self.mirror.to_slave(self.reference_path)]
        if self.step_count is not None:
            paths.append(self.intended.reshape(-1, 3))
        return np.concatenate(paths)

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


def schedule_generator(entropy: int, subject: str, stage: int) -> np.random.Generator:
    """A generator keyed by the episode's draw and the patient (subject, stage): SeedSequence's spawn
    key, so that one seed gives different subjects and stages different schedules."""
    key = int.from_bytes(hashlib.sha256(f"{subject}/stage{stage}".encode()).digest()[:8], "little")
    return np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=(key,)))


def patient_config_with(base: PatientConfig, overrides: dict[str, Any]) -> PatientConfig:
    """``base`` with the env's ``patient`` overrides, nested keys as nested dicts, each validated."""
    if not isinstance(overrides, dict):
        raise ConfigError(f"patient: expected a mapping of overrides, got {type(overrides).__name__}")
    if not overrides:
        return base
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
