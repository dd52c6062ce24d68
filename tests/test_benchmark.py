"""bilateral-bench benchmark: the design, D4RL normalisation, bootstrap CIs, outputs, resume, bad input, the
privileged-policy hook of the rollout loop."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
from conftest import synthetic_episodes

from benchmarks import benchmark as bench
from benchmarks import cli, runner
from bilateral_env import FAMILIES
from controllers.baselines import ConstantActionPolicy
from engine import experiment, keys
from engine.policies import load_policy
from engine.rollout import metric_means, rollout_by_id

TINY = bench.BenchmarkDesign(subjects=("S8",), stages=(5,), seeds=(0, 1), max_steps=4)
TINY_POLICIES = ("limp", "stiff", "fuzzy", "oracle")
TINY_FAMILIES = ("active", "self")


@pytest.fixture(scope="module", autouse=True)
def _frozen_digest(frozen_configs_digest):
    """Every test of the module under conftest's frozen configs digest."""


class FakeOracle(ConstantActionPolicy):
    """A privileged constant policy standing in for the oracle (the test must not depend on its search)."""

    privileged = True

    def observe(self, info):
        pass


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """2 families x 4 policies x 2 episodes of 4 steps, in-process. The stand-in oracle acts as the better of
    limp and stiff in each family (run first), so that each family's scale is known: worse 0, better 1."""
    out = tmp_path_factory.mktemp("bench")
    constants = bench.benchmark(("limp", "stiff"), TINY_FAMILIES, TINY, out, workers=1, progress=False)
    better = {family: max(("limp", "stiff"), key=lambda p: by_policy[p]["mean"])
              for family, by_policy in constants.summary["families"].items()}
    with pytest.MonkeyPatch.context() as mp:
        patch_oracle(mp, better)
        result = bench.benchmark(TINY_POLICIES, TINY_FAMILIES, TINY, out, workers=1, progress=False)
    assert (result.episodes_run, result.episodes_reused) == (8, 8)  # limp's and stiff's episodes were kept
    return out, result, better


def patch_oracle(mp, better):
    """Make 'oracle' the FakeOracle acting as ``better[family]``, for the benchmark's in-process episodes."""
    real = experiment.load_policy

    def load(spec, family=None, patient="v1"):
        return (FakeOracle(-1.0 if better[family] == "limp" else 1.0) if spec == "oracle"
                else real(spec, family, patient))

    mp.setattr(experiment, "load_policy", load)
    mp.setattr(bench, "load_policy", load)


@pytest.fixture
def tiny_copy(tiny_run, tmp_path, monkeypatch):
    """A copy of the tiny run's folder, and its oracle stand-in in place."""
    import shutil

    patch_oracle(monkeypatch, tiny_run[2])
    shutil.copytree(tiny_run[0], tmp_path / "bench")
    return tmp_path / "bench", tiny_run[1]


@pytest.fixture
def count_runs(monkeypatch):
    calls = []
    real = bench.run_episode_files

    def counted(key, config):
        calls.append(config)
        return real(key, config)

    monkeypatch.setattr(bench, "BENCHMARK", dataclasses.replace(bench.BENCHMARK, job=counted))
    return calls


# ------------------------------------------------------------------------------- the design

def test_full_design_is_90_episodes_per_family_with_env_ids_alternating_by_seed():
    for family, env_ids in FAMILIES.items():
        episodes = bench.family_episodes("fuzzy", family, bench.FULL)
        assert len(episodes) == 90
        assert {(e.subject, e.stage) for e in episodes} == {(s, t) for s in ("S8", "S9", "S10") for t in (5, 6, 7)}
        assert all(e.env_id == env_ids[e.seed % 2] for e in episodes)
        assert sorted({e.seed for e in episodes}) == list(range(10))
    quick = bench.family_episodes("fuzzy", "self", bench.QUICK)
    assert [(e.subject, e.stage, e.seed, e.env_id) for e in quick] == [
        ("S8", 5, 0, "BilateralSelfMimic-v1"), ("S8", 5, 1, "BilateralSelfCooperative-v1"),
        ("S8", 7, 0, "BilateralSelfMimic-v1"), ("S8", 7, 1, "BilateralSelfCooperative-v1")]


