"""The MuJoCo scene of paper 004's system, built with MjSpec: the 6-DoF arm and two UR5s at its orthoses.

World frame = the patient's torso frame of the bilateral scene (x forward, y left, z up, origin
midway between the shoulders). The arm is the patient's left arm; F0 of 004 Table I sits at the left
shoulder with the world's axes (arm_model docstring).

- The arm: one body per link of 004 Table I, placed by the table's constant transforms, with the
  model's joints as MuJoCo joints (d1, d2 slides; theta3-theta6 hinges, each along / about its
  body's z, as DH). Masses from anthropometry.py (004 Table V): the upper arm on the theta5 body, the
  forearm and hand as one rigid body on the theta6 body (the model has no wrist). Passive joint
  impedance of 004 Table V as MuJoCo joint stiffness and damping about the rest posture. A
  voluntary share of the arm's weight (``voluntary_support``) is carried by the patient through
  gravcomp; 0 is 004's passive arm (simplified patient, stated).
- The robots: UR5s from the example-robot-data URDF (the same file pinocchio loads), as the
  bilateral scene; a JR3-class sensor disc and the orthosis cuff on tool0. 004's iPAM robots are
  3-DoF pneumatic arms that control only the orthosis centre's position; a UR5 is the nearest real
  arm in example-robot-data and holds its tool at a fixed orientation, which the orthosis's free
  rotations make irrelevant to the arm.
- The orthoses: the cuff hangs on tool0 through a spring-damper in three axes (the inflatable insert,
  ``cuff_stiffness``), and the arm's orthosis centre is joined to the cuff's by a connect equality (a
  ball joint: positions coincide, rotations free, 004 Fig. 1b-c). Its constraint force is the
  interface force 0F of 004 eq. 6. The robot's kinematics know the cuff's rest point on tool0
  ("orthosis_robot"), not the insert's deflection: an unmeasured error, as 004 VI discusses.
- Joint position servos on the UR joints (kp = I w^2, kv = 2 zeta I w, I the joint's inertia at the
  seed posture), torque limits as ``actfrcrange``, the robots' own weight compensated (004 III.B).
- Contacts are disabled: the robots sit beside the arm; collisions are not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ..anthropometry import ArmGeometry, cylinder_inertia
from ..config import ConfigError, bounds
from ..robots import JOINT_NAMES, HandleSpec, RobotSpec, handle_parts
from ..scene import _robot_spec_from_urdf, limit_robot_joint
from .arm_model import JOINTS, PRISMATIC, TABLE_I_ALPHA, TABLE_I_THETA_OFFSET

ROBOTS = ("upper", "lower")     # the robot at the upper-arm orthosis, the one at the forearm orthosis
ARM_ARMATURE = (0.5, 0.5, 0.01, 0.01, 0.005, 0.005)   # kg | kg m^2: conditioning of the light links


@dataclass(frozen=True)
class RobotPlacement:
    base: tuple[float, float, float] = field(metadata=bounds(-3.0, 3.0))   # world, m
    seed_q: tuple[float, ...] = field(metadata=bounds(-7.0, 7.0))          # IK seed at the movement's start


@dataclass(frozen=True)
class IpamSceneConfig:
    """ipam.yaml ``scene``."""

    timestep: float = field(metadata=bounds(1e-4, 0.01))
    upper: RobotPlacement
    lower: RobotPlacement
    tool_rotation: tuple[float, ...] = field(metadata=bounds(-1.0, 1.0))   # 3 x 3 row-major, world
    orthosis: HandleSpec                  # sensor disc and cuff on tool0; grip_offset = flange to centre
    cuff_stiffness: float = field(metadata=bounds(100.0, 1e6))    # N/m per axis, the inflatable insert
    cuff_damping_ratio: float = field(metadata=bounds(0.05, 5.0))
    cuff_timeconst: float = field(metadata=bounds(0.002, 0.2))   # s, the connect's (stiff) solref
    servo_bandwidth: float = field(metadata=bounds(1.0, 2000.0))
    servo_damping_ratio: float = field(metadata=bounds(0.1, 5.0))
    joint_range_deg: tuple[tuple[float, float], ...]    # the arm's anatomical ranges, theta3-theta6
    translation_range: tuple[float, float] = field(metadata=bounds(-0.2, 0.2))   # m, d1 and d2

    def __post_init__(self) -> None:
        R = np.asarray(self.tool_rotation, float)
        if R.shape != (9,) or not np.allclose(R.reshape(3, 3) @ R.reshape(3, 3).T, np.eye(3), atol=1e-9):
            raise ConfigError("ipam.yaml: scene.tool_rotation must be 9 values of a rotation matrix")
        if len(self.joint_range_deg) != 4:
            raise ConfigError("ipam.yaml: scene.joint_range_deg needs 4 ranges (theta3-theta6)")

    @property
    def tool_R(self) -> np.ndarray:
        return np.asarray(self.tool_rotation, float).reshape(3, 3)

    def placement(self, robot: str) -> RobotPlacement:
        return getattr(self, robot)


@dataclass(frozen=True)
class ArmBody:
    """The arm's geometry and dynamics as the scene builds it."""

    geometry: ArmGeometry
    upper_orthosis: float         # L_u2, m
    forearm_orthosis: float       # L_l, m
    shoulder: np.ndarray          # world, m
    damping: np.ndarray           # (6,) SI, 004 Table V
    stiffness: np.ndarray         # (6,) SI, 004 Table V
    rest_q: np.ndarray            # (6,) the springs' reference and the rest posture
    voluntary_support: float      # share of the arm's weight the patient carries


