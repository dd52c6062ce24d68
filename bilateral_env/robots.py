"""The UR robots in pinocchio: model loading, handle frame, FK, Jacobians, IK, task-space inertia.

Both the MuJoCo scene and this module load the *same* example-robot-data URDF, so a test can hold
the two models to each other (FK, Jacobians and mass matrices agree to 1e-6).

The handle (force sensor + grip, about 0.2 kg) is rigidly fixed to ``tool0``; its inertia is added to
``wrist_3_link`` here exactly as MuJoCo sees it, so the apparent mass of 000 eq. (5) includes it.

Task-space inertia (000 eq. 5). The paper writes M = sum_i (m_i J_vi J_vi^T + I_i R_i R_i^T J_wi J_wi^T),
a product order that does not give a matrix of the right size for a 6-joint arm. We use the standard
apparent (operational-space) mass of the handle point, Lambda_v = (J_v M_q^-1 J_v^T)^-1, where
M_q = sum_i (m_i J_vi^T J_vi + J_wi^T R_i I_i R_i^T J_wi) is the joint-space inertia that eq. (5)
intends (computed by pinocchio's CRBA) and J_v the handle's 3x6 linear Jacobian in the world frame.
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit

from .algebra import axis_rotation, matmul, matvec_add
from .config import bounds, config_path, from_mapping, load_yaml

URDF_NAMES = {"ur5": "ur5_robot.urdf", "ur10": "ur10_robot.urdf"}
JOINT_NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
               "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
FLANGE_LINK = "wrist_3_link"
# Per-step IK (robot_targets): a few Newton steps warm-started from the last targets' extrapolation,
# to 1e-9 (m, rad) of pose error; damping and step cap as pinocchio's IK example.
IK_ITERS, IK_TOL, IK_DAMPING, IK_MAX_STEP = 6, 1e-9, 1e-6, 0.3


@dataclass(frozen=True)
class RobotSpec:
    """One UR model's data (configs/robots.yaml); limits from docs/reference.md (ros-industrial)."""

    urdf: str
    reach: float = field(metadata=bounds(0.1, 3.0))
    joint_speed_limit: tuple[float, ...] = field(metadata=bounds(0.0, 10.0, open_lo=True))
    joint_torque_limit: tuple[float, ...] = field(metadata=bounds(0.0, 1000.0, open_lo=True))
    armature: tuple[float, ...] = field(metadata=bounds(0.0, 10.0))
    base_offset: tuple[float, float, float] = field(metadata=bounds(-3.0, 3.0))
    home_q: tuple[float, ...] = field(metadata=bounds(-7.0, 7.0))


@dataclass(frozen=True)
class HandleSpec:
    """The force sensor and handle fixed to tool0 (000 Fig. 1: six-axis sensor between flange and bar)."""

    sensor_thickness: float = field(metadata=bounds(0.0, 0.2, open_lo=True))
    sensor_mass: float = field(metadata=bounds(0.0, 2.0, open_lo=True))
    sensor_radius: float = field(metadata=bounds(0.0, 0.2, open_lo=True))
    grip_offset: float = field(metadata=bounds(0.0, 0.3, open_lo=True))
    handle_mass: float = field(metadata=bounds(0.0, 2.0, open_lo=True))
    handle_radius: float = field(metadata=bounds(0.0, 0.1, open_lo=True))
    handle_length: float = field(metadata=bounds(0.0, 0.5, open_lo=True))
    mount_stiffness: float = field(metadata=bounds(100.0, 1e7))     # N/m, lumped arm compliance (scene.py)
    mount_damping_ratio: float = field(metadata=bounds(0.05, 5.0))


@dataclass(frozen=True)
class RobotsConfig:
    ur5: RobotSpec
    ur10: RobotSpec
    handle: HandleSpec

    @classmethod
    def load(cls, path: str | Path | None = None) -> RobotsConfig:
        return from_mapping(cls, load_yaml(path or config_path("robots.yaml")), "robots.yaml")

    def robot(self, name: str) -> RobotSpec:
        if name not in URDF_NAMES:
            raise ValueError(f"unknown robot {name!r}; valid robots are {sorted(URDF_NAMES)}")
        return getattr(self, name)


