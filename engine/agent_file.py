"""The agent file: a saved agent as a policy with the baselines' ``predict`` protocol (engine.rollout.Policy).

An agent is one SB3 ``.zip``. Beside SB3's own entries it holds ``bilateral_agent.json``: the layout
fingerprint it was trained for, the algorithm, the VecNormalize observation statistics and the
residual scale. SB3's loader ignores entries it does not know, so the file stays a plain SB3 model.
SB3 and torch are imported only when a model is loaded. :func:`save_agent` writes the file (agents.train,
agents.distill), :func:`load_agent` reads it and is registered in controllers.registry for ``.zip``
paths: load agents (and baselines) with ``engine.policies.load_policy``, the one entry point. A bare SB3
policy in a ``.pt`` / ``.pth`` file (the imitation library's BC and DAgger) loads with
:func:`load_policy_file`.
"""

from __future__ import annotations

import io
import json
import os
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bilateral_env import layout
from controllers import registry

AGENT_ENTRY = "bilateral_agent.json"
FORMAT_VERSION = 1
INSTALL_HINT = "the learned agents need the 'rl' extra: pip install -e '.[rl]'"


def layout_fingerprint() -> dict[str, Any]:
    """What a trained policy's inputs and outputs mean; any change makes old models refuse to load."""
    return {"obs_size": layout.OBS_SIZE, "action_size": layout.ACTION_SIZE, "arms": list(layout.ROLES),
            "axes": list(layout.AXES), "gains": list(layout.GAINS), "arm_fields": list(layout.ROLE_FIELDS),
            "phase_fields": list(layout.PHASE_FIELDS)}


def import_sb3() -> Any:
    try:
        import stable_baselines3
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return stable_baselines3


def algorithm_classes() -> dict[str, Any]:
    """The SB3 (and sb3-contrib) classes of the algorithms an agent file can hold, by config name."""
    sb3 = import_sb3()
    try:
        from sb3_contrib import RecurrentPPO
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "recurrent_ppo": RecurrentPPO}


@dataclass(frozen=True)
class ObsNormalization:
    """VecNormalize's observation transform, frozen at the statistics saved with the model."""

    mean: np.ndarray
    var: np.ndarray
    clip_obs: float
    epsilon: float

    def apply(self, obs: np.ndarray) -> np.ndarray:
        # The exact expression of VecNormalize._normalize_obs, so that predictions match training.
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs,
                       self.clip_obs).astype(np.float32)

    def to_json(self) -> dict[str, Any]:
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "clip_obs": self.clip_obs,
                "epsilon": self.epsilon}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ObsNormalization:
        return cls(np.asarray(data["mean"], dtype=np.float64), np.asarray(data["var"], dtype=np.float64),
                   float(data["clip_obs"]), float(data["epsilon"]))

    @classmethod
    def from_vec_normalize(cls, venv: Any) -> ObsNormalization | None:
        if venv is None or not venv.norm_obs:
            return None
        return cls(venv.obs_rms.mean.copy(), venv.obs_rms.var.copy(), float(venv.clip_obs), float(venv.epsilon))


def residual_action(fuzzy_action: np.ndarray, correction: np.ndarray, scale: float) -> np.ndarray:
    """The residual scheduler's action: the fuzzy output plus a bounded learned correction."""
    return np.clip(fuzzy_action + scale * np.clip(correction, -1.0, 1.0), -1.0, 1.0).astype(np.float32)


