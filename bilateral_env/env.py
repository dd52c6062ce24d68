"""The Gymnasium env: paper 000's bilateral rehabilitation system with a simulated patient.

One ``step`` is one high-level loop (10 Hz, 000 II.C) of 50 physics substeps at the 500 Hz servo. The
env owns time, the admittance law and the policy's interface; the physics (physics.Physics) owns the
simulator, the protocol (protocols.py) what differs between the exercises; the episode's patient is
drawn by episode_patient.py and what a step returns is assembled by outputs.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from . import BRUNNSTROM_STAGES, layout, outputs, score
from .admittance import AdmittanceState
from .config import ConfigError, replace_checked
from .episode_patient import draw_patient
from .patient import PatientConfig
from .physics import Configs, Physics, default_configs
from .protocols import BEHAVIOURS, Protocol, get_protocol
from .rendering import OffscreenRenderer, checked_render_mode, hand_paths
from .signal_history import ForceHistory
from .training_modes import TrainingSetup
from .trajectories import episode_steps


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
    affected hand. Each runs an admittance M dp'' + B dp' + K dp = f on its handle force; the master
    tracks DT = RT + dp_master + dp_slave (000 eq. 7), the slave DT through the exercise's mirror map.
    The policy schedules B and K (000 II.B's fuzzy baseline is one such policy).

    ## Arguments
    - ``protocol``: "passive", "active", "self_mimic" or "self_cooperative" (set by the env id).
    - ``exercise``: "flexion" or "abduction" (passive, active); "square" (self).
    - ``subject``: an id of configs/subjects.yaml ("S1".."S10" of 000 Table 3, "P50M" of 004 Table V).
    - ``stage``: Brunnstrom stage 5, 6 or 7 of the affected arm (default: the protocol's, 000 Table 2).
    - ``master``: "ur10" (default) or "ur5"; the other robot is the slave.
    - ``behaviour``: "paper" (v0: 000's patient), "adaptive" (v1: rests and moves, holds, changes its
      target, has spasms and tires; intention.py) or "spastic" (v2: the adaptive schedule keyed by the
      patient as well as the seed, spasticity.py's stretch reflex, catch, clonus, muscle spasms, end
      range and contracture, tone decline and slacking, the watchdog guarding the affected arm's own
      range, configs/score_v2.yaml).
    - ``patient``: overrides of configs/patient.yaml (nested keys as nested dicts), e.g.
      ``{"reaction_delay": 0.2}``; a misspelt key or out-of-range value raises ConfigError.
    - ``control_rate``: high-level loop rate, Hz (default 10); ``servo_rate``: 500 or 125 Hz.
    - ``mode``: "bilateral" (default) or "unilateral" (002 section 3; passive and active only): the
      master holds the unaffected hand at rest, out of the loop, and the score's per-hand errors are the
      affected hand's (training_modes.py). ``coupling``: c in [0, 1] (default 1, bilateral only): DT_master =
      RT + dp_m + c dp_s, DT_slave = RT + c dp_m + dp_s. ``gravity_support``: s in [0, 1] (default 0),
      the share of the arm's weight the system carries (002 2.3.4). ``session``: 1..12 sets both by
      002's programme (1.0 falling 0.1 per session to 0).
    - ``observation``: "v1" (default, 45 values) or "v2" (63: v1, then each handle's measured velocity
      and a 1 s force history; layout.py).
    - ``render_mode``: None, "rgb_array" (480 x 640 x 3 uint8 frames framing both robots, handles and
      the patient; headless: OSMesa where no display exists and MUJOCO_GL is unset) or "human"
      (MuJoCo's viewer; RuntimeError at construction without a display).

    ## Action
    12 values in [-1, 1]: the normalised delta B and delta K per arm and axis (layout.py), mapped
    geometrically onto B in [200, 3000] N s/m and K in [10, 5000] N/m (configs/admittance.yaml); NaN,
    inf, out-of-range or mis-shaped actions raise ValueError. The self protocols have no reference to
    spring back to, so K has no effect there.

    ## Observation
    45 float32 values (layout.py): per arm force, its derivative, admittance state, tracking error and
    gains; then the exercise phase. A copy, sharing no memory with MjData; unnormalised SI units
    (normalise them for learning, e.g. SB3's VecNormalize as ``bilateral-bench train`` does).

    ## Rewards
    Minus the step's cost: a weighted sum of errors in physical units per protocol family
    (configs/score.yaml) over the exercise's nominal length; a protective stop forfeits the steps not
    reached. ``info["reward_<term>"]`` (score.TERMS) sum exactly to the reward, an episode's rewards
    to the benchmark's score; ``info["metric_<term>_<unit>"]`` are the step's errors (mm, N, m/s^3).

    ## Ground truth
    ``info["intended"]`` (both hands' intended positions, master frame), ``info["phase"]`` (per hand,
    intention.PHASES), ``info["effort"]``, ``info["capacity"]`` (fatigue), ``info["spasm"]`` (per arm):
    an oracle's to read, no policy's. The spastic patient adds per arm (spasticity.SpasticState)
    ``reflex`` and ``end_range`` (N m), ``clonus`` (bool), ``drive`` (what slacking left of the
    voluntary drive and weight support), ``tone`` and the shoulder's ``stretch`` (rad from the start,
    about the exercise's stretch axis), and the affected arm's Brunnstrom ``stage`` (an int; the v2
    oracle's stage offsets read it).

    ## Starting state
    Deterministic: the handles at the reference's start, the arms settled there at rest, the F/T
    sensors tared, the admittance at rest: the reset observation and info are the same for every seed.
    The seed draws the sensors' bias, the patient's tremor and motor noise, the intended path (active
    protocols; with the adaptive patient also the self ones), the spasms (the adaptive patient, at
    stages that have them) and, every step, the link's latencies and the sensors' noise.

    ## Episode end
    Truncation by the env at the exercise's end, after ``n_nominal`` steps (duration x ``control_rate``,
    ``bilateral_env.episode_steps``); no registered ``max_episode_steps``, a TimeLimit given to
    ``gym.make`` ends episodes earlier, never later. Termination only by the safety watchdog, the reason
    in ``info["safety_stop"]``. ``step`` before the first ``reset``, past the end or after a stop
    raises ``gymnasium.error.ResetNeeded``.

    ## Version History
    - v0: the paper's patient (``behaviour="paper"``), 000's experiment; stage variants
      (``-Stage5-v0`` ...); 002's training modes as keyword arguments (defaults bit-identical).
    - v1: the adaptive patient (``behaviour="adaptive"``): the benchmark's ids and score (issue 11).
    - v2: the spastic patient (``behaviour="spastic"``, issue 20) with score v2 (time above the comfort
      force; master-slave at 10 mm) and ``info["metric_force_above_frac"]``.
    - ``observation="v2"`` (opt-in): handle velocity, low-passed force and the RMS of the force rate.
    - Interface, every version (issues 14, 23): truncation by the env, no registered TimeLimit;
      ResetNeeded before the first reset, past the end and after a protective stop.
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
        self.render_mode = checked_render_mode(render_mode, self.metadata["render_modes"])
        self.configs = configs or default_configs()
        self.patient_cfg = patient_config_for(self.configs.patient, patient or {}, opts.behaviour)
        self.score_cfg = score.score_config_for(opts.behaviour)
        self.arm_profiles = (self.patient_cfg.unaffected, self.patient_cfg.stage(opts.stage))   # (unaffected, affected)
        self.physics = Physics(self.configs, subject=opts.subject, master=opts.master, affected=self.arm_profiles[1],
                               patient_cfg=self.patient_cfg, control_rate=opts.control_rate,
                               servo_rate=opts.servo_rate, system_support=self.training.gravity_support)
        self.dt = self.physics.dt
        self.mirror = self.protocol.mirror_map(*self.physics.shoulders)
        self.n_nominal = episode_steps(self.configs.exercises, opts.exercise, opts.control_rate)
        self.reference_path = self.protocol.reference_at(np.arange(self.n_nominal + 1) * self.dt,
                                                         self.configs.exercises, opts.exercise,
                                                         self.physics.shoulders[0])
        self.physics.place_at_start(self.reference_path[0], self.mirror.to_slave(self.reference_path[0]))
        self.admittance = AdmittanceState()
        self.obs_layout = layout.observation_layout(observation)   # ValueError for an unknown version
        self.force_history = ForceHistory(self.dt)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.obs_layout.size,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (layout.ACTION_SIZE,), np.float32)
        self.step_count: int | None = None   # None until the first reset
        self._renderer = self._viewer = None

    @property
    def model(self):
        return self.physics.model

    @property
    def data(self):
        return self.physics.data

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.physics.reset()
        self.physics.sensors.draw_bias(self.np_random)
        self.intention, self.intended, self._intended_master_frame, self.behaviour, self.patient = draw_patient(
            protocol=self.protocol, options=self.options, training=self.training, exercises=self.configs.exercises,
            patient_cfg=self.patient_cfg, arm_profiles=self.arm_profiles, physics=self.physics, mirror=self.mirror,
            rest=self.reference_path[0], rng=self.np_random)
        self.physics.settle_and_tare()
        self._start_controller()
        signals = self._signals()
        obs = self._observation(signals)
        self._last_obs = obs.copy()
        return obs, self._info(signals, stopped=None, terms=None)

    def _start_controller(self) -> None:
        nominal = self.configs.admittance
        self.step_count = 0
        self.stop_reason: str | None = None   # set by a protective stop; final until reset
        self.admittance.reset()
        self.damping = np.full((2, 3), nominal.damping_nominal)
        self.stiffness = np.full((2, 3), self.protocol.effective_stiffness(nominal.stiffness_nominal))
        self.q_target = self.physics.robot_q()
        self.q_target_previous = self.q_target.copy()
        self.force_obs, self.dforce_obs, self.force_true = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3))
        self.desired = np.stack([self.reference_path[0]] * 2)   # (master's, slave's before the mirror map)
        self.handle_history: np.ndarray | None = None   # (4, 2, 3) the last 4 post-step handles, master's frame
        self.force_history.reset()
        self.patient.start(self.physics.hand_positions())
        self.physics.start_servo(self.q_target)

    def step(self, action):
        self._check_episode_running()
        damping, stiffness = self.configs.admittance.gains(*layout.gains_from_action(layout.validated_action(action)))
        self.damping, self.stiffness = damping, self.protocol.effective_stiffness(stiffness)
        physics = self.physics
        # 000 eq. 2 on the loop's force sample, with each robot's apparent mass (000 eq. 5).
        self.admittance.advance(physics.inverse_apparent_masses(), self.mirror.R, self.configs.admittance.mass_scale,
                                self.force_obs, self.damping, self.stiffness, self.dt)
        k, dp = self.step_count + 1, self.admittance.dp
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
        self.handle_history = outputs.handle_history_after(self.handle_history, signals, k)
        if stop is not None and stop.startswith("simulator_instability"):
            # The state is not finite: no reward is earned and the last valid observation is returned.
            errors, obs = outputs.no_errors(self.score_cfg.force_comfort_n), self._last_obs.copy()
        else:
            reference = self.protocol.reference_sample(self.reference_path, min(k, self.n_nominal))
            errors = outputs.step_errors(signals, self.handle_history, reference, self.dt,
                                         self.training.handle_weights(), self.score_cfg.force_comfort_n)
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
        return obs, reward, stop is not None, k == self.n_nominal, info

    def _check_episode_running(self) -> None:
        if self.step_count is None:
            raise ResetNeeded("Cannot call env.step() before calling env.reset()")
        if self.stop_reason is not None:   # a protective stop is final until reset, as on the robots
            raise ResetNeeded(f"Cannot call env.step() after a protective stop ({self.stop_reason}, "
                              f"terminated at step {self.step_count}); call env.reset()")
        if self.step_count >= self.n_nominal:
            raise ResetNeeded(f"Cannot call env.step() after the episode's end: the {self.options.exercise!r} "
                              f"exercise ended after {self.n_nominal} steps (truncated); call env.reset()")

    def _signals(self) -> dict[str, np.ndarray]:
        return outputs.step_signals(self.physics, self.mirror, self._intended_master_frame, self.patient.tick,
                                    self.force_true)

    def _observation(self, signals: dict[str, np.ndarray]) -> np.ndarray:
        measured = np.stack([signals["master"], signals["slave_mapped"]])
        role_fields = {"force": self.force_obs, "dforce": self.dforce_obs, "dp": self.admittance.dp,
                       "dp_dot": self.admittance.dv, "track_err": self.desired - measured, "damping": self.damping,
                       "stiffness": self.stiffness}
        extra_fields = {"velocity": signals["velocity"], "force_slow": self.force_history.force_slow,
                        "dforce_rms": self.force_history.dforce_rms}
        return outputs.observation(self.obs_layout, role_fields, extra_fields, self.step_count, self.n_nominal)

    def _info(self, s: dict[str, np.ndarray], stopped: str | None, terms: dict[str, float] | None) -> dict[str, Any]:
        info = {
            "time": self.step_count * self.dt,
            "reference": self.protocol.reference_sample(self.reference_path, min(self.step_count, self.n_nominal)),
            "desired": self.desired[0].copy(), "desired_slave": self.mirror.to_slave(self.desired[1]),
            "master": s["master"], "slave": s["slave"], "slave_mapped": s["slave_mapped"],
            "force": s["force"], "force_measured": self.force_obs.copy(), "intended": s["intended"],
            "velocity": s["velocity"], "damping": self.damping.copy(), "stiffness": self.stiffness.copy(),
            "arm_q": self.physics.arm_angles(), "safety_stop": stopped, "n_nominal": self.n_nominal,
            **outputs.ground_truth(self.intention, self.behaviour, s["tick"]),
        }
        if self.options.behaviour == "spastic":
            info.update(outputs.spastic_truth(self.patient.state.spastic, self.patient.tick))
            info["stage"] = self.options.stage   # the affected arm's Brunnstrom stage, a privileged oracle's to read
        if terms is not None:
            info.update({f"reward_{name}": value for name, value in terms.items()})
        return info

    def render(self):
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                also = hand_paths(self.reference_path, self.mirror, None if self.step_count is None else self.intended)
                self._renderer = OffscreenRenderer(self.model, self.data, also=also)
            return self._renderer.render(self.data)
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer  # needs a display (checked at construction)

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
        return {**self.__dict__, "_renderer": None, "_viewer": None}


def patient_config_for(base: PatientConfig, overrides: dict[str, Any], behaviour: str) -> PatientConfig:
    """The env's patient config: ``base`` with its ``patient`` overrides (patient_config_with); the spastic
    physiology's overrides only for the spastic patient."""
    if overrides and "spastic" in overrides and behaviour != "spastic":
        raise ConfigError(f"patient.spastic: the spastic patient's physiology applies to the v2 ids "
                          f"(behaviour='spastic'), this env's patient is {behaviour!r}")
    return patient_config_with(base, overrides)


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
