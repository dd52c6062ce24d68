"""Fixed normalised scores, as D4RL publishes them: reference raw scores per family, recorded once.

``bilateral-bench benchmark`` normalises each run by that run's own limp / stiff / oracle means; a
number from one paper can then not be set beside another's. This module keeps one record of the
reference raw scores per family (``reference_scores.json`` beside it: the worse of limp's and stiff's
mean raw score, 0, and the oracle's, 1, over the benchmark design's episodes), with the env ids and
design they were measured on, and scores against it:

    from benchmarks.normalisation import get_normalized_score, score_policy
    get_normalized_score("active", raw)               # one raw score (or an array of them)
    score_policy(my_policy, "active")                 # the design's episodes: (mean, (lo, hi), raws)

A family whose env ids differ from the record's is refused: the scale belongs to those envs (the
benchmark's move to new ids must rerun ``bilateral-bench benchmark --refresh-reference-scores``,
which rewrites the record from its own run). The committed record is the snapshot of
docs/results/benchmark (``python -m benchmarks.normalisation docs/results/benchmark``).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bilateral_env import FAMILIES
from bilateral_env.config import UserError

REFERENCE_FILE = Path(__file__).with_name("reference_scores.json")
REFERENCE_POLICIES = ("limp", "stiff", "oracle")
RECORD_VERSION = 1


def record_from_frame(frame, design: Any) -> dict[str, Any]:
    """The reference record of a benchmark run's episodes (episodes.csv's frame): per family, the mean
    raw scores of limp, stiff and oracle, the env ids, the design. Families missing a reference, or
    whose oracle is not above the worse extreme, are left out (as the run's report has no scale)."""
    families = {}
    for family, rows in frame.groupby("family", sort=False):
        means = rows.groupby("policy")["raw"].mean().to_dict()
        if any(p not in means for p in REFERENCE_POLICIES):
            continue
        worst_policy = min(("limp", "stiff"), key=lambda name: means[name])
        if not means["oracle"] > means[worst_policy]:
            continue
        families[family] = {"env_ids": sorted(rows["env_id"].unique().tolist()), "worst_policy": worst_policy,
                            "worst_raw": float(means[worst_policy]), "oracle_raw": float(means["oracle"]),
                            "episodes": int((rows["policy"] == "oracle").sum())}
    return {"record_version": RECORD_VERSION, "design": {"subjects": list(design.subjects),
                                                         "stages": list(design.stages), "seeds": list(design.seeds)},
            "families": families}


def load_references(path: str | Path = REFERENCE_FILE) -> dict[str, Any]:
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: no reference score record ({exc})") from None
    if record.get("record_version") != RECORD_VERSION:
        raise UserError(f"{path}: reference record version {record.get('record_version')!r}, this code reads "
                        f"{RECORD_VERSION}")
    return record


def recorded_reference_scores(family: str, references: Mapping[str, Any] | None = None) -> Mapping[str, Any]:
    """The record's entry for ``family``; UserError where there is none or its env ids are not the
    family's now (bilateral_env.FAMILIES)."""
    references = load_references() if references is None else references
    entry = references["families"].get(family)
    if entry is None:
        raise UserError(f"no reference scores for family {family!r}; recorded: {sorted(references['families'])}")
    if sorted(entry["env_ids"]) != sorted(FAMILIES.get(family, ())):
        raise UserError(f"the reference scores of {family!r} were recorded on {entry['env_ids']}, the family is now "
                        f"{list(FAMILIES.get(family, ()))}: rerun bilateral-bench benchmark "
                        "--refresh-reference-scores")
    return entry


def get_normalized_score(family: str, raw, references: Mapping[str, Any] | None = None):
    """D4RL's ``(raw - worst) / (oracle - worst)`` on the recorded reference raw scores of ``family``."""
    entry = recorded_reference_scores(family, references)
    return (np.asarray(raw, dtype=float) - entry["worst_raw"]) / (entry["oracle_raw"] - entry["worst_raw"])


def normalised_or_why(family: str, env_ids, raw, references: Mapping[str, Any] | None = None):
    """(the normalised scores of ``raw``, "") where every id of ``env_ids`` (the envs ``raw`` came from)
    is one the family's scale was recorded on, else (None, why not): the v2 ids' raw scores are never
    put on the v1 record's scale."""
    try:
        recorded = recorded_reference_scores(family, references)["env_ids"]
    except UserError as exc:
        return None, f"no normalised score ({exc})"
    ran = sorted(set(env_ids))
    if not set(ran) <= set(recorded):
        return None, f"no normalised score: the fixed scale is of {recorded}, this run is of {ran}"
    return get_normalized_score(family, raw, references), ""


def score_policy(policy, family: str, design: Any = None, references: Mapping[str, Any] | None = None,
                 ) -> tuple[float, tuple[float, float], list[float]]:
    """A policy object (``predict(obs, deterministic=True)``) on the benchmark design's episodes of
    ``family`` (benchmark.family_episodes; default the full design): its mean normalised score, the
    95 % bootstrap CI of the mean (engine.stats.bootstrap_ci) and the episodes' raw scores."""
    from benchmarks.benchmark import FULL, family_episodes
    from engine.rollout import rollout_by_id
    from engine.stats import bootstrap_ci

    entry = recorded_reference_scores(family, references)   # refused before any episode runs
    raws = [float(rollout_by_id(e.env_id, policy, e.seed, max_steps=e.max_steps, subject=e.subject,
                                stage=e.stage).score)
            for e in family_episodes("object", family, design or FULL)]
    normalised = get_normalized_score(family, raws, {"families": {family: entry}})
    return float(np.mean(normalised)), bootstrap_ci(normalised), raws


def write_record(record: Mapping[str, Any], path: str | Path) -> None:
    from engine.atomic import atomic_write_bytes

    atomic_write_bytes(Path(path), (json.dumps(record, indent=2) + "\n").encode())


def main(argv: Sequence[str] | None = None) -> int:
    """Write the record of a benchmark results folder (its episodes.csv) to --out (default the package's)."""
    import pandas as pd

    from benchmarks.benchmark import FULL

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("results", type=Path, help="a full benchmark run's folder (episodes.csv)")
    parser.add_argument("--out", type=Path, default=REFERENCE_FILE, help=f"default {REFERENCE_FILE}")
    args = parser.parse_args(argv)
    write_record(record_from_frame(pd.read_csv(args.results / "episodes.csv"), FULL), args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
