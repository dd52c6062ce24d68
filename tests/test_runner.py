"""The evaluation runner: tidy results, resumability, corrupt-file detection, atomic writes, bad input."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from benchmarks import cli, episodes, runner
from bilateral_env import episode_steps
from bilateral_env.metrics import episode_metrics, series_score
from bilateral_env.score import TERMS, score_config_of
from engine import keys
from engine.atomic import atomic_write_bytes
from engine.experiment import episode_json_path, store_files
from engine.policies import load_policy

TINY = runner.Design(subjects=("S1",), protocols=("active",), exercises=("abduction",), seeds=(0,))


@pytest.fixture(scope="module", autouse=True)
def _frozen_digest(frozen_configs_digest):
    """Every test of the module under conftest's frozen configs digest."""


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory, frozen_configs_digest) -> tuple[Path, pd.DataFrame]:
    """One real active abduction episode (560 steps), evaluated in-process."""
    out = tmp_path_factory.mktemp("results")
    return out, runner.evaluate("fuzzy", TINY, out, workers=1, progress=False)


@pytest.fixture
def results_copy(evaluated, tmp_path) -> Path:
    out = tmp_path / "results"
    shutil.copytree(evaluated[0], out)
    return out


@pytest.fixture
def replay(evaluated, monkeypatch) -> list[tuple]:
    """Replace run_episode by a replay of the stored episode and count the calls (a run is then instant)."""
    out, frame = evaluated
    series = runner.load_series(out, frame["hash"].iloc[0])
    stored = json.loads(episode_json_path(out, frame["hash"].iloc[0]).read_text())["metrics"]
    scores = {name: value for name, value in stored.items() if name.startswith(("score", "metric_"))}
    calls = []

    def fake_run_episode(env_id, policy, seed, **env_kwargs):
        calls.append((env_id, seed, env_kwargs))
        return episodes.record_from_series(series, "active", episode_steps("abduction"), None), series, scores

    monkeypatch.setattr(episodes, "run_episode", fake_run_episode)
    return calls


def _key(config: runner.EpisodeConfig) -> str:
    """The episode's key: its config and the files it reads (engine/keys.py)."""
    return keys.episode_key(config, keys.files_digest(keys.episode_files(config.env_id, config.policy)))


def _only_key(frame: pd.DataFrame) -> str:
    assert len(frame) == 1
    return frame["hash"].iloc[0]


# ------------------------------------------------------------------------------- end to end

def test_evaluate_writes_one_tidy_row_with_config_and_metrics_of_the_stored_series(evaluated):
    out, frame = evaluated
    row = frame.iloc[0]
    assert (row["policy"], row["env_id"], row["protocol"], row["exercise"], row["subject"]) == \
           ("fuzzy", "BilateralActiveAbduction-v0", "active", "abduction", "S1")
    assert (row["stage"], row["master"], row["seed"]) == (6, "ur10", 0)  # active protocol: stage 6 (000 Table 2)
    config = runner.episode_configs("fuzzy", TINY)[0]
    assert row["hash"] == _key(config)
    series = runner.load_series(out, row["hash"])
    assert set(series) == set(episodes.SERIES_KEYS)
    assert len(series["t"]) == row["n_steps"]
    assert series["action"].shape == (row["n_steps"], 12)
    # The stored measures are metrics.episode_metrics of the stored series, not a recomputation.
    record = episodes.record_from_series(series, "active", episode_steps("abduction"), row["safety_stop_reason"]
                                         if row["safety_stops"] else None)
    recomputed = episode_metrics(record)
    for name in ("master_rms_mm", "ms_max_mm", "deviation_rms_mm", "intention_slave_rms_mm"):
        assert row[name] == recomputed[name]
    # The score is the env's rewards summed (the one metric path), and the series' recomputation
    # (series_score, the smoothness term included: the env pads its DT history as desired_jerk does)
    # agrees with it term by term within rounding.
    assert row["score"] == pytest.approx(series["reward"].sum(), abs=1e-12)
    from_series = series_score(record, score_config_of(row["env_id"]))
    for name in ("score", *(f"score_{term}" for term in TERMS), "metric_intention_mm", "metric_jerk_m_s3"):
        assert row[name] == pytest.approx(from_series[name], abs=1e-12)
    for term in TERMS:
        assert row[f"score_{term}"] == series[f"reward_{term}"].sum()


def test_csv_and_parquet_hold_the_same_rows(evaluated):
    out, frame = evaluated
    csv = pd.read_csv(out / "episodes.csv", dtype={"hash": str})
    parquet = pd.read_parquet(out / "episodes.parquet")
    assert list(csv.columns) == list(frame.columns) == list(parquet.columns)
    assert csv["hash"].tolist() == parquet["hash"].tolist() == frame["hash"].tolist()
    assert csv["master_rms_mm"].iloc[0] == pytest.approx(frame["master_rms_mm"].iloc[0], rel=1e-12)
    assert runner.load_results(out)["score"].iloc[0] == frame["score"].iloc[0]


