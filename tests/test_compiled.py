"""The compiled models (patient, sensors, arm angles, the period's substep loop, IK, admittance) against
independent NumPy, scipy, MuJoCo and pinocchio implementations."""

import copy

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from crosscheck_models import posture_difference, quat_to_matrix, relax_posture, shoulder_angles

from bilateral_env.arm import angles_to_posture, arm_angles
from bilateral_env.patient import (
    SPASTIC_DOFS,
    ArmReadouts,
    PatientModel,
    arm_readouts,
    hand_force,
    patient_torques,
    shoulder_hand_swivel,
    spasticity,
)
from bilateral_env.sensors import handle_forces, sensor_filter
from bilateral_env.substeps import MjViews

ZERO = np.zeros(12, np.float32)


# --------------------------------------------------------------------- NumPy reference of one patient tick
def _swivel_angle(shoulder, elbow, hand):
    axis = hand - shoulder
    axis = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    e = elbow - shoulder
    d = np.array([0.0, 0.0, -1.0])
    dxe = np.cross(d, e)
    cos_part = e @ d - (axis @ d) * np.einsum("ri,ri->r", e, axis)
    return np.arctan2(np.einsum("ri,ri->r", axis, dxe), cos_part), axis


def _hand_force(p_int, v_int, p_hand, v_hand, gains, strength):
    stiffness, damping, max_force = gains
    f = (stiffness * (p_int - p_hand) + damping * (v_int - v_hand)) * strength[:, None]
    norm = np.linalg.norm(f, axis=1, keepdims=True)
    return f * np.minimum(1.0, max_force * strength[:, None] / np.maximum(norm, 1e-12))


def reference_torques(patient: PatientModel, hands, q, qd, jac, joints, jac_upper, gravcomp=None) -> np.ndarray:
    """patient.patient_torques written with vectorised NumPy (tests/crosscheck_models.py); advances ``patient``."""
    p, s = patient.params, patient.state
    k = min(patient.tick, len(s.hand_hist) - 1)
    s.hand_hist[k], s.qd_hist[k] = hands, qd
    if k > 0:
        s.hand_vel_hist[k] = (hands - s.hand_hist[k - 1]) / p.h
    to_eq = posture_difference(q, s.q_eq)
    s.q_eq[:] = relax_posture(s.q_eq, q, p.relax[:, None], to_eq)
    tau = -p.stiffness * (1 - p.relax[:, None]) * to_eq - p.postural * posture_difference(q, p.q_rest)
    swivel, axis = _swivel_angle(joints[:, 0], joints[:, 1], hands)
    s.swivel_rest[:] = np.where(np.isnan(s.swivel_rest), swivel, s.swivel_rest)
    if p.swivel_mirror != 0.0:   # the affected arm's tone holds the unaffected arm's swivel, mirrored
        s.swivel_rest[1] = p.swivel_mirror * swivel[0]
    wrapped = (swivel - s.swivel_rest + np.pi) % (2 * np.pi) - np.pi
    tau += np.einsum("rij,ri->rj", jac_upper, -p.swivel_stiffness * wrapped[:, None] * axis)
    qd_del = s.qd_hist[max(k - p.reflex_lag, 0)]
    excess = np.maximum(np.abs(qd_del) - p.spastic_threshold[:, None], 0.0)
    spastic = np.zeros(7, bool)
    spastic[list(SPASTIC_DOFS)] = True
    tau -= np.where(spastic, p.spastic_gain[:, None] * excess * np.sign(qd_del), 0.0)
    f = (p.tremor_amp * np.sin(p.tremor_omega * k * p.h + p.tremor_phase))[:, None] * p.tremor_dir
    if len(p.intended):
        j, ki = max(k - p.reaction_lag, 0), min(k, len(p.intended) - 1)
        seen_p = p.intrinsic * hands + (1 - p.intrinsic) * s.hand_hist[j]   # intrinsic share: no delay
        seen_v = p.intrinsic * s.hand_vel_hist[k] + (1 - p.intrinsic) * s.hand_vel_hist[j]
        f_vol = _hand_force(p.intended[ki], p.intended_vel[ki], seen_p, seen_v,
                            (p.hand_stiffness, p.hand_damping, p.max_force), p.strength * p.capacity[k])
        f = f + f_vol * ((1 + p.force_noise[k]) * p.effort[k])[:, None]
    tau += np.einsum("rij,ri->rj", jac * p.voluntary_mask, f) + p.spasm[k][:, None] * p.spasm_dofs
    patient.tick += 1
    return tau


