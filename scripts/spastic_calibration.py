"""Calibration check of the spastic patient (v2): constant gains on a small design, per stage.

    python scripts/spastic_calibration.py --family passive [--subjects S8] [--seeds 0 1] [--workers 2]

For each constant (U_B, U_K) of CONSTANTS (the same on both arms and every axis unless a pair of arm
values is given), the mean raw score over the family's two v2 ids x stages 5-7 x subjects x seeds, its
stops and its mean per stage, and the fraction of the scale between the worse of limp and stiff (0) and
the best constant (1). It is what issue 20's "every constant loses" is checked against before the
CMA-ES search (benchmarks/spastic_search.py) measures the real references.
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor

import numpy as np

CONSTANTS = {"limp": (-1, -1), "nominal": (0, 0), "stiff": (1, 1), "B+0.5 K+0.5": (0.5, 0.5),
             "B+0 K+1": (0, 1), "B+1 K+0.5": (1, 0.5), "B-0.5 K0": (-0.5, 0),
             "master limp, slave B+1": ((-1, 1), (0, 0)), "master limp, slave nominal": ((-1, 0), (0, 0))}


def run(job):
    import gymnasium as gym

    import bilateral_env  # noqa: F401
    from bilateral_env.layout import action_from_gains
    from engine.rollout import rollout

    env_id, stage, subject, seed, name = job
    u_b, u_k = (np.broadcast_to(np.asarray(v, float).reshape(-1, 1), (2, 3)) for v in CONSTANTS[name])

    class Constant:
        action = action_from_gains(u_b, u_k).astype(np.float32)

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return self.action, state

    episode = rollout(gym.make(env_id, stage=stage, subject=subject), Constant(), seed)
    return name, stage, episode.score, episode.safety_stop


def main() -> None:
    from bilateral_env import SPASTIC_FAMILIES

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", choices=list(SPASTIC_FAMILIES), required=True)
    parser.add_argument("--subjects", nargs="+", default=["S8"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--constants", nargs="+", default=list(CONSTANTS), choices=list(CONSTANTS))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = [(env_id, stage, subject, seed, name) for name in args.constants for env_id in SPASTIC_FAMILIES[args.family]
            for stage, subject, seed in itertools.product((5, 6, 7), args.subjects, args.seeds)]
    results: dict[str, list] = {}
    with ProcessPoolExecutor(args.workers) as pool:
        for name, stage, score, stop in pool.map(run, jobs):
            results.setdefault(name, []).append((stage, score, stop))
    means = {n: float(np.mean([r[1] for r in v])) for n, v in results.items()}
    worst = min(means.get("limp", np.inf), means.get("stiff", np.inf))
    best = max(means.values())
    for name, rows in sorted(results.items(), key=lambda item: -means[item[0]]):
        per_stage = {s: round(float(np.mean([r[1] for r in rows if r[0] == s])), 3) for s in (5, 6, 7)}
        stops = sorted({r[2].split(" (")[0] for r in rows if r[2]})
        print(f"{name:28s} raw {means[name]:8.3f}  scale {(means[name] - worst) / (best - worst):6.3f}  "
              f"stops {sum(r[2] is not None for r in rows)}/{len(rows)} {stops}  per stage {per_stage}")


if __name__ == "__main__":
    main()
