"""The swivel angle (002 eqs. 1-2) and its inverse (bilateral_env/swivel.py), the arm's dynamic model and
002's redundancy resolutions (benchmarks/reports/swivel_predictors.py) against known answers and
independent implementations; the swivel report."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from benchmarks.reports.swivel_predictors import (
    MOUTH,
    SEARCH_HALF_WIDTH,
    SEARCH_STEP,
    ArmDynamics,
    ArmPath,
    MinJointAngleChange,
    MinJointWork,
    joint_work,
    max_motion_efficiency_swivel,
    motion_efficiency,
    search_offsets,
    search_swivel_path,
    shoulder_elbow_angles,
)
from bilateral_env.anthropometry import SubjectsConfig, arm_geometry
from bilateral_env.arm import angles_to_posture
from bilateral_env.patient import shoulder_hand_swivel
from bilateral_env.swivel import elbow_from_swivel, shoulder_wrist_swivel, swivel_frame, transmitted_swivel, wrap

ARM = arm_geometry(SubjectsConfig.load().get("S3"))
L1, L2 = ARM.upper.length, ARM.lower.length
LEFT = 1.0
SHOULDER = np.array([0.0, 0.19, 0.0])
DEG = np.pi / 180


def _reachable_wrists(rng, n, shoulder=SHOULDER):
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return shoulder + direction * rng.uniform(abs(L1 - L2) + 0.05, L1 + L2 - 0.05, (n, 1))


def _circle(shoulder, wrist, n=200_000):
    """The elbow's circle for this wrist, sampled in a basis that owes nothing to eq. 2."""
    axis = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
    reach = np.linalg.norm(wrist - shoulder)
    along = (L1**2 - L2**2 + reach**2) / (2 * reach)
    b1 = np.cross(axis, [0.3, 0.5, 0.8])
    b1 /= np.linalg.norm(b1)
    b2 = np.cross(axis, b1)
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)[:, None]
    return shoulder + along * axis + np.sqrt(L1**2 - along**2) * (np.cos(t) * b1 + np.sin(t) * b2)


# ----------------------------------------------------------------------------- eqs. 1-2 and the inverse
def test_elbow_at_its_lowest_point_has_swivel_zero():
    # Horizontal shoulder-wrist axis along x: the lowest elbow is straight below the circle's centre.
    wrist = SHOULDER + [0.4, 0.0, 0.0]
    along = (L1**2 - L2**2 + 0.4**2) / 0.8
    lowest = SHOULDER + [along, 0.0, -np.sqrt(L1**2 - along**2)]
    assert abs(shoulder_wrist_swivel(SHOULDER, lowest, wrist)) < 1e-12
    # Any axis: the lowest of a finely sampled circle.
    for wrist in _reachable_wrists(np.random.default_rng(0), 5):
        circle = _circle(SHOULDER, wrist)
        assert abs(shoulder_wrist_swivel(SHOULDER, circle[np.argmin(circle[:, 2])], wrist)) < 1e-4


def test_elbow_turned_about_the_axis_by_a_known_angle_gives_that_angle():
    rng = np.random.default_rng(1)
    for wrist in _reachable_wrists(rng, 5):
        circle = _circle(SHOULDER, wrist, 20_000)
        lowest = circle[np.argmin(circle[:, 2])]
        lowest_phi = shoulder_wrist_swivel(SHOULDER, lowest, wrist)
        n = (wrist - SHOULDER) / np.linalg.norm(wrist - SHOULDER)
        for angle in rng.uniform(-np.pi, np.pi, 6):
            turned = SHOULDER + Rotation.from_rotvec(angle * n).apply(lowest - SHOULDER)
            assert abs(wrap(shoulder_wrist_swivel(SHOULDER, turned, wrist) - lowest_phi - angle)) < 1e-9


def test_elbow_from_swivel_round_trips():
    rng = np.random.default_rng(2)
    wrists = _reachable_wrists(rng, 50)
    phis = rng.uniform(-np.pi, np.pi, 50)
    elbows = elbow_from_swivel(SHOULDER, wrists, phis, L1, L2)
    np.testing.assert_allclose(np.linalg.norm(elbows - SHOULDER, axis=1), L1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(wrists - elbows, axis=1), L2, atol=1e-12)
    np.testing.assert_allclose(wrap(shoulder_wrist_swivel(SHOULDER, elbows, wrists) - phis), 0.0, atol=1e-12)


def test_reference_vector_is_projected_on_the_plane_normal_to_the_axis():
    n, u = swivel_frame(SHOULDER, SHOULDER + [0.3, 0.1, -0.2], reference=[0.0, 0.0, -2.0])
    assert abs(n @ u) < 1e-15 and abs(np.linalg.norm(u) - 1) < 1e-15 and u[2] < 0