def test_passive_episode_series_intended_is_the_reference_and_rewards_sum():
    record, series, _ = episodes.run_episode("BilateralPassiveAbduction-v0", load_policy("fixed"), seed=0,
                                          subject="S1")
    assert record["protocol"] == "passive"
    np.testing.assert_allclose(record["intended"][:, 0], record["reference"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(record["intended"][:, 1], record["reference"], rtol=0, atol=1e-12)
    assert np.all(series["action"] == series["action"][0])  # the fixed baseline's constant B0, K0
    assert record["arm_q_affected"].shape == (len(series["t"]), 7)
    np.testing.assert_array_equal(series["reward"], sum(series[f"reward_{t}"] for t in TERMS))


@pytest.mark.slow
def test_two_workers_give_the_same_result_as_one(evaluated, tmp_path):
    design = runner.Design(subjects=("S1", "S5"), protocols=("active",), exercises=("abduction",), seeds=(0,))
    parallel = runner.evaluate("fuzzy", design, tmp_path, workers=2, progress=False)
    assert parallel["subject"].tolist() == ["S1", "S5"]
    assert parallel.attrs["episodes_run"] == 2
    in_process = evaluated[1].iloc[0]  # S1's episode run in this process (workers=1)
    s1 = parallel[parallel["subject"] == "S1"].iloc[0]
    for name in ("master_rms_mm", "ms_rms_mm", "score"):
        assert s1[name] == in_process[name]  # bit-identical episodes in a spawned worker


# ------------------------------------------------------------------------------- resuming

def test_rerun_skips_done_episodes(results_copy, replay):
    key = _key(runner.episode_configs("fuzzy", TINY)[0])
    json_path = episode_json_path(results_copy, key)
    mtime = json_path.stat().st_mtime_ns
    frame = runner.evaluate("fuzzy", TINY, results_copy, workers=1, progress=False)
    assert replay == []
    assert json_path.stat().st_mtime_ns == mtime
    assert (frame.attrs["episodes_run"], frame.attrs["episodes_reused"]) == (0, 1)


def _truncate_json(out: Path, key: str) -> None:
    path = episode_json_path(out, key)
    path.write_bytes(path.read_bytes()[:100])


def _wrong_hash(out: Path, key: str) -> None:
    path = episode_json_path(out, key)
    document = json.loads(path.read_text())
    document["hash"] = "0" * keys.KEY_LENGTH
    path.write_text(json.dumps(document))


def _remove_series(out: Path, key: str) -> None:
    runner.series_path(out, key).unlink()


def _truncate_series(out: Path, key: str) -> None:
    path = runner.series_path(out, key)
    path.write_bytes(path.read_bytes()[:1000])


@pytest.mark.parametrize("corrupt", [_truncate_json, _wrong_hash, _remove_series, _truncate_series])
def test_corrupt_or_partial_result_is_detected_and_redone(results_copy, replay, corrupt, capsys):
    config = runner.episode_configs("fuzzy", TINY)[0]
    key = _key(config)
    corrupt(results_copy, key)
    assert runner.read_stored_episode(results_copy, key, config)[0] is None
    frame = runner.evaluate("fuzzy", TINY, results_copy, workers=1, progress=False)
    assert len(replay) == 1 and replay[0][0] == "BilateralActiveAbduction-v0"
    assert f"redoing episode {key}" in capsys.readouterr().err
    document, problem = runner.read_stored_episode(results_copy, key, config)
    assert problem == "" and document["hash"] == key
    assert _only_key(frame) == key


def test_keys_differ_for_every_config_field():
    design = runner.Design(subjects=("S1", "S2"), protocols=("active", "passive"), exercises=("abduction",),
                           seeds=(0, 1))
    assert len({_key(c) for c in runner.episode_configs("fuzzy", design)}) == 8


# ------------------------------------------------------------------------------- atomic writes

def test_failed_replace_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "episodes.csv"
    target.write_bytes(b"old")

    def failing_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_bytes(target, b"new content")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv"]


def test_failing_serialiser_leaves_no_result_file(tmp_path):
    config = runner.episode_configs("fuzzy", TINY)[0]
    series = {"t": np.arange(3.0)}
    with pytest.raises(TypeError, match="not JSON serialisable"):
        store_files(tmp_path, runner.evaluation_files("abc", config, {"bad": object()}, series, wall_s=1.0))
    assert not episode_json_path(tmp_path, "abc").exists()
    assert runner.read_stored_episode(tmp_path, "abc", config) == (None, "not run")


def test_a_write_failing_midway_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "abc.json"
    target.write_bytes(b"old")
    with pytest.raises(TypeError):
        atomic_write_bytes(target, "text, not bytes")  # fails inside the temporary file's write
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["abc.json"]


# ------------------------------------------------------------------------------- bad input

@pytest.mark.parametrize(("policy", "design", "named"), [
    ("fuzy", TINY, "'fuzy'"),
    ("missing/model.zip", TINY, "not found: missing/model.zip"),
    ("fuzzy", runner.Design(subjects=("S1", "S99")), r"\['S99'\]"),
    ("fuzzy", runner.Design(protocols=("activ",)), r"\['activ'\]"),
    ("fuzzy", runner.Design(exercises=("flexon",)), r"\['flexon'\]"),
    ("fuzzy", runner.Design(protocols=("self_mimic",), exercises=("flexion",)), "no episode in the design"),
    ("fuzzy", runner.Design(seeds=(0, 0)), "seeds"),
])
def test_bad_input_is_named_before_any_episode_runs(policy, design, named, tmp_path, replay):
    out = tmp_path / "never"
    with pytest.raises(runner.BadInputError, match=named):
        runner.evaluate(policy, design, out, workers=1, progress=False)
    assert replay == []
    assert not out.exists()


def test_a_zip_that_is_not_a_model_is_refused_before_any_episode(tmp_path, replay):
    fake = tmp_path / "model.zip"
    fake.write_bytes(b"this is not a Stable-Baselines3 model")
    with pytest.raises(runner.BadInputError, match="model.zip"):
        runner.evaluate(str(fake), TINY, tmp_path / "out", workers=1, progress=False)
    assert replay == []


def test_cli_reports_bad_input_with_exit_code_2(tmp_path, capsys, replay):
    code = cli.main(["evaluate", "--policy", "fuzzy", "--subjects", "S42", "--out", str(tmp_path / "o"),
                     "--no-progress"])
    assert code == 2
    assert "S42" in capsys.readouterr().err
    assert replay == []


def test_load_policy_maps_names_to_baselines():
    from controllers.baselines import FixedGainAdmittance, FuzzyGainScheduler, StiffPositionControl

    assert isinstance(load_policy("fuzzy"), FuzzyGainScheduler)
    assert isinstance(load_policy("fixed"), FixedGainAdmittance)
    assert isinstance(load_policy("stiff"), StiffPositionControl)
    with pytest.raises(ValueError, match="unknown policy 'ppo'"):
        load_policy("ppo")


@pytest.mark.parametrize(("tokens", "seeds"), [(["4"], (4,)), (["0", "1", "2"], (0, 1, 2)), (["0,1,2"], (0, 1, 2)),
                                               (["0-9"], tuple(range(10))), (["0-2,7", "9"], (0, 1, 2, 7, 9)),
                                               (["3-3"], (3,))])
def test_seeds_are_a_list_with_ranges(tokens, seeds):
    assert runner.parse_seeds(tokens) == seeds


@pytest.mark.parametrize(("tokens", "named"), [(["4,"], "'4,' is not a seed list"), (["x"], "'x'"),
                                               (["-1"], "'-1'"), (["5-3"], "'5-3' runs backwards"),
                                               (["1-"], "'1-'")])
def test_a_bad_seed_list_is_named(tokens, named):
    with pytest.raises(runner.BadInputError, match=named):
        runner.parse_seeds(tokens)


@pytest.mark.parametrize(("command", "default"), [(["evaluate"], (0,)),
                                                  (["compare", "--agents", "a"], tuple(range(5)))])
def test_every_command_with_seeds_reads_them_alike(command, default):
    parse = cli.build_parser().parse_args
    assert runner.seeds_from_args(parse(command)) == default
    assert runner.seeds_from_args(parse([*command, "--seeds", "4"])) == (4,)      # a list, not a count
    assert runner.seeds_from_args(parse([*command, "--seeds", "0-2", "7"])) == (0, 1, 2, 7)
    assert runner.seeds_from_args(parse([*command, "--n-seeds", "4"])) == (0, 1, 2, 3)
    with pytest.raises(runner.BadInputError, match="--n-seeds must be at least 1, got 0"):
        runner.seeds_from_args(parse([*command, "--n-seeds", "0"]))
    with pytest.raises(SystemExit):  # argparse: not allowed with
        parse([*command, "--seeds", "1", "--n-seeds", "2"])


def test_default_output_folder_is_named_after_the_policy():
    assert runner.policy_name("fuzzy") == "fuzzy"
    assert runner.policy_name("runs/ppo_best.zip") == "ppo_best"
    assert runner.policy_name("runs/ppo_active_seed0/model.zip") == "ppo_active_seed0"  # train's layout
    assert runner.policy_name("model.zip") == "model"


def test_two_agents_get_two_default_output_folders(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    written = []

    def fake_evaluate(policy, design, out_dir, workers, progress, ray=None):
        written.append(out_dir)
        frame = pd.DataFrame({"score": [0.0], "protocol": ["active"], "env_id": ["BilateralActive-v0"]})
        frame.attrs.update(episodes_run=1, episodes_reused=0)
        return frame

    monkeypatch.setattr(runner, "evaluate", fake_evaluate)
    for agent in ("runs/a/model.zip", "runs/b/model.zip", "fuzzy"):
        assert cli.main(["evaluate", "--policy", agent, "--no-progress"]) == 0
    assert written == [Path("results/evaluate/a"), Path("results/evaluate/b"), Path("results/evaluate/fuzzy")]
