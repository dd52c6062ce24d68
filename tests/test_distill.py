"""Teacher-student distillation (agents/distill.py) on tiny budgets: the student's error to the teacher
falls, the saved zip reloads to the same actions through load_policy (window and normalisation
included), and --resume continues a run rather than restarting it."""

from __future__ import annotations

import json
import os

import gymnasium as gym
import numpy as np
import pytest

from agents.config import AGENT_CONFIG_DIR, DistillConfig
from agents.distill import distill, fit, student_actions
from benchmarks import cli
from bilateral_env.config import ConfigError
from engine.history import stack_windows
from engine.policies import load_policy
from engine.rollout import rollout, rollout_by_id

TINY = {"frames": 4, "iterations": 3, "steps_per_iteration": 300, "epochs": 30, "batch_size": 64,
        "net_arch": [64, 64], "throughput_steps": 50, "max_episode_steps": 150, "population.stages": [5]}


def tiny(**overrides) -> DistillConfig:
    return DistillConfig.load("distill_active.yaml", {**TINY, **overrides})


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("distill")
    return out, distill(tiny(), out)


def test_the_students_error_to_the_teacher_falls(run):
    out, result = run
    rows = json.loads((out / "checkpoints" / "state.json").read_text())["curve"]
    assert [r["beta"] for r in rows] == [1.0, 0.5, 0.25]
    untrained = rows[0]["error_new_before"]   # the initial student on the teacher's own visits
    assert untrained > 0.1                    # the teacher's gains span [-1, 1]: far from a near-zero mean
    assert rows[-1]["error_all_after"] < 0.4 * untrained
    assert rows[-1]["error_new_before"] < 0.6 * untrained   # also on the student's own visits, before fitting them
    assert result.summary["iterations"] == 3 and result.summary["steps"] == 900
    assert json.loads((out / "metadata.json").read_text())["steps"] == 900


def test_the_throughput_is_measured_on_both_clocks(run):
    """Issue 21 item 4: steps/s over collection and fitting beside the raw VecEnv's, on the wall clock and
    on this process's CPU time (the clock another process's load leaves alone); a run whose iterations
    lack CPU times (started before they were recorded) gets no CPU ratio rather than a wrong one."""
    from agents.distill import cpu_throughput

    out, result = run
    state = json.loads((out / "checkpoints" / "state.json").read_text())
    cpu_s = sum(r["collect_cpu_s"] + r["fit_cpu_s"] for r in state["curve"])
    assert all(r["collect_cpu_s"] > 0 and r["fit_cpu_s"] > 0 for r in state["curve"])
    summary = result.summary
    assert summary["cpu_steps_per_s"] == pytest.approx(900 / cpu_s, rel=1e-12)
    assert summary["raw_vecenv_cpu_steps_per_s"] > 0   # the mean of the measurements before and after
    assert summary["cpu_ratio_to_raw"] == pytest.approx(
        summary["cpu_steps_per_s"] / summary["raw_vecenv_cpu_steps_per_s"], rel=1e-12)
    assert summary["cpu_ratio_to_raw"] < 1.0   # 30 epochs a fit on 300 steps: learning costs CPU beyond the envs
    # Beside the same VecEnv stepped by the trained student, nothing learnt (train.py's raw VecEnv).
    assert summary["cpu_ratio_to_student_stepped"] == pytest.approx(
        summary["cpu_steps_per_s"] / summary["student_stepped_cpu_steps_per_s"], rel=1e-12)
    assert summary["cpu_ratio_to_student_stepped"] < 1.0
    old = {**state, "curve": [{k: v for k, v in r.items() if not k.endswith("cpu_s")} for r in state["curve"]]}
    assert cpu_throughput(old) == {}


def test_the_saved_student_reloads_to_identical_actions(run):
    out, result = run
    policy = load_policy(out / "model.zip")
    env = gym.make("BilateralActive-v1", subject="S8", stage=5, max_episode_steps=60)
    episode = rollout(env, policy, seed=0)
    obs, _ = env.reset(seed=0)   # the same seed and actions replay the episode's observations
    observations = [obs]
    for action in episode.actions[:-1]:
        obs, *_ = env.step(action.astype(np.float32))
        observations.append(obs)
    windows = stack_windows(result.student_input.features(np.array(observations)), result.student_input.frames)
    in_memory = student_actions(result.model.policy, result.student_input, windows)
    np.testing.assert_allclose(episode.actions, in_memory, atol=1e-6)
    assert np.ptp(episode.actions, axis=0).max() > 0.05   # the student acted, not one constant


def test_the_collections_numpy_actor_is_the_students_policy(run):
    """DAgger's collection steps the student through ActorSnapshot (NumPy, weights copied): the same
    actions as the SB3 policy's Gaussian mean, clipped, to float32 rounding, on windows far apart."""
    from agents.distill import ActorSnapshot

    _, result = run
    windows = np.random.default_rng(1).normal(scale=30.0, size=(64, result.student_input.size))
    torch_actions = student_actions(result.model.policy, result.student_input, windows)
    np.testing.assert_allclose(ActorSnapshot(result.model.policy, result.student_input)(windows), torch_actions,
                               atol=1e-5)
    assert np.ptp(torch_actions, axis=0).max() > 0.1 and (np.abs(torch_actions) == 1.0).any()   # clipped ones too