def test_swivel_is_the_patient_models_angle_about_the_axis_it_is_given():
    """patient.shoulder_hand_swivel (compiled) measures about the shoulder-hand axis; given the wrist for the
    hand it is 002's angle. About the hand the angle differs when the hand is off the shoulder-wrist line."""
    rng = np.random.default_rng(3)
    axis = np.empty(3)
    for wrist in _reachable_wrists(rng, 20):
        elbow = elbow_from_swivel(SHOULDER, wrist, rng.uniform(-np.pi, np.pi), L1, L2)
        about_wrist = shoulder_wrist_swivel(SHOULDER, elbow, wrist)
        assert abs(shoulder_hand_swivel(SHOULDER, elbow, wrist, axis) - about_wrist) < 1e-12
        hand = wrist + 0.07 * (wrist - elbow) / L2          # the grip, beyond the wrist along the forearm
        about_hand = shoulder_wrist_swivel(SHOULDER, elbow, hand)   # the same formula, the hand for the wrist
        assert abs(shoulder_hand_swivel(SHOULDER, elbow, hand, axis) - about_hand) < 1e-12
        assert abs(about_hand - about_wrist) > 1e-6


def test_transmitted_swivel_is_the_mirrored_arms():
    rng = np.random.default_rng(4)
    mirror = np.array([1.0, -1.0, 1.0])
    for wrist in _reachable_wrists(rng, 10):
        elbow = elbow_from_swivel(SHOULDER, wrist, rng.uniform(-np.pi, np.pi), L1, L2)
        # the right arm that mirrors this left one transmits exactly this arm's swivel
        phi = transmitted_swivel(SHOULDER * mirror, elbow * mirror, wrist * mirror)
        assert abs(wrap(phi - shoulder_wrist_swivel(SHOULDER, elbow, wrist))) < 1e-12
        assert abs(wrap(phi + shoulder_wrist_swivel(SHOULDER * mirror, elbow * mirror, wrist * mirror))) < 1e-12


# ----------------------------------------------------------------------------- joint angles, dynamics
@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_joint_angles_from_points_invert_the_chain_and_match_the_scenes_shoulder(side):
    rng = np.random.default_rng(5)
    dynamics = ArmDynamics(ARM, side)
    q = rng.uniform(np.deg2rad([-40, -85, -80, 20]), np.deg2rad([150, 85, 80, 140]), (30, 4))
    centres = dynamics.joint_centres(q)
    np.testing.assert_allclose(shoulder_elbow_angles(*centres.transpose(1, 0, 2), side), q, atol=1e-12)
    R_scene = np.empty(9)
    for qi in q[:5]:   # the hinge chain's upper arm is the scene's ball joint at the same 002 angles
        dynamics.joint_centres(qi)
        mujoco.mju_quat2Mat(R_scene, angles_to_posture(np.concatenate([qi, np.zeros(3)]), side)[:4])
        np.testing.assert_allclose(dynamics.data.xmat[1], R_scene, atol=1e-12)


def _pinocchio_arm(side):
    """The same arm built in pinocchio, from the same anthropometry (an independent RNEA)."""
    import pinocchio as pin

    from bilateral_env.anthropometry import cylinder_inertia

    model = pin.Model()
    axes = [(0.0, -1.0, 0.0), (side, 0.0, 0.0), (0.0, 0.0, side)]
    parent = 0
    for name, axis in zip(("flex", "abd", "rot"), axes):
        parent = model.addJoint(parent, pin.JointModelRevoluteUnaligned(np.array(axis)), pin.SE3.Identity(), name)

    def inertia(segment):
        return pin.Inertia(segment.mass, np.array([0, 0, -segment.com]), np.diag(cylinder_inertia(segment)))
    model.appendBodyToJoint(parent, inertia(ARM.upper), pin.SE3.Identity())
    elbow = model.addJoint(parent, pin.JointModelRevoluteUnaligned(np.array([0.0, -1.0, 0.0])),
                           pin.SE3(np.eye(3), np.array([0, 0, -L1])), "elbow")
    model.appendBodyToJoint(elbow, inertia(ARM.lower), pin.SE3.Identity())
    model.appendBodyToJoint(elbow, inertia(ARM.hand), pin.SE3(np.eye(3), np.array([0, 0, -L2])))
    return pin, model, model.createData()


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_arm_torques_match_pinocchio_rnea(side):
    pin, model, data = _pinocchio_arm(side)
    rng = np.random.default_rng(6)
    q, qd, qdd = rng.uniform(-2, 2, (20, 4)), rng.uniform(-3, 3, (20, 4)), rng.uniform(-20, 20, (20, 4))
    torques = ArmDynamics(ARM, side).torques(q, qd, qdd)
    expected = np.array([pin.rnea(model, data, *x) for x in zip(q, qd, qdd)])
    np.testing.assert_allclose(torques, expected, rtol=0, atol=1e-9)
    assert np.abs(expected).max() > 1.0   # gravity and inertia are in the test


