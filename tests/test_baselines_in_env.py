"""Issue 3: each baseline policy runs a full episode of every env without a safety stop, and the fuzzy
scheduler's gains move when the patient pushes and stay nominal when nobody does."""

import gymnasium as gym
import numpy as np
import pytest
from conftest import ALL_IDS

from controllers.baselines import FuzzyGainScheduler
from controllers.registry import make_policy


@pytest.mark.parametrize("policy_name", ["fuzzy", "fixed", "stiff"])
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_full_episode_without_a_safety_stop(env_id, policy_name):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    policy = make_policy(policy_name)
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        steps += 1
        assert not terminated, f"{policy_name} stopped at step {steps}: {info['safety_stop']}"
        if truncated:
            break
    assert steps == env.unwrapped.n_nominal


def test_fuzzy_gains_stay_nominal_without_force_and_move_under_a_push():
    env = gym.make("BilateralPassive-v0", patient={"sensor": {"noise_std": 0.0, "bias_std": 0.0}})
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    adm = u.configs.admittance
    policy = FuzzyGainScheduler()
    obs[:] = 0.0  # an observation with no force and no force rate
    action = policy.predict(obs)[0]
    info = env.step(action)[-1]
    # U = 0 of Table 1 is the nominal B0, K0, expressed in the env's action coordinates (float32)
    np.testing.assert_allclose(info["damping"], adm.damping_nominal, rtol=1e-5)
    np.testing.assert_allclose(info["stiffness"], adm.stiffness_nominal, rtol=1e-5)
    u.data.xfrc_applied[u.model.body("master_handle").id, :3] = [0.0, 0.0, 20.0]
    for _ in range(5):
        obs, *_, info = env.step(policy.predict(obs)[0])
    assert info["stiffness"][0, 2] < adm.stiffness_nominal - 100.0   # yields along the push (000 II.B)
    assert info["damping"][0, 2] < adm.damping_nominal