def test_resume_continues_the_run(run, tmp_path):
    full_dir, full = run
    distill(tiny(iterations=2), tmp_path)
    before = json.loads((tmp_path / "checkpoints" / "state.json").read_text())["curve"]
    first_data = tmp_path / "checkpoints" / "data_000.npz"
    stamp = os.stat(first_data).st_mtime_ns
    with pytest.raises(FileExistsError, match="pass --resume"):
        distill(tiny(iterations=3), tmp_path)
    resumed = distill(tiny(iterations=3), tmp_path, resume=True)
    assert os.stat(first_data).st_mtime_ns == stamp          # iteration 0 was not collected again
    state = json.loads((tmp_path / "checkpoints" / "state.json").read_text())
    assert [r["iteration"] for r in state["curve"]] == [0, 1, 2]
    assert state["curve"][:2] == before                      # the first two iterations kept as they were
    # From iteration 2 on the resumed run did what the uninterrupted one did: the same student.
    probe = np.random.default_rng(0).normal(size=(32, full.student_input.size)).astype(np.float32)
    np.testing.assert_allclose(student_actions(resumed.model.policy, resumed.student_input, probe),
                               student_actions(full.model.policy, full.student_input, probe), atol=1e-6)
    with pytest.raises(ConfigError, match=r"differs from the run's in \['frames'\]"):
        distill(tiny(iterations=4, frames=2), tmp_path, resume=True)
    # A run written before the keys `patient` and `population.sensor_bias` existed had their defaults:
    # it resumes (and a config that sets another value does not).
    saved = json.loads((tmp_path / "config.json").read_text())
    del saved["patient"], saved["population"]["sensor_bias"]
    (tmp_path / "config.json").write_text(json.dumps(saved))
    distill(tiny(iterations=3), tmp_path, resume=True)
    with pytest.raises(ConfigError, match=r"differs from the run's in \['population'\]"):
        distill(tiny(iterations=4, **{"population.sensor_bias": 2.0}), tmp_path, resume=True)


def test_config_rejects_unknown_keys_and_bad_values():
    assert (AGENT_CONFIG_DIR / "distill_active.yaml").is_file()
    with pytest.raises(ConfigError, match="framez"):
        DistillConfig.load("distill_active.yaml", {"framez": 3})
    with pytest.raises(ConfigError, match="multiple of n_envs"):
        DistillConfig.load("distill_active.yaml", {"n_envs": 2, "steps_per_iteration": 301})
    with pytest.raises(ConfigError, match="unknown 'nope'"):
        DistillConfig.load("distill_active.yaml", {"family": "nope"})
    with pytest.raises(ConfigError, match="patient: unknown 'v3'"):
        DistillConfig.load("distill_active.yaml", {"patient": "v3"})


def test_the_patient_key_picks_the_familys_env_ids():
    from bilateral_env import FAMILIES, SPASTIC_FAMILIES

    assert tiny().env_ids == FAMILIES["active"]                  # a config without the key: v1, as before
    for family in SPASTIC_FAMILIES:
        config = tiny(family=family, patient="v2")
        assert config.env_ids == SPASTIC_FAMILIES[family]
        assert all(env_id.endswith("-v2") for env_id in config.env_ids)


def test_bad_config_is_one_line_and_exit_2(tmp_path, capsys):
    argv = ["distill", "--config", "distill_active.yaml", "--set", "frames=0", "--out", str(tmp_path / "run")]
    assert cli.main(argv) == cli.EXIT_USER_ERROR
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("bilateral-bench distill: error: ") and "frames" in err[0], err
    assert not (tmp_path / "run").exists()


def test_a_student_of_observation_v2_gets_its_observation_in_the_benchmarks_rollout(tmp_path):
    distill(tiny(observation="v2", iterations=1, throughput_steps=0), tmp_path)
    policy = load_policy(tmp_path / "model.zip")
    assert policy.observation == "v2" and policy.student.n_features == 51   # 63 values less the 12 gains
    episode = rollout_by_id("BilateralActive-v1", policy, seed=0, max_steps=20, subject="S8", stage=5)
    assert episode.steps == 20
    with pytest.raises(ValueError, match=r"must end in 63 values \(observation v2\)"):
        policy.predict(np.zeros(45, np.float32))


@pytest.mark.parametrize("epochs, cap, updates", [(2, None, 10), (30, 7, 7)])
def test_the_fit_runs_its_epochs_up_to_the_cap(run, epochs, cap, updates):
    """300 samples in minibatches of 64: 5 updates per epoch, unless max_updates_per_iteration caps them."""
    import torch
    from stable_baselines3 import PPO

    out, result = run
    data = np.load(out / "checkpoints" / "data_000.npz")
    policy = PPO.load(out / "model.zip", device="cpu").policy
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-3)
    fit(policy, optimizer, result.student_input, data["windows"], data["actions"], epochs, 64, seed=0, max_updates=cap)
    assert {int(s["step"]) for s in optimizer.state.values()} == {updates}
