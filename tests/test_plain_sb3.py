"""A plain Stable-Baselines3 zip (trained with SB3 or rl-zoo3, not agents.train) loads as a policy: its
algorithm from its policy class, its observation statistics from the VecNormalize pickle saved beside it
(agents.train's folder layout or rl-zoo3's), its spaces checked against the layout."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import ObservingPolicy

import bilateral_env  # noqa: F401  (registers the ids)
from engine.policies import load_policy
from engine.rollout import rollout_by_id

sb3 = pytest.importorskip("stable_baselines3")


def observations(n=20):
    observer = ObservingPolicy(load_policy("fuzzy"))
    rollout_by_id("BilateralActive-v1", observer, 3, max_steps=n, subject="S9", stage=6)
    return np.array(observer.observations, dtype=np.float32)


def normalised_env():
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("BilateralActive-v1", max_episode_steps=40)]))
    venv.reset()
    for _ in range(30):   # statistics away from the identity
        venv.step(np.zeros((1, 12), np.float32))
    return venv


@pytest.mark.parametrize("zoo_layout", [False, True])
def test_a_plain_ppo_zip_acts_with_the_statistics_saved_beside_it(tmp_path, zoo_layout):
    venv = normalised_env()
    model = sb3.PPO("MlpPolicy", venv, n_steps=16, batch_size=16, device="cpu", seed=0)
    zip_path = tmp_path / ("BilateralActive-v1.zip" if zoo_layout else "agent.zip")
    model.save(zip_path)
    stats = (tmp_path / "BilateralActive-v1" if zoo_layout else tmp_path) / "vecnormalize.pkl"
    stats.parent.mkdir(exist_ok=True)
    venv.save(str(stats))
    obs = observations()
    expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
    actions = np.stack([load_policy(zip_path).predict(o)[0] for o in obs])
    np.testing.assert_allclose(actions, np.clip(expected, -1, 1), atol=1e-6)
    stats.unlink()   # without its statistics it reads the raw observation, as it would be given
    raw, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(np.stack([load_policy(zip_path).predict(o)[0] for o in obs]), np.clip(raw, -1, 1),
                               atol=1e-6)


def test_a_plain_sac_zip_loads_as_sac_and_a_td3_zip_is_refused_by_its_policy(tmp_path):
    env = gym.make("BilateralActive-v1")
    sb3.SAC("MlpPolicy", env, device="cpu", buffer_size=10, seed=0).save(tmp_path / "sac.zip")
    policy = load_policy(tmp_path / "sac.zip")
    assert type(policy.model).__name__ == "SAC"
    sb3.TD3("MlpPolicy", env, device="cpu", buffer_size=10, seed=0).save(tmp_path / "td3.zip")
    with pytest.raises(ValueError, match="td3.*not one of PPO's, SAC's"):
        load_policy(tmp_path / "td3.zip")


@pytest.mark.parametrize("how, name", [("module", "bc_policy.pt"), ("state_dict", "policy.pth")])
def test_a_bare_policy_file_as_imitation_saves_it_acts_with_its_statistics(tmp_path, how, name):
    """The imitation library's BC / DAgger save the SB3 policy alone: ``util.save_policy`` is
    ``torch.save`` of the module (``bc.reconstruct_policy`` loads it back), SB3's own ``BasePolicy.save``
    its state dict; the statistics as ``vec_normalize.pkl`` (imitation's serialize.save_stable_model)."""
    import pickle

    import torch

    venv = normalised_env()
    policy = sb3.PPO("MlpPolicy", venv, n_steps=16, batch_size=16, device="cpu", seed=1).policy
    path = tmp_path / name
    if how == "module":
        torch.save(policy, path)
    else:
        policy.save(str(path))
    with (tmp_path / "vec_normalize.pkl").open("wb") as f:
        pickle.dump(venv, f)
    obs = observations()
    policy.set_training_mode(False)
    expected, _ = policy.predict(venv.normalize_obs(obs), deterministic=True)
    loaded = load_policy(path)
    actions = np.stack([loaded.predict(o)[0] for o in obs])
    np.testing.assert_allclose(actions, np.clip(expected, -1, 1), atol=1e-6)
    episode = rollout_by_id("BilateralActive-v1", loaded, 0, max_steps=10, subject="S8", stage=5)
    assert episode.steps == 10 and np.isfinite(episode.score)


def test_a_policy_file_of_another_layout_or_content_is_refused(tmp_path):
    import torch

    small = gym.make("Pendulum-v1")
    torch.save(sb3.PPO("MlpPolicy", small, n_steps=16, batch_size=16, device="cpu").policy, tmp_path / "pend.pt")
    with pytest.raises(ValueError, match="another observation layout: its observation space has shape"):
        load_policy(tmp_path / "pend.pt")
    torch.save({"weights": [1, 2, 3]}, tmp_path / "dict.pt")
    with pytest.raises(ValueError, match="holds a dict, not a Stable-Baselines3 policy"):
        load_policy(tmp_path / "dict.pt")
    (tmp_path / "text.pt").write_text("not a torch file")
    with pytest.raises(ValueError, match="text.pt is not a saved torch policy"):
        load_policy(tmp_path / "text.pt")
