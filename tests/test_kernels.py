"""The compiled kernels (bilateral_env/kernels.py) against independent NumPy and MuJoCo implementations."""

import copy

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from bilateral_env import kernels
from bilateral_env.arm import posture_difference, quat_mul
from bilateral_env.patient import PatientModel

ZERO = np.zeros(12, np.float32)


# --------------------------------------------------------------------- NumPy reference of one patient tick
def relax_posture(reference: np.ndarray, posture: np.ndarray, fraction: float,
                  difference: np.ndarray | None = None) -> np.ndarray:
    """Move ``reference`` a ``fraction`` of the way toward ``posture`` (slerp for the shoulder), given
    ``difference`` = posture_difference(posture, reference) if it is already known."""
    if difference is None:
        difference = posture_difference(posture, reference)
    step = difference * fraction
    rv = step[..., :3]
    angle = np.linalg.norm(rv, axis=-1, keepdims=True)
    axis = np.where(angle > 1e-12, rv / np.maximum(angle, 1e-300), 0.0)
    dq = np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * axis], axis=-1)
    quat = quat_mul(reference[..., :4], dq)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    return np.concatenate([quat, reference[..., 4:] + step[..., 3:]], axis=-1)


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


def reference_torques(p: PatientModel, hands, q, qd, jac, joints, jac_upper) -> np.ndarray:
    """patient.PatientModel's tick written with the vectorised NumPy helpers of arm.py; advances ``p``."""
    k = min(p.tick, len(p.hand_hist) - 1)
    p.hand_hist[k], p.qd_hist[k] = hands, qd
    if k > 0:
        p.hand_vel_hist[k] = (hands - p.hand_hist[k - 1]) / p.h
    to_eq = posture_difference(q, p.q_eq)
    p.q_eq[:] = relax_posture(p.q_eq, q, p.relax, to_eq)
    tau = -p.stiffness * (1 - p.relax) * to_eq - p.postural * posture_difference(q, p.q_rest)
    swivel, axis = _swivel_angle(joints[:, 0], joints[:, 1], hands)
    p.swivel_rest = np.where(np.isnan(p.swivel_rest), swivel, p.swivel_rest)
    wrapped = (swivel - p.swivel_rest + np.pi) % (2 * np.pi) - np.pi
    tau += np.einsum("rij,ri->rj", jac_upper, -p.swivel_stiffness * wrapped[:, None] * axis)
    qd_del = p.qd_hist[max(k - p.reflex_lag, 0)]
    excess = np.maximum(np.abs(qd_del) - p.spastic_threshold[:, None], 0.0)
    spastic = np.zeros(7, bool)
    spastic[list(kernels.SPASTIC_DOFS)] = True
    tau -= np.where(spastic, p.spastic_gain[:, None] * excess * np.sign(qd_del), 0.0)
    f = (p.tremor_amp * np.sin(p.tremor_omega * k * p.h + p.tremor_phase))[:, None] * p.tremor_dir
    if len(p.intended):
        j, ki = max(k - p.reaction_lag, 0), min(k, len(p.intended) - 1)
        f_vol = _hand_force(p.intended[ki], p.intended_vel[ki], p.hand_hist[j], p.hand_vel_hist[j],
                            p._vol_gains, p.strength)
        f = f + f_vol * (1 + p.force_noise[k])[:, None]
    tau += np.einsum("rij,ri->rj", jac * p.voluntary_mask, f)
    p.tick += 1
    return tau


def _mujoco_readouts(env):
    """The patient's readouts gathered with MuJoCo's own mj_jacSite / mj_jacBody and NumPy indexing."""
    model, data, idx = env.model, env.data, env.idx
    jac, jac_upper = np.zeros((2, 3, 7)), np.zeros((2, 3, 7))
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for r in range(2):
        mujoco.mj_jacSite(model, data, jacp, None, idx.hand_site[r])
        jac[r] = jacp[:, idx.all_arm_dof[r]]
        mujoco.mj_jacBody(model, data, None, jacr, idx.upper_body[r])
        jac_upper[r] = jacr[:, idx.all_arm_dof[r]]
    return (data.site_xpos[idx.hand_site].copy(), data.qpos[idx.all_arm_qpos].copy(),
            data.qvel[idx.all_arm_dof].copy(), jac, data.xpos[idx.arm_chain].copy(), jac_upper)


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
        data.qvel[u.idx.all_arm_dof.ravel()] = rng.normal(0, 1, 14)
        mujoco.mj_forward(u.model, data)
        got = [np.empty_like(x) for x in u._readouts]
        kernels.arm_readouts(data.qpos, data.qvel, data.site_xpos, data.xpos, data.cdof, data.subtree_com,
                             u.idx.all_arm_qpos, u.idx.all_arm_dof, u.idx.hand_site, u.idx.arm_chain, u._arm_root,
                             *got)
        for name, a, b in zip(("hands", "q", "qd", "jac", "joints", "jac_upper"), got, _mujoco_readouts(u)):
            np.testing.assert_allclose(a, b, atol=1e-12, err_msg=name)


