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

import numpy as np
import pinocchio as pin

from .config import bounds, config_path, from_mapping, load_yaml
from .kernels import damped_step, inverse_task_inertia

URDF_NAMES = {"ur5": "ur5_robot.urdf", "ur10": "ur10_robot.urdf"}
JOINT_NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
               "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
FLANGE_LINK = "wrist_3_link"


@dataclass(frozen=True)
class RobotSpec:
    """One UR model's data (configs/robots.yaml); limits from REFERENCE.md (ros-industrial)."""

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

    def _serial_chain(self) -> tuple[np.ndarray, ...]:
        """The model as kernels.serial_chain_pose takes it: joint placements and axes, the handle frame's
        placement on the last joint, the base in the world. Only for a serial chain of 1-dof revolute
        joints about a local axis (every UR is)."""
        model = self.model
        axes = []
        for i in range(1, model.njoints):
            kind = model.joints[i].shortname()
            if model.parents[i] != i - 1 or kind not in REVOLUTE_AXES:
                raise ValueError(f"{self.name}: joint {model.names[i]} ({kind}) is not a revolute joint of a serial "
                                 "chain; the compiled per-step IK (kernels.serial_chain_ik) needs one")
            axes.append(REVOLUTE_AXES[kind])
        frame = model.frames[self.handle_frame]
        if frame.parentJoint != model.njoints - 1:
            raise ValueError(f"{self.name}: the handle frame is not on the last joint")
        placements = [model.jointPlacements[i] for i in range(1, model.njoints)]
        return (np.array([m.rotation for m in placements]), np.array([m.translation for m in placements]),
                np.array(axes, dtype=float), frame.placement.rotation.copy(), frame.placement.translation.copy(),
                self.base_rot, self.base_pos)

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
        triangle, pinocchio's computeMinverse): what kernels.inverse_task_inertia combines."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.handle_frame, pin.LOCAL_WORLD_ALIGNED)
        return J, pin.computeMinverse(self.model, self.data, q)

    def inverse_apparent_mass(self, q: np.ndarray) -> np.ndarray:
        """J_v M_q^-1 J_v^T at the handle, world axes: the inverse of the apparent mass (000 eq. 5), which
        the admittance's state matrix uses directly."""
        out = np.empty((3, 3))
        inverse_task_inertia(*self.inertia_terms(q), self.base_rot, out)
        return out

    def apparent_mass(self, q: np.ndarray) -> np.ndarray:
        """Translational apparent mass at the handle, (J_v M_q^-1 J_v^T)^-1, world axes (000 eq. 5)."""
        return np.linalg.inv(self.inverse_apparent_mass(q))

    def ik(self, p_world: np.ndarray, R_world: np.ndarray, q_seed: np.ndarray, *, iters: int = 50,
           tol: float = 1e-10, damping: float = 1e-6, max_step: float = 0.3) -> tuple[np.ndarray, float]:
        """Damped least-squares IK for the full handle pose; returns (q, final error norm).

        Follows pinocchio's examples/inverse-kinematics.py (log6 error in the local frame); only the
        handle's frame is placed each iteration, and the 6x6 damped step is a compiled solve.
        """
        model, data, frame = self.model, self.data, self.handle_frame
        p_base = self.base_rot.T @ (np.asarray(p_world) - self.base_pos)
        oMdes = pin.SE3(self.base_rot.T @ R_world, p_base)
        q = np.array(q_seed, dtype=float)
        err_norm = np.inf
        for _ in range(iters):
            pin.forwardKinematics(model, data, q)
            iMd = pin.updateFramePlacement(model, data, frame).actInv(oMdes)
            err = pin.log6(iMd).vector
            err_norm = math.sqrt(err @ err)
            if err_norm < tol:
                break
            J = pin.Jlog6(iMd.inverse()) @ pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)
            # J here is d(err)/dq up to sign: err' = -Jlog6 J dq; no wild jumps near singularities.
            q = pin.integrate(model, q, damped_step(J, err, damping, max_step))
        return q, err_norm
