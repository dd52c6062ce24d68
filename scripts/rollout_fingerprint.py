"""Digest of full fuzzy-baseline rollouts of every registered env id, to hold a refactor to bit-identity.

For each id and seed the digest covers every observation (float32 bytes), every reward (float64
bytes) and every info value (arrays as float64 bytes, other values by repr), in step order. Run it
on two commits and compare the JSON it prints:

    python scripts/rollout_fingerprint.py --seeds 0 1 2 > before.json   # at the old commit
    python scripts/rollout_fingerprint.py --seeds 0 1 2 > after.json    # at the new one
    diff before.json after.json
"""

from __future__ import annotations

import argparse
import hashlib
import json

import gymnasium as gym
import numpy as np

import bilateral_env
from controllers.baselines import FuzzyGainScheduler


def _feed(h: hashlib._Hash, value) -> None:
    if isinstance(value, np.ndarray):
        h.update(np.ascontiguousarray(value, dtype=np.float64).tobytes())
    elif isinstance(value, dict):
        for key in sorted(value):
            h.update(key.encode())
            _feed(h, value[key])
    else:
        h.update(repr(value).encode())


def fingerprint(env_id: str, seed: int) -> dict:
    env = gym.make(env_id)
    policy = FuzzyGainScheduler()
    obs, info = env.reset(seed=seed)
    h_obs, h_rew, h_info = hashlib.sha256(obs.tobytes()), hashlib.sha256(), hashlib.sha256()
    _feed(h_info, info)
    steps, total = 0, 0.0
    while True:
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        h_obs.update(np.asarray(obs, np.float32).tobytes())
        h_rew.update(np.float64(reward).tobytes())
        _feed(h_info, info)
        steps, total = steps + 1, total + reward
        if terminated or truncated:
            break
    env.close()
    return {"steps": steps, "score": repr(total), "obs": h_obs.hexdigest()[:16], "reward": h_rew.hexdigest()[:16],
            "info": h_info.hexdigest()[:16]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--ids", nargs="+", default=list(bilateral_env.ENV_IDS))
    args = parser.parse_args()
    out = {f"{env_id}/{seed}": fingerprint(env_id, seed) for env_id in args.ids for seed in args.seeds}
    print(json.dumps(out, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
