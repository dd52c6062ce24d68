"""Paper 004's system (bilateral_env/ipam): arm model, eq. 4-6, Table IV, stops, replay, env contract."""

import dataclasses

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import bilateral_env
from bilateral_env.config import ConfigError, replace_checked
from bilateral_env.ipam import arm_model as am
from bilateral_env.ipam import control, loop, movement, watchdog
from bilateral_env.ipam.env import OBS_SIZE, IpamEnv, obs_slice, table_iv_action
from bilateral_env.ipam.episode import run_fixed, run_policy, tracking_errors
from bilateral_env.ipam.physics import IpamPhysics, default_config, subject_arm


@pytest.fixture(scope="module")
def physics():
    cfg = default_config()
    return IpamPhysics(cfg, subject_arm("P50M"), cfg.arm.rest_q)


def _random_q(rng, n):
    return rng.uniform([-0.03, -0.03, -0.5, -0.3, -0.8, -1.4], [0.03, 0.03, 1.0, 1.5, 0.8, 0.9], (n, 6))


def test_fk_and_jacobian_match_mujoco(physics):
    """004 eq. 2-3 against MuJoCo's own kinematics of the scene's joints (site positions, mj_jacSite)."""
    m, d = physics.model, mujoco.MjData(physics.model)
    for q in _random_q(np.random.default_rng(0), 20):
        d.qpos[physics.arm_qpos] = q
        mujoco.mj_forward(m, d)
        J, p = np.empty((6, 6)), np.empty(6)
        am.orthosis_jacobian(q, physics.arm, J, p)
        assert np.abs(p - d.site_xpos[physics.arm_sites].ravel()).max() < 1e-9
        for r, site in enumerate(physics.arm_sites):
            jac = np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jac, None, site)
            assert np.abs(jac[:, physics.arm_dof] - J[3 * r:3 * r + 3]).max() < 1e-9


def test_fk_geometry_invariants():
    """Independent of the DH code's composition: the orthoses sit at L_u2 from the shoulder and at L_l
    from the elbow whatever the rotations; d1 lifts, d2 moves forward; theta4 = 90 deg points the arm forward."""
    arm = am.arm_params(0.3, 0.24, 0.22)
    p = np.empty(6)
    for q in _random_q(np.random.default_rng(1), 10):
        q[:2] = 0
        am.orthosis_positions(q, arm, p)
        assert abs(np.linalg.norm(p[:3]) - 0.24) < 1e-12
        elbow = p[:3] * 0.3 / 0.24          # on the upper arm's line, beyond the upper orthosis
        assert abs(np.linalg.norm(p[3:] - elbow) - 0.22) < 1e-12
    am.orthosis_positions(np.array([0.1, 0.2, 0, np.pi / 2, 0, 0]), arm, p)
    assert np.allclose(p[:3], [0.2 + 0.24, 0, 0.1], atol=1e-12)


def test_jt_ik_converges_on_reachable_and_reports_unreachable():
    arm = am.arm_params(0.304, 0.243, 0.234)
    rng = np.random.default_rng(2)
    for q in _random_q(rng, 5):
        target = np.empty(6)
        am.orthosis_positions(q, arm, target)
        assert am.stable_gain_bound(q, arm) > 0.5
        q_ik, residual, iters = am.jt_ik(target, q + rng.normal(0, 0.02, 6), arm, 0.5, 1e-7, 400000)
        assert residual < 1e-7 and iters < 400000
        assert np.abs(q_ik - q).max() < 1e-3
    # Orthoses 0.5 m apart: the lower can be at most L_u1 - L_u2 + L_l = 0.295 m from the upper, so the
    # least-squares best leaves (0.5 - 0.295) / sqrt(2) on the 6-vector: reported, not converged.
    far = np.array([0.0, 0.0, -1.0, 0.0, 0.0, -1.5])
    _, residual, iters = am.jt_ik(far, np.zeros(6), arm, 0.5, 1e-6, 20000)
    assert iters == 20000 and residual == pytest.approx((0.5 - 0.295) / np.sqrt(2), abs=2e-3)