class LearnedPolicy:
    """An SB3 model behind ``predict(obs, state, episode_start, deterministic) -> (action, state)``.

    Takes raw env observations (one, or a batch), normalises them with the saved statistics, and returns
    float32 actions in [-1, 1] (SAC squashes, PPO's Gaussian is clipped; the env refuses anything else).
    A distilled student (agents/distill.py, ``student``: an engine.history.StudentInput) reads a window
    of past observations of one episode: the window is the ``state`` it returns, to be passed back with
    the next observation (as engine.rollout does); ``state`` None or ``episode_start`` true starts
    a new episode's window at ``obs``.
    """

    def __init__(self, model: Any, obs_norm: ObsNormalization | None, residual_scale: float | None,
                 student: Any = None) -> None:
        self.model = model
        self.obs_norm = obs_norm
        self.residual_scale = residual_scale
        self.student = student
        self.observation = "v1" if student is None else student.observation   # the env's observation= to make
        self._fuzzy = None
        if residual_scale is not None:
            from controllers.baselines import FuzzyGainScheduler

            self._fuzzy = FuzzyGainScheduler()

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(obs, dtype=np.float32)
        size = layout.observation_layout(self.observation).size
        if obs.shape[-1:] != (size,):
            raise ValueError(f"observation must end in {size} values (observation {self.observation}), "
                             f"got shape {obs.shape}")
        if self.student is not None:
            return self._predict_student(obs, state, episode_start, deterministic)
        model_obs = obs if self.obs_norm is None else self.obs_norm.apply(obs)
        # A recurrent policy's LSTM state is the state handed back (episode_start resets it); SB3's
        # feed-forward policies pass state through unchanged.
        action, state = self.model.predict(model_obs, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        action = np.clip(action, -1.0, 1.0).astype(np.float32)
        if self._fuzzy is not None:
            action = residual_action(self._fuzzy.predict(obs)[0], action, self.residual_scale)
        return action, state


    def _predict_student(self, obs: np.ndarray, window: Any, episode_start: Any,
                         deterministic: bool) -> tuple[np.ndarray, Any]:
        if obs.ndim != 1:
            raise ValueError(f"a student with a window of past observations takes one observation, got {obs.shape}")
        if window is None or (episode_start is not None and bool(np.asarray(episode_start).any())):
            window = self.student.start(obs)
        else:
            window.push(self.student.features(obs))
        model_obs = self.student.normalise(window.flat())
        action, _ = self.model.predict(model_obs, deterministic=deterministic)
        return np.clip(action, -1.0, 1.0).astype(np.float32), window


def save_agent(model: Any, path: Path, algorithm: str, obs_norm: ObsNormalization | None,
               residual_scale: float | None, config: dict[str, Any] | None = None,
               student: dict[str, Any] | None = None) -> None:
    """Save ``model`` with its agent record, atomically (a reader never sees half a file); ``student``
    is a distilled student's input (engine.history.StudentInput.to_json)."""
    from engine.atomic import atomic_write_bytes

    buffer = io.BytesIO()
    model.save(buffer)
    record = {"format": FORMAT_VERSION, "layout": layout_fingerprint(), "algorithm": algorithm,
              "obs_normalization": None if obs_norm is None else obs_norm.to_json(),
              "residual_scale": residual_scale, "config": config, "student": student}
    with zipfile.ZipFile(buffer, "a") as archive:
        archive.writestr(AGENT_ENTRY, json.dumps(record, indent=1))
    atomic_write_bytes(Path(path), buffer.getvalue())


def _read_archive(path: Path) -> tuple[list[str], dict[str, Any] | None]:
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path} is not a Stable-Baselines3 model: not a zip archive")
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        if "data" not in names or "policy.pth" not in names:
            raise ValueError(f"{path} is not a Stable-Baselines3 model: no 'data'/'policy.pth' entries "
                             f"(found {names[:6]})")
        record = json.loads(archive.read(AGENT_ENTRY)) if AGENT_ENTRY in names else None
    return names, record


def _check_spaces(path: Path, data: dict[str, Any], obs_size: int = layout.OBS_SIZE) -> None:
    for name, size in (("observation", obs_size), ("action", layout.ACTION_SIZE)):
        space = data.get(f"{name}_space")
        shape = getattr(space, "shape", None)
        if shape != (size,):
            raise ValueError(f"{path} was trained for another {name} layout: its {name} space has shape "
                             f"{shape}, this version's layout has ({size},)")