def test_patient_kernel_equals_the_numpy_model_over_many_ticks(stepped_env):
    """The compiled tick and the NumPy one, fed the same MuJoCo readouts from a moving episode."""
    u = stepped_env
    compiled, reference = copy.deepcopy(u.patient), copy.deepcopy(u.patient)
    env_copy = copy.deepcopy(u)   # step a copy so the module's env stays untouched
    assert compiled.spastic_gain[1] > 0 and compiled.tremor_amp[1] > 0
    n_ticks = 0
    for _ in range(6):
        env_copy.step(np.random.default_rng(n_ticks).uniform(-1, 1, 12).astype(np.float32))
        for _ in range(5):
            readouts = _mujoco_readouts(env_copy)
            expected = reference_torques(reference, *copy.deepcopy(readouts))
            got = compiled.torques(*readouts).copy()
            np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
            mujoco.mj_step(env_copy.model, env_copy.data, nstep=10)
            n_ticks += 1
    np.testing.assert_allclose(compiled.q_eq, reference.q_eq, atol=1e-13)
    np.testing.assert_array_equal(compiled.swivel_rest, reference.swivel_rest)


def test_hand_force_pulls_toward_the_intention_and_is_bounded():
    out = np.empty(3)
    kernels.hand_force(np.array([0.01, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3), 300.0, 40.0, 30.0, 1.0, out)
    np.testing.assert_allclose(out, [3.0, 0, 0])                     # K (p_int - p), below the bound
    kernels.hand_force(np.array([0.5, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3), 300.0, 40.0, 30.0, 0.4, out)
    np.testing.assert_allclose(np.linalg.norm(out), 0.4 * 30.0)      # bounded by strength x comfortable force
    assert out[0] > 0


def test_spasticity_is_velocity_dependent_above_its_threshold():
    tau = np.zeros(7)
    kernels.spasticity(np.array([0.2, -0.9, 0.0, 1.5, 3.0, 3.0, 3.0]), 2.0, 0.5, tau)
    np.testing.assert_allclose(tau, [0.0, 2.0 * 0.4, 0.0, -2.0 * 1.0, 0.0, 0.0, 0.0])  # wrist/pronation: none


def test_swivel_angle_known_answers():
    """002 eq. 1: 0 with the elbow straight below the shoulder-hand axis, +-90 deg with it out to a side."""
    axis = np.empty(3)
    hand = np.array([0.3, 0.0, 0.0])
    assert abs(kernels.swivel_angle(np.zeros(3), np.array([0.15, 0.0, -0.2]), hand, axis)) < 1e-12
    np.testing.assert_allclose(axis, [1, 0, 0])
    np.testing.assert_allclose(kernels.swivel_angle(np.zeros(3), np.array([0.15, 0.2, 0.0]), hand, axis), np.pi / 2)
    rng = np.random.default_rng(0)
    s, e, h = rng.normal(size=(3, 2, 3))
    expected, _ = _swivel_angle(s, e, h)
    np.testing.assert_allclose([kernels.swivel_angle(s[r], e[r], h[r], axis) for r in range(2)], expected)


def test_sensor_filter_equals_scipy_lfilter():
    from scipy.signal import lfilter

    rng = np.random.default_rng(0)
    force, noise = rng.normal(size=(50, 2, 3)), rng.normal(size=(50, 2, 3))
    tare, bias = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    alpha = 0.1
    state = np.full((2, 3), 0.3)
    reading = (force - tare + bias + noise).reshape(50, 6)
    expected, zf = lfilter([alpha], [1.0, alpha - 1.0], reading, axis=0, zi=state.reshape(1, 6).copy())
    got = kernels.sensor_filter(force, tare, bias, noise, alpha, state)
    np.testing.assert_allclose(got.ravel(), expected[-1], rtol=1e-13)
    np.testing.assert_allclose(state.ravel(), zf[0], rtol=1e-13)


def test_handle_forces_rotate_the_sensor_reading_into_the_world():
    from bilateral_env.arm import quat_to_matrix

    rng = np.random.default_rng(3)
    sens = rng.normal(size=(4, 14))
    quat_idx = np.array([[0, 1, 2, 3], [7, 8, 9, 10]])
    sens[:, quat_idx] /= np.linalg.norm(sens[:, quat_idx], axis=-1, keepdims=True)
    force_idx = np.array([[4, 5, 6], [11, 12, 13]])
    out = np.empty((4, 2, 3))
    kernels.handle_forces(sens, force_idx, quat_idx, out)
    expected = -np.einsum("trij,trj->tri", quat_to_matrix(sens[:, quat_idx]), sens[:, force_idx])
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_arm_angles_equal_the_numpy_decomposition():
    from bilateral_env.arm import angles_to_posture, shoulder_angles

    rng = np.random.default_rng(7)
    sides = np.array([-1.0, 1.0])
    for _ in range(50):
        angles = rng.uniform(-1.2, 1.2, (2, 7))
        postures = np.stack([angles_to_posture(angles[r], sides[r]) for r in range(2)])
        out = np.empty((2, 7))
        kernels.arm_angles(postures, sides, out)
        np.testing.assert_allclose(out, angles, atol=1e-12)   # round trip: Table 1 angles back
        for r in range(2):
            np.testing.assert_allclose(out[r, :3], shoulder_angles(postures[r, :4], sides[r]), atol=1e-14)


# --------------------------------------------------------------------- a whole period against a Python loop
def _python_period(u, q_new):
    """One loop period written with MuJoCo's bindings and NumPy: patient ticks from MuJoCo's own
    Jacobians, the servoj ramp in NumPy, mj_step per substep, then the sensor model with scipy's
    lfilter and the true force. Draws the same random numbers in the same order as the env."""
    from scipy.signal import lfilter

    from bilateral_env.arm import quat_to_matrix

    model, data, idx = u.model, u.data, u.idx
    h, n = model.opt.timestep, u.n_substeps
    arrivals = u._arrivals()
    noise = u.np_random.normal(0.0, u.patient_cfg.sensor.noise_std, (n, 2, 3))
    start, target, t0 = (x.copy() for x in u._ramps)
    phase = (-u.step_count * n) % u.servo_hold
    sens = np.empty((n, model.nsensordata))
    for i in range(n):
        t = u.step_count * u.dt + i * h
        if i % u.neural_hold == 0:
            tau = u.patient.torques(*_mujoco_readouts(u))
            data.qfrc_applied[u.idx.all_arm_dof.ravel()] = tau.ravel()
        tick = u.servo_hold > 1 and i >= phase and (i - phase) % u.servo_hold == 0
        for r in range(2):
            if i == arrivals[r]:
                start[r] = start[r] + (target[r] - start[r]) * max((t - t0[r]) / u.dt, 0.0)
                target[r], t0[r] = q_new[6 * r:6 * r + 6], t
                if u.servo_hold == 1:
                    data.act[u._act_adr[6 * r:6 * r + 6]] = start[r]
                    data.ctrl[idx.actuators[6 * r:6 * r + 6]] = (target[r] - start[r]) / u.dt
        if u.servo_hold > 1 and (tick or i in arrivals):
            for r in range(2):
                data.act[u._act_adr[6 * r:6 * r + 6]] = start[r] + (target[r] - start[r]) * max((t - t0[r]) / u.dt, 0)
                data.ctrl[idx.actuators[6 * r:6 * r + 6]] = 0.0
        mujoco.mj_step(model, data)
        sens[i] = data.sensordata
    force = -np.einsum("trij,trj->tri", quat_to_matrix(sens[:, idx.sens_ft_quat]), sens[:, idx.sens_force])
    reading = (force - u.tare + u.sensor_bias + noise).reshape(n, 6)
    alpha = u._filter_alpha
    filtered, _ = lfilter([alpha], [1.0, alpha - 1.0], reading, axis=0, zi=u._filter_state.reshape(1, 6))
    filtered = filtered[-1].reshape(2, 3)
    true = force[-1] - u.tare
    R = u.mirror.R
    return sens, np.stack([filtered[0], R @ filtered[1]]), np.stack([true[0], R @ true[1]])


@pytest.mark.parametrize("servo_rate", [500.0, 125.0])
def test_compiled_period_equals_a_python_loop(servo_rate):
    """kernels.simulate_period (substeps, patient ticks, servo arrivals, sensing) against _python_period."""
    env = gym.make("BilateralActive-v0", stage=5, servo_rate=servo_rate)
    env.reset(seed=2)
    rng = np.random.default_rng(3)
    for _ in range(7):   # step 7 at 125 Hz: the servo's 8 ms ticks fall off the period's start
        env.step(rng.uniform(-1, 1, 12).astype(np.float32))
    compiled, python = env.unwrapped, copy.deepcopy(env.unwrapped)
    q_new = compiled._robot_targets(compiled.desired + np.array([0.004, -0.002, 0.003]))
    stop = compiled._simulate(q_new)
    sens, measured, true = _python_period(python, q_new)
    assert stop is None
    np.testing.assert_allclose(compiled._sens_buf, sens, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(compiled.data.qpos, python.data.qpos, atol=1e-10)
    np.testing.assert_allclose(compiled.force_obs, measured, atol=1e-7)
    np.testing.assert_allclose(compiled.force_true, true, atol=1e-7)
    assert compiled.patient.tick == python.patient.tick


def test_first_patient_tick_sets_the_swivel_rest_angle():
    """From reset (swivel_rest still NaN) the compiled tick and the NumPy one agree, rest angle included."""
    env = gym.make("BilateralActive-v0", stage=5)
    env.reset(seed=8)
    u = env.unwrapped
    compiled, reference = copy.deepcopy(u.patient), copy.deepcopy(u.patient)
    assert np.all(np.isnan(compiled.swivel_rest))
    readouts = _mujoco_readouts(u)
    np.testing.assert_allclose(compiled.torques(*readouts).copy(), reference_torques(reference, *readouts),
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(compiled.swivel_rest, reference.swivel_rest)
    assert np.all(np.isfinite(compiled.swivel_rest))


def test_robot_targets_put_both_handles_on_dt_and_its_mirror():
    """kernels.robot_targets, checked with pinocchio's FK: the master at DT, the slave at the mirror image."""
    from bilateral_env.scene import HANDLE_ROT_WORLD

    for env_id in ("BilateralActive-v0", "BilateralSelfCooperative-v0"):
        env = gym.make(env_id)
        env.reset(seed=0)
        u = env.unwrapped
        desired = u.desired + np.array([0.01, 0.005, -0.008])
        q = u._robot_targets(desired)
        for r, (role, target) in enumerate((("master", desired), ("slave", u.mirror.to_slave(desired)))):
            p, R = u.kin[role].handle_pose(q[6 * r:6 * r + 6])
            np.testing.assert_allclose(p, target, atol=1e-9)
            np.testing.assert_allclose(R, HANDLE_ROT_WORLD, atol=1e-9)


def test_admittance_period_equals_the_augmented_exponential_with_pinocchios_inertia():
    """kernels.admittance_period against scipy's expm of 000 eq. 2 with Lambda^-1 = J M^-1 J^T from
    pinocchio's CRBA (the slave's rotated into the master's frame), for both arms."""
    import pinocchio as pin
    from scipy.linalg import expm

    env = gym.make("BilateralSelfCooperative-v0")   # the mirror map reverses Y
    env.reset(seed=1)
    u = env.unwrapped
    u.force_obs = np.array([[5.0, -3.0, 8.0], [-2.0, 4.0, 1.0]])
    u.damping = np.array([[500.0, 700.0, 900.0], [300.0, 800.0, 1200.0]])
    u.stiffness = np.array([[100.0, 0.0, 2500.0], [3000.0, 50.0, 0.0]])
    dp0, dv0 = np.array([[0.01, 0.0, -0.02], [0.0, 0.005, 0.0]]), np.array([[0.0, 0.05, 0.0], [0.02, 0.0, -0.01]])
    u.dp, u.dv = dp0.copy(), dv0.copy()
    u._admittance_update()
    for r, role in enumerate(("master", "slave")):
        kin = u.kin[role]
        q = u.data.qpos[u.idx.robot_qpos[role]]
        Jv = kin.base_rot @ pin.computeFrameJacobian(kin.model, kin.data, q, kin.handle_frame,
                                                     pin.LOCAL_WORLD_ALIGNED)[:3]
        M_q = pin.crba(kin.model, kin.data, q)
        Minv = Jv @ np.linalg.solve(np.triu(M_q) + np.triu(M_q, 1).T, Jv.T) / u.configs.admittance.mass_scale
        if r == 1:
            Minv = u.mirror.R @ Minv @ u.mirror.R.T
        aug = np.zeros((9, 9))
        aug[0:3, 3:6] = np.eye(3)
        aug[3:6, 0:3], aug[3:6, 3:6] = -Minv * u.stiffness[r], -Minv * u.damping[r]
        aug[3:6, 6:9] = Minv
        E = expm(aug * u.dt)
        x = E[:6, :6] @ np.concatenate([dp0[r], dv0[r]]) + E[:6, 6:] @ u.force_obs[r]
        np.testing.assert_allclose(u.dp[r], x[:3], rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose(u.dv[r], x[3:], rtol=1e-9, atol=1e-12)
