"""The Gymnasium contract of every registered id (Gymnasium's own test_envs.py pattern)."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from conftest import ALL_IDS, PAPER_IDS
from gymnasium.utils.env_checker import check_env as gym_check_env

from bilateral_env import layout, metrics


def _rollout(env, n_steps, seed=3):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    out = [obs]
    for _ in range(n_steps):
        action = rng.uniform(-1, 1, layout.ACTION_SIZE).astype(np.float32)
        obs, reward, term, trunc, info = env.step(action)
        out += [obs, np.float64(reward), info["desired"], info["master"], info["slave"], info["force"]]
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_gymnasium_check_env(env_id):
    env = gym.make(env_id).unwrapped
    gym_check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id).unwrapped
    sb3_check_env(env, warn=True)
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_same_seed_same_actions_bit_identical(env_id):
    a = _rollout(gym.make(env_id), 15)
    b = _rollout(gym.make(env_id), 15)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


def test_different_seeds_differ():
    a = _rollout(gym.make("BilateralActive-v0"), 10, seed=1)
    b = _rollout(gym.make("BilateralActive-v0"), 10, seed=2)
    assert not all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("env_id", PAPER_IDS)
def test_pickle_round_trip_continues_identically(env_id):
    env = gym.make(env_id)
    env.reset(seed=5)
    action = np.full(layout.ACTION_SIZE, 0.3, np.float32)
    for _ in range(3):
        env.step(action)
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(3):
        o1, r1, *_ = env.step(action)
        o2, r2, *_ = clone.step(action)
        assert np.array_equal(o1, o2) and r1 == r2


def test_observation_shares_no_memory_with_mjdata(make_env):
    env = make_env("BilateralActive-v0")
    obs, info = env.reset(seed=0)
    obs, *_, info = env.step(np.zeros(layout.ACTION_SIZE, np.float32))
    data = env.unwrapped.data
    arrays = [getattr(data, name) for name in ("qpos", "qvel", "act", "ctrl", "sensordata", "site_xpos",
                                               "xpos", "qfrc_applied")]
    outputs = [obs] + [v for v in info.values() if isinstance(v, np.ndarray)]
    for out in outputs:
        for arr in arrays:
            assert not np.shares_memory(out, arr)


@pytest.mark.parametrize("env_id", PAPER_IDS)
def test_reward_equals_sum_of_its_terms(env_id, make_env):
    env = make_env(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(5):
        _, reward, _, _, info = env.step(rng.uniform(-1, 1, layout.ACTION_SIZE).astype(np.float32))
        terms = [info[f"reward_{t}"] for t in metrics.TERMS]
        assert reward == sum(terms)
        assert all(t <= 0 for t in terms)   # each term is minus a weighted error (configs/score.yaml)
        errors = {t: info[f"metric_{t}_{u}"] for t, u in metrics.ERROR_UNITS.items()}
        assert all(e >= 0 for e in errors.values())


def test_observation_layout_matches_env_state(make_env):
    env = make_env("BilateralActive-v0")
    env.reset(seed=0)
    action = np.zeros(layout.ACTION_SIZE, np.float32)
    action[layout.ACTION_SIZE // 2:] = 0.5   # the slave's delta B and delta K
    obs, *_, info = env.step(action)
    u = env.unwrapped
    assert obs.shape == (layout.OBS_SIZE,) and obs.dtype == np.float32
    np.testing.assert_allclose(layout.obs_field(obs, "damping"), info["damping"], rtol=1e-6)
    np.testing.assert_allclose(layout.obs_field(obs, "stiffness"), info["stiffness"], rtol=1e-6)
    adm = u.configs.admittance
    b_lo, b_hi = adm.damping_range
    np.testing.assert_allclose(info["damping"][1], b_lo * (b_hi / b_lo) ** 0.75)   # U = 0.5: 3/4 of the log range
    np.testing.assert_allclose(info["stiffness"][0], np.sqrt(np.prod(adm.stiffness_range)))   # U = 0
    np.testing.assert_allclose(layout.obs_field(obs, "track_err")[0], info["desired"] - info["master"], atol=1e-6)


def test_episode_truncates_at_the_exercise_length_and_never_terminates_without_a_stop(make_env):
    env = make_env("BilateralActiveAbduction-v0")
    env.reset(seed=0)
    n = env.spec.max_episode_steps
    assert n == env.unwrapped.n_nominal == 560  # 4 x (2 x (60/10 s + 1 s blend)) at 10 Hz
    action = np.zeros(layout.ACTION_SIZE, np.float32)
    for i in range(n):
        _, _, term, trunc, info = env.step(action)
        assert not term, info["safety_stop"]
        assert trunc == (i == n - 1)


def test_stepping_past_the_exercise_is_refused(make_env):
    env = make_env("BilateralActive-v0", exercise="abduction")  # 560-step exercise under a 1040-step limit
    env.reset(seed=0)
    action = np.zeros(layout.ACTION_SIZE, np.float32)
    for _ in range(560):
        env.step(action)
    with pytest.raises(ValueError, match="max_episode_steps=560"):
        env.step(action)


def test_roles_swap_with_a_ur5_master(make_env):
    """000 II.A: the roles of the two robots can be switched."""
    env = make_env("BilateralActive-v0", master="ur5")
    env.reset(seed=0)
    u = env.unwrapped
    assert (u.physics.kin["master"].name, u.physics.kin["slave"].name) == ("ur5", "ur10")
    assert u.model.body("master_upper_arm_link").mass[0] == pytest.approx(8.393)   # UR5 link 2
    for _ in range(100):
        _, _, terminated, _, info = env.step(np.zeros(layout.ACTION_SIZE, np.float32))
        assert not terminated, info["safety_stop"]
    assert np.linalg.norm(info["desired"] - info["master"]) < 0.005


def test_cb3_servo_at_125_hz_tracks_worse_than_500_hz(make_env):
    """The 125 Hz servoj holds each target 8 ms: a larger master error than the 500 Hz servo."""
    errors = {}
    for rate in (500.0, 125.0):
        env = make_env("BilateralPassive-v0", servo_rate=rate)
        env.reset(seed=0)
        e = [np.linalg.norm(info["desired"] - info["master"]) for info in
             (env.step(np.zeros(layout.ACTION_SIZE, np.float32))[-1] for _ in range(200))]
        errors[rate] = np.sqrt(np.mean(np.square(e)))
    assert errors[125.0] > errors[500.0]
    assert errors[125.0] < 0.005  # still tracks (mm-level)


def test_stage_variants_are_registered_ids():
    """Patient variants are ids (STYLE.md 8): each base id at each Brunnstrom stage, with the stage's
    arm profile (configs/patient.yaml stages) and the base id's length."""
    from bilateral_env import ENV_IDS, STAGE_VARIANT_IDS
    from bilateral_env.physics import default_configs

    assert len(STAGE_VARIANT_IDS) == 3 * 2 * len(ENV_IDS)   # v0 (paper patient) and v1 (adaptive)
    stages = default_configs().patient.stages
    for env_id, stage in (("BilateralActive-Stage5-v0", 5), ("BilateralSelfMimic-Stage6-v0", 6)):
        env = gym.make(env_id)
        base = gym.spec(env_id.replace(f"-Stage{stage}", ""))
        assert env.spec.max_episode_steps == base.max_episode_steps
        u = env.unwrapped
        assert u.options.stage == stage
        env.reset(seed=0)
        assert u.patient.params.spastic_gain[1] == stages[str(stage)].spasticity_gain
        assert u.patient.params.strength[1] == stages[str(stage)].strength
