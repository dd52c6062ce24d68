"""Each training episode's peak handle speed (the faster arm's, m/s) under a v2 reference, against the
watchdog's 0.25 m/s handle-speed limit: how close the search's training episodes come to the stop the
held-out design meets (S9, stage 7, SelfMimic, seed 2472764687, under limp and the plane oracle).

    .venv/bin/python docs/results/search_v2/pilots/handle_speed_peaks.py self [limp]
"""
import sys

import gymnasium as gym
import numpy as np

import bilateral_env  # noqa: F401  (registers the env ids)
from benchmarks import spastic_search as ss
from controllers.references import SpasticReferencesConfig, make_spastic_reference

family, name = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "limp")
policy = make_spastic_reference(name, family, SpasticReferencesConfig.load())
peaks = []
for ep in ss.training_episodes(family):
    env = gym.make(ep.env_id, subject=ep.subject, stage=ep.stage)
    obs, info = env.reset(seed=ep.seed)
    peak, at, stop, done = 0.0, 0, None, False
    t = 0
    while not done:
        if hasattr(policy, "observe"):
            policy.observe(info)
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        speed = float(np.linalg.norm(info["velocity"], axis=1).max())
        peak, at = (speed, t) if speed > peak else (peak, at)
        done, stop, t = terminated or truncated, info["safety_stop"], t + 1
    env.close()
    peaks.append(peak)
    print(ep.env_id, ep.subject, ep.stage, ep.seed, f"peak {peak:.3f} m/s at step {at}", f"stop {stop}", flush=True)
print(f"{name} on {len(peaks)} training episodes: peak {min(peaks):.3f}-{max(peaks):.3f} m/s, median {np.median(peaks):.3f}")