def test_gravity_torque_of_the_arm_held_horizontal():
    """Shoulder flexed 90 deg, elbow straight: the flexion torque carries each segment's weight at its
    centre of mass (analytic), the other joints none."""
    q = np.array([[np.pi / 2, 0.0, 0.0, 0.0]])
    tau = ArmDynamics(ARM, LEFT).torques(q, np.zeros((1, 4)), np.zeros((1, 4)))[0]
    g = 9.81
    shoulder_moment = (ARM.upper.mass * ARM.upper.com + ARM.lower.mass * (L1 + ARM.lower.com)
                       + ARM.hand.mass * (L1 + L2 + ARM.hand.com)) * g
    elbow_moment = (ARM.lower.mass * ARM.lower.com + ARM.hand.mass * (L2 + ARM.hand.com)) * g
    # both axes are -y, the arm points along +x: holding it up takes +moment about -y
    np.testing.assert_allclose(tau, [shoulder_moment, 0.0, 0.0, elbow_moment], atol=1e-9)


# ----------------------------------------------------------------------------- eq. 51-52: the work of a step
@pytest.mark.parametrize("t0, t1, dq", [(2.0, -3.0, 0.04), (-1.5, 0.5, -0.03), (0.7, 1.9, 0.02), (-2.0, -0.4, -0.05)])
def test_joint_work_equals_the_integral_of_a_linearly_varying_torque(t0, t1, dq):
    s = np.linspace(0.0, 1.0, 200_001)
    torque = t0 + (t1 - t0) * s
    absolute = np.trapezoid(np.abs(torque), s) * abs(dq)
    net = np.trapezoid(torque, s) * dq
    w = joint_work(t0, t1, dq)
    assert abs(abs(w) - absolute) < 1e-9
    if t0 * t1 > 0:   # eq. 51: the net work
        assert abs(w - net) < 1e-12
    else:             # eq. 52: both lobes count, so more than the net
        assert abs(w) > abs(net) + 1e-3


# ----------------------------------------------------------------------------- (I) motion efficiency
def test_max_motion_efficiency_puts_the_elbow_on_the_shoulder_wrist_mouth_plane():
    rng = np.random.default_rng(7)
    wrists = SHOULDER + rng.uniform([0.15, -0.15, -0.35], [0.45, 0.2, 0.15], (12, 3))
    wrists = wrists[np.linalg.norm(wrists - SHOULDER, axis=1) < L1 + L2 - 0.05]
    phi = max_motion_efficiency_swivel(SHOULDER, wrists, ARM)
    # the two swivels of the elbow on the plane (P_s, P_w, P_m): the mouth's direction about the axis
    mouth_phi = shoulder_wrist_swivel(SHOULDER, np.broadcast_to(MOUTH, wrists.shape), wrists)
    to_plane = np.minimum(np.abs(wrap(phi - mouth_phi)), np.abs(wrap(phi - mouth_phi - np.pi)))
    assert np.all(to_plane <= SEARCH_STEP / 2 + 1e-9)
    # and the exact plane angle nearest the search's is at least as efficient as every other swivel
    grid = np.linspace(-np.pi, np.pi, 721)
    for w, p, m in zip(wrists, phi, mouth_phi):
        on_plane = min((m, m + np.pi), key=lambda c: abs(wrap(c - p)))
        best = motion_efficiency(SHOULDER, elbow_from_swivel(SHOULDER, w, on_plane, L1, L2), w)
        others = motion_efficiency(SHOULDER, elbow_from_swivel(SHOULDER, w, grid, L1, L2), w)
        assert best >= others.max() - 1e-12 and others.min() < best - 0.1


