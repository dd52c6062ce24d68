"""rl-zoo3 (issue 21, item 6): its hyperparameter file builds, for each population id agents/zoo.py
registers, the PPO that agents/train.py builds from that id's baseline config (two independent
constructions of one set-up: baseline_active_ppo.yaml on the v1 patient, baseline_{active,passive,self}_
ppo_v2.yaml on the spastic patient), on the population that config trains on, and a model rl-zoo3 trains
loads through the project's loader."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents import zoo  # registers the population ids
from agents.config import AgentConfig
from agents.population import PopulationEnv

ENV_ID = "BilateralActivePopulation-v1"
every_population = pytest.mark.parametrize("env_id", sorted(zoo.POPULATION_IDS))


def test_a_population_id_per_family_on_the_spastic_patient():
    from bilateral_env import SPASTIC_FAMILIES

    v2 = {AgentConfig.load(config).env_ids for env_id, config in zoo.POPULATION_IDS.items() if env_id.endswith("-v2")}
    assert v2 == set(SPASTIC_FAMILIES.values())


def zoo_model(tmp_path: Path, env_id: str):
    """rl-zoo3's own construction of the model from the hyperparameter file (ExperimentManager)."""
    from rl_zoo3.exp_manager import ExperimentManager

    manager = ExperimentManager(argparse.Namespace(), "ppo", env_id, str(tmp_path / "logs"), eval_freq=-1,
                                seed=0, verbose=0, vec_env_type="dummy", device="cpu",
                                config=str(zoo.HYPERPARAMETER_FILE))
    model, _ = manager.setup_experiment()
    return manager, model


def project_model(tmp_path: Path, env_id: str):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.train import make_env_fn, make_model, normalized

    config = AgentConfig.load(zoo.POPULATION_IDS[env_id])
    venv = normalized(config, DummyVecEnv([make_env_fn(config) for _ in range(config.n_envs)]))
    return config, make_model(config, venv, tmp_path / "tb")


@every_population
def test_the_zoo_file_builds_the_ppo_of_the_baseline_config(tmp_path, env_id):
    manager, theirs = zoo_model(tmp_path, env_id)
    config, ours = project_model(tmp_path, env_id)
    try:
        assert manager.n_envs == theirs.n_envs == ours.n_envs == config.n_envs
        assert manager.n_timesteps == config.total_timesteps
        for name in ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "ent_coef", "vf_coef",
                     "max_grad_norm"):
            assert getattr(theirs, name) == getattr(ours, name), name
        for schedule in ("lr_schedule", "clip_range"):
            assert getattr(theirs, schedule)(1.0) == getattr(ours, schedule)(1.0)
            assert getattr(theirs, schedule)(0.3) == getattr(ours, schedule)(0.3)   # constant, as ours
        assert theirs.policy.net_arch == ours.policy.net_arch
        assert theirs.policy.activation_fn is ours.policy.activation_fn
        assert [p.shape for p in theirs.policy.parameters()] == [p.shape for p in ours.policy.parameters()]
        np.testing.assert_array_equal(theirs.policy.log_std.detach().numpy(), ours.policy.log_std.detach().numpy())
        norm_theirs, norm_ours = theirs.get_vec_normalize_env(), ours.get_vec_normalize_env()
        assert (norm_theirs.norm_obs, norm_theirs.norm_reward, norm_theirs.gamma) == (
            norm_ours.norm_obs, norm_ours.norm_reward, norm_ours.gamma)
    finally:
        theirs.get_env().close()
        ours.get_env().close()


@every_population
def test_the_zoo_id_is_the_configs_population(tmp_path, env_id):
    import gymnasium as gym

    env = gym.make(env_id)
    try:
        population = env
        while not isinstance(population, PopulationEnv):
            population = population.env
        config = AgentConfig.load(zoo.POPULATION_IDS[env_id])
        assert population.env_ids == config.env_ids and population.population == config.population
        env.reset(seed=3)
        env_id, patient = population.current
        assert env_id in config.env_ids and patient.subject in config.population.subjects
        assert patient.stage in config.population.stages
    finally:
        env.close()


@pytest.mark.slow
def test_rl_zoo3_trains_with_the_file_unmodified_and_the_agent_loads(tmp_path):
    from engine.policies import load_policy
    from engine.rollout import rollout_by_id

    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID, "--gym-packages",
               "agents.zoo", "--conf-file", str(zoo.HYPERPARAMETER_FILE), "--vec-env", "dummy", "--num-threads",
               "1", "--seed", "0", "--eval-freq", "-1", "-n", "2048", "-f", str(tmp_path / "logs")]
    subprocess.run(command, check=True, capture_output=True, timeout=900)
    model = next((tmp_path / "logs" / "ppo").glob(f"{ENV_ID}_*/{ENV_ID}.zip"))
    assert (model.parent / ENV_ID / "vecnormalize.pkl").is_file()
    episode = rollout_by_id("BilateralActive-v1", load_policy(str(model)), 0, max_steps=20, subject="S8", stage=5)
    assert episode.steps == 20 and np.isfinite(episode.score)
