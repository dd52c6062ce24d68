"""Observation v2 (the env's ``observation="v2"``, layout.py): v1's 45 values unchanged, then each
handle's measured velocity and a 1 s force history (bilateral_env/signal_history.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

from bilateral_env import layout

V2 = layout.observation_layout("v2")


def steps(env, n, seed=0):
    """The reset's and n steps' (obs, info) under seeded random actions."""
    rng = np.random.default_rng(1)
    out = [env.reset(seed=seed)]
    for _ in range(n):
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, layout.ACTION_SIZE).astype(np.float32))
        out.append((obs, info))
    return out


def test_v2_begins_with_v1_bit_for_bit(make_env):
    v1 = steps(make_env("BilateralActive-v1", stage=5), 40)
    v2 = steps(make_env("BilateralActive-v1", stage=5, observation="v2"), 40)
    assert v1[0][0].shape == (45,) and v2[0][0].shape == (V2.size,) == (63,)
    for (o1, i1), (o2, i2) in zip(v1, v2):
        np.testing.assert_array_equal(o2[:layout.OBS_SIZE], o1)
        np.testing.assert_array_equal(i2["master"], i1["master"])   # the same episode, not only its view


def test_v2_fields_are_the_handles_velocity_and_the_filtered_force(make_env):
    env = make_env("BilateralActive-v1", stage=5, observation="v2")
    record = steps(env, 30)
    alpha = 1.0 - math.exp(-env.unwrapped.dt / 1.0)
    slow, ms = np.zeros((2, 3)), np.zeros((2, 3))
    for obs, info in record[1:]:
        force = layout.obs_field(obs, "force")
        dforce = layout.obs_field(obs, "dforce")
        slow += alpha * (force - slow)
        ms += alpha * (dforce ** 2 - ms)
        for r, role in enumerate(layout.ROLES):
            np.testing.assert_allclose(obs[V2.slice(role, "velocity")], info["velocity"][r], rtol=1e-6, atol=1e-7)
            np.testing.assert_allclose(obs[V2.slice(role, "force_slow")], slow[r], rtol=1e-5, atol=1e-5)
            np.testing.assert_allclose(obs[V2.slice(role, "dforce_rms")], np.sqrt(ms[r]), rtol=1e-5, atol=1e-5)
    assert np.abs(record[-1][1]["velocity"]).max() > 1e-3   # the handles moved: the check compared something


def test_v2_passes_gymnasiums_checker_and_rejects_an_unknown_version(make_env):
    gym_check_env(make_env("BilateralActive-v1", observation="v2").unwrapped, skip_render_check=True)
    with pytest.raises(ValueError, match="unknown observation version 'v3'"):
        make_env("BilateralActive-v1", observation="v3")
