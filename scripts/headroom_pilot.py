"""How much a gain schedule can gain over constants on the v2 patient, on a few training episodes.

A cheap look before a reference search (issue 20): the family's training episodes of ``--subjects``
(S1-S7 x stages 5-7 x seeds 1000-1001, as benchmarks/spastic_search.py draws them) under named search
vectors of that module: best_fixed vectors (a constant per arm and axis group) and oracle vectors
(benchmarks.spastic_search.decode_oracle: gains per phase, slopes per state feature). Prints each
candidate's mean score and its mean metrics. The candidates are the ones docs/results/search_v2/README.md
cites for the self family (17 December, 23:40):

    python scripts/headroom_pilot.py --family self --subjects S2 S5
    python scripts/headroom_pilot.py --family active --subjects S2 S5
"""

from __future__ import annotations

import argparse
import json
import pickle
from collections import defaultdict
from pathlib import Path

import numpy as np

from benchmarks import spastic_search as search
from engine.rollout import metric_means, rollout_by_id


def self_oracle(m_move: float, m_hold: float, s_move: float, s_hold: float, slopes: list[float]) -> list[float]:
    """The self family's oracle vector: master then slave, move then hold, the same damping on each axis
    group, then the slave's damping slope per feature (spasm, reflex, end_range, slack), and no stage offset."""
    n = len(search.groups("self"))
    offsets = [0.0] * len(search.FAMILY_STAGES["self"]) * n
    return [*[m_move] * n, *[m_hold] * n, *[s_move] * n, *[s_hold] * n, *slopes, *offsets]


def candidates(family: str) -> dict[str, tuple[str, list[float]]]:
    n = search.dimension(family, "best_fixed")
    out = {"limp": ("best_fixed", [-1.0] * n), "nominal": ("best_fixed", [0.0] * n),
           "stiff": ("best_fixed", [1.0] * n), "half stiff": ("best_fixed", [0.5] * n)}
    if family == "self":   # best_fixed: the master's axis groups, then the slave's
        half = n // 2
        out |= {f"master -1, slave {s:+g}": ("best_fixed", [-1] * half + [s] * half) for s in (-0.5, 0.0, 0.5, 1.0)}
        out |= {"slave move -1, hold +1": ("oracle", self_oracle(-1, -1, -1, 1, [0, 0, 0, 0])),
                "slave move -1, hold 0": ("oracle", self_oracle(-1, -1, -1, 0, [0, 0, 0, 0])),
                "master hold 0, slave -1 / 0": ("oracle", self_oracle(-1, 0, -1, 0, [0, 0, 0, 0])),
                "slave -1, every slope +2": ("oracle", self_oracle(-1, -1, -1, -1, [2, 2, 2, 2])),
                "slave -0.5, slopes spasm reflex slack +2": ("oracle", self_oracle(-1, -1, -0.5, -0.5, [2, 2, 0, 2])),
                "slave -1, slack slope +2": ("oracle", self_oracle(-1, -1, -1, -1, [0, 0, 0, 2])),
                "slave -1, spasm slope +2": ("oracle", self_oracle(-1, -1, -1, -1, [2, 0, 0, 0]))}
    if family == "active":   # the searched best_fixed as an oracle, then one change at a time
        out |= active_variants()
    return out


# The active best_fixed of the plane-grouped search (18 December), as the variants below were measured on it.
ACTIVE_BEST_FIXED = Path(__file__).resolve().parents[1] / "docs/results/search_v2/active_best_fixed_plane.pkl"


def axis_vector_of_plane(family: str, plane: np.ndarray) -> np.ndarray:
    """A best_fixed vector of the plane grouping (per arm: horizontal, vertical x gains) as the family's
    axis-grouped one: the horizontal gains on x and y, the vertical on z (the same action)."""
    n_gains = len(search.FAMILY_GAINS[family])
    per_arm = np.asarray(plane, float).reshape(2, 2, n_gains)   # arm, (horizontal, vertical), gains
    return np.concatenate([np.concatenate([arm[0], arm[0], arm[1]]) for arm in per_arm])


