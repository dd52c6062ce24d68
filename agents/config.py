"""Typed configs of the learned gain schedulers, loaded from ``agents/configs/*.yaml``.

The YAML holds data only. :meth:`AgentConfig.load` builds frozen dataclasses with
:func:`bilateral_env.config.from_mapping`, so an unknown or misspelt key is an error naming it, and a
value out of the bounds declared below is refused. Cross-field rules (checkpoints at rollout boundaries,
held-out subjects not in the training population, every subject in configs/subjects.yaml) are checked in
``__post_init__``, so that a bad config fails when it is loaded, not after hours of training.

:meth:`AgentConfig.load` also takes overrides of dotted keys (``train --set ppo.n_epochs=5``), applied to
the file's mapping before it is validated, so an override is checked exactly as the file is.
"""

from __future__ import annotations

import importlib.resources
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from bilateral_env import ADAPTIVE_IDS, ENV_IDS, SPASTIC_IDS
from bilateral_env.config import CONFIG_DIR, ConfigError, bounds, from_mapping, load_yaml

ALGORITHMS = ("ppo", "sac", "recurrent_ppo")
# The agents' configs belong to the layer that reads them (no episode of the env reads one, so editing one
# re-keys no cached episode, engine/keys.py). Paths into their old folder still find them.
AGENT_CONFIG_DIR = Path(str(importlib.resources.files("agents") / "configs"))
OLD_AGENT_CONFIG_DIR = CONFIG_DIR / "agents"



def _check_range(name: str, pair: tuple[float, float]) -> None:
    if pair[0] > pair[1]:
        raise ConfigError(f"{name}: range {list(pair)} has lo > hi")


@dataclass(frozen=True)
class PPOParams:
    """Arguments of ``stable_baselines3.PPO`` of the same names."""

    learning_rate: float = field(metadata=bounds(0.0, 1.0, open_lo=True))
    n_steps: int = field(metadata=bounds(2))            # steps per env per rollout
    batch_size: int = field(metadata=bounds(2))
    n_epochs: int = field(metadata=bounds(1))
    gamma: float = field(metadata=bounds(0.0, 1.0))
    gae_lambda: float = field(metadata=bounds(0.0, 1.0))
    clip_range: float = field(metadata=bounds(0.0, 1.0, open_lo=True))
    ent_coef: float = field(metadata=bounds(0.0))
    vf_coef: float = field(metadata=bounds(0.0))
    max_grad_norm: float = field(metadata=bounds(0.0, open_lo=True))
    log_std_init: float = field(metadata=bounds(-5.0, 2.0))  # initial exploration, std = exp(.)


@dataclass(frozen=True)
class RecurrentPPOParams(PPOParams):
    """sb3-contrib's ``RecurrentPPO`` (PPO with an LSTM actor and critic, ``MlpLstmPolicy``): PPO's
    arguments and the LSTM's size. A window of the past in the network's state rather than in the
    observation: the plain RL baseline beside the distilled student's 16-observation window."""

    lstm_hidden_size: int = field(default=256, metadata=bounds(1, 4096))
    n_lstm_layers: int = field(default=1, metadata=bounds(1, 8))


@dataclass(frozen=True)
class SACParams:
    """Arguments of ``stable_baselines3.SAC`` of the same names; the entropy coefficient is learned
    from ``ent_coef_init`` when ``learn_ent_coef`` (SB3's "auto_<init>"), else fixed at it."""

    learning_rate: float = field(metadata=bounds(0.0, 1.0, open_lo=True))
    buffer_size: int = field(metadata=bounds(1))
    learning_starts: int = field(metadata=bounds(0))
    batch_size: int = field(metadata=bounds(1))
    tau: float = field(metadata=bounds(0.0, 1.0, open_lo=True))
    gamma: float = field(metadata=bounds(0.0, 1.0))
    train_freq: int = field(metadata=bounds(1))          # env steps (per env) between updates
    gradient_steps: int = field(metadata=bounds(1))
    ent_coef_init: float = field(metadata=bounds(0.0, open_lo=True))
    learn_ent_coef: bool
    log_std_init: float = field(metadata=bounds(-5.0, 2.0))


