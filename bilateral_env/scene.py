"""The MuJoCo scene, built with MjSpec: two UR arms, force/torque sensors, handles, and the patient.

World frame = patient (torso) frame: origin midway between the shoulders, x forward, y to the
patient's left, z up. The master serves the unaffected (right) arm, the slave the affected (left) arm;
the exercises and mirror maps are defined in this frame (protocols.py).

Parts:
- UR arms from the example-robot-data URDFs (the same files pinocchio loads), collision STLs as
  geometry (MuJoCo does not read the .dae visuals). Each joint gets a position servo (kp, kv set at
  build time), motor armature, the UR torque limit as ``actfrcrange`` and gravity compensation routed
  through the actuators (``actgravcomp``) so that it counts against the torque limit.
- A six-axis force/torque sensor between the flange and the handle of each robot (000 Fig. 1).
- The patient's arms: 7 DoF each as EXO-UL7's arm model (002 Table 1: shoulder flexion, abduction,
  rotation; elbow flexion; pronation; wrist flexion and deviation), segments from anthropometry.py,
  passive joint damping from 004 Table V (stiffness is applied by the patient model). The hand is
  strapped to the handle by a soft weld (a compliant strap, not a rigid merge) that holds its
  position; its rotational share (``strap_torquescale``) is 0 by default, so the hand may roll on the
  bar and the wrist is held by the patient's own tone.
- Contacts are disabled: inside the watchdog's workspace no two bodies can touch (the arms are 0.4 m
  apart and the patient's hands hold the handles), so collision detection would only cost time.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import mujoco
import numpy as np

from .anthropometry import ArmGeometry, cylinder_inertia
from .config import bounds
from .layout import ROLES, side_sign
from .robots import JOINT_NAMES, HandleSpec, RobotSpec, handle_parts, robots_root
from .servo import LinkTiming

# Patient arm joints, 002 Table 1 order (7 DoF).
ARM_JOINTS = ("sh_flex", "sh_abd", "sh_rot", "elbow", "pronation", "wrist_flex", "wrist_dev")
# Anatomical ranges of motion (AAOS norms) in 002 Table 1's angles. The shoulder is a ball joint, so its
# three ranges are checked by the watchdog only; sh_abd's negative range includes horizontal adduction
# (the hand moving across the body, up to ~90 deg).
ARM_RANGES_DEG = {
    "sh_flex": (-60, 180), "sh_abd": (-90, 150), "sh_rot": (-90, 90), "elbow": (0, 150),
    "pronation": (-90, 90), "wrist_flex": (-70, 80), "wrist_dev": (-25, 35),
}
# Joint armature of the patient's arm (kg m^2): small, for the conditioning of the light distal
# segments at the 2 ms step (an assumption with no physiological meaning).
ARM_ARMATURE = {"shoulder": 0.005, "elbow": 0.005, "pronation": 0.002, "wrist_flex": 0.002, "wrist_dev": 0.002}
# Handle orientation in the world: tool z points at the patient (-x), the bar (tool x) is vertical.
HANDLE_ROT_WORLD = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
BASE_YAW = np.pi  # the arm at q = 0 stretches along its base +x; turn it to face the patient


@dataclass(frozen=True)
class PhysicsConfig:
    timestep: float = field(metadata=bounds(1e-4, 0.01))
    servo_bandwidth: float = field(metadata=bounds(1.0, 2000.0))   # rad/s, joint servo natural frequency
    servo_damping_ratio: float = field(metadata=bounds(0.1, 5.0))
    strap_timeconst: float = field(metadata=bounds(0.002, 0.5))    # s, weld softness (MuJoCo solref)
    strap_torquescale: float = field(metadata=bounds(0.0, 1.0))    # rotational share of the strap
    link: LinkTiming                                               # command latencies (servo.py)


@dataclass(frozen=True)
class SceneSpec:
    master_robot: str
    slave_robot: str
    master_arm: ArmGeometry       # the unaffected arm, on the master
    slave_arm: ArmGeometry        # the affected arm, on the slave
    arm_damping: tuple[float, ...]  # N m s/rad per ARM_JOINTS (004 Table V)
    gravity_support: tuple[float, float]  # fraction of each arm's weight the patient carries
    robots: dict[str, RobotSpec]
    handle: HandleSpec
    physics: PhysicsConfig


def shoulder_position(arm: ArmGeometry, role: str) -> np.ndarray:
    return np.array([0.0, side_sign(role) * arm.shoulder_half_width, 0.0])


def robot_base_position(arm: ArmGeometry, robot: RobotSpec, role: str) -> np.ndarray:
    dx, d_out, dz = robot.base_offset
    return shoulder_position(arm, role) + np.array([dx, side_sign(role) * d_out, dz])


def base_rotation() -> np.ndarray:
    c, s = np.cos(BASE_YAW), np.sin(BASE_YAW)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _robot_spec_from_urdf(robot: str) -> mujoco.MjSpec:
    """The UR URDF with package:// paths resolved to the collision STLs, compiled by MuJoCo."""
    urdf_file = robots_root() / "ur_description" / "urdf" / f"{robot}_robot.urdf"
    if not urdf_file.is_file():
        raise FileNotFoundError(f"URDF of {robot} not found: {urdf_file}")
    text = urdf_file.read_text()
    mesh_pattern = r"package://example-robot-data/robots/ur_description/meshes/(\w+)/(?:visual|collision)/(\w+)\.(?:dae|stl)"
    text = re.sub(mesh_pattern, r"\1_\2.stl", text)
    mesh_dir = robots_root() / "ur_description" / "meshes" / robot / "collision"
    assets = {f"{robot}_{f.stem}.stl": f.read_bytes() for f in mesh_dir.glob("*.stl")}
    if not assets:
        raise FileNotFoundError(f"no collision meshes for {robot} in {mesh_dir}")
    return mujoco.MjSpec.from_string(text, assets=assets)