def active_variants() -> dict[str, tuple[str, list[float]]]:
    """The active oracle's start (the best_fixed CMA-ES found, its checkpoint's best_x) and single
    changes of it: a slope (dB, dK) on one slave feature, or both arms' gains in one phase."""
    with open(ACTIVE_BEST_FIXED, "rb") as f:
        best = axis_vector_of_plane("active", pickle.load(f)["best_x"])
    start = search.oracle_start("active", best)
    features, phases = search.FAMILY_FEATURES["active"], search.FAMILY_PHASES["active"]
    n_groups = len(search.groups("active"))
    per_phase = 2 * n_groups                 # (U_B, U_K) per axis group
    per_arm = len(phases) * per_phase        # an arm's phase table; the slave's slopes follow both tables

    def sloped(feature: str, gains: tuple[float, float]) -> list[float]:
        x = start.copy()
        i = 2 * per_arm + 2 * features.index(feature)
        x[i:i + 2] = gains
        return x.tolist()

    def phased(phase: str, gains: tuple[float, float]) -> list[float]:
        x = start.copy()
        for arm in range(2):
            for group in range(n_groups):
                i = per_arm * arm + per_phase * phases.index(phase) + 2 * group
                x[i:i + 2] = gains
        return x.tolist()

    return {"best_fixed as the oracle's start": ("oracle", start.tolist()),
            "reflex slope (-1, -1)": ("oracle", sloped("reflex", (-1, -1))),
            "reflex slope (+1, -1)": ("oracle", sloped("reflex", (1, -1))),
            "end_range slope (0, -2)": ("oracle", sloped("end_range", (0, -2))),
            "spasm slope (+1, -1)": ("oracle", sloped("spasm", (1, -1))),
            "slack slope (0, +1)": ("oracle", sloped("slack", (0, 1))),
            "rest: both arms (+1, +1)": ("oracle", phased("rest", (1, 1))),
            "hold: both arms (+1, +1)": ("oracle", phased("hold", (1, 1))),
            "hold: both arms (-1, -1)": ("oracle", phased("hold", (-1, -1)))}


def evaluate(family: str, kind: str, x: list[float], episodes, patient: dict | None = None) -> tuple[
        float, dict[str, float]]:
    scores, metrics = [], defaultdict(float)
    kwargs = {"patient": patient} if patient else {}
    for ep in episodes:
        episode = rollout_by_id(ep.env_id, search.policy_of(family, kind, x), ep.seed, subject=ep.subject,
                                stage=ep.stage, **kwargs)
        scores.append(episode.score)
        for name, value in metric_means(episode.infos).items():
            metrics[name] += value / len(episodes)
    return float(np.mean(scores)), dict(metrics)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", required=True, choices=list(search.FAMILY_GAINS))
    parser.add_argument("--subjects", nargs="+", default=["S2", "S5"], help="training subjects (S1-S7)")
    parser.add_argument("--patient", type=json.loads, default=None,
                        help='the env\'s patient overrides as JSON, e.g. \'{"spastic": {"slack_error_mm": 50}}\' '
                             "(a physiology variant to try)")
    parser.add_argument("--only", nargs="+", default=None, help="the candidates to run (default all)")
    args = parser.parse_args()
    episodes = [ep for ep in search.training_episodes(args.family) if ep.subject in args.subjects]
    print(f"{args.family}: {len(episodes)} training episodes; patient overrides {args.patient}")
    for name, (kind, x) in candidates(args.family).items():
        if args.only and name not in args.only:
            continue
        score, metrics = evaluate(args.family, kind, x, episodes, args.patient)
        shown = ", ".join(f"{k} {v:.2f}" for k, v in metrics.items() if k != "tracking_mm" or v)
        print(f"{name:42s} {score:8.3f}   {shown}", flush=True)


if __name__ == "__main__":
    main()
