"""The simulated patient (issue 2 section 6)."""

import gymnasium as gym
import numpy as np
import pytest

from bilateral_env import layout
from bilateral_env.anthropometry import subject_rng
from bilateral_env.intention import active_deviation
from bilateral_env.patient import ActiveIntention, PatientConfig
from bilateral_env.trajectories import ExercisesConfig, square_path

ZERO = np.zeros(layout.ACTION_SIZE, np.float32)


def test_active_deviation_is_smooth_bounded_and_seeded():
    cfg = ActiveIntention(amplitude_range=(0.03, 0.06), bump_duration_range=(3.0, 8.0), bumps_per_minute=4.0,
                          out_of_plane_fraction=0.2, wobble_rms=0.0, wobble_frequency=0.4)
    t = np.arange(0, 104, 0.02)
    d1 = active_deviation(t, cfg, 0.05, (0, 2), np.random.default_rng(1))
    d2 = active_deviation(t, cfg, 0.05, (0, 2), np.random.default_rng(1))
    d3 = active_deviation(t, cfg, 0.05, (0, 2), np.random.default_rng(2))
    np.testing.assert_array_equal(d1, d2)
    assert not np.array_equal(d1, d3)
    norm = np.linalg.norm(d1, axis=1)
    assert norm.max() <= 0.05 + 1e-12 and norm.max() > 0.02
    assert np.abs(np.diff(d1, axis=0)).max() / 0.02 < 0.05 * np.pi / 3.0 + 1e-9  # |d'| <= A pi / T_min
    assert np.abs(d1[:, 1]).max() < np.abs(d1[:, [0, 2]]).max()      # mostly in the exercise plane


def test_subject_traits_do_not_depend_on_the_episode_seed():
    assert subject_rng("S3").uniform() == subject_rng("S3").uniform() != subject_rng("S4").uniform()


def test_self_protocol_intention_is_the_square_and_is_reported():
    env = gym.make("BilateralSelfMimic-v0")
    _, info0 = env.reset(seed=0)
    u = env.unwrapped
    sq = ExercisesConfig.load().square
    start = info0["desired"]
    for _ in range(35):
        info = env.step(ZERO)[-1]
    t = u.patient.tick * u.physics.neural_dt
    expected = start + square_path(np.array([t]), sq, -1.0)[0]
    np.testing.assert_allclose(info["intended"][0], expected, atol=1e-9)
    np.testing.assert_allclose(info["intended"][1], expected, atol=1e-9)  # mimic: same path, master frame


def test_passive_patient_intends_the_reference():
    env = gym.make("BilateralPassive-v0")
    env.reset(seed=0)
    for _ in range(20):
        info = env.step(ZERO)[-1]
    assert len(env.unwrapped.patient.params.intended) == 0  # no voluntary effort
    np.testing.assert_allclose(info["intended"][0], info["reference"], atol=2e-3)


def test_active_patient_pushes_the_trajectory_away_from_the_reference():
    """Paper 000 Tables 4 and 6: under the fuzzy scheduler the trajectory deviation D grows from ~1 mm
    RMS (passive) to ~9 mm (active), because the patient pushes toward an intention off the reference."""
    from controllers.baselines import FuzzyGainScheduler

    dev = {}
    for env_id in ("BilateralPassive-v0", "BilateralActive-v0"):
        env = gym.make(env_id, subject="S5", stage=7)
        obs, _ = env.reset(seed=0)
        policy, d = FuzzyGainScheduler(), []
        for _ in range(env.unwrapped.n_nominal):
            obs, *_, info = env.step(policy.predict(obs)[0])
            d.append(np.linalg.norm(info["reference"] - info["master"]))
        dev[env_id] = np.sqrt(np.mean(np.square(d)))
    assert dev["BilateralActive-v0"] > 2.0 * dev["BilateralPassive-v0"]


def test_stage_presets_order_the_affected_arm():
    cfg = PatientConfig.load()
    s5, s6, s7 = (cfg.stage(s) for s in (5, 6, 7))
    assert s5.strength < s6.strength < s7.strength
    assert s5.spasticity_gain > s6.spasticity_gain > s7.spasticity_gain == 0.0
    with pytest.raises(ValueError, match="stage"):
        cfg.stage(4)


def test_motor_noise_has_the_configured_size_and_correlation():
    from bilateral_env.patient import motor_noise

    x = motor_noise(200_000, 0.15, 0.15, 0.02, np.random.default_rng(0))
    assert x.std() == pytest.approx(0.15, rel=0.03)
    lag = int(round(0.15 / 0.02))  # one correlation time later the autocorrelation is 1/e
    r = np.corrcoef(x[:-lag, 0], x[lag:, 0])[0, 1]
    assert r == pytest.approx(np.exp(-lag * 0.02 / 0.15), abs=0.02)


def test_subject_traits_stay_in_their_ranges():
    from bilateral_env.patient import subject_traits

    variation = PatientConfig.load().subject_variation
    traits = [subject_traits(variation, f"S{i}") for i in range(1, 11)]
    for name in ("hand_stiffness_factor", "relax_time_factor", "force_noise_factor"):
        lo, hi = getattr(variation, name)
        values = [t[name] for t in traits]
        assert all(lo <= v <= hi for v in values) and len(set(values)) == 10


def test_wobble_has_its_rms_in_the_exercise_plane_and_starts_at_rest():
    from bilateral_env.intention import wobble

    t = np.arange(0, 400, 0.02)
    w = wobble(t, 0.006, 0.4, (0, 2), np.random.default_rng(3))
    assert np.all(w[0] == 0) and np.all(w[:, 1] == 0)
    rms = np.sqrt(np.mean(w[len(t) // 10:, [0, 2]] ** 2, axis=0))
    np.testing.assert_allclose(rms, 0.006, rtol=0.35)   # random phases: the RMS of 6 sinusoids varies


