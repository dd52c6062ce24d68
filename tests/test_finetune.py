"""RL on top of a distilled student (agents/train.py ``init_from``, issue 21 item 3), on tiny budgets: PPO
starts from the student's exact policy and reads the env as the student does; while the critic warms up
the actor does not move, after it it does; the fine-tuned zip loads and acts as a student (its window)."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from test_agents import run as train_run
from test_agents import tiny_dict
from test_distill import tiny as tiny_distill

from agents.config import AgentConfig
from agents.distill import distill
from bilateral_env.config import ConfigError
from engine.agent_file import read_student
from engine.history import StudentObservation
from engine.policies import load_policy
from engine.rollout import rollout


@pytest.fixture(scope="module")
def student(tmp_path_factory):
    out = tmp_path_factory.mktemp("student")
    distill(tiny_distill(iterations=1, steps_per_iteration=200, epochs=5), out)
    return out / "model.zip"


def finetune_dict(student_path, **overrides):
    base = {"env_ids": ["BilateralActiveAbduction-v1"], "init_from": str(student_path), "normalize_obs": False,
            "net_arch": [64, 64], "critic_warmup_steps": 64, "total_timesteps": 192, "checkpoint_every": 64,
            "curve_every": 64}
    return tiny_dict(**{**base, **overrides})


def actor_and_critic(model_path):
    from stable_baselines3 import PPO

    policy = PPO.load(model_path, device="cpu").policy
    state = {k: v.clone() for k, v in policy.state_dict().items()}
    actor_keys, critic_keys = ("mlp_extractor.policy_net", "action_net", "log_std"), ("mlp_extractor.value_net",
                                                                                      "value_net")
    actor = torch.cat([v.flatten() for k, v in state.items() if k.startswith(actor_keys)])
    critic = torch.cat([v.flatten() for k, v in state.items() if k.startswith(critic_keys)])
    return actor, critic


def test_the_wrapped_env_gives_the_window_the_student_acts_on(student):
    """The student's model on the wrapper's observations takes the actions load_policy's student takes."""
    policy = load_policy(student)
    env = gym.make("BilateralActive-v1", subject="S8", stage=5, max_episode_steps=40)
    episode = rollout(env, policy, seed=3)
    wrapped = StudentObservation(gym.make("BilateralActive-v1", subject="S8", stage=5, max_episode_steps=40),
                                 read_student(student))
    obs, _ = wrapped.reset(seed=3)
    actions = []
    for action in episode.actions:
        actions.append(policy.model.predict(obs, deterministic=True)[0])
        obs, *_ = wrapped.step(action.astype(np.float32))
    np.testing.assert_allclose(np.clip(actions, -1, 1), episode.actions, atol=1e-6)
    assert wrapped.observation_space.shape == (read_student(student).size,)


def test_finetuning_starts_from_the_student_keeps_its_actor_while_the_critic_warms_up_then_moves_it(student, tmp_path):
    student_actor, student_critic = actor_and_critic(student)
    warm = tmp_path / "warm"
    train_run(AgentConfig.from_dict(finetune_dict(student, total_timesteps=64)), warm)   # one update, frozen actor
    actor, critic = actor_and_critic(warm / "model.zip")
    assert torch.equal(actor, student_actor)            # the student's actor, untouched by the warm-up update
    assert not torch.allclose(critic, student_critic)   # the critic learned
    tuned = tmp_path / "tuned"
    train_run(AgentConfig.from_dict(finetune_dict(student)), tuned)   # 3 updates: 1 frozen, 2 not
    actor, _ = actor_and_critic(tuned / "model.zip")
    assert not torch.allclose(actor, student_actor)
    # It loads and acts as a student: its window, the student's normalisation.
    policy = load_policy(tuned / "model.zip")
    assert policy.student is not None and policy.student.to_json() == read_student(student).to_json()
    episode = rollout(gym.make("BilateralActive-v1", subject="S9", stage=6, max_episode_steps=30), policy, seed=0)
    assert episode.steps == 30 and np.all(np.abs(episode.actions) <= 1.0)


@pytest.mark.parametrize(("overrides", "named"), [({"algorithm": "sac"}, "algorithm: sac"),
                                                 ({"normalize_obs": True}, "normalize_obs: true"),
                                                 ({"residual": True}, "residual: true"),
                                                 ({"init_from": "no/such/model.zip"}, "does not exist"),
                                                 ({"init_from": None}, "critic_warmup_steps"),
                                                 # the student is active's, on the adaptive patient (v1)
                                                 ({"env_ids": ["BilateralPassive-v1"]},
                                                  r"distilled on the active family of patient v1 \(Bilateral"
                                                  r"Active-v1, BilateralActiveAbduction-v1\); env_ids "
                                                  r"\['BilateralPassive-v1'\]"),
                                                 ({"env_ids": ["BilateralActive-v2"]},
                                                  r"patient v1 .*\['BilateralActive-v2'\] are not among them")])
def test_a_finetuning_config_that_cannot_start_from_the_student_is_refused_naming_why(student, overrides, named):
    data = finetune_dict(student, **overrides)
    if overrides.get("algorithm") == "sac":
        data["sac"] = tiny_dict(algorithm="sac").get("sac") or {
            "learning_rate": 3e-4, "buffer_size": 1000, "learning_starts": 10, "batch_size": 32, "tau": 0.005,
            "gamma": 0.98, "train_freq": 64, "gradient_steps": 1, "ent_coef_init": 0.1, "learn_ent_coef": True,
            "log_std_init": -1.0}
    with pytest.raises(ConfigError, match=named):
        AgentConfig.from_dict(data)


def test_a_student_of_another_net_arch_is_refused_when_the_model_is_built(student, tmp_path):
    with pytest.raises(ConfigError, match="net_arch"):
        train_run(AgentConfig.from_dict(finetune_dict(student, net_arch=[32])), tmp_path / "run")


def test_a_plain_ppo_agent_is_refused_as_the_student_to_fine_tune():
    """init_from names a distilled student: a plain PPO zip (no observation window) is refused at load."""
    plain = Path(__file__).parents[1] / "docs/results/baselines_v2/baseline_spastic_passive_ppo_seed0/model.zip"
    with pytest.raises(ConfigError, match=r"init_from: .*baseline_spastic_passive_ppo_seed0/model.zip is not a "
                                          r"distilled student"):
        AgentConfig.from_dict(finetune_dict(plain, env_ids=["BilateralPassive-v2"]))