# ----------------------------------------------------------------------------- (II), (III): the local search
def _elbow_flexion_path(rate_deg_s, seconds=1.5, start_deg=20.0, dt=0.01):
    """The shoulder fixed (flex 100, abd 0, rot 45 deg), the elbow flexing at a constant rate: the joint
    angles change only at the elbow, whose angle every candidate shares, so min joint-angle change (eq. 54)
    must follow this path; its swivel turns smoothly by some 30 deg as the elbow bends 20-140 deg."""
    t = np.arange(int(round(seconds / dt)) + 1) * dt
    q = np.stack([np.full_like(t, 100 * DEG), np.zeros_like(t), np.full_like(t, 45 * DEG),
                  (start_deg + rate_deg_s * t) * DEG], axis=1)
    centres = ArmDynamics(ARM, LEFT).joint_centres(q) + SHOULDER
    return ArmPath(centres[:, 0], centres[:, 2], dt), shoulder_wrist_swivel(*centres.transpose(1, 0, 2))


def _arm_points(flex, abd, rot, elbow, side=LEFT):
    """Shoulder, elbow and wrist of arm.py's angles, by rotations alone (scipy): R = Ry(-flex) Rx(s abd)
    Rz(s rot) carries the hanging upper arm, the elbow bends the forearm toward the upper arm's +x."""
    R = Rotation.from_euler("YXZ", [-flex, side * abd, side * rot])
    elbow_point = SHOULDER + R.apply([0.0, 0.0, -L1])
    return SHOULDER, elbow_point, elbow_point + R.apply([L2 * np.sin(elbow), 0.0, -L2 * np.cos(elbow)])


def test_min_joint_angle_change_follows_a_known_smooth_swivel_within_the_grid():
    """The shoulder fixed, the elbow bent so that the swivel turns by 0.2 deg every 10 ms (30 deg in all):
    the true posture changes no shoulder angle, so eq. 54 must pick it among the candidates."""
    from scipy.optimize import brentq

    def swivel_at(elbow):
        return shoulder_wrist_swivel(*_arm_points(100 * DEG, 0.0, 45 * DEG, elbow))
    true_phi = swivel_at(20 * DEG) - 2 * SEARCH_STEP * np.arange(151)
    elbows = [brentq(lambda q, p=p: swivel_at(q) - p, 20 * DEG, 150 * DEG, xtol=1e-14) for p in true_phi]
    points = np.array([_arm_points(100 * DEG, 0.0, 45 * DEG, q) for q in elbows])
    phi = search_swivel_path(ArmPath(points[:, 0], points[:, 2], 0.01), true_phi[0], ARM, LEFT,
                             MinJointAngleChange())
    np.testing.assert_allclose(wrap(phi - true_phi), 0.0, atol=1e-9)
    # the shoulder stays where it was, the elbow does all of the change
    elbows_found = elbow_from_swivel(points[:, 0], points[:, 2], phi, L1, L2)
    angles = shoulder_elbow_angles(points[:, 0], elbows_found, points[:, 2], LEFT)
    np.testing.assert_allclose(angles[:, :3], [[100 * DEG, 0.0, 45 * DEG]] * len(phi), atol=1e-7)


def test_min_joint_angle_change_drifts_off_a_path_between_its_grid_points():
    """The same motion at a rate the 0.1 deg grid does not divide: eq. 54 has no pull back toward the
    true posture, so the rounding of each step accumulates (here to about 1 deg in 2 s): what the report
    measures for III includes this."""
    path, true_phi = _elbow_flexion_path(60.0, seconds=2.0)
    phi = search_swivel_path(path, true_phi[0], ARM, LEFT, MinJointAngleChange())
    error = np.abs(wrap(phi - true_phi))
    assert 0.3 * DEG < error.max() < 3 * DEG
    assert np.abs(np.diff(phi)).max() <= SEARCH_HALF_WIDTH + 1e-12


def test_the_search_moves_at_most_half_a_degree_per_10_ms():
    path, true_phi = _elbow_flexion_path(400.0, seconds=0.1, start_deg=90.0)
    assert np.abs(np.diff(true_phi)).min() > 2 * SEARCH_HALF_WIDTH   # faster than the search can go
    phi = search_swivel_path(path, true_phi[0], ARM, LEFT, MinJointAngleChange())
    steps = np.abs(np.diff(phi))
    assert steps.max() <= SEARCH_HALF_WIDTH + 1e-12
    assert steps.max() > SEARCH_HALF_WIDTH - 1e-12   # the bound is what holds it back


def test_search_candidates_are_half_a_degree_either_side_in_tenths():
    offsets = np.sort(search_offsets())
    np.testing.assert_allclose(np.rad2deg(offsets), np.arange(-5, 6) / 10, atol=1e-12)
    assert search_offsets()[0] == 0.0


