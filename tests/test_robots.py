"""pinocchio against MuJoCo on the same URDFs (issue 2 section 3), and the robot data."""

import mujoco
import numpy as np
import pytest
from crosscheck_models import pinocchio_ik

from bilateral_env.layout import ROLES
from bilateral_env.physics import RESET_IK_ITERS, RESET_IK_TOL, Indices, build_world, default_configs, subject_arm
from bilateral_env.robots import (
    RobotsConfig,
    SerialChain,
    inverse_task_inertia,
    serial_chain_ik,
    serial_chain_pose,
    ur_analytic_ik,
    ur_geometry,
)
from bilateral_env.scene import HANDLE_ROT_WORLD


@pytest.fixture(scope="module")
def world():
    cfg = default_configs()
    arm = subject_arm(cfg, "S5")
    model, kin = build_world(cfg, master="ur10", slave="ur5", master_arm=arm, slave_arm=arm,
                             weight_compensated=(1.0, 1.0))
    return model, mujoco.MjData(model), Indices(model), kin


def _set_robot_q(model, data, idx, role, q):
    data.qpos[idx.robot_qpos[role]] = q
    mujoco.mj_forward(model, data)


@pytest.mark.parametrize("role", ROLES)
def test_fk_and_jacobian_agree_with_mujoco(world, role):
    model, data, idx, kin = world
    rng = np.random.default_rng(0)
    site = idx.grip_site[ROLES.index(role)]
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 6)
        _set_robot_q(model, data, idx, role, q)
        p_pin, R_pin = kin[role].handle_pose(q)
        np.testing.assert_allclose(p_pin, data.site_xpos[site], atol=1e-6)
        np.testing.assert_allclose(R_pin @ np.diag([1, 1, 1]), data.site_xmat[site].reshape(3, 3), atol=1e-6)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        J_pin = kin[role].handle_jacobian(q)
        dofs = idx.robot_dof[role]
        np.testing.assert_allclose(J_pin[:3], jacp[:, dofs], atol=1e-6)
        np.testing.assert_allclose(J_pin[3:], jacr[:, dofs], atol=1e-6)


@pytest.mark.parametrize("role", ROLES)
def test_mass_matrix_agrees_with_mujoco(world, role):
    """CRBA in pinocchio (with the handle added) = MuJoCo's M minus armature."""
    model, data, idx, kin = world
    rng = np.random.default_rng(1)
    dofs = idx.robot_dof[role]
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 6)
        _set_robot_q(model, data, idx, role, q)
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M)
        M_mj = M[np.ix_(dofs, dofs)] - np.diag(model.dof_armature[dofs])
        np.testing.assert_allclose(kin[role].mass_matrix(q), M_mj, atol=1e-9)


def test_apparent_mass_is_the_operational_space_inertia(world):
    """Lambda = (J M^-1 J^T)^-1 (000 eq. 5 as used): symmetric positive definite, and the same when built
    from MuJoCo's mass matrix and Jacobian (an independent implementation)."""
    model, data, idx, kin = world
    q = np.array(default_configs().robots.ur10.home_q)
    inv = np.empty((3, 3))
    inverse_task_inertia(*kin["master"].inertia_terms(q), kin["master"].base_rot, inv)   # the env's path
    lam = np.linalg.inv(inv)
    np.testing.assert_allclose(lam, lam.T, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(lam) > 0)
    _set_robot_q(model, data, idx, "master", q)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    dofs = idx.robot_dof["master"]
    M_q = M[np.ix_(dofs, dofs)] - np.diag(model.dof_armature[dofs])
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, idx.grip_site[0])
    Jv = jacp[:, dofs]
    lam_mj = np.linalg.inv(Jv @ np.linalg.solve(M_q, Jv.T))
    np.testing.assert_allclose(lam, lam_mj, rtol=1e-3, atol=1e-3 * np.abs(lam).max())