def test_joint_forces_are_virtual_work():
    """004 eq. 6: qF . dq = 0F . dP for a small motion."""
    arm = am.arm_params(0.304, 0.243, 0.234)
    q, dq = np.array([0.01, 0.0, 0.2, 0.7, -0.3, 0.4]), np.full(6, 1e-7)
    force = np.random.default_rng(3).normal(0, 20, 6)
    a, b = np.empty(6), np.empty(6)
    am.orthosis_positions(q, arm, a)
    am.orthosis_positions(q + dq, arm, b)
    assert abs(am.joint_forces(q, arm, force) @ dq - force @ (b - a)) < 1e-10


def test_eq5_step_response_is_the_analytic_first_order_lag():
    """x(t) = F / k (1 - exp(-k t / c)) exactly at every 2 ms tick (ZOH of a held step)."""
    c, k, h, force = np.array([80.0, 14.3]), np.array([1e4, 171.9]), 0.002, np.array([30.0, 5.0])
    x, xs = np.zeros(2), []
    for _ in range(500):
        x = control.admittance_tick(x, force, c, k, h)
        xs.append(x)
    t = np.arange(1, 501) * h
    for j in range(2):
        assert np.abs(np.array(xs)[:, j] - control.step_response(t, force[j], c[j], k[j])).max() < 1e-12
    assert abs(xs[-1][0] - force[0] / k[0]) < 1e-12


def test_table_iv_levels():
    cfg = default_config().assistance
    high_c, high_k = cfg.table_iv(control.case_assistance(1))
    for case, joint in ((2, am.SHOULDER_FLEXION), (3, am.ELBOW)):
        c, k = cfg.table_iv(control.case_assistance(case))
        assert k[joint] == pytest.approx(0.1 * high_k[joint], rel=1e-12)       # low = 10 % stiffness
        assert np.array_equal(np.delete(k, joint), np.delete(high_k, joint))
        assert np.array_equal(c, high_c)                                       # damping constant
    assert high_k[2] == pytest.approx(3.0 * 180 / np.pi) and high_c[0] == 80.0 and high_k[0] == 1e4
    u = table_iv_action(default_config(), 2)
    c, k = cfg.gains(u[:6], u[6:])
    assert np.allclose(k, cfg.table_iv(control.case_assistance(2))[1], rtol=1e-6)
    assert u[6 + am.SHOULDER_FLEXION] == pytest.approx(0.0, abs=1e-6) and u[6 + am.ELBOW] == pytest.approx(1.0)


def test_soft_stop_profile_respects_deceleration():
    v, decel, h = np.array([0.3, -0.1, 2.0, -1.5, 0.0, 0.7]), np.full(6, 5.0), 0.002
    vs = [v]
    while np.any(vs[-1]):
        vs.append(watchdog.soft_stop_velocity(vs[-1], decel, h))
    dv = np.abs(np.diff(vs, axis=0)) / h
    assert dv.max() <= 5.0 + 1e-9
    assert len(vs) - 1 == int(np.ceil(2.0 / (5.0 * h) - 1e-9))   # stops as soon as the limit allows


def _physics_with(watchdog_overrides):
    cfg = default_config()
    cfg = dataclasses.replace(cfg, watchdog=replace_checked(cfg.watchdog, watchdog_overrides))
    return IpamPhysics(cfg, subject_arm("P50M"), movement.Movement.load().q[0])


def _run_case1(physics, n_ticks, offset=0.0):
    physics.reset()
    state = loop.LoopState.start(physics)
    c, k = physics.cfg.assistance.table_iv(control.case_assistance(1))
    rec = movement.Movement.load()
    loop.run_ticks(physics, state, loop.loop_params(physics, watchdog_on=False), np.repeat(rec.q[:1], 150, 0), c, k)
    t = np.arange(1, n_ticks + 1) * physics.dt
    return state, loop.run_ticks(physics, state, loop.loop_params(physics), rec.at(t + offset), c, k)


def test_soft_stop_in_the_loop_decelerates_within_limit():
    physics = _physics_with({"soft_force": 30.0})   # the arm's weight alone exceeds it on the move
    state, log = _run_case1(physics, 1000)
    assert state.mode == watchdog.SOFT and state.done, state.reason
    start = int(np.flatnonzero(log.mode == watchdog.SOFT)[0])
    v = np.diff(log.q_demand[start - 1:], axis=0) / physics.dt
    decel = physics.cfg.watchdog.per_joint(physics.cfg.watchdog.soft_decel)
    assert np.all(np.abs(np.diff(v, axis=0)) / physics.dt <= decel + 1e-6)
    assert np.all(v[-1] == 0.0)