@dataclass(frozen=True)
class PopulationConfig:
    """The training population, drawn anew every episode (agents/population.py).

    The scales multiply the values of configs/patient.yaml; ``reaction_delay`` is absolute (s).
    """

    subjects: tuple[str, ...]
    stages: tuple[int, ...] = field(metadata=bounds(5, 7))
    reaction_delay: tuple[float, float] = field(metadata=bounds(0.0, 0.5))
    max_force_scale: tuple[float, float] = field(metadata=bounds(0.0, 5.0, open_lo=True))
    noise_std_scale: tuple[float, float] = field(metadata=bounds(0.0, 10.0))
    # N: each axis of both sensors' bias offset (sensors.py bias_offset) drawn from U(-b, b) per episode,
    # a tared sensor's drift or an uncompensated handle mass; 0 (the default) draws nothing, so a config
    # without it samples its patients exactly as before.
    sensor_bias: float = field(default=0.0, metadata=bounds(0.0, 20.0))

    def __post_init__(self) -> None:
        if not self.subjects or not self.stages:
            raise ConfigError("population: subjects and stages must not be empty")
        for name in ("reaction_delay", "max_force_scale", "noise_std_scale"):
            _check_range(f"population.{name}", getattr(self, name))


@dataclass(frozen=True)
class EvaluationConfig:
    """The evaluation at the end of training, on held-out subjects, learned policy vs fuzzy baseline."""

    enabled: bool
    subjects: tuple[str, ...]                       # held out: must not be in the training population
    stages: tuple[int, ...] = field(metadata=bounds(5, 7))
    seeds: tuple[int, ...] = field(metadata=bounds(0))
    out_of_range: bool                              # also the variants outside the training ranges
    max_steps: int | None = field(metadata=bounds(1))  # cut episodes short (smoke tests); null: full

    def __post_init__(self) -> None:
        if self.enabled and not (self.subjects and self.stages and self.seeds):
            raise ConfigError("evaluation: an enabled evaluation needs subjects, stages and seeds")