def _check_record(path: Path, record: dict[str, Any] | None) -> None:
    if record is None:
        raise ValueError(f"{path} has no {AGENT_ENTRY} record (layout fingerprint, normalisation): "
                         "save agents with agents.train")
    if record.get("format") != FORMAT_VERSION:
        raise ValueError(f"{path}: agent record format {record.get('format')!r}, expected {FORMAT_VERSION}")
    saved, current = record.get("layout", {}), layout_fingerprint()
    diff = {k: (saved.get(k), v) for k, v in current.items() if saved.get(k) != v}
    if diff:
        details = "; ".join(f"{k}: model {a!r} vs layout {b!r}" for k, (a, b) in diff.items())
        raise ValueError(f"{path} was trained for another observation/action layout: {details}")


def read_student(path: str | os.PathLike) -> Any:
    """The input (engine.history.StudentInput) of the distilled student saved at ``path``; ValueError for a
    file that is not an agent or an agent that is not a student (no window to fine-tune it on)."""
    from .history import StudentInput

    return StudentInput.from_json(student_record(path)["student"])


def student_record(path: str | os.PathLike) -> dict[str, Any]:
    """The agent record of the distilled student saved at ``path`` (its window under "student", its
    distillation config under "config"); ValueError for a file that is not an agent or not a student."""
    path = Path(path)
    _, record = _read_archive(path)
    _check_record(path, record)
    if record.get("student") is None:
        raise ValueError(f"{path} is not a distilled student (bilateral-bench distill): its record has no "
                         "observation window")
    return record


PLAIN_ALGORITHMS = (("sb3_contrib", "recurrent", "recurrent_ppo"), ("stable_baselines3.sac", "", "sac"),
                    ("stable_baselines3", "", "ppo"))   # (policy module prefix, and word in it, algorithm)


def plain_algorithm(path: Path, data: dict[str, Any]) -> str:
    """The algorithm of a plain SB3 zip (one without this project's record) from its policy class: SAC's,
    sb3-contrib's recurrent one, else an actor-critic (PPO's; A2C's acts the same); ValueError otherwise."""
    policy = data.get("policy_class")
    module = getattr(policy, "__module__", "")
    for prefix, word, algorithm in PLAIN_ALGORITHMS:
        if module.startswith(prefix) and word in module and (algorithm != "ppo" or "ActorCritic" in policy.__name__):
            return algorithm
    raise ValueError(f"{path}: a plain Stable-Baselines3 zip of policy {module}.{getattr(policy, '__name__', '?')}, "
                     "not one of PPO's, SAC's or sb3-contrib's RecurrentPPO's")


def normalisation_candidates(path: Path) -> tuple[Path, Path, Path]:
    """Where a plain policy file's VecNormalize statistics may be: agents.train's, rl-zoo3's, imitation's."""
    return (path.parent / "vecnormalize.pkl", path.with_suffix("") / "vecnormalize.pkl",
            path.parent / "vec_normalize.pkl")


def plain_normalisation(path: Path) -> ObsNormalization | None:
    """The observation statistics of a plain SB3 zip or policy file: the VecNormalize pickle saved beside
    it, ``vecnormalize.pkl`` in its folder (as agents.train writes it), in the folder named after it
    (rl-zoo3's ``<env>.zip`` and ``<env>/vecnormalize.pkl``) or the imitation library's
    ``vec_normalize.pkl`` (its serialize.save_stable_model); None where none exists."""
    for candidate in normalisation_candidates(path):
        if candidate.is_file():
            with candidate.open("rb") as f:
                return ObsNormalization.from_vec_normalize(pickle.load(f))
    return None


