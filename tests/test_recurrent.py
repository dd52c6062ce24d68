"""RecurrentPPO (sb3-contrib) as a training algorithm (issue 21's plain RL baseline with memory), on tiny
budgets: it trains and checkpoints, and the loaded agent acts as the model with its LSTM state carried
from step to step and reset at an episode's start; a resumed run makes the uninterrupted run's update."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("sb3_contrib")

from sb3_contrib import RecurrentPPO  # noqa: E402
from test_agents import run, tiny_dict  # noqa: E402

from agents.config import AgentConfig  # noqa: E402
from bilateral_env.config import ConfigError  # noqa: E402
from engine.policies import load_policy  # noqa: E402
from engine.rollout import rollout  # noqa: E402


def recurrent(**overrides) -> AgentConfig:
    data = tiny_dict(algorithm="recurrent_ppo", normalize_obs=False, net_arch=[32])
    data["recurrent_ppo"] = {**data.pop("ppo"), "lstm_hidden_size": 16, "n_lstm_layers": 1}
    data.update(overrides)
    return AgentConfig.from_dict(data)


def test_a_recurrent_agent_acts_with_its_lstm_state_carried_and_reset(tmp_path):
    run(recurrent(), tmp_path / "run")
    policy = load_policy(tmp_path / "run" / "model.zip")
    env = gym.make("BilateralActive-v1", subject="S8", stage=6, max_episode_steps=25)
    episode = rollout(env, policy, seed=4)
    model = RecurrentPPO.load(tmp_path / "run" / "model.zip", device="cpu")
    obs, _ = env.reset(seed=4)
    state, start, actions = None, np.ones(1, bool), []
    for _ in range(episode.steps):
        action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, bool)
        actions.append(np.clip(action, -1, 1))
        obs, *_ = env.step(actions[-1].astype(np.float32))
    np.testing.assert_allclose(episode.actions, actions, atol=1e-6)
    # The memory matters: the same observation with the state of step 10 or a fresh one acts differently.
    fresh, _ = model.predict(obs, state=None, episode_start=np.ones(1, bool), deterministic=True)
    carried, _ = model.predict(obs, state=state, episode_start=np.zeros(1, bool), deterministic=True)
    assert not np.allclose(fresh, carried)


def test_resume_of_a_recurrent_run_matches_the_uninterrupted_one(tmp_path):
    config = recurrent(total_timesteps=128, checkpoint_every=64)
    run(config, tmp_path / "full")
    run(dataclasses.replace(config, total_timesteps=64), tmp_path / "part")
    run(config, tmp_path / "part", resume=True)
    full = RecurrentPPO.load(tmp_path / "full" / "model.zip", device="cpu").policy.state_dict()
    part = RecurrentPPO.load(tmp_path / "part" / "model.zip", device="cpu").policy.state_dict()
    for key in full:
        np.testing.assert_allclose(full[key].numpy(), part[key].numpy(), atol=1e-6, err_msg=key)


def test_a_recurrent_config_needs_its_section_and_a_rollout_its_batch_fits():
    with pytest.raises(ConfigError, match="recurrent_ppo"):
        AgentConfig.from_dict(tiny_dict(algorithm="recurrent_ppo"))
    data = tiny_dict(algorithm="recurrent_ppo")
    data["recurrent_ppo"] = {**data.pop("ppo"), "batch_size": 1000}
    with pytest.raises(ConfigError, match=r"recurrent_ppo.batch_size \(1000\) exceeds"):
        AgentConfig.from_dict(data)


def test_the_training_measures_its_vecenvs_raw_rate_beside_its_own(tmp_path):
    """throughput_steps: metadata.json has the raw VecEnv's steps/s (a fresh env stepped by the policy)
    and the training's ratio to it; the trained model is the one an unmeasured run saves."""
    import json

    from stable_baselines3 import PPO

    measured = run(AgentConfig.from_dict(tiny_dict(throughput_steps=64)), tmp_path / "measured")
    plain = run(AgentConfig.from_dict(tiny_dict()), tmp_path / "plain")
    meta = json.loads((tmp_path / "measured" / "metadata.json").read_text())
    assert meta["raw_vecenv_steps_per_s"] == measured["raw_vecenv_steps_per_s"] > 0
    assert meta["ratio_to_raw"] == pytest.approx(meta["steps_per_s"] / meta["raw_vecenv_steps_per_s"])
    assert plain["ratio_to_raw"] is None and plain["raw_vecenv_steps_per_s"] is None
    a = PPO.load(tmp_path / "measured" / "model.zip", device="cpu").policy.state_dict()
    b = PPO.load(tmp_path / "plain" / "model.zip", device="cpu").policy.state_dict()
    assert all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)


def test_the_raw_rate_is_measured_when_only_the_reward_is_normalised(tmp_path):
    """normalize_obs false, normalize_reward true (a fine-tuned student's set-up): the VecNormalize holds no
    observation statistics, and the measurement must not ask for them (it did, after 12 minutes of training)."""
    import json

    run(AgentConfig.from_dict(tiny_dict(throughput_steps=64, normalize_obs=False, normalize_reward=True)), tmp_path)
    meta = json.loads((tmp_path / "metadata.json").read_text())
    assert meta["raw_vecenv_steps_per_s"] > 0 and (tmp_path / "model.zip").is_file()