def _dh_pose(theta: float, d: float, a: float, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """(pos, quat) of Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    pos = np.array([a * math.cos(theta), a * math.sin(theta), d])
    qz = np.array([math.cos(theta / 2), 0, 0, math.sin(theta / 2)])
    qx = np.array([math.cos(alpha / 2), math.sin(alpha / 2), 0, 0])
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, qz, qx)
    return pos, quat


def _forearm_inertia(geo: ArmGeometry) -> tuple[float, np.ndarray, np.ndarray]:
    """Forearm and hand as one rigid body along +x from the elbow: mass, CoM, inertia about the CoM."""
    parts = [(geo.lower, geo.lower.com), (geo.hand, geo.lower.length + geo.hand.com)]
    mass = sum(seg.mass for seg, _ in parts)
    com = sum(seg.mass * x for seg, x in parts) / mass
    inertia = np.zeros(3)
    for seg, x in parts:
        transverse, _, axial = cylinder_inertia(seg)
        inertia += np.array([axial, transverse + seg.mass * (x - com) ** 2, transverse + seg.mass * (x - com) ** 2])
    return mass, np.array([com, 0.0, 0.0]), inertia


def _add_arm(spec: mujoco.MjSpec, arm: ArmBody, scene: IpamSceneConfig) -> None:
    """The Table I chain: body k carries joint k (along / about its z); the next body sits at link k's
    constant transform with the joint's variable at zero."""
    geo = arm.geometry
    skin = [0.93, 0.76, 0.64, 1.0]
    parent = spec.worldbody
    pos, quat = arm.shoulder, np.array([1.0, 0, 0, 0])
    ranges = [scene.translation_range] * 2 + [tuple(np.deg2rad(r)) for r in scene.joint_range_deg]
    for k, name in enumerate(JOINTS):
        body = parent.add_body(name=f"arm_{name}", pos=pos, quat=quat)
        jtype = mujoco.mjtJoint.mjJNT_SLIDE if PRISMATIC[k] else mujoco.mjtJoint.mjJNT_HINGE
        body.add_joint(name=name, type=jtype, axis=[0, 0, 1], range=list(ranges[k]),
                       limited=mujoco.mjtLimited.mjLIMITED_TRUE, damping=float(arm.damping[k]),
                       stiffness=float(arm.stiffness[k]), springref=float(arm.rest_q[k]),
                       armature=ARM_ARMATURE[k])
        spec.add_sensor(name=f"{name}_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=name)
        if k < 4:   # links 1-4 of Table I: the virtual shoulder links, massless but for a trace
            body.mass, body.inertia, body.explicitinertial = 1e-3, [1e-6] * 3, True
            theta = TABLE_I_THETA_OFFSET[k]
            pos, quat = _dh_pose(theta, 0.0, 0.0, TABLE_I_ALPHA[k])
        parent = body
        if name == "theta5":   # the upper arm along z; the orthosis (F5b) at L_u2, the elbow (F5a) at L_u1
            upper = geo.upper
            t, _, ax = cylinder_inertia(upper)
            body.mass, body.ipos, body.inertia, body.explicitinertial = upper.mass, [0, 0, upper.com], [t, t, ax], True
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, upper.length],
                          size=[0.045, 0, 0], contype=0, conaffinity=0, mass=0, rgba=skin)
            body.add_site(name="arm_upper_orthosis", pos=[0, 0, arm.upper_orthosis], size=[0.015, 0, 0])
            pos, quat = _dh_pose(0.0, upper.length, 0.0, TABLE_I_ALPHA[4])
        if name == "theta6":   # forearm and hand along x; the orthosis (F6) at L_l
            mass, com, inertia = _forearm_inertia(geo)
            body.mass, body.ipos, body.inertia, body.explicitinertial = mass, com, inertia, True
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                          fromto=[0, 0, 0, geo.lower.length + geo.hand.length, 0, 0], size=[0.035, 0, 0],
                          contype=0, conaffinity=0, mass=0, rgba=skin)
            body.add_site(name="arm_lower_orthosis", pos=[arm.forearm_orthosis, 0, 0], size=[0.015, 0, 0])
            body.add_site(name="arm_hand", pos=[geo.lower.length + geo.hand.com, 0, 0], size=[0.01, 0, 0])
    for body in spec.bodies:
        if body.name.startswith("arm_"):
            body.gravcomp = arm.voluntary_support


