"""The residual scheduler's training env: the agent learns a bounded correction to the fuzzy baseline."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from controllers.baselines import FuzzyGainScheduler
from engine.agent_file import residual_action


class ResidualFuzzyEnv(gym.Wrapper):
    """Training env of the residual scheduler: the agent's action in [-1, 1] is a correction added to
    the fuzzy baseline's output for the current observation (the same rule as LearnedPolicy)."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        self.scale = float(scale)
        self.fuzzy = FuzzyGainScheduler()
        self._last_obs: np.ndarray | None = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._last_obs = obs
        return obs, info

    def step(self, action):
        fuzzy_action, _ = self.fuzzy.predict(self._last_obs)
        obs, reward, terminated, truncated, info = self.env.step(residual_action(fuzzy_action, action, self.scale))
        self._last_obs = obs
        return obs, reward, terminated, truncated, info
