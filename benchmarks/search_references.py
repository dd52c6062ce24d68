"""``bilateral-bench search-references``: find the best fixed gains and the oracle's table per family.

On the training patients (subjects of S1-S7, every Brunnstrom stage, seeds apart from the benchmark's),
each candidate is scored by its mean episode score (the env's reward summed, bilateral_env/score.py):

- best fixed gains: every (U_B, U_K) of the grid {-1, -0.5, 0, 0.5, 1}^2, the same on every arm and axis
  (U_K alone in the self protocols, where K has no effect: it is held at 0);
- the oracle's table (controllers.references.PhaseOracle): starting from the best fixed gains in every
  state, ``--sweeps`` sweeps of coordinate descent: for each state the family's patient can be in
  (resting, moving, holding, in a spasm) the grid value that scores best with the other states held. The table
  therefore contains the best fixed gains as a candidate: on the training patients the oracle scores at
  least as well.

The result, with the search's design and the training scores, goes to configs/references.yaml
(written atomically), which the benchmark reads; commit it with the code that found it. The candidates'
episodes run on the engine's workers (engine/workers.py): ``--workers`` processes, or Ray with ``--ray``.
"""

from __future__ import annotations

import argparse
import itertools
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from bilateral_env import BRUNNSTROM_STAGES, FAMILIES, FAMILY_HAS_STIFFNESS
from bilateral_env.config import CONFIG_DIR
from bilateral_env.intention import PHASES, REST
from controllers.baselines import ConstantGains
from controllers.references import SPASM, Gains, PhaseOracle
from engine.atomic import atomic_write_bytes, check_output_file
from engine.scaleout import add_ray_argument
from engine.workers import Workers

GRID = (-1.0, -0.5, 0.0, 0.5, 1.0)
TRAINING_SUBJECTS = ("S2", "S6")   # of S1-S7 (the benchmark holds out S8-S10)
TRAINING_STAGES = BRUNNSTROM_STAGES
TRAINING_SEEDS = (100,)            # apart from the benchmark's 0-9
# The states each family's patient can be in (intention.PHASES, and spasms of the affected arm).
FAMILY_STATES = {"passive": (PHASES[REST], SPASM), "active": (*PHASES, SPASM), "self": ("move", "hold", SPASM)}


@dataclass(frozen=True)
class TrainingEpisode:
    env_id: str
    subject: str
    stage: int
    seed: int


def design_episodes(ids: Sequence[str], subjects: Sequence[str], stages: Sequence[int],
                    seeds: Sequence[int]) -> list[TrainingEpisode]:
    """Every subject x stage x seed, the env ids alternating."""
    combos = itertools.product(subjects, stages, seeds)
    return [TrainingEpisode(ids[i % len(ids)], subject, stage, seed) for i, (subject, stage, seed) in enumerate(combos)]


def training_episodes(family: str) -> list[TrainingEpisode]:
    """Every training subject x stage x seed, the family's env ids alternating."""
    return design_episodes(FAMILIES[family], TRAINING_SUBJECTS, TRAINING_STAGES, TRAINING_SEEDS)


def episode_score(policy: object, ep: TrainingEpisode) -> float:
    """One training episode's score under a policy (a worker's job)."""
    from engine.rollout import rollout_by_id

    return rollout_by_id(ep.env_id, policy, ep.seed, subject=ep.subject, stage=ep.stage).score


def mean_score(pool: Workers, policy: object, episodes: Sequence[TrainingEpisode]) -> float:
    return float(np.mean(pool.map(episode_score, [(policy, ep) for ep in episodes])))


def grid_gains(family: str) -> list[Gains]:
    stiffness = GRID if FAMILY_HAS_STIFFNESS[family] else (0.0,)
    return [Gains(b, k) for b in GRID for k in stiffness]


def best_of(candidates: Sequence[Gains], score: Callable[[Gains], float]) -> tuple[Gains, float]:
    scored = [(score(g), i) for i, g in enumerate(candidates)]
    best, i = max(scored)
    return candidates[i], best


def search_family(pool: Workers, family: str, log: Callable[[str], None], sweeps: int) -> dict:
    episodes = training_episodes(family)
    candidates = grid_gains(family)
    best_fixed, fixed_score = best_of(candidates, lambda g: mean_score(pool, ConstantGains(g.damping, g.stiffness),
                                                                       episodes))
    log(f"{family}: best fixed {best_fixed} scores {fixed_score:.4f}")
    table = dict.fromkeys(FAMILY_STATES[family], best_fixed)
    oracle_score = fixed_score
    for sweep in range(sweeps):
        for state in FAMILY_STATES[family]:
            def with_state(g: Gains, state: str = state) -> float:
                return mean_score(pool, PhaseOracle({**table, state: g}), episodes)
            table[state], oracle_score = best_of(candidates, with_state)
            log(f"{family}: sweep {sweep + 1}, oracle {state} -> {table[state]} scores {oracle_score:.4f}")
    return {"best_fixed": {"damping": best_fixed.damping, "stiffness": best_fixed.stiffness},
            "oracle": {s: {"damping": g.damping, "stiffness": g.stiffness} for s, g in table.items()},
            "training_scores": {"best_fixed": round(fixed_score, 6), "oracle": round(oracle_score, 6)}}