def _robot_spec(scene: IpamSceneConfig, spec_robot: RobotSpec, seed_inertia: np.ndarray) -> mujoco.MjSpec:
    """A UR5 with the sensor disc and orthosis cuff on tool0 and position servos on its joints."""
    spec = _robot_spec_from_urdf("ur5")
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0
        geom.rgba = [0.55, 0.6, 0.68, 1.0]
    tool = spec.body("tool0")
    (ms, sensor_c, sensor_i), (mc, cuff_c, cuff_i) = handle_parts(scene.orthosis)
    sensor = tool.add_body(name="sensor", pos=sensor_c, mass=ms, inertia=np.diag(sensor_i), ipos=[0, 0, 0],
                           iquat=[1, 0, 0, 0], explicitinertial=True)
    sensor.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[scene.orthosis.sensor_radius,
                    scene.orthosis.sensor_thickness / 2, 0], contype=0, conaffinity=0, mass=0, rgba=[0.2, 0.2, 0.2, 1])
    cuff = tool.add_body(name="cuff", pos=cuff_c, mass=mc, inertia=np.diag(cuff_i), ipos=[0, 0, 0],
                         iquat=[1, 0, 0, 0], explicitinertial=True)
    cuff.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[scene.orthosis.handle_radius,
                  scene.orthosis.handle_length / 2, 0], quat=[math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0],
                  contype=0, conaffinity=0, mass=0, rgba=[0.2, 0.5, 0.9, 0.6])
    # The inflatable insert (004 II.A.2): a spring-damper in three tool axes between the robot and
    # the arm's orthosis centre. The robot knows only its own side (site "orthosis_robot").
    k = scene.cuff_stiffness
    c = 2.0 * scene.cuff_damping_ratio * math.sqrt(k * scene.orthosis.handle_mass)
    for axis in np.eye(3):
        cuff.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, stiffness=k, damping=c, armature=0.01)
    cuff.add_site(name="orthosis", size=[0.012, 0, 0])
    tool.add_site(name="orthosis_robot", pos=cuff_c, size=[0.008, 0, 0])
    w, zeta = scene.servo_bandwidth, scene.servo_damping_ratio
    for name, armature, torque, inertia in zip(JOINT_NAMES, spec_robot.armature, spec_robot.joint_torque_limit,
                                               seed_inertia):
        joint = limit_robot_joint(spec, name, armature, torque)
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        i_total = inertia + armature
        act.set_to_position(kp=i_total * w**2, kv=2 * zeta * i_total * w)
        act.ctrlrange = list(joint.range)
    for body in spec.bodies[1:]:
        body.gravcomp = 1.0
    return spec


def build_scene(scene: IpamSceneConfig, arm: ArmBody, ur5: RobotSpec,
                seed_inertia: dict[str, np.ndarray]) -> mujoco.MjModel:
    """Compile the scene; ``seed_inertia[robot]`` is the diagonal of M_q at its seed (pinocchio)."""
    spec = mujoco.MjSpec()
    spec.modelname = "ipam"
    spec.compiler.degree = False
    spec.option.timestep = scene.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.disableflags = int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    _add_arm(spec, arm, scene)
    for robot in ROBOTS:
        child = _robot_spec(scene, ur5, seed_inertia[robot])
        frame = spec.worldbody.add_frame(pos=list(scene.placement(robot).base), quat=[1, 0, 0, 0])
        spec.attach(child, frame=frame, prefix=f"{robot}_")
        eq = spec.add_equality(name=f"{robot}_cuff", type=mujoco.mjtEq.mjEQ_CONNECT,
                               objtype=mujoco.mjtObj.mjOBJ_SITE, name1=f"arm_{robot}_orthosis",
                               name2=f"{robot}_orthosis")
        eq.solref = [scene.cuff_timeconst, 1.0]
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[-0.08, 0, -0.28], size=[0.1, 0.17, 0.3],
                            contype=0, conaffinity=0, rgba=[0.3, 0.45, 0.7, 1])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[-0.06, 0, 0.2], size=[0.1, 0, 0],
                            contype=0, conaffinity=0, rgba=[0.93, 0.76, 0.64, 1])
    spec.worldbody.add_light(pos=[0.3, 0, 2.0], dir=[0, 0, -1])
    spec.worldbody.add_camera(name="side", pos=[0.3, 2.2, 0.1], xyaxes=[-1, 0, 0, 0, 0, 1])
    return spec.compile()