def test_hard_stop_freezes_the_robots_at_once():
    physics = _physics_with({"robot_speed_fraction": 0.1})   # a UR5 joint beyond 0.31 rad/s: critical
    state, log = _run_case1(physics, 1500)
    assert state.mode == watchdog.HARD and "speed" in state.reason
    start = int(np.flatnonzero(log.mode == watchdog.HARD)[0])
    assert start > 0 and not np.array_equal(log.robot_cmd[start - 1], log.robot_cmd[start])
    assert np.all(log.robot_cmd[start:] == log.robot_cmd[start])   # zero velocity command from the event tick


def test_patient_stop_returns_to_rest():
    env = IpamEnv(patient_stop_time=1.5)
    env.reset(seed=0)
    action = table_iv_action(env.cfg, 1)
    for _ in range(60):
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    assert terminated and info["stop"]["kind"] == "patient_stop"
    assert np.abs(info["q_demand"] - env.cfg.arm.rest_q).max() < 1e-12
    expected = 1.5 + env.cfg.patient_stop.duration
    assert expected - 0.1 <= info["stop"]["time"] <= expected + 0.1


@pytest.mark.parametrize("env_id", ["IpamHandToMouth-P05F-v1", "IpamHandToMouth-P95M-v1"])
def test_recorded_movement_replays_on_percentile_arms(env_id):
    """004 IV.B.4: the P50M recording, replayed in arm coordinates on the 5th and 95th percentile arms,
    is tracked at high assistance (Table IV case 1) as well as on the arm it was recorded on."""
    env = gym.make(env_id)
    u = env.unwrapped
    assert u.physics.arm.upper_arm != pytest.approx(0.304, abs=0.01)
    env.reset(seed=0)
    action, errors = table_iv_action(u.cfg, 1), []
    for _ in range(u.n_nominal):
        _, _, terminated, truncated, info = env.step(action)
        errors.append(np.rad2deg(info["q_true"] - info["q_prescribed"])[2:])
        assert not terminated
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    assert rms.max() < 15.0 and rms[am.ELBOW - 2] < 5.0


def test_env_contract():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("IpamHandToMouth-v1")
    assert env.unwrapped.n_nominal == bilateral_env.IPAM_STEPS and env.spec.max_episode_steps is None
    check_env(env.unwrapped, skip_render_check=True)
    with pytest.raises(ValueError, match="NaN"):
        env.reset(seed=0)
        env.step(np.full(12, np.nan))
    runs = []
    for _ in range(2):
        env.reset(seed=5)
        rng, out = np.random.default_rng(0), []
        for _ in range(4):
            obs, reward, *_, info = env.step(rng.uniform(-1, 1, 12).astype(np.float32))
            assert reward == info["reward_tracking"] + info["reward_stop"]
            out += [obs, reward, info["q_true"]]
        runs.append(out)
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a, b)
    assert not np.shares_memory(obs, env.unwrapped.physics.data.qpos)


def test_movement_yaml_round_trip_and_validation(tmp_path):
    rec = movement.Movement.load()
    again = movement.Movement.from_plain(__import__("yaml").safe_load(rec.to_yaml()))
    assert np.abs(again.q - rec.q).max() < 1e-8 and again.rate == rec.rate
    assert rec.duration == pytest.approx(8.0)
    bad = rec.to_plain() | {"speed": 1}
    with pytest.raises(ConfigError, match="keys"):
        movement.Movement.from_plain(bad)
    with pytest.raises(ConfigError, match="finite"):
        movement.Movement("x", 50.0, np.full((3, 6), np.nan))