@functools.cache
def robots_root() -> Path:
    """example-robot-data's ``robots`` folder inside the installed cmeel prefix."""
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("example-robot-data is not installed: `pip install example-robot-data` "
                            "(its robots/ folder was not found under any sys.path entry)")


def urdf_path(robot: str) -> Path:
    if robot not in URDF_NAMES:
        raise ValueError(f"unknown robot {robot!r}; valid robots are {sorted(URDF_NAMES)}")
    path = robots_root() / "ur_description" / "urdf" / URDF_NAMES[robot]
    if not path.is_file():
        raise FileNotFoundError(f"URDF of {robot} not found: {path}")
    return path


def handle_parts(handle: HandleSpec) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(mass, centre in the tool0 frame, inertia about the centre in tool0 axes) of sensor and grip.

    The sensor is a disc along tool0's z axis; the grip is a bar along tool0's x axis (which the scene
    orients vertically), centred ``grip_offset`` beyond the flange.
    """
    r, t, ms = handle.sensor_radius, handle.sensor_thickness, handle.sensor_mass
    sensor_c = np.array([0.0, 0.0, t / 2])
    sensor_i = np.diag([ms * (3 * r**2 + t**2) / 12, ms * (3 * r**2 + t**2) / 12, ms * r**2 / 2])
    mh, rh, lh = handle.handle_mass, handle.handle_radius, handle.handle_length
    grip_c = np.array([0.0, 0.0, handle.grip_offset])
    grip_i = np.diag([mh * rh**2 / 2, mh * (3 * rh**2 + lh**2) / 12, mh * (3 * rh**2 + lh**2) / 12])
    return [(ms, sensor_c, sensor_i), (mh, grip_c, grip_i)]


class SerialChain(NamedTuple):
    """A serial chain of revolute joints as the compiled FK/IK read it (pinocchio's model of a UR):
    joint i sits at placement (joint_R[i], joint_p[i]) in joint i-1 and turns about its local
    ``axes[i]``; the frame (the handle) is fixed to the last joint; the base is placed in the world."""

    joint_R: np.ndarray   # (n, 3, 3)
    joint_p: np.ndarray   # (n, 3)
    axes: np.ndarray      # (n, 3)
    frame_R: np.ndarray   # (3, 3) in the last joint
    frame_p: np.ndarray   # (3,)
    base_R: np.ndarray    # (3, 3) world
    base_p: np.ndarray    # (3,) world


REVOLUTE_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}


class RobotKinematics:
    """Pinocchio model of one UR arm with its handle, in the robot's base frame.

    Placement in the world (``base_pos``, ``base_rot``) is applied here so that all public results are
    in the world (patient) frame.
    """

    def __init__(self, robot: str, handle: HandleSpec, base_pos: np.ndarray, base_rot: np.ndarray):
        self.name = robot
        self.model = pin.buildModelFromUrdf(str(urdf_path(robot)))
        self._add_handle(handle)
        self.data = self.model.createData()
        self.base_pos = np.asarray(base_pos, dtype=float).copy()
        self.base_rot = np.asarray(base_rot, dtype=float).copy()
        self.handle_frame = self.model.getFrameId("handle")
        self.sensor_frame = self.model.getFrameId("sensor")
        self.chain = self._serial_chain()

    def _serial_chain(self) -> SerialChain:
        """The model as serial_chain_pose takes it (a SerialChain): joint placements and axes, the handle frame's
        placement on the last joint, the base in the world. Only for a serial chain of 1-dof revolute
        joints about a local axis (every UR is)."""
        model = self.model
        axes = []
        for i in range(1, model.njoints):
            kind = model.joints[i].shortname()
            if model.parents[i] != i - 1 or kind not in REVOLUTE_AXES:
                raise ValueError(f"{self.name}: joint {model.names[i]} ({kind}) is not a revolute joint of a serial "
                                 "chain; the compiled per-step IK (serial_chain_ik) needs one")
            axes.append(REVOLUTE_AXES[kind])
        frame = model.frames[self.handle_frame]
        if frame.parentJoint != model.njoints - 1:
            raise ValueError(f"{self.name}: the handle frame is not on the last joint")
        placements = [model.jointPlacements[i] for i in range(1, model.njoints)]
        return SerialChain(joint_R=np.array([m.rotation for m in placements]),
                           joint_p=np.array([m.translation for m in placements]), axes=np.array(axes, dtype=float),
                           frame_R=frame.placement.rotation.copy(), frame_p=frame.placement.translation.copy(),
                           base_R=self.base_rot, base_p=self.base_pos)

    def _add_handle(self, handle: HandleSpec) -> None:
        model = self.model
        tool0 = model.frames[model.getFrameId("tool0")]
        joint = tool0.parentJoint
        for mass, centre, inertia in handle_parts(handle):
            placement = tool0.placement * pin.SE3(np.eye(3), centre)
            body = pin.Inertia(mass, np.zeros(3), inertia)
            model.inertias[joint] = model.inertias[joint] + placement.act(body)
        for name, offset in (("sensor", 0.0), ("handle", handle.grip_offset)):
            placement = tool0.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, offset]))
            model.addFrame(pin.Frame(name, joint, tool0.parentFrame, placement, pin.FrameType.OP_FRAME))

    # -- kinematics in the world frame -------------------------------------------------------------
    def _update(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def handle_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation of the grip centre."""
        self._update(q)
        oMf = self.data.oMf[self.handle_frame]
        return self.base_pos + self.base_rot @ oMf.translation, self.base_rot @ oMf.rotation

    def handle_jacobian(self, q: np.ndarray) -> np.ndarray:
        """6x6 Jacobian of the grip centre (linear; angular), world axes (LOCAL_WORLD_ALIGNED)."""
        self._update(q)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.handle_frame, pin.LOCAL_WORLD_ALIGNED)
        R = self.base_rot
        return np.vstack([R @ J[:3], R @ J[3:]])

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M_q (CRBA), without motor armature."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def inertia_terms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The handle's frame Jacobian (6 x 6, LOCAL_WORLD_ALIGNED in the base frame) and M_q^-1 (upper
        triangle, pinocchio's computeMinverse): what inverse_task_inertia combines."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.handle_frame, pin.LOCAL_WORLD_ALIGNED)
        return J, pin.computeMinverse(self.model, self.data, q)