@pytest.mark.parametrize("robot", ["ur5", "ur10"])
def test_ik_reaches_a_pose(world, robot):
    _, _, _, kin = world
    role = "master" if robot == "ur10" else "slave"
    k = kin[role]
    q0 = np.array(default_configs().robots.robot(robot).home_q)
    p0, _ = k.handle_pose(q0)
    target = p0 + np.array([0.10, -0.08, 0.15])   # far from the seed, as the reset's start pose is
    q, err = serial_chain_ik(q0, HANDLE_ROT_WORLD, target, k.chain, RESET_IK_ITERS, RESET_IK_TOL, 1e-6, 0.3)
    p, R = k.handle_pose(q)   # pinocchio's FK
    assert err < 1e-9
    np.testing.assert_allclose(p, target, atol=1e-9)
    np.testing.assert_allclose(R, HANDLE_ROT_WORLD, atol=1e-9)
    q_pin, err_pin = pinocchio_ik(k, target, HANDLE_ROT_WORLD, q0, iters=RESET_IK_ITERS)
    assert err_pin < 1e-9
    np.testing.assert_allclose(q, q_pin, atol=1e-7)   # pinocchio's own IK lands on the same solution


def test_robot_limits_are_the_datasheet_values():
    """docs/reference.md: UR5 180 deg/s, 150/150/150/28/28/28 N m; UR10 120,120,180.. deg/s, 330/330/150/56/56/56."""
    cfg = RobotsConfig.load()
    np.testing.assert_allclose(np.rad2deg(cfg.ur5.joint_speed_limit), 180.0, atol=1e-3)
    np.testing.assert_allclose(np.rad2deg(cfg.ur10.joint_speed_limit), [120, 120, 180, 180, 180, 180], atol=1e-3)
    assert cfg.ur5.joint_torque_limit == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    assert cfg.ur10.joint_torque_limit == (330.0, 330.0, 150.0, 56.0, 56.0, 56.0)


def test_link_masses_match_reference(world):
    """docs/reference.md link masses 1..6 (ros-industrial); the URDFs loaded by MuJoCo carry them."""
    model, *_ = world
    expected = {"master": [7.778, 12.93, 3.87, 1.96, 1.96, 0.202], "slave": [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]}
    links = ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]
    for role, masses in expected.items():
        got = [model.body(f"{role}_{name}").mass[0] for name in links]
        np.testing.assert_allclose(got, masses, rtol=1e-6)