# ------------------------------------------------------------------------------- statistics

def test_normalisation_limp_worse_maps_limp_to_0_and_oracle_to_1():
    frame = synthetic_episodes([("f", "limp", 0.1), ("f", "limp", 0.3), ("f", "stiff", 0.5), ("f", "stiff", 0.7),
                    ("f", "oracle", 1.0), ("f", "oracle", 1.4), ("f", "fuzzy", 0.7), ("f", "fuzzy", 0.9)])
    normed, normalisers = bench.normalise_frame(frame)
    assert normalisers["f"] == bench.Normaliser(worst=0.2, oracle=1.2, worst_policy="limp")
    by_policy = normed.groupby("policy")["normalised"].mean()
    assert by_policy["limp"] == pytest.approx(0.0)
    assert by_policy["oracle"] == pytest.approx(1.0)
    assert by_policy["stiff"] == pytest.approx(0.4)
    np.testing.assert_allclose(normed.loc[normed["policy"] == "fuzzy", "normalised"], [0.5, 0.7])


def test_normalisation_stiff_worse_maps_stiff_to_0_per_family():
    frame = synthetic_episodes([("a", "limp", 0.6), ("a", "stiff", 0.2), ("a", "oracle", 1.0), ("a", "fuzzy", 0.4),
                    ("b", "limp", 0.0), ("b", "stiff", 1.0), ("b", "oracle", 2.0), ("b", "fuzzy", 1.5)])
    normed, normalisers = bench.normalise_frame(frame)
    assert normalisers["a"].worst_policy == "stiff" and normalisers["b"].worst_policy == "limp"
    got = normed.set_index(["family", "policy"])["normalised"]
    assert got["a", "stiff"] == pytest.approx(0.0) and got["a", "limp"] == pytest.approx(0.5)
    assert got["a", "fuzzy"] == pytest.approx(0.25) and got["b", "fuzzy"] == pytest.approx(0.75)
    assert got["a", "oracle"] == pytest.approx(1.0) and got["b", "oracle"] == pytest.approx(1.0)


def test_no_normaliser_without_a_reference_or_with_a_zero_scale():
    assert bench.family_normaliser({"limp": 0.1, "stiff": 0.2}) == "oracle not in the run: raw scores only"
    assert "limp and stiff not in the run" in bench.family_normaliser({"oracle": 1.0, "fuzzy": 0.5})
    assert "no scale" in bench.family_normaliser({"limp": 0.3, "stiff": 0.5, "oracle": 0.3})
    assert "is not above limp's" in bench.family_normaliser({"limp": 0.3, "stiff": 0.5, "oracle": 0.2})
    normed, normalisers = bench.normalise_frame(synthetic_episodes([("f", "limp", 0.1), ("f", "fuzzy", 0.4)]))
    assert isinstance(normalisers["f"], str) and normed["normalised"].isna().all()


def test_comparisons_resolve_the_better_scheduler_and_name_what_is_missing():
    frame = synthetic_episodes([("f", "fuzzy", 0.4), ("f", "best_fixed", 0.6), ("f", "oracle", 1.0),
                                ("f", "stiff", 0.0)])
    stats = {p: bench.policy_stats(rows, "raw", []) for p, rows in frame.groupby("policy")}
    done, notes = bench.family_comparisons(frame, stats, "raw")
    assert [(c.a, c.b) for c in done] == [("fuzzy", "best_fixed"), ("oracle", "best_fixed"), ("stiff", "fuzzy")]
    assert [c.mean for c in done] == pytest.approx([-0.2, 0.4, -0.4])
    assert notes == ["limp vs fuzzy: limp not in the run"]


