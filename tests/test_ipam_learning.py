"""The iPAM envs can be learned on (issue 23): constant extremes, the nominal action and uniformly random
actions complete the hand-to-mouth movement without a stop, the bounded demand holds its speed limit,
and PPO trains."""

import gymnasium as gym
import numpy as np
import pytest

import bilateral_env
from bilateral_env.ipam import loop
from bilateral_env.ipam.env import IpamEnv

POLICIES = {
    "all_minus_one": lambda rng, n: -np.ones(12),
    "nominal_zero": lambda rng, n: np.zeros(12),
    "uniform_random": lambda rng, n: rng.uniform(-1.0, 1.0, 12),
}


def _episode(env, policy, seed=0):
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    demand, modes = [], []
    for n in range(env.unwrapped.n_nominal):
        _, reward, terminated, truncated, info = env.step(policy(rng, n).astype(np.float32))
        demand.append(env.unwrapped.last_log.q_demand)
        modes.append(info["mode"])
        assert np.isfinite(reward)
        if terminated or truncated:
            break
    return n + 1, terminated, truncated, info, np.vstack(demand), modes


@pytest.mark.parametrize("env_id", sorted(bilateral_env.IPAM_IDS))
@pytest.mark.parametrize("name", sorted(POLICIES))
def test_actions_complete_the_movement_without_a_stop(env_id, name):
    env = gym.make(env_id)
    steps, terminated, truncated, info, demand, modes = _episode(env, POLICIES[name])
    assert not terminated, info["stop"]
    assert truncated and steps == bilateral_env.IPAM_STEPS and set(modes) == {"run"}
    params = env.unwrapped.params
    speed = np.abs(np.diff(demand, axis=0)) / params.h
    assert np.all(speed <= params.demand_speed * (1 + 1e-9))       # the bound holds ...
    assert np.all(params.demand_speed < params.soft_speed)          # ... below the watchdog's limit


def test_demand_bound_slews_a_step_at_the_speed_limit():
    """A demand 10 deg away is reached at demand_speed per tick, no faster, and no slower."""
    params = loop.tick_params(loop.loop_params(IpamEnv().physics))
    q = np.zeros(6)
    target = np.r_[0.0, 0.0, np.deg2rad([0.0, 10.0, 0.0, 0.0])]
    ticks = 0
    while not np.allclose(q, target, atol=1e-15):
        q_next = loop.bounded_demand(target, q, params)
        assert abs(q_next[3] - q[3]) <= params.demand_speed[3] * params.h * (1 + 1e-12)
        q, ticks = q_next, ticks + 1
    assert ticks == int(np.ceil(np.deg2rad(10.0) / (params.demand_speed[3] * params.h)))


def test_ppo_trains_on_the_ipam_env():
    """SB3 PPO, a tiny budget: the rollouts under the initial (random) policy stop nowhere, their
    rewards are finite and negative (a tracking cost), and an update changes the policy."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    class Watch(BaseCallback):
        def __init__(self):
            super().__init__()
            self.stops, self.rewards = [], []

        def _on_step(self) -> bool:
            self.stops += [info["stop"] for info in self.locals["infos"] if info["stop"] is not None]
            self.rewards += list(self.locals["rewards"])
            return True

    env = gym.make("IpamHandToMouth-v1")
    model = PPO("MlpPolicy", env, n_steps=80, batch_size=40, n_epochs=2, seed=0, device="cpu")
    before = [p.detach().clone() for p in model.policy.parameters()]
    watch = Watch()
    model.learn(total_timesteps=160, callback=watch)
    assert len(watch.rewards) == 160 and watch.stops == []
    assert np.all(np.isfinite(watch.rewards)) and np.all(np.asarray(watch.rewards) < 0.0)
    assert any(not torch.equal(a, b) for a, b in zip(before, model.policy.parameters()))
