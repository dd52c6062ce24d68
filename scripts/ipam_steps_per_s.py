"""Steps/s of an iPAM env id on this thread's CPU time and on the wall clock, for a side-by-side run
against another checkout (issue 23: >= 20 x the v0 iPAM env's): Table IV case 1's fixed action, 80
steps from reset (or up to the episode's end), median of 3 episodes after one warm-up episode.

    PYTHONPATH=. python scripts/ipam_steps_per_s.py IpamHandToMouth-v1   # from each checkout's root

Prints one JSON line: the id, cpu_steps_per_s, wall_steps_per_s, steps per episode.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

import gymnasium as gym

import bilateral_env  # noqa: F401
from bilateral_env.ipam.env import table_iv_action

STEPS, EPISODES = 80, 3


def episode_rates(env, action) -> tuple[float, float, int]:
    env.reset(seed=0)
    n, cpu, wall = 0, time.thread_time(), time.perf_counter()
    for _ in range(STEPS):
        _, _, terminated, truncated, _ = env.step(action)
        n += 1
        if terminated or truncated:
            break
    return n / (time.thread_time() - cpu), n / (time.perf_counter() - wall), n


def main(env_id: str) -> None:
    env = gym.make(env_id)
    action = table_iv_action(env.unwrapped.cfg, 1)
    episode_rates(env, action)   # warm-up: the first calls load the compiled kernels
    runs = [episode_rates(env, action) for _ in range(EPISODES)]
    print(json.dumps({"id": env_id, "cpu_steps_per_s": statistics.median(r[0] for r in runs),
                      "wall_steps_per_s": statistics.median(r[1] for r in runs), "steps": runs[0][2]}))


if __name__ == "__main__":
    main(sys.argv[1])
