"""The shipped v2 students (models/distill_spastic_active_seed*) and the committed v2 baselines score what
their committed records say.

docs/results/benchmark_v2_active/episodes.csv holds each student's held-out episodes; one of them, run
again from the shipped model.zip through load_policy (its window and normalisation), must give the same
raw score within 1e-4 relative (torch's float32 inference may differ across CPUs in the last bits; the
three students' scores of these episodes differ from each other by 1e-3 relative or more)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from engine.policies import load_policy
from engine.rollout import rollout_by_id

ROOT = Path(__file__).resolve().parents[1]
SNAPSHOT = ROOT / "docs" / "results" / "benchmark_v2_active" / "episodes.csv"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_shipped_student_reproduces_its_snapshot_episode(seed):
    name = f"distill_spastic_active_seed{seed}"
    rows = pd.read_csv(SNAPSHOT)
    row = rows[(rows["policy"] == name) & (rows["stage"] == 6)].iloc[seed]
    policy = load_policy(str(ROOT / "models" / name / "model.zip"))
    run = rollout_by_id(row["env_id"], policy, int(row["seed"]), subject=row["subject"], stage=int(row["stage"]))
    assert run.score == pytest.approx(row["raw"], rel=1e-4) and run.steps == row["steps"]
    assert bool(row["stopped"]) is False


BASELINES = ROOT / "docs" / "results" / "baselines_v2"


@pytest.mark.parametrize("run", ["passive_ppo", "passive_residual", "self_ppo", "self_residual"])
def test_a_committed_baseline_reproduces_its_training_evaluation(run):
    """The committed plain RL baselines (docs/results/baselines_v2) score, through load_policy (the
    VecNormalize pickle beside the zip, the residual on fuzzy saved in it), the first held-out episode that
    their training's evaluation.json recorded; the four runs' scores there differ by 0.09 or more."""
    import json

    folder = BASELINES / f"baseline_spastic_{run}_seed0"
    heldout = json.loads((folder / "evaluation.json").read_text())["heldout"]
    episode, recorded = heldout["episodes"][0], heldout["learned"]["scores"][0]
    policy = load_policy(str(folder / "model.zip"))
    result = rollout_by_id(episode["env_id"], policy, episode["seed"], subject=episode["subject"],
                           stage=episode["stage"])
    assert result.score == pytest.approx(recorded, rel=1e-4)
