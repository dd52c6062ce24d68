"""Issue 23: a fixed normalisation (D4RL's get_normalized_score) on recorded reference raw scores, and
the README's leaderboard generated from the snapshot."""

import copy
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks import cli, leaderboard, normalisation
from benchmarks.benchmark import FULL, BenchmarkDesign
from bilateral_env.config import UserError
from controllers.baselines import FuzzyGainScheduler

SNAPSHOT = Path(__file__).resolve().parent.parent / "docs" / "results" / "benchmark"


@pytest.fixture(scope="module")
def snapshot():
    return json.loads((SNAPSHOT / "summary.json").read_text())["families"], pd.read_csv(SNAPSHOT / "episodes.csv")


def test_the_fixed_scale_reproduces_the_snapshots_normalised_scores(snapshot):
    summary, episodes = snapshot
    checked = 0
    for family, by_policy in summary.items():
        for policy, stats in by_policy.items():
            raw = episodes[(episodes.family == family) & (episodes.policy == policy)]["raw"].to_numpy()
            assert len(raw) == stats["episodes"] == 90
            assert float(np.mean(normalisation.get_normalized_score(family, raw))) == pytest.approx(
                stats["mean"], abs=1e-12)
            checked += 1
    assert checked == 18
    assert normalisation.get_normalized_score("active", normalisation.load_references()["families"]["active"][
        "oracle_raw"]) == pytest.approx(1.0, abs=1e-15)


def test_the_committed_record_is_the_snapshots(snapshot):
    assert normalisation.record_from_frame(snapshot[1], FULL) == normalisation.load_references()


def test_a_family_on_other_env_ids_is_refused():
    references = copy.deepcopy(normalisation.load_references())
    references["families"]["active"]["env_ids"] = ["BilateralActive-v2", "BilateralActiveAbduction-v2"]
    with pytest.raises(UserError, match=r"recorded on \['BilateralActive-v2'.*--refresh-reference-scores"):
        normalisation.get_normalized_score("active", -0.5, references)
    with pytest.raises(UserError, match="no reference scores for family 'bogus'"):
        normalisation.get_normalized_score("bogus", -0.5)


def test_raw_scores_of_other_ids_are_not_put_on_the_scale():
    """The v2 ids' raw scores (another patient, another score) are never normalised on the v1 record,
    whose ids are the family's: shift --patient v2 and run report raw, saying why."""
    raw = np.array([-0.5, -1.0])
    normalised, why = normalisation.normalised_or_why("active", ["BilateralActive-v2"], raw)
    assert normalised is None and "this run is of ['BilateralActive-v2']" in why
    normalised, why = normalisation.normalised_or_why("active", ["BilateralActive-v1", "BilateralActive-v1"], raw)
    assert why == "" and normalised == pytest.approx(normalisation.get_normalized_score("active", raw), abs=0)
    assert normalisation.normalised_or_why("bogus", ["X-v1"], raw)[0] is None


def test_score_policy_reruns_the_snapshots_episode(snapshot):
    """A policy object on one episode of the design gives the snapshot's raw score for that episode."""
    design = BenchmarkDesign(subjects=("S8",), stages=(5,), seeds=(1,))
    mean, ci, raws = normalisation.score_policy(FuzzyGainScheduler(), "passive", design)
    row = snapshot[1].query("family == 'passive' and policy == 'fuzzy' and subject == 'S8' and stage == 5 "
                            "and seed == 1")
    assert raws == pytest.approx(row["raw"].tolist(), abs=1e-9)
    assert mean == pytest.approx(row["normalised"].iloc[0], abs=1e-9) and ci[0] <= mean <= ci[1]


def test_the_readme_leaderboard_is_generated_from_the_snapshot():
    table = leaderboard.leaderboard_markdown(json.loads((SNAPSHOT / "summary.json").read_text()))
    readme = leaderboard.README.read_text()
    assert leaderboard.with_leaderboard(readme, table) == readme
    assert "| active | 1.000 [0.977, 1.018] | 0.852 [0.827, 0.875] |" in table and "-0.000" not in table


def test_refreshing_the_scale_needs_a_full_run(tmp_path, capsys):
    assert cli.main(["benchmark", "--quick", "--out", str(tmp_path / "b"), "--refresh-reference-scores"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "needs the full design" in err
