"""Compile the env's numba kernels once (numba caches them on disk beside each model module), so that no
later run pays the compilation (about 20 s and a 417 MB peak once; a warm start, import to three
steps, takes about 1 s)."""

import gymnasium as gym
import numpy as np

import bilateral_env  # noqa: F401

for env_id in ("BilateralPassive-v0", "BilateralActive-v0", "BilateralSelfCooperative-v0"):
    for servo_rate in (500.0, 125.0):
        env = gym.make(env_id, servo_rate=servo_rate)
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.zeros(env.action_space.shape, np.float32))
        env.close()
env = gym.make("IpamHandToMouth-v1")   # the iPAM loop's compiled period (bilateral_env/ipam/loop.py)
env.reset(seed=0)
env.step(np.zeros(env.action_space.shape, np.float32))
env.close()
print("bilateral_env kernels compiled and cached")