def load_agent(path: str | os.PathLike) -> LearnedPolicy:
    """Load an agent as a policy: one saved by agents.train (its record: layout fingerprint, statistics,
    residual, window), or a plain SB3 zip of PPO, SAC or RecurrentPPO trained on this project's
    observation and action layout (checked by their sizes, all a plain zip can show), with the
    VecNormalize statistics saved beside it if there are any (:func:`plain_normalisation`); refuses
    anything else."""
    path = Path(path)
    _, record = _read_archive(path)
    algorithms = algorithm_classes()
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(path, device="cpu", print_system_info=False)
    if record is None:
        _check_spaces(path, data)
        model = algorithms[plain_algorithm(path, data)].load(path, device="cpu")
        return LearnedPolicy(model, plain_normalisation(path), None)
    student = None
    if record is not None and record.get("student") is not None:   # a distilled student's window
        from engine.history import StudentInput

        student = StudentInput.from_json(record["student"])
    _check_spaces(path, data, layout.OBS_SIZE if student is None else student.size)
    _check_record(path, record)
    if record.get("algorithm") not in algorithms:
        raise ValueError(f"{path}: unknown algorithm {record.get('algorithm')!r}; valid are {sorted(algorithms)}")
    model = algorithms[record["algorithm"]].load(path, device="cpu")
    norm = record.get("obs_normalization")
    obs_norm = None if norm is None else ObsNormalization.from_json(norm)
    return LearnedPolicy(model, obs_norm, record.get("residual_scale"), student)


def load_policy_file(path: str | os.PathLike) -> LearnedPolicy:
    """A bare SB3 policy (no algorithm around it) as a policy: the file the imitation library's BC and
    DAgger save (``util.save_policy``: ``torch.save`` of the policy module, read back by
    ``bc.reconstruct_policy``) or SB3's ``BasePolicy.save`` writes (its state dict and constructor
    arguments), trained on this project's observation and action layout, with the VecNormalize
    statistics saved beside it if there are any (:func:`plain_normalisation`); refuses anything else."""
    path = Path(path)
    import_sb3()
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy

    try:
        saved = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:   # torch raises several types for a file that is not its format
        raise ValueError(f"{path} is not a saved torch policy: {exc}") from None
    if isinstance(saved, dict) and {"state_dict", "data"} <= set(saved):
        policy = ActorCriticPolicy.load(str(path), device="cpu")
    elif isinstance(saved, BasePolicy):
        policy = saved
    else:
        raise ValueError(f"{path} holds a {type(saved).__name__}, not a Stable-Baselines3 policy "
                         "(the imitation library's util.save_policy or SB3's BasePolicy.save)")
    _check_spaces(path, {"observation_space": policy.observation_space, "action_space": policy.action_space})
    policy.set_training_mode(False)
    return LearnedPolicy(policy, plain_normalisation(path), None)


def files_read(path: str | os.PathLike) -> tuple[Path, ...]:
    """The files that loading the agent at ``path`` and acting with it read: the zip; a plain zip's
    VecNormalize statistics (:func:`plain_normalisation`); a residual agent's fuzzy base's config. An
    unreadable zip gives just itself (loading it will say what is wrong)."""
    from bilateral_env.config import CONFIG_DIR

    path = Path(path)
    try:
        _, record = _read_archive(path)
    except (OSError, ValueError):
        return (path,)
    if record is None:
        return policy_file_read(path)
    return (path, CONFIG_DIR / "fuzzy.yaml") if record.get("residual_scale") is not None else (path,)


def policy_file_read(path: str | os.PathLike) -> tuple[Path, ...]:
    """The files that loading a plain policy file reads: itself and the statistics beside it, if any."""
    path = Path(path)
    return (path, *[c for c in normalisation_candidates(path) if c.is_file()][:1])


# what load_policy reads a path ending in .zip (or a bare policy file) with, and the files that reads (a cached
# episode's key, engine/keys.py)
registry.register_loader(".zip", load_agent, reads=files_read)
for _suffix in (".pt", ".pth"):   # a bare policy file (imitation's BC / DAgger)
    registry.register_loader(_suffix, load_policy_file, reads=policy_file_read)