def _add_handle(spec: mujoco.MjSpec, handle: HandleSpec) -> None:
    """Sensor disc and handle bar on the URDF's tool0 frame; the F/T site sits on the sensor's tool face."""
    tool = spec.body("tool0")
    (ms, sensor_c, sensor_i), (mh, grip_c, grip_i) = handle_parts(handle)
    # ipos/iquat given explicitly: MjSpec would otherwise place the inertial frame at ``pos`` again.
    sensor = tool.add_body(name="sensor", pos=sensor_c, mass=ms, inertia=np.diag(sensor_i), ipos=[0, 0, 0],
                           iquat=[1, 0, 0, 0], explicitinertial=True)
    sensor.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[handle.sensor_radius, handle.sensor_thickness / 2, 0],
                    contype=0, conaffinity=0, mass=0, rgba=[0.2, 0.2, 0.2, 1])
    grip = tool.add_body(name="handle", pos=grip_c, mass=mh, inertia=np.diag(grip_i), ipos=[0, 0, 0],
                         iquat=[1, 0, 0, 0], explicitinertial=True)
    _add_compliance(grip, handle)
    # The bar along tool x (vertical in the world): a cylinder rotated from z to x.
    grip.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[handle.handle_radius, handle.handle_length / 2, 0],
                  quat=[np.cos(np.pi / 4), 0, np.sin(np.pi / 4), 0], contype=0, conaffinity=0, mass=0,
                  rgba=[0.9, 0.5, 0.1, 1])
    grip.add_site(name="grip", size=[0.01, 0, 0])
    # The sensor measures what passes from the handle bar to the sensor body: at the sensor's tool face.
    grip.add_site(name="ft", pos=[0.0, 0.0, handle.sensor_thickness - handle.grip_offset], size=[0.005, 0, 0])
    spec.add_sensor(name="force", type=mujoco.mjtSensor.mjSENS_FORCE, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="ft")
    spec.add_sensor(name="torque", type=mujoco.mjtSensor.mjSENS_TORQUE, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="ft")
    spec.add_sensor(name="grip_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="grip")
    spec.add_sensor(name="grip_vel", type=mujoco.mjtSensor.mjSENS_FRAMELINVEL, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="grip")
    spec.add_sensor(name="ft_rot", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="ft")


def _add_compliance(grip: mujoco.MjsBody, handle: HandleSpec) -> None:
    """The arm's structural compliance lumped at the handle: three spring-damper slides in tool0 axes.

    A UR arm's harmonic drives and links give way a little under a push (a few N/mm at the tool), so the
    handle's measured position departs from the command in proportion to the patient's force: this is
    the master error of paper 000's active protocol, which grows with the pushes (000 V.A). pinocchio
    models the rigid arm (the slides at zero), where the tests hold the two models equal.
    """
    k = handle.mount_stiffness
    c = 2.0 * handle.mount_damping_ratio * np.sqrt(k * handle.handle_mass)
    for axis in np.eye(3):
        grip.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis, stiffness=k, damping=c, armature=0.01)


