"""One episode's score terms and handle forces under a constant action, per Brunnstrom stage (issue 20).

Reads where a family's cost sits before a physiology or score decision: each ``reward_*`` term of the
env's info summed over the episode, the two handles' force magnitudes (mean, 95th percentile, peak) and
the handles' peak speeds.

    python scripts/episode_terms.py BilateralSelfMimic-v2 --master -1 --slave 0
    python scripts/episode_terms.py BilateralSelfMimic-v2 --master 0 --slave 0 --subject S2 --seed 1000

The constant action: U_B of each arm on all three axes (``--master``, ``--slave``), U_K = ``--stiffness``
on both (no effect in the self protocols).
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import bilateral_env  # noqa: F401  (registers the ids)
from bilateral_env.layout import action_from_gains

TERMS = ("reward_intention", "reward_tracking", "reward_master_slave", "reward_force", "reward_jerk", "reward_stop")


def episode_terms(env_id: str, subject: str, stage: int, seed: int, action: np.ndarray) -> dict:
    env = gym.make(env_id, subject=subject, stage=stage)
    env.reset(seed=seed)
    sums, forces, speeds = dict.fromkeys(TERMS, 0.0), [], []
    while True:
        _, _, terminated, truncated, info = env.step(action)
        for term in TERMS:
            sums[term] += float(info[term])
        forces.append(np.linalg.norm(np.asarray(info["force"]).reshape(2, -1), axis=1))
        speeds.append(np.linalg.norm(np.asarray(info["velocity"]).reshape(2, -1), axis=1))
        if terminated or truncated:
            break
    forces, speeds = np.array(forces), np.array(speeds)
    return {"terms": sums, "force_mean": forces.mean(0), "force_p95": np.percentile(forces, 95, axis=0),
            "force_max": forces.max(0), "speed_max": speeds.max(0), "steps": len(forces),
            "stop": info.get("safety_stop")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("env_id")
    parser.add_argument("--master", type=float, default=-1.0, help="the master's U_B (normalised, -1..1)")
    parser.add_argument("--slave", type=float, default=0.0, help="the slave's U_B (normalised, -1..1)")
    parser.add_argument("--stiffness", type=float, default=0.0, help="U_K of both arms")
    parser.add_argument("--subject", default="S2")
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--stages", type=int, nargs="+", default=[5, 6, 7])
    args = parser.parse_args()
    b = np.array([[args.master] * 3, [args.slave] * 3])
    action = action_from_gains(b, np.full((2, 3), args.stiffness)).astype(np.float32)
    for stage in args.stages:
        r = episode_terms(args.env_id, args.subject, stage, args.seed, action)
        terms = ", ".join(f"{k[7:]} {v:+.3f}" for k, v in r["terms"].items() if v)
        print(f"stage {stage} ({r['steps']} steps, stop {r['stop']}): {terms}; |F| master / slave: mean "
              f"{r['force_mean'].round(1)}, p95 {r['force_p95'].round(1)}, max {r['force_max'].round(1)} N; "
              f"peak speed {r['speed_max'].round(3)} m/s")


if __name__ == "__main__":
    main()
