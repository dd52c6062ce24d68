"""The learnability probe (agents/probe.py): its input leaves the driver's gains out, its windows run
in time order, its splits keep seeds apart, and bad input is one line with exit code 2."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from agents import probe
from benchmarks import cli
from bilateral_env import layout
from engine.history import Window, observation_columns, stack_windows


def test_windows_stack_oldest_first_and_pad_with_the_first_row():
    x = np.arange(12, dtype=np.float64).reshape(4, 3)   # 4 steps of 3 features
    w = stack_windows(x, 3)
    assert w.shape == (4, 9)
    np.testing.assert_array_equal(w[0], np.concatenate([x[0], x[0], x[0]]))
    np.testing.assert_array_equal(w[1], np.concatenate([x[0], x[0], x[1]]))
    np.testing.assert_array_equal(w[3], np.concatenate([x[1], x[2], x[3]]))
    np.testing.assert_array_equal(stack_windows(x, 1), x)


def test_the_online_window_equals_the_offline_stack():
    x = np.random.default_rng(0).normal(size=(7, 5)).astype(np.float32)
    window, online = Window(4, x[0]), [None] * 7
    online[0] = window.flat()
    for t in range(1, 7):
        window.push(x[t])
        online[t] = window.flat()
    np.testing.assert_array_equal(np.array(online), stack_windows(x, 4))


def test_the_columns_leave_out_exactly_both_arms_gains():
    columns = set(observation_columns("v1").tolist())
    gains = {i for role in layout.ROLES for f in ("damping", "stiffness")
             for i in range(layout.OBS_SIZE)[layout.obs_slice(role, f)]}
    assert len(gains) == 12 and not columns & gains
    assert columns | gains == set(range(layout.OBS_SIZE))
    assert len(observation_columns("v1", keep_gains=True)) == layout.OBS_SIZE


def split(subjects, seeds):
    return probe.Split(tuple(subjects), (5,), tuple(seeds))


def test_splits_must_keep_subjects_and_seeds_apart():
    probe.check_splits(split(["S1"], [100]), split(["S8"], [0]))
    with pytest.raises(ValueError, match=r"seeds \[0\] are in both splits"):
        probe.check_splits(split(["S1"], [0, 100]), split(["S8"], [0]))
    probe.check_splits(split(["S1"], [0]), split(["S8"], [0]), allow_shared_seeds=True)
    with pytest.raises(ValueError, match=r"subjects \['S8'\] are in both splits"):
        probe.check_splits(split(["S8"], [100]), split(["S8"], [0]), allow_shared_seeds=True)


def test_balanced_accuracy_is_the_mean_recall():
    truth = np.array(["rest"] * 8 + ["hold"] * 2)
    predicted = np.array(["rest"] * 8 + ["rest", "hold"])
    scores = probe.state_scores(truth, predicted)
    assert scores["balanced_accuracy"] == pytest.approx((1.0 + 0.5) / 2)
    assert scores["states"]["hold"] == {"recall": 0.5, "support": 2, "mostly_read_as": "rest"}
    assert scores["chance"] == 0.5


@pytest.mark.parametrize("argv, message", [
    (["--windows", "0"], "windows must be distinct step counts >= 1"),
    (["--train-seeds", "0", "--test-seeds", "0"], "are in both splits"),
    (["--family", "nope"], "unknown family 'nope'"),
    (["--observations", "v9"], "unknown observation version 'v9'"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert cli.main(["probe", *argv, "--out", str(tmp_path / "out")]) == cli.EXIT_USER_ERROR
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("bilateral-bench probe: error: ") and message in err[0], err
    assert not (tmp_path / "out").exists()


def test_the_oracles_own_gains_give_its_state_away(tmp_path):
    """With the oracle driving, a linear probe on one observation reads the slave arm's state from the
    gains the oracle set; with the gains left out it reads much less (issue 21: 0.91-0.97 against
    0.35-0.44 on full episodes). Here the first 300 steps of 6 training and 2 held-out episodes (here:
    0.83 against 0.68)."""
    train = probe.Split(("S1",), (5,), tuple(range(100, 106)))
    test = probe.Split(("S8",), (5,), (0, 1))
    common = dict(family="active", windows=(1,), observations=("v1",), driver="oracle", train=train, test=test,
                  max_steps=300, models=("linear",))
    kept = probe.run_probe(probe.ProbeSettings(**common, keep_gains=True), tmp_path)["results"]["v1/1/linear/slave"]
    left_out = probe.run_probe(probe.ProbeSettings(**common), tmp_path)["results"]["v1/1/linear/slave"]
    assert kept["balanced_accuracy"] > 0.78
    assert left_out["balanced_accuracy"] < kept["balanced_accuracy"] - 0.1


def test_a_second_observation_version_is_probed_beside_the_first(tmp_path):
    """v2 adds 18 values (layout.py), none of them gains; the report sets its recalls beside v1's."""
    settings = probe.ProbeSettings("active", (1,), ("v1", "v2"), "best_fixed", probe.Split(("S1",), (5,), (100,)),
                                   probe.Split(("S8",), (5,), (0,)), max_steps=60, models=("linear",))
    summary = probe.run_probe(settings, tmp_path)
    assert len(summary["columns"]["v1"]) == 33 and len(summary["columns"]["v2"]) == 51
    assert summary["columns"]["v2"][:33] == summary["columns"]["v1"]
    assert "## v2 against v1: recall gained per state" in probe.report_markdown(summary)