def test_metric_means_average_each_metric_key_over_the_steps():
    infos = [{"metric_force_n": 1.0, "metric_err_mm": 4.0, "reward": 1.0}, {"metric_force_n": 3.0},
             {"metric_force_n": 5.0, "metric_err_mm": 6.0}]
    assert metric_means(infos) == {"err_mm": 5.0, "force_n": 3.0}
    assert metric_means([{"reward": 1.0}]) == {}
    assert bench.metric_label("err_mm") == "err_mm (mm)" and bench.metric_label("share") == "share"


def test_episode_result_keeps_the_raw_score_and_the_watchdogs_stop():
    from engine.rollout import Rollout

    infos = [{"metric_force_n": 2.0}, {"metric_force_n": 4.0, "safety_stop": "handle_speed (0.3)"}]
    stopped = Rollout(infos, np.zeros((2, 12)), np.array([0.25, 0.5]), 0.75, 2, "handle_speed (0.3)", "active")
    assert bench.episode_result(stopped) == {"raw": 0.75, "steps": 2, "stopped": True,
                                             "stop_reason": "handle_speed (0.3)", "metrics": {"force_n": 3.0}}
    assert bench.episode_result(stopped._replace(safety_stop=None))["stopped"] is False


# ------------------------------------------------------------------------------- the rollout hook

class RecordingPolicy:
    """Logs the order of observe and predict calls and the infos it was shown."""

    def __init__(self, privileged):
        self.privileged, self.log, self.infos = privileged, [], []

    def observe(self, info):
        self.log.append("observe")
        self.infos.append(info)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.log.append("predict")
        return np.zeros(12, dtype=np.float32), state


def test_privileged_policy_observes_the_reset_and_every_step_info_before_predicting():
    policy = RecordingPolicy(privileged=True)
    episode = rollout_by_id("BilateralActive-v0", policy, 0, max_steps=3, subject="S8")
    assert policy.log == ["observe", "predict", "observe", "predict", "observe", "predict", "observe"]
    assert policy.infos[0]["time"] == 0.0  # the reset's info
    assert all(seen is step for seen, step in zip(policy.infos[1:], episode.infos))
    unprivileged = RecordingPolicy(privileged=False)
    rollout_by_id("BilateralActive-v0", unprivileged, 0, max_steps=3, subject="S8")
    assert unprivileged.log == ["predict"] * 3


def test_family_references_need_a_family():
    with pytest.raises(ValueError, match="per episode family"):
        load_policy("oracle")
    with pytest.raises(ValueError, match="per episode family"):
        load_policy("best_fixed")
    assert np.all(load_policy("limp", "active").predict(np.zeros(load_obs_size()))[0] == -1.0)


def load_obs_size():
    from bilateral_env.layout import OBS_SIZE

    return OBS_SIZE


# ------------------------------------------------------------------------------- a tiny real run

def test_summary_json_has_the_schema_and_the_normalised_values_of_the_episodes(tiny_run):
    out, result, better = tiny_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(result.summary))
    assert set(summary) == {"families"} and set(summary["families"]) == set(TINY_FAMILIES)
    episodes = pd.read_csv(out / "episodes.csv")
    assert len(episodes) == len(TINY_POLICIES) * len(TINY_FAMILIES) * 2
    for family in TINY_FAMILIES:
        rows = episodes[episodes["family"] == family]
        raw = rows.groupby("policy")["raw"].mean()
        worst = min(raw["limp"], raw["stiff"])
        assert set(summary["families"][family]) == set(TINY_POLICIES)
        for policy, entry in summary["families"][family].items():
            assert set(entry) == {"mean", "ci", "stops", "episodes"} and len(entry["ci"]) == 2
            assert entry["mean"] == pytest.approx((raw[policy] - worst) / (raw["oracle"] - worst), rel=1e-9)
            assert entry["ci"][0] <= entry["mean"] <= entry["ci"][1]
            mine = rows[rows["policy"] == policy]
            assert entry["episodes"] == 2 and entry["stops"] == int(mine["stopped"].sum())
        worse = "stiff" if better[family] == "limp" else "limp"
        assert summary["families"][family]["oracle"]["mean"] == pytest.approx(1.0)
        assert summary["families"][family][better[family]]["mean"] == pytest.approx(1.0)
        assert summary["families"][family][worse]["mean"] == pytest.approx(0.0)
        assert set(rows["env_id"]) == set(FAMILIES[family])
    assert (episodes["steps"] <= TINY.max_steps).all()
    # raw = the sum of the env's rewards of the same episode, run again
    row = episodes.iloc[0]
    again = rollout_by_id(row["env_id"], load_policy(row["policy"], row["family"]), int(row["seed"]),
                          max_steps=TINY.max_steps, subject=row["subject"], stage=int(row["stage"]))
    assert row["raw"] == pytest.approx(again.score, rel=1e-12) and row["steps"] == again.steps


