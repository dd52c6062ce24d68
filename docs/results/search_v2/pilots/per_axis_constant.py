"""Does a per-axis constant beat a family's committed best_fixed, on training as on held-out episodes?

check-best-fixed moves one component at a time; this scores the combination of the single moves that
helped, on the 42 training episodes (benchmarks/spastic_search.py) and on a benchmark run's held-out
best_fixed episodes, paired with best_fixed on each.

    PYTHONPATH=. python docs/results/search_v2/pilots/per_axis_constant.py self BENCHMARK_DIR \
        "master y U_B -0.25" "slave x U_B +0.25" "slave y U_B -0.25"
"""
import sys

import numpy as np
import pandas as pd

from benchmarks.best_fixed_check import probe_score
from benchmarks.spastic_search import training_episodes
from bilateral_env.layout import action_from_gains, gains_from_action
from controllers.references import SpasticReferencesConfig, make_spastic_reference
from engine.stats import bootstrap_ci
from engine.workers import Workers

ROLES, AXES, GAINS = ("master", "slave"), ("x", "y", "z"), {"U_B": 0, "U_K": 1}


def moved(base: np.ndarray, moves: list[str]) -> np.ndarray:
    """best_fixed's action with each 'role axis gain delta' move applied, clipped to [-1, 1]."""
    gains = [g.copy() for g in gains_from_action(base)]
    for move in moves:
        role, axis, gain, delta = move.split()
        g = gains[GAINS[gain]]
        g[ROLES.index(role), AXES.index(axis)] = np.clip(g[ROLES.index(role), AXES.index(axis)] + float(delta), -1, 1)
    return action_from_gains(*gains).astype(np.float32)


def paired(pool: Workers, base: np.ndarray, probe: np.ndarray, episodes: list[tuple]) -> np.ndarray:
    jobs = [((tuple(map(float, a)), *ep, None),) for a in (base, probe) for ep in episodes]
    raws = np.array(pool.map(probe_score, jobs)).reshape(2, len(episodes))
    return raws[1] - raws[0]


def main() -> None:
    family, benchmark, moves = sys.argv[1], sys.argv[2], sys.argv[3:]
    base = make_spastic_reference("best_fixed", family, SpasticReferencesConfig.load(None)).action
    probe = moved(base, moves)
    print(f"{family}: best_fixed {np.round(base, 4).tolist()}\n  moved {moves}: {np.round(probe, 4).tolist()}")
    frame = pd.read_csv(f"{benchmark}/episodes.csv")
    held = frame[(frame.family == family) & (frame.policy == "best_fixed")]
    splits = {"training": [(e.env_id, e.subject, e.stage, e.seed) for e in training_episodes(family)],
              "held-out": [(r.env_id, r.subject, int(r.stage), int(r.seed)) for r in held.itertuples()]}
    with Workers(2) as pool:
        for split, episodes in splits.items():
            diff = paired(pool, base, probe, episodes)
            print(f"  {split} ({len(diff)} episodes): {diff.mean():+.5f} raw [{bootstrap_ci(diff)[0]:+.5f}, "
                  f"{bootstrap_ci(diff)[1]:+.5f}], better in {(diff > 0).sum()}, median {np.median(diff):+.5f}")


if __name__ == "__main__":
    main()