def test_the_regressors_r2_is_one_on_a_linear_feature_and_none_on_a_constant_one():
    """Known answers: a feature that is a linear function of the window is read with R^2 ~ 1 by the
    linear probe; a feature that never varies has nothing to predict (None)."""
    from controllers.references import FEATURES

    rng = np.random.default_rng(0)
    x_train, x_test = rng.normal(size=(400, 5)), rng.normal(size=(200, 5))
    weights = np.array([0.3, -0.2, 0.1, 0.0, 0.05])

    def targets(x):
        y = np.zeros((len(x), 2, len(FEATURES)))
        y[:, 1, FEATURES.index("reflex")] = x @ weights + 0.5
        return y

    scores = probe.feature_scores("linear", (x_train, targets(x_train)), (x_test, targets(x_test)), arm=1)
    assert scores["reflex"]["r2"] > 0.999
    assert scores["spasm"]["r2"] is None and scores["spasm"]["active_share"] == 0.0
    expected_share = np.mean(x_test @ weights + 0.5 > 0.2)
    assert scores["reflex"]["active_share"] == pytest.approx(expected_share)


def test_the_stage_probe_reads_a_stage_the_observation_carries_and_not_one_it_does_not():
    rng = np.random.default_rng(0)
    stage = np.repeat(np.array(["5", "6", "7"]), 200)
    carries = np.c_[stage.astype(float) + rng.normal(0, 0.1, 600), rng.normal(size=600)]
    blind = rng.normal(size=(600, 2))
    order = rng.permutation(600)
    train, test = order[:400], order[400:]
    read = probe.fit_and_score("linear", (carries[train], stage[train]), (carries[test], stage[test]))
    assert read["balanced_accuracy"] == 1.0 and read["chance"] == pytest.approx(1 / 3)
    guessed = probe.fit_and_score("linear", (blind[train], stage[train]), (blind[test], stage[test]))
    assert guessed["balanced_accuracy"] < 0.5


def test_the_v2_probe_labels_with_the_v2_oracles_states_and_features(tmp_path):
    """On the spastic patient the labels are the v2 oracle's (controllers.references.PhaseStateOracle:
    the strongest feature above 0.2, else the phase) and its continuous features, read from the same
    infos whatever the oracle's table; the report adds their R^2."""
    import gymnasium as gym

    from benchmarks.spastic_search import dimension, policy_of
    from controllers.references import FEATURES, state_features
    from engine.policies import load_policy

    episode = probe.ProbeEpisode("active", "BilateralActive-v2", "S8", 5, 0, "nominal", "v1", 80)
    assert episode.patient == "v2"
    record = probe.run_probe_episode(episode)
    env = gym.make("BilateralActive-v2", subject="S8", stage=5, max_episode_steps=80)
    policy = load_policy("nominal")
    oracle = policy_of("active", "oracle", np.zeros(dimension("active", "oracle")))   # any table
    obs, info = env.reset(seed=0)
    features, states = [], []
    while True:
        oracle.observe(info)
        features.append(state_features(info))
        states.append(list(oracle.state))
        if len(states) > 80:
            break
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        if terminated or truncated:
            oracle.observe(info)
            features.append(state_features(info))
            states.append(list(oracle.state))
            break
    np.testing.assert_allclose(record["features"], np.array(features, dtype=np.float32))
    assert record["state"].tolist() == states
    settings = probe.ProbeSettings("active", (1,), ("v1",), "nominal", probe.Split(("S1",), (5,), (100,)),
                                   probe.Split(("S8",), (5,), (0,)), max_steps=80, models=("linear",),
                                   patient="v2")
    summary = probe.run_probe(settings, tmp_path)
    assert set(summary["regression"]["v1/1/linear/slave"]) == set(FEATURES)
    assert "continuous features: held-out R^2" in probe.report_markdown(summary)
    assert np.all(record["stage"] == 5) and "stage" not in summary   # one stage: nothing to tell apart
    two = dataclasses.replace(settings, train=probe.Split(("S1",), (5, 7), (100,)),
                              test=probe.Split(("S8",), (5, 7), (0,)))
    stage = probe.run_probe(two, tmp_path)["stage"]["v1/1/linear"]
    assert set(stage["states"]) == {"5", "7"} and stage["chance"] == 0.5
    with pytest.raises(probe.UserError, match="unknown patient 'v9'"):
        probe.validate(probe.ProbeSettings("active", (1,), ("v1",), "nominal", settings.train, settings.test,
                                           patient="v9"))


def test_an_arm_with_one_state_is_listed_not_fitted(tmp_path):
    # Passive's master (the unaffected arm, never moved by its hand) is at rest throughout: no classifier
    # can be fitted on one class, so the probe names it instead of failing.
    settings = probe.ProbeSettings("passive", (1,), ("v1",), "nominal", probe.Split(("S1",), (5,), (100,)),
                                   probe.Split(("S8",), (5,), (0,)), max_steps=40, models=("linear",),
                                   patient="v2")
    summary = probe.run_probe(settings, tmp_path)
    assert "v1/1/linear/master" in summary["single_state"] and "v1/1/linear/master" not in summary["results"]
    assert set(summary["single_state"]) | set(summary["results"]) == {"v1/1/linear/master", "v1/1/linear/slave"}
    assert "One state only" in probe.report_markdown(summary)