# -- compiled: the apparent mass's inverse and the per-step IK ------------------------------------
@njit(cache=True)
def inverse_task_inertia(J, Minv_upper, R, out):
    """out = (R J_v) M_q^-1 (R J_v)^T: the inverse of the apparent mass at a point (000 eq. 5) from its
    6 x n frame Jacobian J (linear rows first), the upper triangle of M_q^-1 (as pinocchio's
    computeMinverse fills it) and the base rotation R to world axes."""
    n = J.shape[1]
    Jw = np.zeros((3, n))
    for a in range(3):
        for b in range(3):
            for j in range(n):
                Jw[a, j] += R[a, b] * J[b, j]
    for a in range(3):
        for b in range(3):
            s = 0.0
            for i in range(n):
                for j in range(n):
                    m = Minv_upper[i, j] if i <= j else Minv_upper[j, i]
                    s += Jw[a, i] * m * Jw[b, j]
            out[a, b] = s


@njit(cache=True)
def damped_step(J, err, damping, max_step):
    """The damped least-squares step J^T (J J^T + damping I)^-1 err (pinocchio's IK example), its
    norm capped at ``max_step``; J J^T + damping I is symmetric positive definite (Cholesky)."""
    n, m = J.shape
    dq = np.empty(m)
    damped_step_into(J, err, damping, max_step, np.empty((n, n)), np.empty((n, n)), np.empty(n), dq)
    return dq


@njit(cache=True, inline='always')
def damped_step_into(J, err, damping, max_step, A, L, y, dq):
    """damped_step written into dq (m,), with A and L (n, n) and y (n,) as its work arrays: the iPAM
    loop's tick runs it without allocating (ipam/arm_model.newton_ik_into). L's upper triangle is
    never read; the sums run in damped_step's order (the same values)."""
    n, m = J.shape
    matmul(J, J.T, A)
    for i in range(n):
        A[i, i] += damping
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = math.sqrt(s) if i == j else s / L[j, j]
    for i in range(n):
        s = err[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]
    for k in range(m):
        dq[k] = 0.0
        for i in range(n):
            dq[k] += J[i, k] * y[i]
    norm2 = 0.0
    for k in range(m):   # np.sum(dq * dq)'s order
        norm2 += dq[k] * dq[k]
    scale = min(1.0, max_step / max(math.sqrt(norm2), 1e-12))
    for k in range(m):
        dq[k] *= scale


