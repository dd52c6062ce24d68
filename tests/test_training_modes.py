"""Paper 002's training modes and programme (bilateral_env/training_modes.py): the schedule, the coupled
eq. 7, unilateral training with the unaffected robot out of the loop, gravity support."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from benchmarks import episodes
from bilateral_env.intention import REST
from bilateral_env.metrics import series_score
from bilateral_env.training_modes import TrainingSetup, handle_weights, session_factor
from controllers.baselines import FuzzyGainScheduler
from engine.experiment import run_experiment

RT, DP_M, DP_S, REST_POINT = (np.array(v, float) for v in ([0.4, -0.2, 0.1], [0.01, 0, 0], [0, 0.02, 0], [1, 2, 3]))


def test_coupling_and_support_fall_by_ten_percent_per_session_to_zero():
    """002 2.3.3-2.3.4: full in the first treatment, 10 % less each, uncoupled and unsupported at the end."""
    expected = [1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.0, 0.0]
    assert [session_factor(s) for s in range(1, 13)] == expected
    for bad in (0, 13, 2.5, True):
        with pytest.raises(ValueError, match="session must be an integer 1..12"):
            session_factor(bad)
    setup = TrainingSetup.validated("bilateral", None, None, 4, has_reference=True)
    assert (setup.coupling, setup.gravity_support, setup.session) == (0.7, 0.7, 4)


@pytest.mark.parametrize("kwargs, message", [
    ({"mode": "unilateral", "has_reference": False}, "unaffected arm leads"),
    ({"session": 2, "coupling": 0.5}, "not both"),
    ({"coupling": 1.5}, r"coupling must be a number in \[0, 1\]"),
    ({"gravity_support": float("nan")}, "gravity_support must be"),
    ({"mode": "unilateral", "coupling": 0.5}, "couples nothing"),
    ({"mode": "mirror"}, "mode must be one of"),
])
def test_bad_training_setups_are_refused_by_name(kwargs, message):
    args = {"mode": "bilateral", "coupling": None, "gravity_support": None, "session": None, "has_reference": True}
    with pytest.raises(ValueError, match=message):
        TrainingSetup.validated(**(args | kwargs))


def test_full_coupling_is_eq7_and_none_leaves_each_arm_on_its_own():
    full = TrainingSetup().desired(RT, DP_M, DP_S, REST_POINT)
    np.testing.assert_array_equal(full, [RT + DP_M + DP_S] * 2)           # 000 eq. 7: one DT for both
    free = TrainingSetup(coupling=0.0).desired(RT, DP_M, DP_S, REST_POINT)
    np.testing.assert_array_equal(free, [RT + DP_M, RT + DP_S])
    half = TrainingSetup(coupling=0.5).desired(RT, DP_M, DP_S, REST_POINT)
    np.testing.assert_allclose(half, [RT + DP_M + 0.5 * DP_S, RT + 0.5 * DP_M + DP_S])
    uni = TrainingSetup(mode="unilateral", coupling=0.0).desired(RT, DP_M, DP_S, REST_POINT)
    np.testing.assert_array_equal(uni, [REST_POINT, RT + DP_S])
    assert handle_weights("bilateral") == (0.5, 0.5) and handle_weights("unilateral") == (0.0, 1.0)


def test_the_default_env_is_bilateral_fully_coupled_and_unsupported(make_env):
    assert make_env("BilateralActive-v1").unwrapped.training == TrainingSetup()


def _run(env, n, policy=None):
    policy = policy or FuzzyGainScheduler()
    obs, info = env.reset(seed=3)
    infos = [info]
    for _ in range(n):
        obs, _, terminated, _, info = env.step(policy.predict(obs)[0])
        infos.append(info)
        assert not terminated
    return infos


def test_unilateral_training_keeps_the_unaffected_robot_out_of_the_loop(make_env):
    env = make_env("BilateralActive-v1", mode="unilateral", stage=6)
    u = env.unwrapped
    q_master_start = u.physics.robot_q()[:6].copy()
    rest = u.reference_path[0]
    infos = _run(env, 120)
    for info in infos[1:]:
        np.testing.assert_array_equal(info["desired"], rest)                  # the master robot holds
        np.testing.assert_array_equal(info["intended"][0], rest)              # the unaffected hand rests
        assert info["phase"][0] == REST and info["effort"][0] == 0.0
    np.testing.assert_allclose(u.q_target[:6], q_master_start, atol=1e-6)
    assert np.max([np.linalg.norm(i["master"] - rest) for i in infos]) < 2e-3
    # The slave's desired path is RT plus its own admittance's motion only: no master term.
    k = u.step_count
    np.testing.assert_allclose(u.mirror.to_master(infos[-1]["desired_slave"]),
                               u.reference_path[k] + u.admittance.dp[1], atol=1e-12)
    assert np.ptp([i["slave"] for i in infos], axis=0).max() > 0.05           # the affected arm trains


def test_bilateral_slave_follows_both_arms_motion(make_env):
    env = make_env("BilateralActive-v1", stage=6)
    _run(env, 60)
    u = env.unwrapped
    dp = u.admittance.dp
    np.testing.assert_allclose(u.desired, [u.reference_path[u.step_count] + dp[0] + dp[1]] * 2, atol=1e-15)


def test_unilateral_rewards_sum_to_the_score_of_the_affected_hand():
    record, series, scores = episodes.run_episode("BilateralActive-v1", FuzzyGainScheduler(), 1, mode="unilateral",
                                                  stage=6)
    metrics = series_score(record)
    assert metrics["score"] == pytest.approx(float(np.sum(series["reward"])), rel=1e-9, abs=1e-12)
    assert scores["score"] == pytest.approx(metrics["score"], rel=1e-9, abs=1e-12)
    bilateral_view = series_score(record | {"mode": "bilateral"})   # the resting hand's errors would count
    assert bilateral_view["metric_intention_mm"] < metrics["metric_intention_mm"]


def _arm_gravcomp(model, role):
    bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(f"{role}_arm")]
    return model.body_gravcomp[bodies]


def test_gravity_support_compensates_the_weight_the_patient_does_not_carry(make_env):
    """Stage 5 carries 70 % of its arm (configs/patient.yaml); support s takes s of the other 30 %, and
    the load the settled arm puts on the slave's handle falls with it (not in exact proportion: the
    settled posture, and so the arm's passive tension, moves with the load)."""
    loads = {}
    for support in (0.0, 0.5, 1.0):
        env = make_env("BilateralPassive-v1", stage=5, gravity_support=support)
        u = env.unwrapped
        assert np.allclose(_arm_gravcomp(u.model, "slave"), 0.7 + 0.3 * support)
        assert np.allclose(_arm_gravcomp(u.model, "master"), 1.0)            # the unaffected arm carries itself
        env.reset(seed=0)                                                     # settled on the start pose
        mujoco.mj_forward(u.model, u.data)
        loads[support] = u.data.sensordata[u.physics.idx.sens_force[1]].copy()   # untared, sensor frame
    unsupported, half = (np.linalg.norm(loads[s] - loads[1.0]) for s in (0.0, 0.5))
    assert unsupported > 1.5 and 0.2 < half < unsupported                    # newtons: a real load, falling