def limit_robot_joint(spec: mujoco.MjSpec, name: str, armature: float, torque: float) -> mujoco.MjsJoint:
    """A UR joint's motor armature and torque limit, with gravity compensation routed through the
    actuator (``actgravcomp``) so that it counts against the limit."""
    joint = spec.joint(name)
    joint.armature = armature
    joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
    joint.actfrcrange = [-torque, torque]
    joint.actgravcomp = True
    return joint


def _add_servos(spec: mujoco.MjSpec, robot: RobotSpec, home_inertia: np.ndarray, phys: PhysicsConfig) -> None:
    """Position servos: kp = I w^2, kv = 2 zeta I w with I the joint's inertia at home (incl. armature)."""
    w, zeta = phys.servo_bandwidth, phys.servo_damping_ratio
    for name, armature, torque, inertia in zip(JOINT_NAMES, robot.armature, robot.joint_torque_limit,
                                               home_inertia):
        joint = limit_robot_joint(spec, name, armature, torque)
        # An integrated-velocity servo: the activation is the joint target, ramped inside MuJoCo by a
        # velocity command, so servoj's linear interpolation costs no Python per substep.
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_intvelocity(kp=inertia * w**2, kv=2 * zeta * inertia * w)
        act.actrange = list(joint.range)
        act.actearly = True  # the force uses this substep's target, as servoj does at its tick
        spec.add_sensor(name=f"{name}_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=name)
        spec.add_sensor(name=f"{name}_vel", type=mujoco.mjtSensor.mjSENS_JOINTVEL,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=name)
    for body in spec.bodies[1:]:
        body.gravcomp = 1.0


def _robot_spec(robot: str, robot_cfg: RobotSpec, handle: HandleSpec, home_inertia: np.ndarray,
                phys: PhysicsConfig) -> mujoco.MjSpec:
    spec = _robot_spec_from_urdf(robot)
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 0, 0
        geom.rgba = [0.55, 0.6, 0.68, 1.0]
    _add_handle(spec, handle)
    _add_servos(spec, robot_cfg, home_inertia, phys)
    return spec


def _add_capsule(body: mujoco.MjsBody, length: float, radius: float, rgba: list[float]) -> None:
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, -length], size=[radius, 0, 0],
                  contype=0, conaffinity=0, mass=0, rgba=rgba)