@njit(cache=True)
def serial_chain_pose(q, chain, R_out, p_out, joint_pos, joint_axis):
    """Forward kinematics of a serial chain of revolute joints, world frame: the frame's rotation and
    position, and each joint's origin and axis (for the Jacobian). The chain is pinocchio's model of
    the robot (RobotKinematics.chain, a SerialChain)."""
    R = chain.base_R.copy()
    p = chain.base_p.copy()
    Rj, tmp = np.empty((3, 3)), np.empty((3, 3))
    for i in range(q.shape[0]):
        matvec_add(R, chain.joint_p[i], p, p)
        matmul(R, chain.joint_R[i], tmp)
        axis_rotation(chain.axes[i], q[i], Rj)
        matmul(tmp, Rj, R)
        joint_pos[i] = p
        matvec_add(R, chain.axes[i], np.zeros(3), joint_axis[i])
    matvec_add(R, chain.frame_p, p, p_out)
    matmul(R, chain.frame_R, R_out)


@njit(cache=True)
def _pose_error(R, p, R_des, p_des, err):
    """World-frame pose error [p_des - p; log3(R_des R^T)] (rotation vector of the remaining turn)."""
    for a in range(3):
        err[a] = p_des[a] - p[a]
    E = np.empty((3, 3))
    matmul(R_des, R.T, E)
    cos_angle = min(max((E[0, 0] + E[1, 1] + E[2, 2] - 1.0) / 2.0, -1.0), 1.0)
    angle = math.acos(cos_angle)
    wx, wy, wz = E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]
    scale = 0.5 if angle < 1e-8 else angle / (2.0 * math.sin(angle))   # small angles: log3 -> (E - E^T)/2
    err[3], err[4], err[5] = scale * wx, scale * wy, scale * wz


@njit(cache=True)
def serial_chain_ik(q_seed, R_des, p_des, chain, iters, tol, damping, max_step):
    """Damped least-squares IK for the frame's full pose from a nearby seed: Newton steps on the
    world-frame pose error with the world-aligned Jacobian (column i: [a_i x (p - o_i); a_i]).
    Returns (q, error norm before the last step taken)."""
    n = q_seed.shape[0]
    q = q_seed.copy()
    R, p = np.empty((3, 3)), np.empty(3)
    joint_pos, joint_axis = np.empty((n, 3)), np.empty((n, 3))
    err, J = np.empty(6), np.empty((6, n))
    err_norm = np.inf
    for _ in range(iters):
        serial_chain_pose(q, chain, R, p, joint_pos, joint_axis)
        _pose_error(R, p, R_des, p_des, err)
        err_norm = math.sqrt(np.sum(err * err))
        if err_norm < tol:
            break
        for i in range(n):
            a, o = joint_axis[i], joint_pos[i]
            J[0, i] = a[1] * (p[2] - o[2]) - a[2] * (p[1] - o[1])
            J[1, i] = a[2] * (p[0] - o[0]) - a[0] * (p[2] - o[2])
            J[2, i] = a[0] * (p[1] - o[1]) - a[1] * (p[0] - o[0])
            J[3, i], J[4, i], J[5, i] = a[0], a[1], a[2]
        q += damped_step(J, err, damping, max_step)
    return q, err_norm


class UrGeometry(NamedTuple):
    """A UR arm's lengths as the closed-form IK reads them (from its SerialChain, ur_geometry): joint 1
    turns about the base's z, joints 2-4 about parallel axes (y of joint 1's frame), joint 5 about the
    forearm's z, joint 6 about y, and the frame sits on joint 6's axis."""

    base_R: np.ndarray     # (3, 3) world
    base_p: np.ndarray     # (3,) world
    shoulder: np.ndarray   # (3,) joint 1's origin in the base frame
    y_offset: float        # d4: joints 2-6's common offset along joint 1's y (m)
    upper_arm: float       # joint 2 to joint 3 (m)
    forearm: float         # joint 3 to joint 4 (m)
    wrist: float           # joint 5 to joint 6, along joint 5's axis (m)
    tool: float            # joint 6's origin to the frame, along joint 6's axis (m)
    frame_R: np.ndarray    # (3, 3) the frame in joint 6


