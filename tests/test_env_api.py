"""The Gymnasium contract of every registered id (Gymnasium's own test_envs.py pattern)."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from conftest import ALL_IDS, PAPER_IDS
from gymnasium.utils.env_checker import check_env as gym_check_env

from bilateral_env import layout, score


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
        terms = [info[f"reward_{t}"] for t in score.TERMS]
        assert reward == sum(terms)
        assert all(t <= 0 for t in terms)   # each term is minus a weighted error (configs/score.yaml)
        errors = {t: info[f"metric_{t}_{u}"] for t, u in score.ERROR_UNITS.items()}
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


def run_to_the_end(env, limit=3000):
    """Zero actions to the episode's end: the number of steps, asserting no watchdog stop on the way."""
    env.reset(seed=0)
    action = np.zeros(layout.ACTION_SIZE, np.float32)
    for k in range(1, limit + 1):
        _, _, term, trunc, info = env.step(action)
        assert not term, info["safety_stop"]
        if trunc:
            return k
    raise AssertionError(f"no truncation in {limit} steps")


@pytest.mark.parametrize(("env_id", "kwargs", "n"), [
    ("BilateralActiveAbduction-v0", {}, 560),   # 4 x (2 x (60/10 s + 1 s blend)) at 10 Hz
    ("BilateralActive-v0", {"exercise": "abduction"}, 560),   # the kwarg sets the length (issue 14)
    ("BilateralActive-v0", {"exercise": "abduction", "control_rate": 5.0}, 280),
])
def test_the_env_truncates_at_its_exercise_end_whatever_kwargs_set_it(env_id, kwargs, n, make_env):
    env = make_env(env_id, **kwargs)
    assert env.spec.max_episode_steps is None   # no TimeLimit: the env's own limit
    assert env.unwrapped.n_nominal == n
    assert run_to_the_end(env) == n


@pytest.mark.parametrize(("limit", "n"), [(7, 7), (2000, 560)])
def test_max_episode_steps_shortens_the_episode_and_cannot_lengthen_the_exercise(limit, n, make_env):
    env = make_env("BilateralActive-v0", exercise="abduction", max_episode_steps=limit)
    assert env.spec.max_episode_steps == limit
    assert run_to_the_end(env) == n


def test_stepping_past_the_exercise_end_needs_a_reset(make_env):
    env = make_env("BilateralActiveAbduction-v0")
    run_to_the_end(env)
    with pytest.raises(gym.error.ResetNeeded, match="'abduction' exercise ended after 560 steps.*env.reset"):
        env.step(np.zeros(layout.ACTION_SIZE, np.float32))
    env.reset(seed=1)   # and a reset starts a new episode
    assert not any(env.step(np.zeros(layout.ACTION_SIZE, np.float32))[2:4])


def test_step_before_reset_raises_gymnasiums_reset_needed():
    env = gym.make("BilateralActive-v0").unwrapped   # no OrderEnforcing wrapper in front of it
    with pytest.raises(gym.error.ResetNeeded, match=r"Cannot call env.step\(\) before calling env.reset\(\)"):
        env.step(np.zeros(layout.ACTION_SIZE, np.float32))
    env.close()


@pytest.mark.parametrize(("env_id", "drawn_path", "drawn_spasms"), [
    ("BilateralActive-v1", True, True), ("BilateralSelfMimic-v0", False, False)])
def test_reset_is_one_start_for_every_seed_and_the_seed_draws_what_follows(env_id, drawn_path, drawn_spasms,
                                                                           make_env):
    """As the class docstring says: the start state is deterministic; the seed draws the sensors' bias,
    the active (and adaptive) patient's intended path, the adaptive patient's spasms, and each step's noise."""
    env = make_env(env_id)
    u = env.unwrapped
    obs0, info0 = env.reset(seed=0)
    bias0, intended0, spasm0 = u.physics.sensors.bias.copy(), u.intended.copy(), u.behaviour.spasm.copy()
    step0 = env.step(np.zeros(layout.ACTION_SIZE, np.float32))[0]
    obs1, info1 = env.reset(seed=1)
    np.testing.assert_array_equal(obs0, obs1)
    assert info0.keys() == info1.keys()
    for key in info0:
        np.testing.assert_array_equal(info0[key], info1[key], err_msg=key)
    assert not np.array_equal(bias0, u.physics.sensors.bias)
    assert np.array_equal(intended0, u.intended) != drawn_path
    assert np.array_equal(spasm0, u.behaviour.spasm) != drawn_spasms
    assert not np.array_equal(step0, env.step(np.zeros(layout.ACTION_SIZE, np.float32))[0])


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

    assert len(STAGE_VARIANT_IDS) == 3 * 3 * len(ENV_IDS)   # v0 (paper), v1 (adaptive) and v2 (spastic)
    stages = default_configs().patient.stages
    for env_id, stage in (("BilateralActive-Stage5-v0", 5), ("BilateralSelfMimic-Stage6-v0", 6)):
        env = gym.make(env_id)
        u = env.unwrapped
        assert u.n_nominal == gym.make(env_id.replace(f"-Stage{stage}", "")).unwrapped.n_nominal
        assert u.options.stage == stage
        env.reset(seed=0)
        assert u.patient.params.spastic_gain[1] == stages[str(stage)].spasticity_gain
        assert u.patient.params.strength[1] == stages[str(stage)].strength


def test_making_a_v0_id_does_not_call_it_out_of_date():
    """v0 (the paper's patient) and v1 (the adaptive one) are two patients, not two versions."""
    import subprocess
    import sys

    script = "import gymnasium as gym, bilateral_env; gym.make('BilateralActive-v0').close()"
    run = subprocess.run([sys.executable, "-W", "default", "-c", script], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "out of date" not in run.stderr