@dataclass(frozen=True)
class AgentConfig:
    """One training run: algorithm, budget, environments, population and evaluation."""

    algorithm: Literal["ppo", "sac", "recurrent_ppo"]
    env_ids: tuple[str, ...]          # each episode draws one of them
    total_timesteps: int = field(metadata=bounds(1))
    seed: int = field(metadata=bounds(0))
    n_envs: int = field(metadata=bounds(1, 64))  # 1: DummyVecEnv; more: SubprocVecEnv
    net_arch: tuple[int, ...] = field(metadata=bounds(1))
    normalize_obs: bool
    normalize_reward: bool
    checkpoint_every: int = field(metadata=bounds(1))   # timesteps, all envs together
    curve_every: int = field(metadata=bounds(1))        # timesteps between learning-curve rows
    torch_threads: int = field(metadata=bounds(1, 64))
    max_train_minutes: float = field(metadata=bounds(0.0, open_lo=True))  # wall-clock stop, resumes included
    residual: bool                     # action = clip(fuzzy + residual_scale * learned, -1, 1)
    residual_scale: float = field(metadata=bounds(0.0, 2.0, open_lo=True))
    population: PopulationConfig
    evaluation: EvaluationConfig
    ppo: PPOParams | None = None
    sac: SACParams | None = None
    recurrent_ppo: RecurrentPPOParams | None = None
    # RL on top of a distilled student (issue 21, item 3): PPO starts from the student's policy (a
    # ``bilateral-bench distill`` model.zip; relative paths from the working directory) and reads the env
    # through the student's window (engine.history.StudentObservation). Its critic is untrained: for the
    # first ``critic_warmup_steps`` timesteps only the value function learns (the actor frozen), so the
    # first policy updates use advantages of a fitted critic, not of a random one.
    init_from: str | None = None
    critic_warmup_steps: int = field(default=0, metadata=bounds(0))
    # Issue 21's throughput: after training, a fresh VecEnv of the same kind is stepped this many steps
    # (all envs together) by the trained policy, no learning; metadata.json has both rates and their
    # ratio. 0: not measured.
    throughput_steps: int = field(default=0, metadata=bounds(0))

    def __post_init__(self) -> None:
        trainable = {**ENV_IDS, **ADAPTIVE_IDS, **SPASTIC_IDS}   # the paper's (v0), adaptive (v1), spastic (v2) patient
        unknown = [e for e in self.env_ids if e not in trainable]
        if not self.env_ids or unknown:
            raise ConfigError(f"env_ids: unknown id(s) {unknown}; valid ids are {sorted(trainable)}")
        if getattr(self, self.algorithm) is None:
            raise ConfigError(f"algorithm {self.algorithm!r} needs a '{self.algorithm}:' section of "
                              "hyperparameters")
        _check_subjects("population.subjects", self.population.subjects)
        _check_subjects("evaluation.subjects", self.evaluation.subjects)
        overlap = sorted(set(self.population.subjects) & set(self.evaluation.subjects))
        if overlap:
            raise ConfigError(f"evaluation.subjects {overlap} are also in population.subjects; "
                              "held-out subjects must not be trained on")
        # Checkpoints (and the env re-seeding that goes with them) happen between rollouts, so that
        # a resumed run sees exactly what the uninterrupted one saw (agents/train.py).
        if self.checkpoint_every % self.rollout_steps:
            raise ConfigError(f"checkpoint_every ({self.checkpoint_every}) must be a multiple of the "
                              f"rollout size ({self.rollout_steps} = steps per rollout x n_envs)")
        if self.init_from is not None:
            self._check_init_from()
        elif self.critic_warmup_steps:
            raise ConfigError("critic_warmup_steps: only a run that starts from a student (init_from) has an "
                              "actor to keep while its critic learns")
        for name in ("ppo", "recurrent_ppo"):
            section = getattr(self, name)
            if section is not None and section.batch_size > section.n_steps * self.n_envs:
                raise ConfigError(f"{name}.batch_size ({section.batch_size}) exceeds the rollout size "
                                  f"({section.n_steps * self.n_envs})")

    def _check_init_from(self) -> None:
        """A student is fine-tuned by PPO on its own input: its normalised window, no residual on fuzzy."""
        clashes = [name for name, bad in (("algorithm: sac", self.algorithm != "ppo"),
                                          ("normalize_obs: true", self.normalize_obs),
                                          ("residual: true", self.residual)) if bad]
        if clashes:
            raise ConfigError(f"init_from ({self.init_from}): a distilled student is fine-tuned by PPO on its own "
                              f"normalised window, as it acts; this config has {', '.join(clashes)}")
        if not Path(self.init_from).is_file():
            raise ConfigError(f"init_from: the student's model file {self.init_from} does not exist")
        self._check_student_family()

    def _check_student_family(self) -> None:
        """A student is fine-tuned on the family and patient it was distilled on: its teacher was that family's
        oracle, searched on that patient, and another family's episodes are a different task."""
        from bilateral_env import PATIENT_FAMILIES
        from engine.agent_file import student_record

        try:
            trained = student_record(self.init_from)["config"]
        except ValueError as exc:
            raise ConfigError(f"init_from: {exc}") from exc
        # A student saved before its config had ``patient`` was distilled on the key's default (as a resumed
        # distillation reads it, agents/distill.py check_resumable).
        family, patient = trained["family"], trained.get("patient", DistillConfig.patient)
        ids = PATIENT_FAMILIES[patient][family]
        foreign = [env_id for env_id in self.env_ids if env_id not in ids]
        if foreign:
            raise ConfigError(f"init_from ({self.init_from}): the student was distilled on the {family} family "
                              f"of patient {patient} ({', '.join(ids)}); env_ids {foreign} are not among them")

    @property
    def hyperparameters(self) -> PPOParams | SACParams | RecurrentPPOParams:
        """The algorithm's own section (``ppo:``, ``sac:`` or ``recurrent_ppo:``)."""
        return getattr(self, self.algorithm)

    @property
    def rollout_steps(self) -> int:
        """Timesteps (all envs together) collected between two updates."""
        per_env = self.sac.train_freq if self.algorithm == "sac" else self.hyperparameters.n_steps
        return per_env * self.n_envs

    @classmethod
    def from_dict(cls, data: Any, where: str = "agent config") -> AgentConfig:
        if isinstance(data, dict) and data.get("algorithm") not in ALGORITHMS:
            raise ConfigError(f"{where}: unknown algorithm {data.get('algorithm')!r}; valid algorithms "
                              f"are {list(ALGORITHMS)}")
        return from_mapping(cls, data, where)

    @classmethod
    def load(cls, path: str | Path, overrides: Mapping[str, Any] | None = None) -> AgentConfig:
        """The config file at ``path`` (or a shipped one, :func:`config_file`), with ``overrides`` of dotted
        keys (``{"ppo.n_epochs": 5}``) set in its mapping first; the result is validated as a whole."""
        path = config_file(path)
        data = load_yaml(path)
        if not overrides or not isinstance(data, dict):  # from_dict says what is wrong with a non-mapping
            return cls.from_dict(data, path.name)
        for key, value in overrides.items():
            set_dotted(data, key, value)
        try:
            return cls.from_dict(data, path.name)
        except ConfigError as exc:
            given = ", ".join(f"{key}={value!r}" for key, value in overrides.items())
            raise ConfigError(f"{exc} (with the overrides {given})") from exc


