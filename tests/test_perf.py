"""``bilateral-bench perf``: what its physics floor replays, and the figures it reports."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from benchmarks import cli
from benchmarks.perf import speed as perf
from engine.policies import load_policy
from engine.rollout import rollout

ENV_ID = "BilateralActive-v0"


def test_floor_replays_each_period_from_the_envs_own_state(make_env):
    """Each replayed period starts in the env's state and ends at the env's next time; the inputs are
    held, so it does not end in the env's next state, but no error carries into the next period."""
    env = make_env(ENV_ID)
    model, data = env.unwrapped.model, env.unwrapped.data
    spec, n_sub = mujoco.mjtState.mjSTATE_INTEGRATION, perf.substeps(env)
    assert n_sub * model.opt.timestep == pytest.approx(env.unwrapped.dt, rel=1e-12)
    replay = mujoco.MjData(model)
    state, replayed = np.empty(mujoco.mj_stateSize(model, spec)), np.empty(mujoco.mj_stateSize(model, spec))
    gaps = []

    def replay_step(k, info):
        if k == 0:
            mujoco.mj_getState(model, data, state, spec)
            return
        perf.replay_period(model, replay, state, spec, n_sub)
        assert replay.time == data.time  # n_sub steps of the same timestep from the same start
        gaps.append(np.abs(replay.qpos - data.qpos).max())
        mujoco.mj_getState(model, data, state, spec)
        mujoco.mj_setState(model, replay, state, spec)
        mujoco.mj_getState(model, replay, replayed, spec)
        np.testing.assert_array_equal(replayed, state)  # the next period starts exactly where the env is

    rollout(env, load_policy("fuzzy"), seed=0, max_steps=30, on_step=replay_step)
    assert len(gaps) == 30 and max(gaps) > 1e-3  # the held inputs differ from the env's within a period
    assert max(gaps[20:]) < 2 * max(gaps[:10])  # restarting every period: no drift that grows


def test_measure_env_reports_consistent_figures():
    row = perf.measure_env(ENV_ID, steps=20, repeats=1, block=10)
    assert (row["steps"], row["substeps"]) == (20, 50)  # 10 Hz control, 2 ms MuJoCo timestep
    assert row["env_realtime"] == pytest.approx(20 * 0.1 / row["env_wall_s"])
    assert row["ratio"] == pytest.approx(row["env_wall_s"] / row["floor_wall_s"])
    # the env does the floor's physics and more, on either clock
    assert row["cpu_ratios"] == [row["cpu_ratio"]] and row["cpu_ratio"] > 1.0
    assert row["floor_steps_per_s"] == pytest.approx(20 / row["floor_wall_s"])
    assert row["episode_s"] == pytest.approx(1040 * 0.1)  # the flexion exercise: 104 s


def test_cli_writes_the_json_it_prints(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(perf, "measure_memory", lambda env_id: 123.0)  # a subprocess running one episode
    out = tmp_path / "perf.json"
    assert cli.main(["perf", "--envs", ENV_ID, "--steps", "10", "--repeats", "1", "--no-fuzzy", "--no-recording",
                     "--json", str(out)]) == 0
    [row] = json.loads(out.read_text())["envs"]
    assert row["env_id"] == ENV_ID and row["peak_rss_mb"] == 123.0
    assert f"| {ENV_ID} | {row['env_steps_per_s']:.0f} |" in capsys.readouterr().out


def test_fuzzy_perf_matches_scikit_fuzzy():
    pytest.importorskip("skfuzzy")
    from benchmarks.perf.fuzzy import format_fuzzy_perf, run_fuzzy_perf

    result = run_fuzzy_perf(repeats=40, batch_steps=50, batch_repeats=1, skfuzzy_evaluations=4)
    assert result["skfuzzy"]["evaluations"] == 4
    assert result["skfuzzy"]["max_abs_diff_centroid"] < 1e-6
    assert "scikit-fuzzy ControlSystemSimulation" in format_fuzzy_perf(result)


@pytest.mark.slow
def test_memory_of_one_env_process_without_torch():
    """The subprocess runs one whole episode and asserts that torch was never imported."""
    assert 50 < perf.measure_memory(ENV_ID) < 1000