def _commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False)
    return out.stdout.strip() or "unknown"


def search(families: Sequence[str], out: Path, workers: int = 2, sweeps: int = 1,
           log: Callable[[str], None] = print, ray: str | None = None) -> dict:
    start = time.perf_counter()
    with Workers(workers, ray) as pool:
        results = {family: search_family(pool, family, log, sweeps) for family in families}
    previous = yaml.safe_load(out.read_text()) if out.is_file() else None
    sweep_counts = dict.fromkeys(families, sweeps)
    if previous and set(families) != set(FAMILIES):   # a partial search keeps the other families' results
        for family in set(previous["families"]) - set(families):
            results[family] = previous["families"][family]
            results[family]["training_scores"] = previous["search"]["training_scores"][family]
            sweep_counts[family] = previous["search"].get("sweeps", {}).get(family, 1)
    results = {family: results[family] for family in FAMILIES if family in results}
    document = {
        "search": {"command": "bilateral-bench search-references", "commit": _commit(), "grid": list(GRID),
                   "subjects": list(TRAINING_SUBJECTS), "stages": list(TRAINING_STAGES),
                   "seeds": list(TRAINING_SEEDS), "sweeps": {f: sweep_counts[f] for f in results},
                   "wall_s": round(time.perf_counter() - start, 1),
                   "training_scores": {f: r.pop("training_scores") for f, r in results.items()}},
        "families": results,
    }
    header = ("# The benchmark's searched references (controllers/references.py), written by\n"
              "# `bilateral-bench search-references` (benchmarks/search_references.py: the grid, the training\n"
              "# patients and the coordinate descent are described there). Do not edit by hand: rerun it.\n")
    atomic_write_bytes(out, (header + yaml.safe_dump(document, sort_keys=False)).encode())
    return document


RESULTS_DIR = Path("results") / "references"   # where a search writes unless --out names another file


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--families", nargs="+", default=list(FAMILIES), choices=list(FAMILIES),
                        help=f"the episode families to search (default all: {' '.join(FAMILIES)}); a partial search "
                             "keeps the other families of the --out file")
    parser.add_argument("--out", type=Path, default=None,
                        help="the YAML written (default results/references/references.yaml, with --patient v2 "
                             "references_v2.yaml); the benchmark reads the package's "
                             f"{CONFIG_DIR / 'references.yaml'} (v2: references_v2.yaml): name it to replace the "
                             "committed references")
    parser.add_argument("--workers", type=int, default=2, help="worker processes scoring candidates (default 2)")
    parser.add_argument("--sweeps", type=int, default=1, help="coordinate-descent sweeps over the oracle's states")
    parser.add_argument("--patient", choices=("v1", "v2"), default="v1",
                        help="v1: the adaptive patient's grid and coordinate descent; v2: the spastic patient's "
                             "CMA-ES search (benchmarks/spastic_search.py)")
    add_ray_argument(parser)
    parser.add_argument("--checkpoints", type=Path, default=Path("results/search_v2"),
                        help="v2: folder of the per-generation CMA checkpoints (a rerun resumes from them)")
    parser.add_argument("--popsize", type=int, nargs=2, default=[8, 12], metavar=("FIXED", "ORACLE"),
                        help="v2: CMA-ES population of the best_fixed and the oracle search")
    parser.add_argument("--generations", type=int, nargs=2, default=[20, 30], metavar=("FIXED", "ORACLE"),
                        help="v2: CMA-ES generations of the best_fixed and the oracle search")
    parser.add_argument("--warm-start", choices=("plane",), default=None,
                        help="v2: start each search from the best point of the same family's and kind's search of "
                             "that grouping (CHECKPOINTS/FAMILY_KIND_plane.pkl), widened per axis, at the step size "
                             "it had reached or the cold 0.3, the larger; the oracle then need not wait for "
                             "best_fixed")
    parser.add_argument("--kinds", nargs="+", choices=("best_fixed", "oracle"), default=["best_fixed", "oracle"],
                        help="v2, with --warm-start: the searches this run makes (two processes may share a "
                             "family); the references file is written by a run naming both")


def output_path(args: argparse.Namespace) -> Path:
    """--out, or by default the results folder's file of the patient (never the package's own)."""
    return args.out or RESULTS_DIR / ("references_v2.yaml" if args.patient == "v2" else "references.yaml")


def main(args: argparse.Namespace) -> int:
    out = output_path(args)
    check_output_file(out, "--out")
    if args.patient == "v2":
        from benchmarks import spastic_search

        budgets = {kind: spastic_search.Budget(popsize=p, generations=g)
                   for kind, p, g in zip(spastic_search.KINDS, args.popsize, args.generations)}
        document = spastic_search.search(args.families, out, args.checkpoints, budgets, args.workers, ray=args.ray,
                                         kinds=args.kinds, warm=args.warm_start)
        print(f"wrote {out}" if document else f"searched {' and '.join(args.kinds)}; {out} is written by a run "
              "naming both kinds once both have ended")
        return 0
    search(args.families, out, args.workers, args.sweeps, ray=args.ray)
    print(f"wrote {out}")
    return 0