def test_session_sets_both_factors_in_the_env(make_env):
    u = make_env("BilateralActive-v1", session=3).unwrapped
    assert (u.training.coupling, u.training.gravity_support) == (0.8, 0.8)
    with pytest.raises(ValueError, match="unaffected arm leads"):
        gym.make("BilateralSelfMimic-v1", mode="unilateral")


def test_uncoupled_bilateral_training_is_unilateral_for_the_paretic_arm(make_env):
    """With c = 0 the slave follows RT and its own admittance only, as in unilateral training: the
    affected arm moves alike (to the constraint solver's tolerance: MuJoCo solves both arms at once)."""
    slaves = []
    for kwargs in ({"coupling": 0.0}, {"mode": "unilateral"}):
        infos = _run(make_env("BilateralActive-v1", stage=6, **kwargs), 80)
        slaves.append(np.array([i["slave"] for i in infos]))
    np.testing.assert_allclose(slaves[0], slaves[1], atol=1e-6)
    assert np.ptp(slaves[0], axis=0).max() > 0.03


def test_training_modes_report_on_a_tiny_design(tmp_path, monkeypatch, frozen_configs_digest):
    from benchmarks.reports import training_report as tr

    monkeypatch.setattr(tr, "QUICK_SUBJECTS", ("S1",))
    monkeypatch.setattr(tr, "QUICK_SESSIONS", (1, 12))
    monkeypatch.setattr(tr, "ENV_ID", "BilateralActiveAbduction-v1")
    report = tr.training_modes(tmp_path, quick=True, workers=1, progress=False)
    text = report.read_text()
    assert "| elbow range of motion, deg |" in text and "| bilateral | 12 | 0.0 | 0.0 |" in text
    programme = __import__("pandas").read_csv(tmp_path / "programme.csv")
    assert sorted(zip(programme["mode"], programme["session"], programme["coupling"], programme["gravity_support"])) \
        == [("bilateral", 1, 1.0, 1.0), ("bilateral", 12, 0.0, 0.0), ("unilateral", 1, 0.0, 1.0),
            ("unilateral", 12, 0.0, 0.0)]
    assert (tmp_path / "figures" / "modes.png").stat().st_size > 10_000
    again = run_experiment(tr.TRAINING_MODES, tr.design_episodes(True), tmp_path, workers=1, progress=False)
    assert again.attrs == {"episodes_run": 0, "episodes_reused": 6}