def test_min_work_keeps_the_swivel_of_an_arm_at_rest_and_moves_it_with_the_wrist():
    wrist = SHOULDER + [0.3, 0.05, -0.25]
    still = ArmPath(np.tile(SHOULDER, (50, 1)), np.tile(wrist, (50, 1)), 0.01)
    criterion = MinJointWork(ArmDynamics(ARM, LEFT), 0.01)
    phi = search_swivel_path(still, 0.4, ARM, LEFT, criterion)
    np.testing.assert_allclose(phi, 0.4, rtol=0, atol=1e-15)
    moving, true_phi = _elbow_flexion_path(60.0)
    phi = search_swivel_path(moving, true_phi[0], ARM, LEFT, MinJointWork(ArmDynamics(ARM, LEFT), 0.01))
    assert np.abs(np.diff(phi)).max() <= SEARCH_HALF_WIDTH + 1e-12 and np.ptp(phi) > 0


# ----------------------------------------------------------------------------- the env and the report
def test_physics_joint_centres_are_the_patients_arm():
    import gymnasium as gym

    import bilateral_env  # noqa: F401

    env = gym.make("BilateralSelfMimic-v1", subject="S3")
    try:
        env.reset(seed=0)
        physics = env.unwrapped.physics
        centres = physics.arm_joint_centres()
        np.testing.assert_allclose(np.linalg.norm(centres[:, 1] - centres[:, 0], axis=1), L1, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(centres[:, 2] - centres[:, 1], axis=1), L2, atol=1e-12)
        for r, side in enumerate((-1.0, 1.0)):
            np.testing.assert_allclose(shoulder_elbow_angles(*centres[r], side), physics.arm_angles()[r, :4],
                                       atol=1e-9)
        centres[:] = 0.0
        assert np.all(physics.arm_joint_centres()[:, 1] != 0.0)   # a copy
    finally:
        env.close()


def test_swivel_report_on_a_tiny_design_writes_its_files(tmp_path):
    import argparse

    from benchmarks.reports import swivel_report

    parser = argparse.ArgumentParser()
    swivel_report.add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path), "--envs", "BilateralSelfCooperative-v1", "--subjects", "S1",
                              "--max-steps", "5", "--workers", "1"])
    assert swivel_report.main(args) == 0
    rows = (tmp_path / "swivel_errors.csv").read_text().splitlines()
    assert rows[0].split(",") == list(swivel_report.CSV_FIELDS)
    assert sorted(r.split(",")[7] for r in rows[1:]) == sorted(swivel_report.PREDICTORS)
    hold = next(r.split(",") for r in rows[1:] if r.split(",")[7] == "hold")
    assert hold[4] == "5" and hold[5] == "True"
    assert (tmp_path / "swivel_errors.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    tone = (tmp_path / "swivel_tone_target.csv").read_text().splitlines()
    assert tone[0].split(",") == list(swivel_report.TONE_FIELDS)
    assert sorted(r.split(",")[3] for r in tone[1:]) == ["start", "transmitted"]
    text = (tmp_path / "report.md").read_text()
    assert "Fig. 9" in text and "| II: min. work" in text and "tone target" in text


# ----------------------------------------------------------------------------- the transmitted tone target
def test_swivel_target_is_validated_and_transmits_only_where_the_arms_mirror():
    import gymnasium as gym

    import bilateral_env  # noqa: F401
    from bilateral_env.config import ConfigError
    from bilateral_env.env import patient_config_with
    from bilateral_env.physics import default_configs

    with pytest.raises(ConfigError, match="swivel_target"):
        patient_config_with(default_configs().patient, {"passive": {"swivel_target": "mirrored"}})
    assert default_configs().patient.passive.swivel_target == "start"
    transmitted = {"passive": {"swivel_target": "transmitted"}}
    for env_id, expected in (("BilateralSelfCooperative-v1", -1.0), ("BilateralSelfMimic-v1", 0.0)):
        env = gym.make(env_id, patient=transmitted)
        env.reset(seed=0)
        assert env.unwrapped.patient.params.swivel_mirror == expected
        env.close()


def test_resample_path_interpolates_the_samples_to_the_search_period():
    from benchmarks.reports.swivel_predictors import resample_path

    wrist = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, -0.2], [0.3, 0.1, -0.2]])
    path = resample_path(np.zeros((3, 3)), wrist, 0.1)
    assert len(path.wrist) == 21 and path.dt == 0.01
    np.testing.assert_allclose(path.wrist[::10], wrist, atol=1e-15)
    np.testing.assert_allclose(path.wrist[15], (wrist[1] + wrist[2]) / 2, atol=1e-15)
    with pytest.raises(ValueError, match="whole number"):
        resample_path(np.zeros((3, 3)), wrist, 0.105)