UR_AXES = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0))
UR_QUARTER_TURNS = (False, True, False, True, False, False)   # joint placements turned pi/2 about y
# The nonzero entries of each joint placement and of the frame's (all others 0): UR's kinematic pattern.
UR_OFFSETS = ((2,), (1,), (1, 2), (2,), (1,), (2,))


def ur_geometry(chain: SerialChain, tol: float = 1e-9) -> UrGeometry:
    """The closed-form IK's lengths of a UR chain; ValueError where the chain has another structure
    (then only the iterative serial_chain_ik applies)."""
    quarter = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])   # Ry(pi / 2)
    for i in range(6):
        R_expected = quarter if UR_QUARTER_TURNS[i] else np.eye(3)
        zero = np.delete(chain.joint_p[i], UR_OFFSETS[i])
        if (not np.allclose(chain.axes[i], UR_AXES[i], atol=tol) or not np.allclose(chain.joint_R[i], R_expected,
                                                                                      atol=tol)
                or not np.allclose(zero, 0.0, atol=tol)):
            raise ValueError(f"joint {i + 1} of the chain does not have a UR arm's axis and placement")
    if not np.allclose(chain.frame_p[[0, 2]], 0.0, atol=tol):
        raise ValueError("the chain's frame is not on joint 6's axis")
    p = chain.joint_p
    return UrGeometry(chain.base_R, chain.base_p, p[0].copy(), float(p[1, 1] + p[2, 1] + p[4, 1]), float(p[2, 2]),
                      float(p[3, 2]), float(p[5, 2]), float(chain.frame_p[1]), chain.frame_R)


@njit(cache=True)
def _nearest_turn(angle, near):
    """angle + 2 pi k closest to ``near``."""
    return angle + 2.0 * math.pi * round((near - angle) / (2.0 * math.pi))


@njit(cache=True)
def _closer(a, b, near):
    """a or b, whichever lies closer to ``near`` on the circle."""
    return a if abs(_nearest_turn(a, near) - near) <= abs(_nearest_turn(b, near) - near) else b


@njit(cache=True)
def ur_analytic_ik(R_des, p_des, q_near, geo):
    """The joint angles putting a UR's frame at (R_des, p_des), world, in closed form: of the 8
    solutions the one on ``q_near``'s branches (shoulder, wrist, elbow), each angle within pi of
    q_near's. Returns (q, ok); ok is False out of reach or within 1e-6 of the wrist singularity
    (sin q5 = 0), where q is meaningless."""
    return ur_analytic_ik_rotated(ur_joint6_rotation(R_des, geo), p_des, q_near, geo)


@njit(cache=True)
def ur_joint6_rotation(R_des, geo):
    """Joint 6's rotated frame in the base frame (3 x 3) that puts the UR's frame at rotation R_des,
    world: what ur_analytic_ik_rotated takes (a caller whose R_des stays fixed takes it once)."""
    R6 = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            R6[a, b] = (geo.base_R[0, a] * (R_des[0, 0] * geo.frame_R[b, 0] + R_des[0, 1] * geo.frame_R[b, 1]
                                            + R_des[0, 2] * geo.frame_R[b, 2])
                        + geo.base_R[1, a] * (R_des[1, 0] * geo.frame_R[b, 0] + R_des[1, 1] * geo.frame_R[b, 1]
                                              + R_des[1, 2] * geo.frame_R[b, 2])
                        + geo.base_R[2, a] * (R_des[2, 0] * geo.frame_R[b, 0] + R_des[2, 1] * geo.frame_R[b, 1]
                                              + R_des[2, 2] * geo.frame_R[b, 2]))
    return R6