def _add_arm(spec: mujoco.MjSpec, role: str, arm: ArmGeometry, damping: tuple[float, ...],
             support: float) -> None:
    """A 7-DoF human arm hanging along -z in its zero posture (002 Table 1's DoFs).

    The shoulder is a ball joint (arm.py: no gimbal lock; reported in 002's three angles), the elbow,
    pronation and wrist are hinges with anatomical limits.
    """
    s = side_sign(role)
    axes = {"elbow": (0, -1, 0), "pronation": (0, 0, s), "wrist_flex": (0, -1, 0), "wrist_dev": (s, 0, 0)}
    skin = [0.93, 0.76, 0.64, 1.0]
    parent = spec.worldbody
    chain = [("upper", shoulder_position(arm, role), arm.upper, ()),
             ("lower", (0, 0, -arm.upper.length), arm.lower, ARM_JOINTS[3:5]),
             ("hand", (0, 0, -arm.lower.length), arm.hand, ARM_JOINTS[5:])]
    for seg_name, pos, seg, joints in chain:
        body = parent.add_body(name=f"{role}_arm_{seg_name}", pos=pos, mass=seg.mass, ipos=[0, 0, -seg.com],
                               inertia=cylinder_inertia(seg), explicitinertial=True, gravcomp=support)
        if seg_name == "upper":
            _add_shoulder(spec, body, role, damping)
        for jname in joints:
            lo, hi = ARM_RANGES_DEG[jname]
            body.add_joint(name=f"{role}_arm_{jname}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axes[jname],
                           range=np.deg2rad([lo, hi]), limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                           damping=damping[ARM_JOINTS.index(jname)], armature=ARM_ARMATURE[jname])
            spec.add_sensor(name=f"{role}_arm_{jname}_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                            objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=f"{role}_arm_{jname}")
        radius = 0.045 if seg_name == "upper" else 0.035
        _add_capsule(body, arm.grip_distance if seg_name == "hand" else seg.length, radius, skin)
        parent = body
    parent.add_site(name=f"{role}_arm_grip", pos=[0, 0, -arm.grip_distance], size=[0.012, 0, 0])


def _add_shoulder(spec: mujoco.MjSpec, body: mujoco.MjsBody, role: str, damping: tuple[float, ...]) -> None:
    """Ball joint with the shoulder's passive damping (004 Table V's theta3-5 share one value)."""
    shoulder_damping = damping[ARM_JOINTS.index("sh_flex")]
    body.add_joint(name=f"{role}_arm_shoulder", type=mujoco.mjtJoint.mjJNT_BALL, damping=shoulder_damping,
                   armature=ARM_ARMATURE["shoulder"])
    spec.add_sensor(name=f"{role}_arm_shoulder_quat", type=mujoco.mjtSensor.mjSENS_BALLQUAT,
                    objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=f"{role}_arm_shoulder")


def _add_furniture(spec: mujoco.MjSpec, spec_in: SceneSpec) -> None:
    """Torso, seat and table as visuals, and a light; rendering.framed_camera frames the scene."""
    w = spec_in.master_arm.shoulder_half_width
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[-0.08, 0, -0.28], size=[0.1, w * 0.9, 0.3],
                            contype=0, conaffinity=0, rgba=[0.3, 0.45, 0.7, 1])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[-0.06, 0, 0.2], size=[0.1, 0, 0],
                            contype=0, conaffinity=0, rgba=[0.93, 0.76, 0.64, 1])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[-0.1, 0, -0.62], size=[0.25, 0.25, 0.04],
                            contype=0, conaffinity=0, rgba=[0.35, 0.3, 0.25, 1])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.75, 0, -0.33], size=[0.25, 0.6, 0.03],
                            contype=0, conaffinity=0, rgba=[0.6, 0.6, 0.6, 1])
    spec.worldbody.add_light(pos=[0.3, 0, 2.0], dir=[0, 0, -1])
    # Software (OSMesa) rendering's cost is the shadow map and multisampling: a 1024 map without
    # multisampling draws a 640 x 480 frame about 4 x faster than MuJoCo's 4096 and 4 samples, and
    # looks the same at that size (benchmarks/recording.py's videos).
    spec.visual.quality.shadowsize = 1024
    spec.visual.quality.offsamples = 0


def build_scene(spec_in: SceneSpec, home_inertia: dict[str, np.ndarray]) -> mujoco.MjModel:
    """Compile the scene. ``home_inertia[role]`` is the diagonal of M_q at home (pinocchio), for gains."""
    spec = mujoco.MjSpec()
    spec.modelname = "bilateral_rehab"
    spec.compiler.degree = False  # all angles below are radians
    opt = spec.option
    opt.timestep = spec_in.physics.timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # No contacts can occur (module docstring); no auto-reset, so instability shows as a warning.
    opt.disableflags = int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    arms = {"master": spec_in.master_arm, "slave": spec_in.slave_arm}
    robots = {"master": spec_in.master_robot, "slave": spec_in.slave_robot}
    for role in ROLES:
        robot = robots[role]
        cfg = spec_in.robots[robot]
        child = _robot_spec(robot, cfg, spec_in.handle, home_inertia[role] + np.array(cfg.armature),
                            spec_in.physics)
        pos = robot_base_position(arms[role], cfg, role)
        frame = spec.worldbody.add_frame(pos=pos, quat=[np.cos(BASE_YAW / 2), 0, 0, np.sin(BASE_YAW / 2)])
        spec.attach(child, frame=frame, prefix=f"{role}_")
    for role, support in zip(ROLES, spec_in.gravity_support):
        _add_arm(spec, role, arms[role], spec_in.arm_damping, support)
        weld = spec.add_equality(name=f"{role}_strap", type=mujoco.mjtEq.mjEQ_WELD,
                                 objtype=mujoco.mjtObj.mjOBJ_BODY, name1=f"{role}_arm_hand",
                                 name2=f"{role}_handle")
        weld.solref = [spec_in.physics.strap_timeconst, 1.0]
        weld.data = np.zeros_like(weld.data)
        weld.data[10] = spec_in.physics.strap_torquescale
    _add_furniture(spec, spec_in)
    return spec.compile()
