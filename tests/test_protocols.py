"""Paper 000 eq. (7), the mirror maps (II.C.3) and the sign of the admittance (Fig. 8(c)), through the env."""

import gymnasium as gym
import numpy as np
import pytest

from bilateral_env import layout
from bilateral_env.protocols import PROTOCOLS, SAGITTAL_REFLECTION, get_protocol

ZERO = np.zeros(layout.ACTION_SIZE, np.float32)


def _push(env, role, force, steps):
    """Apply a constant external force (world, N) on a handle, as a patient's push would."""
    u = env.unwrapped
    body = u.model.body(f"{role}_handle").id
    u.data.xfrc_applied[body, :3] = force
    infos = [env.step(ZERO)[-1] for _ in range(steps)]
    u.data.xfrc_applied[body, :3] = 0.0
    return infos


def test_zero_human_force_gives_dt_equal_rt():
    """000 eq. (7), first case: MF = SF = 0 -> DT = RT, exactly."""
    env = gym.make("BilateralPassive-v0")
    env.reset(seed=0)
    u = env.unwrapped
    for _ in range(30):
        u.force_obs[:] = 0.0  # the loop reads no force
        info = env.step(ZERO)[-1]
        np.testing.assert_array_equal(info["desired"], info["reference"])


def test_push_up_on_master_moves_dt_up():
    """000 Fig. 8(c): a force along +z on the master handle bends DT along +z (robot yields)."""
    env = gym.make("BilateralPassive-v0", patient={"sensor": {"noise_std": 0.0, "bias_std": 0.0}})
    env.reset(seed=0)
    infos = _push(env, "master", [0.0, 0.0, 30.0], 30)
    last = infos[-1]
    assert last["force_measured"][0, 2] > 20.0          # the F/T sensor reads the push with its sign
    dz = last["desired"][2] - last["reference"][2]
    assert dz > 0.005                                   # about f / K once the admittance settles
    k = last["stiffness"][0, 2]
    assert dz == pytest.approx(last["force_measured"][0, 2] / k, rel=0.5)
    assert abs(last["desired"][0] - last["reference"][0]) < 0.3 * dz


@pytest.mark.parametrize("env_id, y_sign", [("BilateralSelfCooperative-v0", -1.0), ("BilateralSelfMimic-v0", +1.0)])
def test_mirror_map_of_the_self_protocols(env_id, y_sign):
    """Self-cooperative reverses Y, self-mimic moves both handles the same way (000 II.C.3, Fig. 6(d,e))."""
    env = gym.make(env_id, patient={"voluntary": {"max_force": 1e-6}, "sensor": {"noise_std": 0.0, "bias_std": 0.0}})
    _, info0 = env.reset(seed=0)
    infos = _push(env, "master", [0.0, 12.0, 0.0], 15)
    d_master = infos[-1]["desired"] - info0["desired"]
    d_slave = infos[-1]["desired_slave"] - info0["desired_slave"]
    assert d_master[1] > 0.005
    np.testing.assert_allclose(d_slave, d_master * np.array([1.0, y_sign, 1.0]), atol=1e-12)
    # and the slave robot follows its target
    np.testing.assert_allclose(infos[-1]["slave"] - info0["slave"], d_slave, atol=3e-3)


def test_slave_force_enters_dt_through_the_mirror_map():
    """ST change: a push on the slave moves DT (in the master's frame) along the mirrored direction."""
    env = gym.make("BilateralSelfCooperative-v0",
                   patient={"voluntary": {"max_force": 1e-6}, "sensor": {"noise_std": 0.0, "bias_std": 0.0}})
    _, info0 = env.reset(seed=0)
    infos = _push(env, "slave", [0.0, 12.0, 0.0], 15)   # slave pushed to the patient's left (+y world)
    assert infos[-1]["desired"][1] - info0["desired"][1] < -0.005  # master frame: mirrored, -y


def test_mirror_maps_are_involutions():
    shoulders = np.array([[0, -0.2, 0], [0, 0.2, 0]])
    reflect = get_protocol("active").mirror_map(*shoulders)
    p = np.array([0.3, -0.25, 0.1])
    np.testing.assert_allclose(reflect.to_slave(p), [0.3, 0.25, 0.1])
    np.testing.assert_allclose(reflect.to_master(reflect.to_slave(p)), p)
    np.testing.assert_allclose(reflect.R, SAGITTAL_REFLECTION)
    translate = get_protocol("self_mimic").mirror_map(*shoulders)
    np.testing.assert_allclose(translate.to_slave(p), [0.3, 0.15, 0.1])
    np.testing.assert_allclose(translate.vector_to_master(np.array([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])
    for protocol in PROTOCOLS.values():   # every map is an involution: R R = I, and to_master undoes to_slave
        m = protocol.mirror_map(*shoulders)
        np.testing.assert_allclose(m.R @ m.R, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(m.to_master(m.to_slave(p)), p, atol=1e-15)
        np.testing.assert_allclose(m.to_slave(shoulders[0]), shoulders[1], atol=1e-15)   # shoulder to shoulder


def test_each_protocol_defines_its_stiffness_and_intention():
    """Self protocols have no reference, so K has no effect (docs/design.md); the passive patient intends the
    reference; the active patient departs from it (000 II.C.2)."""
    from bilateral_env.physics import default_configs

    cfg = default_configs()
    t = np.linspace(0.0, 60.0, 601)
    ref = get_protocol("active").reference_at(t, cfg.exercises, "flexion", np.zeros(3))
    np.testing.assert_array_equal(get_protocol("self_mimic").effective_stiffness(np.full(3, 500.0)), 0.0)
    np.testing.assert_array_equal(get_protocol("active").effective_stiffness(np.full(3, 500.0)), 500.0)
    rng = np.random.default_rng(0)
    passive = get_protocol("passive").intention(t, ref, cfg.exercises, "flexion", cfg.patient, "S1", "paper", rng)
    np.testing.assert_array_equal(passive.master, ref)
    np.testing.assert_array_equal(passive.effort, 0.0)
    active = get_protocol("active").intention(t, ref, cfg.exercises, "flexion", cfg.patient, "S1", "paper", rng)
    departure = np.linalg.norm(active.master - ref, axis=1)
    assert 0.01 < departure.max() <= cfg.patient.active_intention.amplitude_range[1] + 4 * 0.006


def test_symmetric_exercises_start_with_mirrored_handles():
    env = gym.make("BilateralActiveAbduction-v0")
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["slave"] * [1, -1, 1], info["master"], atol=2e-3)
    np.testing.assert_allclose(info["master"], info["reference"], atol=2e-3)
