"""What an observation-only scheduler reads: the observation without its own actions, over a window of steps.

Two rules shared by the learnability probe (agents/probe.py) and the distilled student (agents/distill.py),
so that the probe measures exactly the input the student gets:

- **The driver's own actions are left out.** The observation carries the gains in force (layout.py
  ``damping``, ``stiffness``), which are the policy's last action. A probe (or student) trained on
  episodes that the oracle drove would read the oracle's state from the oracle's own gains, which an
  observation-only policy never has (issue 21: the linear probe reads 0.91-0.97 with them in).
- **A window of the last ``frames`` observations**, oldest first, the episode's first observation
  standing for the steps before it (as the env's reset state stood still before the start).
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from bilateral_env import layout

GAIN_FIELDS = ("damping", "stiffness")   # what the policy set: its own previous action, in N s/m and N/m


def observation_columns(observation: str = "v1", keep_gains: bool = False) -> np.ndarray:
    """Indices of the flat observation (of version ``observation``) that an observation-only policy
    reads: every column but the gains, unless ``keep_gains``."""
    obs_layout = layout.observation_layout(observation)
    dropped = set() if keep_gains else {i for role in layout.ROLES for field in GAIN_FIELDS
                                        for i in range(obs_layout.size)[obs_layout.slice(role, field)]}
    return np.array([i for i in range(obs_layout.size) if i not in dropped], dtype=np.int64)


def observation_features(obs: np.ndarray, observation: str = "v1", keep_gains: bool = False) -> np.ndarray:
    """The columns of :func:`observation_columns` of observations (..., size); kept gains enter as their
    logarithm, the scale on which the action sets them (the geometric map of configs/admittance.yaml)."""
    obs = np.asarray(obs, dtype=np.float32)
    columns = observation_columns(observation, keep_gains)
    features = obs[..., columns].copy()
    if keep_gains:
        obs_layout = layout.observation_layout(observation)
        gain_columns = [i for role in layout.ROLES for field in GAIN_FIELDS
                        for i in range(obs_layout.size)[obs_layout.slice(role, field)]]
        where = np.searchsorted(columns, gain_columns)
        features[..., where] = np.log(features[..., where])
    return features


def stack_windows(features: np.ndarray, frames: int) -> np.ndarray:
    """Row t of the result is rows t-frames+1 .. t of ``features`` (T, n), oldest first, concatenated:
    (T, frames * n). Rows before the first are the first row (the episode's reset observation)."""
    features = np.asarray(features)
    if features.ndim != 2 or frames < 1:
        raise ValueError(f"expected (T, n) features and frames >= 1, got shape {features.shape}, frames {frames}")
    padded = np.concatenate([np.repeat(features[:1], frames - 1, axis=0), features])
    return np.concatenate([padded[lag:lag + len(features)] for lag in range(frames)], axis=1)


class Window:
    """The online form of :func:`stack_windows`: push one observation's features per step, read the
    stacked window. ``Window(frames, first)`` starts an episode at its reset observation."""

    def __init__(self, frames: int, first: np.ndarray) -> None:
        first = np.asarray(first, dtype=np.float32)
        self.rows: list[np.ndarray] = [first] * frames

    def push(self, features: np.ndarray) -> None:
        self.rows = self.rows[1:] + [np.asarray(features, dtype=np.float32)]

    def flat(self) -> np.ndarray:
        return np.concatenate(self.rows)


def check_frames(windows: Sequence[int]) -> list[int]:
    """The window lengths, each >= 1, without repeats (ValueError otherwise)."""
    windows = [int(w) for w in windows]
    if not windows or min(windows) < 1 or len(set(windows)) != len(windows):
        raise ValueError(f"windows must be distinct step counts >= 1, got {windows}")
    return windows


class StudentInput:
    """The input of an observation-only student (agents/distill.py): the features of
    :func:`observation_features` over the last ``frames`` steps, normalised by statistics of each feature
    (mean, var) fixed at training, tiled over the window. Saved with the student's ``.zip``."""

    def __init__(self, observation: str, frames: int, keep_gains: bool = False,
                 mean: np.ndarray | None = None, var: np.ndarray | None = None, clip: float = 10.0) -> None:
        self.observation, self.frames, self.keep_gains, self.clip = observation, int(frames), bool(keep_gains), clip
        self.n_features = len(observation_columns(observation, keep_gains))
        self.mean = None if mean is None else np.asarray(mean, dtype=np.float64)
        self.var = None if var is None else np.asarray(var, dtype=np.float64)

    @property
    def size(self) -> int:
        return self.frames * self.n_features

    @property
    def obs_size(self) -> int:
        return layout.observation_layout(self.observation).size

    def features(self, obs: np.ndarray) -> np.ndarray:
        return observation_features(obs, self.observation, self.keep_gains)

    def start(self, obs: np.ndarray) -> Window:
        return Window(self.frames, self.features(obs))

    def fit_normalisation(self, windows: np.ndarray) -> None:
        """Each feature's mean and variance over raw windows (rows, size), all frames pooled."""
        per_feature = np.asarray(windows, dtype=np.float64).reshape(-1, self.n_features)
        self.mean, self.var = per_feature.mean(axis=0), per_feature.var(axis=0)

    def normalise(self, windows: np.ndarray) -> np.ndarray:
        """Raw windows (..., size) as the student reads them; SB3 VecNormalize's expression, per feature."""
        if self.mean is None:
            raise RuntimeError("the student's input has no normalisation statistics yet (fit_normalisation)")
        mean, var = np.tile(self.mean, self.frames), np.tile(self.var, self.frames)
        return np.clip((windows - mean) / np.sqrt(var + 1e-8), -self.clip, self.clip).astype(np.float32)

    def to_json(self) -> dict:
        return {"observation": self.observation, "frames": self.frames, "keep_gains": self.keep_gains,
                "clip": self.clip, "mean": None if self.mean is None else self.mean.tolist(),
                "var": None if self.var is None else self.var.tolist()}

    @classmethod
    def from_json(cls, data: dict) -> StudentInput:
        return cls(data["observation"], data["frames"], data["keep_gains"], data["mean"], data["var"], data["clip"])


class StudentObservation(gym.Wrapper):
    """An env as a distilled student reads it, for fine-tuning the student with RL (agents/train.py,
    ``init_from``): each observation becomes the student's normalised window (:class:`StudentInput`),
    started at the reset's observation and pushed every step, as ``engine.agent_file.LearnedPolicy`` builds
    it when the student acts. The statistics stay the student's: they are part of the policy PPO starts
    from, so they are not re-estimated."""

    def __init__(self, env: gym.Env, student: StudentInput) -> None:
        super().__init__(env)
        if student.mean is None:
            raise ValueError("a student input without normalisation statistics cannot be read")
        if env.observation_space.shape != (student.obs_size,):
            raise ValueError(f"the student reads observation {student.observation!r} ({student.obs_size} values), "
                             f"the env gives {env.observation_space.shape}")
        self.student = student
        self.observation_space = gym.spaces.Box(-student.clip, student.clip, (student.size,), np.float32)
        self._window: Window | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._window = self.student.start(obs)
        return self.student.normalise(self._window.flat()), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._window.push(self.student.features(obs))
        return self.student.normalise(self._window.flat()), reward, terminated, truncated, info