def set_dotted(data: Any, key: str, value: Any) -> None:
    """``data[a][b] = value`` for ``key`` "a.b", making a section the file leaves out (``sac:`` of a PPO
    config); ConfigError where a part of the key is empty or not a section. A misspelt key is left to
    the config's validation, which names it."""
    parts = key.split(".")
    if not all(parts):
        raise ConfigError(f"override {key!r}: an empty part in the key")
    node = data
    for depth, name in enumerate(parts[:-1]):
        if node.get(name) is None:
            node[name] = {}
        node = node[name]
        if not isinstance(node, dict):
            raise ConfigError(f"override {key!r}: {'.'.join(parts[:depth + 1])} is {node!r}, not a section")
    node[parts[-1]] = value


def _check_subjects(where: str, subjects: tuple[str, ...]) -> None:
    from bilateral_env.anthropometry import SubjectsConfig

    known = SubjectsConfig.load().subjects
    unknown = [s for s in subjects if s not in known]
    if unknown:
        raise ConfigError(f"{where}: unknown subject(s) {unknown}; configs/subjects.yaml has {list(known)}")


@dataclass(frozen=True)
class DistillConfig:
    """One teacher-student distillation run (agents/distill.py): DAgger with a privileged teacher.

    Iteration i collects ``steps_per_iteration`` env steps (all envs together) with, at each step and
    env, the teacher's action with probability ``beta_decay ** i`` and the student's otherwise (Ross et
    al. 2011's mixture; iteration 0 is the teacher alone), labels every visited observation with the
    teacher's action, and trains the student for ``epochs`` on everything collected so far.
    """

    family: str                        # bilateral_env.FAMILIES: the env ids, and the teacher's table
    teacher: str                       # a privileged policy name of controllers/registry.py ("oracle")
    observation: str                   # the student's observation version (bilateral_env/layout.py)
    frames: int = field(metadata=bounds(1, 64))   # window of past observations (engine/history.py)
    keep_gains: bool                   # feed the student its own gains (issue 21: leave them out)
    seed: int = field(metadata=bounds(0))
    n_envs: int = field(metadata=bounds(1, 8))   # DummyVecEnv, stepped in this process
    iterations: int = field(metadata=bounds(1))
    steps_per_iteration: int = field(metadata=bounds(1))
    beta_decay: float = field(metadata=bounds(0.0, 1.0))
    epochs: int = field(metadata=bounds(1))
    # null: every epoch over the aggregate (the fit's cost grows with it); a number caps the updates
    # per iteration, so that each iteration costs the same (the throughput target of issue 21, item 4)
    max_updates_per_iteration: int | None = field(metadata=bounds(1))
    batch_size: int = field(metadata=bounds(1))
    learning_rate: float = field(metadata=bounds(0.0, 1.0, open_lo=True))
    net_arch: tuple[int, ...] = field(metadata=bounds(1))
    log_std_init: float = field(metadata=bounds(-5.0, 2.0))   # the saved PPO policy's, for fine-tuning
    torch_threads: int = field(metadata=bounds(1, 64))
    max_train_minutes: float = field(metadata=bounds(0.0, open_lo=True))   # checked between iterations
    throughput_steps: int = field(metadata=bounds(0))   # the same VecEnv stepped without learning, first
    max_episode_steps: int | None = field(metadata=bounds(1))   # cut episodes (tests); null: the exercise
    population: PopulationConfig
    # the patient of the family's env ids and of the teacher's searched table: "v1" the adaptive
    # patient (references.yaml), "v2" the spastic one (issue 20; references_v2.yaml)
    patient: str = "v1"

    def __post_init__(self) -> None:
        from bilateral_env import PATIENT_FAMILIES, layout

        if self.patient not in PATIENT_FAMILIES:
            raise ConfigError(f"patient: unknown {self.patient!r}; valid are {sorted(PATIENT_FAMILIES)}")
        if self.family not in PATIENT_FAMILIES[self.patient]:
            raise ConfigError(f"family: unknown {self.family!r}; valid are {list(PATIENT_FAMILIES[self.patient])}")
        if self.teacher != "oracle":
            raise ConfigError(f"teacher: {self.teacher!r}; the privileged teacher is 'oracle'")
        if self.observation not in layout.OBSERVATIONS:
            raise ConfigError(f"observation: unknown version {self.observation!r}; valid are "
                              f"{sorted(layout.OBSERVATIONS)}")
        if self.steps_per_iteration % self.n_envs:
            raise ConfigError(f"steps_per_iteration ({self.steps_per_iteration}) must be a multiple of n_envs "
                              f"({self.n_envs})")
        _check_subjects("population.subjects", self.population.subjects)

    @property
    def env_ids(self) -> tuple[str, ...]:
        from bilateral_env import PATIENT_FAMILIES

        return PATIENT_FAMILIES[self.patient][self.family]

    @classmethod
    def load(cls, path: str | Path, overrides: Mapping[str, Any] | None = None) -> DistillConfig:
        """As :meth:`AgentConfig.load`: a path or a shipped config's name, dotted overrides."""
        path = config_file(path)
        data = load_yaml(path)
        for key, value in (overrides or {}).items():
            if isinstance(data, dict):
                set_dotted(data, key, value)
        return from_mapping(cls, data, path.name)


def config_file(path: str | Path) -> Path:
    """``path`` if it is a file; else the shipped config it names: a bare name ("ppo_active.yaml") or a
    path into the agents' configs' old folder (bilateral_env/configs/agents/, before they moved to
    agents/configs/), so that commands and scripts written for it still run."""
    path = Path(path)
    shipped = AGENT_CONFIG_DIR / path.name
    if path.is_file() or not shipped.is_file():
        return path
    old_folder = path.parent.parts[-3:] == OLD_AGENT_CONFIG_DIR.parts[-3:]
    return shipped if not path.parent.name or old_folder else path