def test_report_and_figure(tiny_run):
    out, result, _ = tiny_run
    report = (out / "report.md").read_text()
    headers = [line for line in report.splitlines() if line.startswith("| policy | normalised [95 % CI] | raw mean |")]
    assert len(headers) == len(TINY_FAMILIES)
    for header in headers:   # every metric_* of the env in its unit, then the stops
        assert "| force_n (N) |" in header and "| intention_mm (mm) |" in header
        assert header.endswith("| stops / episodes |")
    oracle = result.stats["active"]["oracle"]
    assert f"| oracle | {oracle.mean:.3f} [{oracle.ci[0]:.3f}, {oracle.ci[1]:.3f}] |" in report
    assert "| limp - fuzzy |" in report and "| oracle - fuzzy |" in report
    assert "not compared: fuzzy vs best_fixed: best_fixed not in the run" in report
    assert (out / "figures" / bench.FIGURE_NAME).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_rerun_computes_nothing_and_a_deleted_or_corrupt_result_is_recomputed(tiny_copy, count_runs):
    out, first = tiny_copy
    again = bench.benchmark(TINY_POLICIES, TINY_FAMILIES, TINY, out, workers=1, progress=False)
    assert count_runs == [] and (again.episodes_run, again.episodes_reused) == (0, 16)
    assert again.summary == first.summary
    deleted, corrupt = sorted((out / "episodes").glob("*.json"))[:2]
    deleted.unlink()
    corrupt.write_text("{not json")
    redone = bench.benchmark(TINY_POLICIES, TINY_FAMILIES, TINY, out, workers=1, progress=False)
    assert redone.episodes_run == 2 and len(count_runs) == 2
    redone_keys = {keys.episode_key(c, keys.files_digest(keys.episode_files(c.env_id, c.policy))) for c in count_runs}
    assert redone_keys == {deleted.stem, corrupt.stem}
    assert redone.summary == first.summary


def test_without_oracle_the_summary_holds_raw_scores_and_the_report_says_why(tiny_copy, count_runs):
    out, _ = tiny_copy
    result = bench.benchmark(("limp", "fuzzy"), ("active",), TINY, out, workers=1, progress=False)
    assert count_runs == []  # a subset of the stored run
    raw = pd.read_csv(out / "episodes.csv").groupby("policy")["raw"].mean()
    assert result.summary["families"]["active"]["fuzzy"]["mean"] == pytest.approx(raw["fuzzy"])
    assert "No normalised score: stiff and oracle not in the run: raw scores only." in (out / "report.md").read_text()


# ------------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("policies, families, message", [
    (["fuzzy", "ppo"], ["active"], "unknown policy 'ppo'"),
    (["fuzzy", "missing.zip"], ["active"], "not found: missing.zip"),
    (["fuzzy"], ["active", "swimming"], r"unknown family\(ies\) \['swimming'\]"),
    (["fuzzy", "fuzzy"], ["active"], "distinct"),
])
def test_bad_input_is_refused_before_any_episode(policies, families, message, tmp_path, count_runs):
    with pytest.raises(runner.BadInputError, match=message):
        bench.benchmark(policies, families, TINY, tmp_path / "out", workers=1, progress=False)
    assert count_runs == [] and not (tmp_path / "out").exists()


