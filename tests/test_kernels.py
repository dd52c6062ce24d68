"""The compiled kernels (bilateral_env/kernels.py) against independent NumPy and MuJoCo implementations."""

import copy

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from bilateral_env import kernels
from bilateral_env.arm import posture_difference, relax_posture
from bilateral_env.patient import PatientModel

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
    assert n_ticks == 30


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