def test_servo_torques_respect_ur_limits(world):
    model, *_ = world
    for role, robot in (("master", "ur10"), ("slave", "ur5")):
        limits = default_configs().robots.robot(robot).joint_torque_limit
        for name, limit in zip(["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                                "wrist_2_joint", "wrist_3_joint"], limits, strict=True):
            np.testing.assert_allclose(model.jnt_actfrcrange[model.joint(f"{role}_{name}").id], [-limit, limit])


def _rotation(angles, side):
    """Ry(-flex) Rx(s abd) Rz(s rot) from elementary matrices (arm.py's convention)."""
    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        i, j = [k for k in range(3) if k != axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R if axis != 1 else R.T   # about y the sine's sign is the other way round
    flex, abd, r = angles
    return rot(1, -flex) @ rot(0, side * abd) @ rot(2, side * r)


def test_quaternion_helpers_agree_with_rotation_matrices():
    from crosscheck_models import quat_to_matrix

    from bilateral_env.arm import shoulder_angles, shoulder_quat

    rng = np.random.default_rng(0)
    q = rng.normal(size=(50, 2, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    mj = np.empty(9)
    mujoco.mju_quat2Mat(mj, q[0, 0])
    np.testing.assert_allclose(quat_to_matrix(q[0, 0]), mj.reshape(3, 3), atol=1e-12)    # MuJoCo's convention
    angles = rng.uniform(-1.2, 1.2, (100, 3))
    for side in (-1.0, 1.0):
        back = np.empty(3)
        for expected in angles:
            quat = shoulder_quat(*expected, side)
            np.testing.assert_allclose(quat_to_matrix(quat), _rotation(expected, side), atol=1e-12)
            shoulder_angles(quat, side, back)   # the compiled decomposition
            np.testing.assert_allclose(back, expected, atol=1e-12)


def test_compiled_serial_chain_equals_pinocchio(world):
    """robots.serial_chain_pose (the per-step IK's kinematics) against pinocchio's FK on the same model."""
    kin = world[3]
    rng = np.random.default_rng(11)
    for role in ("master", "slave"):
        for _ in range(20):
            q = rng.uniform(-np.pi, np.pi, 6)
            p_pin, R_pin = kin[role].handle_pose(q)
            R, p = np.empty((3, 3)), np.empty(3)
            serial_chain_pose(q, kin[role].chain, R, p, np.empty((6, 3)), np.empty((6, 3)))
            np.testing.assert_allclose(p, p_pin, atol=1e-12)
            np.testing.assert_allclose(R, R_pin, atol=1e-12)


def test_compiled_tracking_ik_reaches_the_pose_pinocchio_measures(world):
    kin = world[3]
    rng = np.random.default_rng(12)
    for role in ("master", "slave"):
        k = kin[role]
        q0 = np.array(default_configs().robots.robot(k.name).home_q)
        p0, _ = k.handle_pose(q0)
        for _ in range(10):
            target = p0 + rng.normal(0, 0.01, 3)
            q, err = serial_chain_ik(q0, HANDLE_ROT_WORLD, target, k.chain, 6, 1e-9, 1e-6, 0.3)
            p, R = k.handle_pose(q)            # pinocchio, independently
            assert err < 1e-9
            np.testing.assert_allclose(p, target, atol=1e-9)
            np.testing.assert_allclose(R, HANDLE_ROT_WORLD, atol=1e-9)
            q_pin, _ = pinocchio_ik(k, target, HANDLE_ROT_WORLD, q0, iters=50, tol=1e-12)
            np.testing.assert_allclose(q, q_pin, atol=1e-7)   # the same solution branch as pinocchio's IK


def _chain_pose(chain, q):
    R, p = np.empty((3, 3)), np.empty(3)
    serial_chain_pose(q, chain, R, p, np.empty((6, 3)), np.empty((6, 3)))
    return R, p


def test_closed_form_ik_inverts_the_chain_on_the_seeds_branch(world):
    """robots.ur_analytic_ik returns the joint angles of poses serial_chain_pose computes (the UR10 and the
    UR5), from a seed 0.02 rad away, wherever the elbow (q3), the wrist (q5) and the shoulder are
    0.1 away from their singularities."""
    _, _, _, kin = world
    rng = np.random.default_rng(0)
    for role in ROLES:
        chain, checked = kin[role].chain, 0
        geo = ur_geometry(chain)
        for _ in range(300):
            q_true = rng.uniform(-3.0, 3.0, 6)
            R, p = _chain_pose(chain, q_true)
            joint_6_axis = (geo.base_R.T @ R @ geo.frame_R.T)[:, 1]
            wrist = geo.base_R.T @ (p - geo.base_p) - geo.shoulder - geo.tool * joint_6_axis
            shoulder = np.linalg.norm(wrist[:2])   # the wrist's distance from joint 1's axis
            if min(abs(np.sin(q_true[2])), abs(np.sin(q_true[4]))) < 0.1 or shoulder < abs(geo.y_offset) + 0.1:
                continue
            q, exact = ur_analytic_ik(R, p, q_true + rng.uniform(-0.02, 0.02, 6), geo)
            assert exact
            np.testing.assert_allclose(q, q_true, atol=1e-9)
            checked += 1
        assert checked > 100


def test_closed_form_ik_agrees_with_the_iterative_ik(world):
    """The closed form and serial_chain_ik iterated to 1e-12 from the same seed reach the same angles."""
    _, _, _, kin = world
    for role in ROLES:
        chain = kin[role].chain
        q0 = np.array([0.3, -1.2, 1.4, -1.8, 1.2, 0.4])
        R, p = _chain_pose(chain, q0 + 0.05)
        q_iter, err = serial_chain_ik(q0, R, p, chain, 50, 1e-12, 1e-12, 0.3)
        q_closed, exact = ur_analytic_ik(R, p, q0, ur_geometry(chain))
        assert exact and err < 1e-12
        np.testing.assert_allclose(q_closed, q_iter, atol=1e-9)
        np.testing.assert_allclose(q_closed, q0 + 0.05, atol=1e-9)


def test_closed_form_ik_reports_a_pose_out_of_reach(world):
    _, _, _, kin = world
    chain = kin["slave"].chain
    R, p = _chain_pose(chain, np.zeros(6))
    _, exact = ur_analytic_ik(R, p + np.array([0.0, 0.0, 5.0]), np.zeros(6), ur_geometry(chain))
    assert not exact


def test_closed_form_ik_refuses_a_chain_of_another_structure(world):
    chain = world[3]["slave"].chain
    swapped = chain._replace(axes=chain.axes[[1, 0, 2, 3, 4, 5]])
    with pytest.raises(ValueError, match="joint 1"):
        ur_geometry(SerialChain(*swapped))
