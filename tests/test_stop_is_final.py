"""A protective stop is final until reset (issue 23): the step after ``terminated=True`` raises
``ResetNeeded`` in every registered env, as it does after truncation."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import registry
from gymnasium.error import ResetNeeded

import bilateral_env
from bilateral_env.ipam.env import table_iv_action

BILATERAL_IDS = sorted(set(bilateral_env.ENV_IDS) | set(bilateral_env.ADAPTIVE_IDS) | set(bilateral_env.SPASTIC_IDS)
                       | set(bilateral_env.STAGE_VARIANT_IDS))
IPAM_IDS = sorted(bilateral_env.IPAM_IDS)
# The stage variants share the env class and its stop path with their base ids: run them slow.
STAGE_IDS = set(bilateral_env.STAGE_VARIANT_IDS)


def test_the_lists_cover_every_registered_id():
    ours = {env_id for env_id, spec in registry.items()
            if spec.entry_point in (bilateral_env.ENTRY_POINT, bilateral_env.IPAM_ENTRY_POINT)}
    assert ours == set(BILATERAL_IDS) | set(IPAM_IDS)


def _trip_bilateral(env):
    """A force limit below zero: the first substep trips it, whatever the handle force (the limits
    outlive reset: the next reset's episode gets the env's own back)."""
    physics = env.unwrapped.physics
    limits = physics.limits
    physics.limits = limits._replace(force=-1.0)
    return lambda: setattr(physics, "limits", limits)


def _trip_ipam(env):
    """A 1 N soft force limit: the arm's weight on the orthoses exceeds it in the first tick (reset
    rebuilds the loop's parameters from the config)."""
    u = env.unwrapped
    u.params = dataclasses.replace(u.params, watchdog=dataclasses.replace(u.params.watchdog, soft_force=1.0))
    return lambda: None


def _step_until_stop(env, trip, action) -> dict:
    env.reset(seed=0)
    undo = trip(env)
    _, _, terminated, truncated, info = env.step(action)
    assert terminated and not truncated
    with pytest.raises(ResetNeeded, match="stop"):
        env.step(action)
    undo()
    env.reset(seed=0)   # reset clears the stop: the next episode runs
    _, _, terminated, _, _ = env.step(action)
    assert not terminated
    return info


@pytest.mark.parametrize("env_id", [i if i not in STAGE_IDS else pytest.param(i, marks=pytest.mark.slow)
                                    for i in BILATERAL_IDS])
def test_bilateral_step_after_a_stop_raises(env_id):
    env = gym.make(env_id)
    info = _step_until_stop(env, _trip_bilateral, np.zeros(env.action_space.shape, np.float32))
    assert info["safety_stop"].startswith("force")
    env.close()


@pytest.mark.parametrize("env_id", IPAM_IDS)
def test_ipam_step_after_a_stop_raises(env_id):
    env = gym.make(env_id)
    info = _step_until_stop(env, _trip_ipam, table_iv_action(env.unwrapped.cfg, 1))
    stop = info["stop"]
    assert stop["kind"] == "soft_stop" and info["mode"] == "soft_stop"
    assert "N >" in stop["reason"] and stop["reason"].endswith("> 1 N")   # quantity, value, limit, unit
    env.close()
