"""The first steps of the held-out episode where self's plane oracle and limp stop (S9, stage 7,
BilateralSelfMimic-v2, seed 2472764687): each arm's handle velocity and the slave's U_B per axis under the
provisional plane references (provisional_passive13_self7/), and under the nominal action, until the
first hold or a stop.

    .venv/bin/python docs/results/search_v2/pilots/s9_start_stop.py
"""
from pathlib import Path

import gymnasium as gym
import numpy as np

import bilateral_env  # noqa: F401  (registers the env ids)
from bilateral_env.layout import gains_from_action
from controllers.references import SpasticReferencesConfig, make_spastic_reference

FILE = Path(__file__).parents[1] / "provisional_passive13_self7" / "references_v2_provisional.yaml"
config = SpasticReferencesConfig.load(FILE)
for name in ("oracle", "best_fixed", "limp", "nominal"):
    policy = make_spastic_reference(name, "self", config)
    env = gym.make("BilateralSelfMimic-v2", subject="S9", stage=7)
    obs, info = env.reset(seed=2472764687)
    for step in range(12):
        if hasattr(policy, "observe"):
            policy.observe(info)
        action = policy.predict(obs)[0]
        obs, _, terminated, truncated, info = env.step(action)
        speed = np.linalg.norm(info["velocity"], axis=1)
        print(f"{name:10s} step {step:2d} phase {info['phase'].tolist()} slave U_B (x, y, z) "
              f"{np.round(gains_from_action(action)[0][1], 2).tolist()} handle speed (master, slave) "
              f"{np.round(speed, 3).tolist()} m/s stop {info['safety_stop']}")
        if terminated or truncated or info["phase"][0] == 2:
            break
    env.close()