def compiled_torques(patient: PatientModel, *readouts) -> np.ndarray:
    """patient.patient_torques on the given readouts; advances ``patient``."""
    patient_torques(patient.tick, ArmReadouts(*readouts), patient.params, patient.state)
    patient.tick += 1
    return patient.state.tau.copy()


def _mujoco_readouts(env):
    """The patient's readouts gathered with MuJoCo's own mj_jacSite / mj_jacBody and NumPy indexing."""
    model, data, idx = env.model, env.data, env.physics.idx
    jac, jac_upper = np.zeros((2, 3, 7)), np.zeros((2, 3, 7))
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for r in range(2):
        mujoco.mj_jacSite(model, data, jacp, None, idx.hand_site[r])
        jac[r] = jacp[:, idx.all_arm_dof[r]]
        mujoco.mj_jacBody(model, data, None, jacr, idx.upper_body[r])
        jac_upper[r] = jacr[:, idx.all_arm_dof[r]]
    return (data.site_xpos[idx.hand_site].copy(), data.qpos[idx.all_arm_qpos].copy(),
            data.qvel[idx.all_arm_dof].copy(), jac, data.xpos[idx.arm_chain].copy(), jac_upper,
            data.qfrc_gravcomp[idx.all_arm_dof].copy())


@pytest.fixture(scope="module", params=["BilateralActive-v0", "BilateralPassive-v0"])
def stepped_env(request):
    env = gym.make(request.param, stage=5)   # stage 5: spasticity and tremor are on
    env.reset(seed=4)
    rng = np.random.default_rng(1)
    for _ in range(15):
        env.step(rng.uniform(-1, 1, 12).astype(np.float32))
    return env.unwrapped


def test_arm_readouts_equal_mujocos_jacobians(stepped_env):
    u = stepped_env
    rng = np.random.default_rng(2)
    data = u.data
    for _ in range(5):
        data.qvel[u.physics.idx.all_arm_dof.ravel()] = rng.normal(0, 1, 14)
        mujoco.mj_forward(u.model, data)
        got = ArmReadouts.empty()
        arm_readouts(MjViews.of(u.model, data), u.physics.idx.arms, got)
        for name, a, b in zip(ArmReadouts._fields, got, _mujoco_readouts(u)):
            np.testing.assert_allclose(a, b, atol=1e-12, err_msg=name)


def test_patient_kernel_equals_the_numpy_model_over_many_ticks(stepped_env):
    """The compiled tick and the NumPy one, fed the same MuJoCo readouts from a moving episode."""
    u = stepped_env
    compiled, reference = copy.deepcopy(u.patient), copy.deepcopy(u.patient)
    env_copy = copy.deepcopy(u)   # step a copy so the module's env stays untouched
    assert compiled.params.spastic_gain[1] > 0 and compiled.params.tremor_amp[1] > 0
    n_ticks, stopped = 0, False
    for _ in range(6):
        if not stopped:   # a protective stop is final (issue 23); mj_step below keeps the arms moving
            stopped = env_copy.step(np.random.default_rng(n_ticks).uniform(-1, 1, 12).astype(np.float32))[2]
        for _ in range(5):
            readouts = _mujoco_readouts(env_copy)
            expected = reference_torques(reference, *copy.deepcopy(readouts))
            got = compiled_torques(compiled, *readouts)
            np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
            mujoco.mj_step(env_copy.model, env_copy.data, nstep=10)
            n_ticks += 1
    np.testing.assert_allclose(compiled.state.q_eq, reference.state.q_eq, atol=1e-13)
    np.testing.assert_array_equal(compiled.state.swivel_rest, reference.state.swivel_rest)