@njit(cache=True)
def _joint6_origin(R6, p_des, geo, a):
    """Coordinate a of joint 6's origin in the base frame relative to joint 1's origin."""
    d = (geo.base_R[0, a] * (p_des[0] - geo.base_p[0]) + geo.base_R[1, a] * (p_des[1] - geo.base_p[1])
         + geo.base_R[2, a] * (p_des[2] - geo.base_p[2]))
    return d - geo.shoulder[a] - geo.tool * R6[a, 1]


@njit(cache=True, inline='always')
def ur_analytic_ik_rotated(R6, p_des, q_near, geo):
    """ur_analytic_ik from joint 6's rotation R6 (ur_joint6_rotation), on scalars: the iPAM loop runs it
    twice a tick, where each array would cost an allocation."""
    q = np.empty(6)
    x6, y6, z6 = (_joint6_origin(R6, p_des, geo, 0), _joint6_origin(R6, p_des, geo, 1),
                  _joint6_origin(R6, p_des, geo, 2))
    # q1: joint 6's origin lies y_offset along joint 1's y axis (-sin q1, cos q1, 0)
    r = math.hypot(x6, y6)
    if r <= abs(geo.y_offset):
        return q, False
    phi, lean = math.atan2(y6, x6), math.asin(geo.y_offset / r)
    q[0] = _closer(phi - lean, phi - math.pi + lean, q_near[0])
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    # M = Rz(q1)^T R6 = Ry(theta) Rz(q5) Ry(q6), theta = pi + q2 + q3 + q4 (two quarter turns about y);
    # the entries of M that the angles need
    m01 = c1 * R6[0, 1] + s1 * R6[1, 1]
    m10, m11, m12 = (-s1 * R6[0, 0] + c1 * R6[1, 0], -s1 * R6[0, 1] + c1 * R6[1, 1], -s1 * R6[0, 2] + c1 * R6[1, 2])
    m21 = R6[2, 1]
    q5 = math.acos(min(max(m11, -1.0), 1.0))
    q[4] = _closer(q5, -q5, q_near[4])
    s5 = math.sin(q[4])
    if abs(s5) < 1e-6:
        return q, False
    q[5] = math.atan2(m12 / s5, m10 / s5)
    theta = math.atan2(m21 / s5, -m01 / s5)
    # joints 2-4: a planar two-link arm in joint 1's xz plane, from joint 2 to joint 5's origin
    x = c1 * x6 + s1 * y6 - geo.wrist * math.sin(theta)
    z = z6 - geo.wrist * math.cos(theta)
    L2, L3 = geo.upper_arm, geo.forearm
    c3 = (x * x + z * z - L2 * L2 - L3 * L3) / (2.0 * L2 * L3)
    if abs(c3) > 1.0:
        return q, False
    q3 = math.acos(c3)
    q[2] = _closer(q3, -q3, q_near[2])
    alpha = math.atan2(x, z) - math.atan2(L3 * math.sin(q[2]), L2 + L3 * math.cos(q[2]))
    q[1] = alpha - 0.5 * math.pi
    q[3] = theta - math.pi - q[1] - q[2]
    for i in range(6):
        q[i] = _nearest_turn(q[i], q_near[i])
    return q, True


@njit(cache=True)
def robot_targets(desired, mirror_R, mirror_t, R_des, q_target, q_previous, master_chain, slave_chain, iters, tol,
                  damping, max_step):
    """Both robots' joint targets for one period (12,): the master's handle at desired[0], the slave's at
    desired[1] through the mirror map (R desired[1] + t; both rows are DT under 000 eq. 7), each solved
    by serial_chain_ik from the extrapolation of its last two targets (DT is smooth)."""
    q_new = np.empty(12)
    slave_target = np.empty(3)
    matvec_add(mirror_R, desired[1], mirror_t, slave_target)
    for r in range(2):
        seed = 2.0 * q_target[6 * r:6 * r + 6] - q_previous[6 * r:6 * r + 6]
        chain = master_chain if r == 0 else slave_chain
        target = desired[0] if r == 0 else slave_target
        q, _ = serial_chain_ik(seed, R_des, target, chain, iters, tol, damping, max_step)
        q_new[6 * r:6 * r + 6] = q
    return q_new