def test_cli_reports_bad_input_and_exits_2(tmp_path, capsys, count_runs):
    code = cli.main(["benchmark", "--quick", "--policies", "nope", "--out", str(tmp_path / "out")])
    assert code == 2 and count_runs == []
    assert "bilateral-bench benchmark: error: policy 'nope': unknown policy 'nope'" in capsys.readouterr().err


@pytest.mark.slow
def test_quick_run_of_every_reference_takes_under_two_minutes(tmp_path):
    import time

    pytest.importorskip("controllers.references", reason="the reference policies are not written yet")
    start = time.perf_counter()
    result = bench.benchmark(bench.BENCHMARK_POLICIES, tuple(FAMILIES), bench.QUICK, tmp_path, workers=2,
                             progress=False)
    assert time.perf_counter() - start < 120.0
    assert result.episodes_run == len(bench.BENCHMARK_POLICIES) * len(FAMILIES) * 4
    for family in FAMILIES:
        by_policy = result.summary["families"][family]
        assert set(by_policy) == set(bench.BENCHMARK_POLICIES)
        assert all(entry["episodes"] == 4 for entry in by_policy.values())
        assert by_policy["oracle"]["mean"] == pytest.approx(1.0)


def test_beside_joins_a_snapshots_other_policies_on_the_same_episodes_and_refuses_another_design(tiny_run, tmp_path):
    """A run of fuzzy alone beside the tiny run's folder reports every policy, the joined rows equal to the
    snapshot's, fuzzy's computed here; fuzzy's paired differences are as in the snapshot's own report."""
    snapshot, result, _ = tiny_run
    beside = bench.benchmark(("fuzzy",), TINY_FAMILIES, TINY, tmp_path / "run", workers=1, progress=False,
                             beside=snapshot)
    assert beside.episodes_run == len(TINY_FAMILIES) * 2
    key = ["family", "policy", *bench.PAIR_COLUMNS]
    ours = beside.frame.sort_values(key).reset_index(drop=True)
    theirs = result.frame.sort_values(key).reset_index(drop=True)
    np.testing.assert_allclose(ours["normalised"], theirs["normalised"], atol=1e-12)   # same rows, same scale
    assert "episodes (limp, oracle, stiff) are" in (tmp_path / "run" / "report.md").read_text()
    other = bench.BenchmarkDesign(subjects=("S9",), stages=(5,), seeds=(0, 1), max_steps=4)
    with pytest.raises(bench.BadInputError, match="not this run's design"):
        bench.benchmark(("fuzzy",), TINY_FAMILIES, other, tmp_path / "other", workers=1, progress=False,
                        beside=snapshot)


def test_a_trained_agent_is_compared_with_the_better_scheduler():
    scores = (("fuzzy", -1.0), ("best_fixed", -0.8), ("my_agent", -0.5))
    frame = synthetic_episodes([("active", p, r) for p, r in scores] * 3)
    stats = {p: bench.policy_stats(frame[frame["policy"] == p], "raw", []) for p in ("fuzzy", "best_fixed", "my_agent")}
    done, _ = bench.family_comparisons(frame, stats, "raw")
    agent = [c for c in done if c.a == "my_agent"]
    assert len(agent) == 1 and agent[0].b == "best_fixed" and agent[0].mean == pytest.approx(0.3)


def test_the_criterion_is_not_judged_without_best_fixed_and_says_so(tiny_run):
    out, _, _ = tiny_run
    document = json.loads((out / "criterion.json").read_text())
    assert document["design"] == {"patient": "v1", "subjects": ["S8"], "stages": [5], "seeds": 2, "max_steps": 4,
                                  "held_out_design": False}
    assert document["families"] == {family: {"reason": "best_fixed not in the run"} for family in TINY_FAMILIES}
    assert "Issue 20's criterion (benchmarks/headroom.py): not judged, best_fixed not in the run." in \
        (out / "report.md").read_text()