def test_hand_force_pulls_toward_the_intention_and_is_bounded():
    out = np.empty(3)
    hand_force(np.array([0.01, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3), 300.0, 40.0, 30.0, 1.0, out)
    np.testing.assert_allclose(out, [3.0, 0, 0])                     # K (p_int - p), below the bound
    hand_force(np.array([0.5, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3), 300.0, 40.0, 30.0, 0.4, out)
    np.testing.assert_allclose(np.linalg.norm(out), 0.4 * 30.0)      # bounded by strength x comfortable force
    assert out[0] > 0


def test_spasticity_is_velocity_dependent_above_its_threshold():
    tau = np.zeros(7)
    spasticity(np.array([0.2, -0.9, 0.0, 1.5, 3.0, 3.0, 3.0]), 2.0, 0.5, tau)
    np.testing.assert_allclose(tau, [0.0, 2.0 * 0.4, 0.0, -2.0 * 1.0, 0.0, 0.0, 0.0])  # wrist/pronation: none


def test_shoulder_hand_swivel_known_answers():
    """002 eq. 1: 0 with the elbow straight below the shoulder-hand axis, +-90 deg with it out to a side."""
    axis = np.empty(3)
    hand = np.array([0.3, 0.0, 0.0])
    assert abs(shoulder_hand_swivel(np.zeros(3), np.array([0.15, 0.0, -0.2]), hand, axis)) < 1e-12
    np.testing.assert_allclose(axis, [1, 0, 0])
    np.testing.assert_allclose(shoulder_hand_swivel(np.zeros(3), np.array([0.15, 0.2, 0.0]), hand, axis), np.pi / 2)
    rng = np.random.default_rng(0)
    s, e, h = rng.normal(size=(3, 2, 3))
    expected, _ = _swivel_angle(s, e, h)
    np.testing.assert_allclose([shoulder_hand_swivel(s[r], e[r], h[r], axis) for r in range(2)], expected)


def test_sensor_filter_equals_scipy_lfilter():
    from scipy.signal import lfilter

    rng = np.random.default_rng(0)
    force, noise = rng.normal(size=(50, 2, 3)), rng.normal(size=(50, 2, 3))
    tare, bias = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    alpha = 0.1
    state = np.full((2, 3), 0.3)
    reading = (force - tare + bias + noise).reshape(50, 6)
    expected, zf = lfilter([alpha], [1.0, alpha - 1.0], reading, axis=0, zi=state.reshape(1, 6).copy())
    got = sensor_filter(force, tare, bias, noise, alpha, state)
    np.testing.assert_allclose(got.ravel(), expected[-1], rtol=1e-13)
    np.testing.assert_allclose(state.ravel(), zf[0], rtol=1e-13)


def test_handle_forces_rotate_the_sensor_reading_into_the_world():
    rng = np.random.default_rng(3)
    sens = rng.normal(size=(4, 14))
    quat_idx = np.array([[0, 1, 2, 3], [7, 8, 9, 10]])
    sens[:, quat_idx] /= np.linalg.norm(sens[:, quat_idx], axis=-1, keepdims=True)
    force_idx = np.array([[4, 5, 6], [11, 12, 13]])
    out = np.empty((4, 2, 3))
    handle_forces(sens, force_idx, quat_idx, out)
    expected = -np.einsum("trij,trj->tri", quat_to_matrix(sens[:, quat_idx]), sens[:, force_idx])
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_arm_angles_equal_the_numpy_decomposition():
    rng = np.random.default_rng(7)
    sides = np.array([-1.0, 1.0])
    for _ in range(50):
        angles = rng.uniform(-1.2, 1.2, (2, 7))
        postures = np.stack([angles_to_posture(angles[r], sides[r]) for r in range(2)])
        out = np.empty((2, 7))
        arm_angles(postures, sides, out)
        np.testing.assert_allclose(out, angles, atol=1e-12)   # round trip: Table 1 angles back
        for r in range(2):
            np.testing.assert_allclose(out[r, :3], shoulder_angles(postures[r, :4], sides[r]), atol=1e-14)


# --------------------------------------------------------------------- a whole period against a Python loop
def _python_period(env, q_new):
    """One loop period written with MuJoCo's bindings and NumPy: patient ticks from MuJoCo's own
    Jacobians, the servoj ramp in NumPy, mj_step per substep, then the sensor model with scipy's
    lfilter and the true force. Draws the same random numbers in the same order as the physics."""
    from scipy.signal import lfilter

    from bilateral_env.servo import arrival_substeps

    physics, model, data = env.physics, env.model, env.data
    idx, ramps, sensors = physics.idx, physics.ramps, physics.sensors
    h, n, dt, hold = model.opt.timestep, physics.n_substeps, physics.dt, physics.servo_hold
    arrivals = arrival_substeps(physics.configs.physics.link, env.np_random, h, n)
    noise = sensors.draw_noise(env.np_random, n)
    start, target, t0 = ramps.start.copy(), ramps.target.copy(), ramps.t0.copy()
    phase = (-env.step_count * n) % hold
    sens = np.empty((n, model.nsensordata))
    for i in range(n):
        t = env.step_count * dt + i * h
        if i % physics.neural_hold == 0:
            tau = reference_torques(env.patient, *_mujoco_readouts(env))
            data.qfrc_applied[idx.all_arm_dof.ravel()] = tau.ravel()
        tick = hold > 1 and i >= phase and (i - phase) % hold == 0
        for r in range(2):
            act = idx.act_adr[6 * r:6 * r + 6]
            if i == arrivals[r]:
                start[r] = start[r] + (target[r] - start[r]) * max((t - t0[r]) / dt, 0.0)
                target[r], t0[r] = q_new[6 * r:6 * r + 6], t
                if hold == 1:
                    data.act[act] = start[r]
                    data.ctrl[idx.actuators[6 * r:6 * r + 6]] = (target[r] - start[r]) / dt
        if hold > 1 and (tick or i in arrivals):
            for r in range(2):
                data.act[idx.act_adr[6 * r:6 * r + 6]] = start[r] + (target[r] - start[r]) * max((t - t0[r]) / dt, 0)
                data.ctrl[idx.actuators[6 * r:6 * r + 6]] = 0.0
        mujoco.mj_step(model, data)
        sens[i] = data.sensordata
    force = -np.einsum("trij,trj->tri", quat_to_matrix(sens[:, idx.sens_ft_quat]), sens[:, idx.sens_force])
    reading = (force - sensors.tare + sensors.bias + noise).reshape(n, 6)
    alpha = sensors.alpha
    filtered, _ = lfilter([alpha], [1.0, alpha - 1.0], reading, axis=0, zi=sensors.filter_state.reshape(1, 6))
    filtered = filtered[-1].reshape(2, 3)
    true = force[-1] - sensors.tare
    R = env.mirror.R
    return sens, np.stack([filtered[0], R @ filtered[1]]), np.stack([true[0], R @ true[1]])


def _period_inputs(env):
    offset = np.array([0.004, -0.002, 0.003])
    return env.physics.robot_targets(env.desired + offset, env.mirror.R, env.mirror.t, env.q_target,
                                     env.q_target_previous)


@pytest.mark.parametrize("servo_rate", [500.0, 125.0])
def test_compiled_period_equals_a_python_loop(servo_rate):
    """substeps.simulate_period (substeps, patient ticks, servo arrivals, sensing) against _python_period."""
    env = gym.make("BilateralActive-v0", stage=5, servo_rate=servo_rate)
    env.reset(seed=2)
    rng = np.random.default_rng(3)
    for _ in range(7):   # step 7 at 125 Hz: the servo's 8 ms ticks fall off the period's start
        env.step(rng.uniform(-1, 1, 12).astype(np.float32))
    compiled, python = env.unwrapped, copy.deepcopy(env.unwrapped)
    q_new = _period_inputs(compiled)
    result = compiled.physics.simulate_period(q_new, compiled.step_count, compiled.patient, compiled.mirror.R,
                                              compiled.np_random)
    sens, measured, true = _python_period(python, q_new)
    assert result.stop is None
    np.testing.assert_allclose(compiled.physics.substep_sensordata, sens, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(compiled.data.qpos, python.data.qpos, atol=1e-10)
    np.testing.assert_allclose(result.force_measured, measured, atol=1e-7)
    np.testing.assert_allclose(result.force_true, true, atol=1e-7)
    assert compiled.patient.tick == python.patient.tick


def test_first_patient_tick_sets_the_swivel_rest_angle():
    """From reset (swivel_rest still NaN) the compiled tick and the NumPy one agree, rest angle included."""
    env = gym.make("BilateralActive-v0", stage=5)
    env.reset(seed=8)
    u = env.unwrapped
    compiled, reference = copy.deepcopy(u.patient), copy.deepcopy(u.patient)
    assert np.all(np.isnan(compiled.state.swivel_rest))
    readouts = _mujoco_readouts(u)
    np.testing.assert_allclose(compiled_torques(compiled, *readouts), reference_torques(reference, *readouts),
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(compiled.state.swivel_rest, reference.state.swivel_rest)
    assert np.all(np.isfinite(compiled.state.swivel_rest))


def test_patient_kernel_with_the_transmitted_swivel_equals_the_numpy_model():
    """swivel_target: transmitted (002 2.3): the affected arm's tone target is minus the unaffected arm's
    swivel, every tick, in the compiled tick as in the NumPy one."""
    env = gym.make("BilateralActive-v0", stage=5, patient={"passive": {"swivel_target": "transmitted"}})
    env.reset(seed=8)
    u = env.unwrapped
    assert u.patient.params.swivel_mirror == -1.0
    compiled, reference = copy.deepcopy(u.patient), copy.deepcopy(u.patient)
    for _ in range(4):
        readouts = _mujoco_readouts(u)
        np.testing.assert_allclose(compiled_torques(compiled, *readouts), reference_torques(reference, *readouts),
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_array_equal(compiled.state.swivel_rest, reference.state.swivel_rest)
        joints, hands = readouts[4], readouts[0]
        unaffected = shoulder_hand_swivel(joints[0, 0], joints[0, 1], hands[0], np.empty(3))
        assert compiled.state.swivel_rest[1] == -unaffected
        mujoco.mj_step(u.model, u.data, nstep=10)


def test_robot_targets_put_both_handles_on_their_targets_the_slaves_mirrored():
    """robots.robot_targets, checked with pinocchio's FK: the master at desired[0], the slave at the mirror
    image of desired[1] (both DT under 000 eq. 7; apart in unilateral or partly coupled training)."""
    from bilateral_env.scene import HANDLE_ROT_WORLD

    for env_id in ("BilateralActive-v0", "BilateralSelfCooperative-v0"):
        env = gym.make(env_id)
        env.reset(seed=0)
        u = env.unwrapped
        desired = u.desired + np.array([[0.01, 0.005, -0.008], [-0.006, 0.004, 0.009]])   # each robot its own
        q = u.physics.robot_targets(desired, u.mirror.R, u.mirror.t, u.q_target, u.q_target_previous)
        for r, (role, target) in enumerate((("master", desired[0]), ("slave", u.mirror.to_slave(desired[1])))):
            p, R = u.physics.kin[role].handle_pose(q[6 * r:6 * r + 6])
            np.testing.assert_allclose(p, target, atol=1e-9)
            np.testing.assert_allclose(R, HANDLE_ROT_WORLD, atol=1e-9)


def test_admittance_period_equals_the_augmented_exponential_with_pinocchios_inertia():
    """admittance.admittance_period against scipy's expm of 000 eq. 2 with Lambda^-1 = J M^-1 J^T from
    pinocchio's CRBA (the slave's rotated into the master's frame), for both arms."""
    import pinocchio as pin
    from scipy.linalg import expm

    from bilateral_env.admittance import AdmittanceState

    env = gym.make("BilateralSelfCooperative-v0")   # the mirror map reverses Y
    env.reset(seed=1)
    u = env.unwrapped
    physics = u.physics
    force = np.array([[5.0, -3.0, 8.0], [-2.0, 4.0, 1.0]])
    damping = np.array([[500.0, 700.0, 900.0], [300.0, 800.0, 1200.0]])
    stiffness = np.array([[100.0, 0.0, 2500.0], [3000.0, 50.0, 0.0]])
    dp0, dv0 = np.array([[0.01, 0.0, -0.02], [0.0, 0.005, 0.0]]), np.array([[0.0, 0.05, 0.0], [0.02, 0.0, -0.01]])
    state = AdmittanceState()
    state.dp, state.dv = dp0.copy(), dv0.copy()
    mass_scale = u.configs.admittance.mass_scale
    state.advance(physics.inverse_apparent_masses(), u.mirror.R, mass_scale, force, damping, stiffness, u.dt)
    for r, role in enumerate(("master", "slave")):
        kin = physics.kin[role]
        q = u.data.qpos[physics.idx.robot_qpos[role]]
        Jv = kin.base_rot @ pin.computeFrameJacobian(kin.model, kin.data, q, kin.handle_frame,
                                                     pin.LOCAL_WORLD_ALIGNED)[:3]
        M_q = pin.crba(kin.model, kin.data, q)
        Minv = Jv @ np.linalg.solve(np.triu(M_q) + np.triu(M_q, 1).T, Jv.T) / mass_scale
        if r == 1:
            Minv = u.mirror.R @ Minv @ u.mirror.R.T
        aug = np.zeros((9, 9))
        aug[0:3, 3:6] = np.eye(3)
        aug[3:6, 0:3], aug[3:6, 3:6] = -Minv * stiffness[r], -Minv * damping[r]
        aug[3:6, 6:9] = Minv
        E = expm(aug * u.dt)
        x = E[:6, :6] @ np.concatenate([dp0[r], dv0[r]]) + E[:6, 6:] @ force[r]
        np.testing.assert_allclose(state.dp[r], x[:3], rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose(state.dv[r], x[3:], rtol=1e-9, atol=1e-12)