def test_a_movement_recorded_with_the_robots_passive_replays_on_percentile_arms():
    """004 IV.A.1: the therapist moves the arm while iPAM is passive (eq. 5, K = 0: the robots yield,
    so the cuffs carry little force); the recording is eq. 4's estimate, off the true arm only by the
    cuffs' deflection; replayed at high assistance on the 5th and 95th percentile arms, it is tracked."""
    cfg = default_config()
    physics = IpamPhysics(cfg, subject_arm("P50M"), cfg.arm.rest_q)
    recorded, extra = movement.record_passive(physics, 8.0, 50.0)
    assert recorded.q.shape == (401, 6) and extra["peak_force"] < cfg.watchdog.soft_force / 2
    rotations = np.rad2deg(recorded.q - extra["q_true"])[:, 2:]
    assert np.abs(rotations).max() < 10.0 and np.sqrt(np.mean(rotations**2)) < 5.0
    assert np.rad2deg(np.ptp(extra["q_true"][:, am.ELBOW])) > 60.0     # the therapist did move the arm
    for subject in ("P05F", "P95M"):
        episode = run_fixed(IpamEnv(subject=subject, movement=recorded), table_iv_action(cfg, 1), seed=0)
        rms, _ = tracking_errors(episode.q_true, episode.q_prescribed)
        assert episode.stop is None and rms[2:].max() < 15.0 and rms[am.ELBOW] < 5.0


def test_joint_space_fuzzy_scheduler_is_table_1_on_each_rotation():
    """controllers/joint_fuzzy.py: no force gives U = 0, the geometric middle of Table IV's assistance
    (A = sqrt(0.1)); a growing push lowers it, a release raises it; d1, d2 and c stay at Table IV's."""
    from controllers.joint_fuzzy import JointFuzzyScheduler

    cfg = default_config()
    scheduler = JointFuzzyScheduler(cfg)
    obs = np.zeros(OBS_SIZE)
    force = obs_slice("joint_force")

    def gains(obs):
        action = scheduler.predict(obs.astype(np.float32))[0].astype(np.float64)
        return cfg.assistance.gains(action[:6], action[6:])

    c, k = gains(obs)                                   # t / T = 0: the episode's first observation
    c_iv, k_high = cfg.assistance.table_iv(np.ones(6))
    np.testing.assert_allclose(c, c_iv, rtol=1e-6)
    np.testing.assert_allclose(k[:2], k_high[:2], rtol=1e-6)
    np.testing.assert_allclose(k[2:], k_high[2:] * np.sqrt(0.1), rtol=1e-6)
    obs[-1], obs[force] = 0.1, 0.5 * np.asarray(cfg.fuzzy.force_range)     # a push, growing from 0
    _, k_push = gains(obs)
    obs[-1], obs[force] = 0.2, 0.1 * np.asarray(cfg.fuzzy.force_range)     # released
    _, k_release = gains(obs)
    assert np.all(k_push[2:] < k[2:]) and np.all(k_release[2:] > k_push[2:])
    np.testing.assert_allclose(k_push[:2], k_high[:2], rtol=1e-6)


def test_joint_space_fuzzy_completes_hand_to_mouth_without_a_stop():
    from controllers.joint_fuzzy import JointFuzzyScheduler

    env = IpamEnv()
    scheduler = JointFuzzyScheduler(env.cfg)
    episode = run_policy(env, lambda obs: scheduler.predict(obs)[0], seed=0)
    assert episode.stop is None and episode.steps == env.n_nominal


def test_ipam_episodes_end_with_their_movement_and_need_a_reset():
    """The env truncates at the end of the movement it was made with, whatever its length; a step
    before reset, or past the end, raises Gymnasium's ResetNeeded."""
    from gymnasium.error import ResetNeeded

    recorded = movement.Movement.load()
    short = movement.Movement("first_1s", recorded.rate, recorded.q[:51], recorded.source)
    env = gym.make("IpamHandToMouth-v1", movement=short)
    with pytest.raises(ResetNeeded, match="before calling env.reset"):
        env.unwrapped.step(np.zeros(12, np.float32))
    env.reset(seed=0)
    action, flags = table_iv_action(env.unwrapped.cfg, 1), []
    for _ in range(env.unwrapped.n_nominal):
        _, _, terminated, truncated, _ = env.step(action)
        flags.append((terminated, truncated))
    assert env.unwrapped.n_nominal == 10 and flags == [(False, False)] * 9 + [(False, True)]
    with pytest.raises(ResetNeeded, match="movement is over after 10 steps"):
        env.unwrapped.step(action)
