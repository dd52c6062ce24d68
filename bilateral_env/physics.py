"""The assembled world of one env (dm_control's Physics): the MuJoCo model and data, named indices,
the pinocchio robots, the sensors' and servo's state, buffers, and named readouts.

One call, :meth:`Physics.simulate_period`, runs a control period (substeps.simulate_period) and
returns a named result; the task (protocols.py) and the env read the physics only through the
readouts here, never through raw MjData indices.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from .admittance import AdmittanceConfig
from .algebra import quat_mul
from .anthropometry import ArmGeometry, SubjectsConfig, arm_geometry
from .arm import angles_to_posture, arm_angles, posture_difference
from .config import config_path, from_mapping, load_yaml
from .layout import ROLES, side_sign
from .patient import ArmIndices, ArmProfile, ArmReadouts, PatientConfig, PatientModel
from .robots import (
    IK_DAMPING,
    IK_ITERS,
    IK_MAX_STEP,
    IK_TOL,
    JOINT_NAMES,
    RobotKinematics,
    RobotsConfig,
    inverse_task_inertia,
    robot_targets,
    serial_chain_ik,
)
from .safety import Limits, SafetyConfig, describe_violation, instability, scene_limits
from .scene import (
    ARM_JOINTS,
    ARM_RANGES_DEG,
    HANDLE_ROT_WORLD,
    PhysicsConfig,
    SceneSpec,
    base_rotation,
    build_scene,
    robot_base_position,
    shoulder_position,
)
from .sensors import ForceSensors, handle_forces
from .servo import ServoRamps, arrival_substeps
from .spasticity import range_violation
from .substeps import MjViews, PeriodTiming, SensingState, SensorChannels, simulate_period
from .trajectories import ExercisesConfig

SERVO_RATES = (500.0, 125.0)  # Hz: e-Series RTDE, CB3 servoj (docs/reference.md)
SETTLE_TIME = 0.3             # s of physics at reset before the sensors are tared
RESET_IK_ITERS, RESET_IK_TOL = 200, 1e-10   # the start pose from the robot's home posture


@dataclass(frozen=True)
class Configs:
    robots: RobotsConfig
    subjects: SubjectsConfig
    exercises: ExercisesConfig
    patient: PatientConfig
    admittance: AdmittanceConfig
    safety: SafetyConfig
    physics: PhysicsConfig


@functools.cache
def default_configs() -> Configs:
    """The shipped configs, loaded and validated once per process."""
    return Configs(
        robots=RobotsConfig.load(), subjects=SubjectsConfig.load(), exercises=ExercisesConfig.load(),
        patient=PatientConfig.load(), admittance=AdmittanceConfig.load(), safety=SafetyConfig.load(),
        physics=from_mapping(PhysicsConfig, load_yaml(config_path("physics.yaml")), "physics.yaml"),
    )


class Indices:
    """Addresses in MjModel of everything the physics reads or writes, per role; ``arms`` and
    ``channels`` are the named records the compiled loop takes."""

    def __init__(self, model: mujoco.MjModel):
        def jnt(name: str) -> mujoco._structs._MjModelJointViews:
            return model.joint(name)

        self.robot_qpos = {r: np.array([jnt(f"{r}_{j}").qposadr[0] for j in JOINT_NAMES]) for r in ROLES}
        self.robot_dof = {r: np.array([jnt(f"{r}_{j}").dofadr[0] for j in JOINT_NAMES]) for r in ROLES}
        hinges = ARM_JOINTS[3:]
        # Arm posture (arm.py): shoulder quaternion (4 qpos, 3 dofs), then the 4 hinges.
        self.arm_qpos = {r: np.concatenate([jnt(f"{r}_arm_shoulder").qposadr[0] + np.arange(4),
                                            [jnt(f"{r}_arm_{j}").qposadr[0] for j in hinges]]) for r in ROLES}
        self.arm_dof = {r: np.concatenate([jnt(f"{r}_arm_shoulder").dofadr[0] + np.arange(3),
                                           [jnt(f"{r}_arm_{j}").dofadr[0] for j in hinges]]) for r in ROLES}
        self.actuators = np.array([model.actuator(f"{r}_{j}").id for r in ROLES for j in JOINT_NAMES])
        self.grip_site = np.array([model.site(f"{r}_grip").id for r in ROLES])
        self.hand_site = np.array([model.site(f"{r}_arm_grip").id for r in ROLES])
        # Index arrays into sensordata, so a buffer of substeps (n, nsensordata) slices in one go.
        self.sens_force = self._sensor_block(model, [f"{r}_force" for r in ROLES], 3)         # (2, 3)
        self.sens_ft_quat = self._sensor_block(model, [f"{r}_ft_rot" for r in ROLES], 4)      # (2, 4)
        self.sens_grip_pos = self._sensor_block(model, [f"{r}_grip_pos" for r in ROLES], 3)   # (2, 3)
        self.sens_grip_vel = self._sensor_block(model, [f"{r}_grip_vel" for r in ROLES], 3)   # (2, 3)
        self.sens_robot_q = np.concatenate([self._sensor_block(model, [f"{r}_{j}_pos" for j in JOINT_NAMES], 1)
                                            .ravel() for r in ROLES])                          # (12,)
        self.sens_robot_qd = np.concatenate([self._sensor_block(model, [f"{r}_{j}_vel" for j in JOINT_NAMES], 1)
                                             .ravel() for r in ROLES])                         # (12,)
        self.sens_arm_posture = np.stack([np.concatenate([
            self._sensor_block(model, [f"{r}_arm_shoulder_quat"], 4).ravel(),
            self._sensor_block(model, [f"{r}_arm_{j}_pos" for j in hinges], 1).ravel()]) for r in ROLES])  # (2, 8)
        self.strap = np.array([model.eq(f"{r}_strap").id for r in ROLES])
        self.upper_body = np.array([model.body(f"{r}_arm_upper").id for r in ROLES])
        self.arm_chain = np.array([[model.body(f"{r}_arm_upper").id, model.body(f"{r}_arm_lower").id] for r in ROLES])
        self.arm_bodies = np.array([[model.body(f"{r}_arm_{b}").id for b in ("upper", "lower", "hand")] for r in ROLES])
        self.all_robot_qpos = np.concatenate([self.robot_qpos[r] for r in ROLES])
        self.all_arm_qpos = np.stack([self.arm_qpos[r] for r in ROLES])
        self.all_arm_dof = np.stack([self.arm_dof[r] for r in ROLES])
        self.act_adr = np.array([model.actuator_actadr[a] for a in self.actuators])
        self.arms = ArmIndices(qpos=self.all_arm_qpos, dof=self.all_arm_dof, hand_site=self.hand_site,
                               chain_body=self.arm_chain,
                               root_body=np.array([model.body_rootid[model.site_bodyid[s]] for s in self.hand_site]))
        self.channels = SensorChannels(force=self.sens_force, ft_quat=self.sens_ft_quat, grip_pos=self.sens_grip_pos,
                                       grip_vel=self.sens_grip_vel, robot_q=self.sens_robot_q,
                                       robot_qd=self.sens_robot_qd, affected_posture=self.sens_arm_posture[1])

    @staticmethod
    def _sensor_block(model: mujoco.MjModel, names: list[str], dim: int) -> np.ndarray:
        return np.stack([model.sensor(n).adr[0] + np.arange(dim) for n in names])


def natural_arm_posture(role: str) -> np.ndarray:
    """Seed posture (8 qpos) of a seated patient holding a handle in front: elbow bent, slight abduction."""
    return angles_to_posture(np.deg2rad([40.0, 15.0, 0.0, 100.0, 0.0, 0.0, 0.0]), side_sign(role))


def solve_arm_posture(model: mujoco.MjModel, data: mujoco.MjData, idx: Indices, role: str,
                      p_target: np.ndarray, iters: int = 300) -> np.ndarray:
    """Arm posture (8 qpos) putting the grip at ``p_target``: damped least squares with a pull toward
    the natural posture in the null space (the swivel angle of 002 eqs. 1-2 is left to that posture)."""
    qadr, dofs, site = idx.arm_qpos[role], idx.arm_dof[role], idx.hand_site[ROLES.index(role)]
    q_nat = natural_arm_posture(role)
    q = q_nat.copy()
    jacp = np.zeros((3, model.nv))
    hinge_lo, hinge_hi = model.jnt_range[[model.dof_jntid[d] for d in dofs[3:]]].T
    for it in range(iters):
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        err = p_target - data.site_xpos[site]
        mujoco.mj_jacSite(model, data, jacp, None, site)
        J = jacp[:, dofs]
        JJt = J @ J.T + 1e-3 * np.eye(3)
        dq = J.T @ np.linalg.solve(JJt, err)
        # The posture pull only once the hand is close, so it never stalls the reach.
        if np.linalg.norm(err) < 0.01 and it < iters - 50:
            null = np.eye(7) - J.T @ np.linalg.solve(JJt, J)
            to_natural = np.empty(7)
            posture_difference(q, q_nat, to_natural)
            dq += 0.05 * null @ -to_natural
        dq *= min(1.0, 0.2 / max(np.linalg.norm(dq), 1e-12))
        q = _integrate_posture(q, dq, hinge_lo + 0.05, hinge_hi - 0.05)
    data.qpos[qadr] = q
    mujoco.mj_kinematics(model, data)
    residual = float(np.linalg.norm(p_target - data.site_xpos[site]))
    if residual > 1e-4:
        raise ValueError(f"the {role} arm cannot reach its handle at {np.round(p_target, 3)} "
                         f"(residual {residual:.4f} m): check the subject's arm length and the exercise")
    return q


def _integrate_posture(q: np.ndarray, dq: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Posture + dof displacement: the shoulder rotates by dq[:3] in its local frame; hinges clipped."""
    angle = np.linalg.norm(dq[:3])
    axis = dq[:3] / angle if angle > 1e-12 else np.zeros(3)
    quat = np.empty(4)
    quat_mul(q[:4], np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis]), quat)
    return np.concatenate([quat / np.linalg.norm(quat), np.clip(q[4:] + dq[3:], lo, hi)])


def arm_reach(arm: ArmGeometry) -> float:
    return arm.upper.length + arm.lower.length + arm.grip_distance


def build_world(configs: Configs, *, master: str, slave: str, master_arm: ArmGeometry, slave_arm: ArmGeometry,
                weight_compensated: tuple[float, float]) -> tuple[mujoco.MjModel, dict[str, RobotKinematics]]:
    """Compile the scene; servo gains use each robot's joint inertia at its home posture (pinocchio).
    ``weight_compensated``: the share of each arm's weight (master side, slave side) that does not load
    the handle: the patient's own ``gravity_support`` and any system support (training_modes.py)."""
    arms = {"master": master_arm, "slave": slave_arm}
    robot_names = {"master": master, "slave": slave}
    kin = {}
    home_inertia = {}
    for role in ROLES:
        cfg = configs.robots.robot(robot_names[role])
        kin[role] = RobotKinematics(robot_names[role], configs.robots.handle,
                                    robot_base_position(arms[role], cfg, role), base_rotation())
        home_inertia[role] = np.diag(kin[role].mass_matrix(np.array(cfg.home_q)))
    spec = SceneSpec(
        master_robot=master, slave_robot=slave, master_arm=master_arm, slave_arm=slave_arm,
        arm_damping=configs.patient.passive.damping,
        gravity_support=weight_compensated,
        robots={"ur5": configs.robots.ur5, "ur10": configs.robots.ur10}, handle=configs.robots.handle,
        physics=configs.physics)
    return build_scene(spec, home_inertia), kin


def subject_arm(configs: Configs, subject_id: str) -> ArmGeometry:
    return arm_geometry(configs.subjects.get(subject_id))



class PeriodResult(NamedTuple):
    """What one control period of physics gives the env."""

    force_measured: np.ndarray   # (2, 3) N, the F/T model's reading at the period's end, master's frame
    force_true: np.ndarray       # (2, 3) N, the patient's tared push at the period's end, master's frame
    stop: str | None             # the watchdog's reason, or None


class Physics:
    """One scene (subject, robots, the affected arm's stage) in MuJoCo, with its pinocchio robots.

    Built once per env; :meth:`reset` starts an episode from the start pose that :meth:`place_at_start`
    solved, :meth:`simulate_period` runs one control period.
    """

    def __init__(self, configs: Configs, *, subject: str, master: str, affected: ArmProfile,
                 patient_cfg: PatientConfig, control_rate: float, servo_rate: float, system_support: float = 0.0):
        if servo_rate not in SERVO_RATES:
            raise ValueError(f"servo_rate must be one of {SERVO_RATES} Hz, got {servo_rate!r}")
        self.configs = configs
        self.timestep = configs.physics.timestep
        self.dt = 1.0 / control_rate
        self.n_substeps = _integer_ratio(self.dt, self.timestep, "control period", "physics timestep")
        self.servo_hold = _integer_ratio(1.0 / servo_rate, self.timestep, "servo period", "physics timestep")
        self.neural_hold = _integer_ratio(1.0 / patient_cfg.neural_rate, self.timestep, "patient neural period",
                                          "physics timestep")
        if self.n_substeps % self.neural_hold:
            raise ValueError("the control period must be a whole number of patient neural periods")
        self.neural_dt = self.neural_hold * self.timestep
        self.arm = subject_arm(configs, subject)
        slave = "ur5" if master == "ur10" else "ur10"
        # The system supports ``system_support`` of the weight the patient does not carry (002 2.3.4).
        carried = (configs.patient.unaffected.gravity_support, affected.gravity_support)
        compensated = tuple(c + (1.0 - c) * system_support for c in carried)
        self.model, self.kin = build_world(configs, master=master, slave=slave, master_arm=self.arm,
                                           slave_arm=self.arm, weight_compensated=compensated)
        self.data = mujoco.MjData(self.model)
        self.idx = Indices(self.model)
        self._check_arm_chains()
        self.shoulders = np.stack([shoulder_position(self.arm, r) for r in ROLES])
        self.sides = np.array([side_sign(r) for r in ROLES])
        self.sensors = ForceSensors(patient_cfg.sensor, self.timestep)
        self.limits = self._watchdog_limits()
        # the last period's sensordata, per substep
        self.substep_sensordata = np.empty((self.n_substeps, self.model.nsensordata))
        self._force_buf = np.empty((self.n_substeps, 2, 3))
        self._pos_buf = np.empty((self.n_substeps + 1, 2, 3))
        self._sensed = ArmReadouts.empty()
        self.base_rotations = np.stack([self.kin[r].base_rot for r in ROLES])   # (2, 3, 3) base to world
        self.handle_velocity = np.zeros((2, 3))

    def _check_arm_chains(self) -> None:
        """patient.arm_readouts takes each hand's Jacobian over its arm's 7 dofs and the upper arm's
        over the ball's 3: true while the arms hang from fixed bodies, as scene.py builds them."""
        model, idx = self.model, self.idx
        for r in range(2):
            body = model.site_bodyid[idx.hand_site[r]]
            dof = model.body_dofadr[body] + model.body_dofnum[body] - 1
            chain = []
            while dof >= 0:
                chain.append(dof)
                dof = model.dof_parentid[dof]
            upper = model.body_dofadr[idx.upper_body[r]] + np.arange(model.body_dofnum[idx.upper_body[r]])
            if sorted(chain) != sorted(idx.all_arm_dof[r]) or list(upper) != list(idx.all_arm_dof[r][:3]):
                raise ValueError(f"the {ROLES[r]} arm is not a fixed-base chain of its 7 dofs; the compiled "
                                 "Jacobians of patient.arm_readouts would be wrong")

    def _watchdog_limits(self) -> Limits:
        robots = [self.kin[r] for r in ROLES]
        q_range = (np.concatenate([k.model.lowerPositionLimit for k in robots]),
                   np.concatenate([k.model.upperPositionLimit for k in robots]))
        qd = np.concatenate([self.configs.robots.robot(k.name).joint_speed_limit for k in robots])
        arm_range = np.array([ARM_RANGES_DEG[j] for j in ARM_JOINTS])
        return scene_limits(self.configs.safety, q_range, qd, arm_range, arm_reach(self.arm), self.shoulders,
                            side_sign(ROLES[1]), self.timestep)

    # ------------------------------------------------------------------------------ the start pose
    def place_at_start(self, p_master: np.ndarray, p_slave: np.ndarray) -> None:
        """Robot and arm postures holding the handles at the exercise start, and the straps' rest poses."""
        model, data, idx = self.model, self.data, self.idx
        mujoco.mj_resetData(model, data)
        targets = {"master": p_master, "slave": p_slave}
        self.q_robot0 = {}
        for role in ROLES:
            robot_cfg = self.configs.robots.robot(self.kin[role].name)
            q, err = serial_chain_ik(np.array(robot_cfg.home_q), HANDLE_ROT_WORLD, targets[role], self.kin[role].chain,
                                     RESET_IK_ITERS, RESET_IK_TOL, IK_DAMPING, IK_MAX_STEP)
            if err > 1e-8:
                raise ValueError(f"the {role} robot ({self.kin[role].name}) cannot reach the exercise start "
                                 f"{np.round(targets[role], 3)} (IK error {err:.2e})")
            self.q_robot0[role] = q
            data.qpos[idx.robot_qpos[role]] = q
        self.q_arm0 = np.stack([solve_arm_posture(model, data, idx, role, targets[role]) for role in ROLES])
        mujoco.mj_kinematics(model, data)
        for r in range(len(ROLES)):
            self._set_strap_rest_pose(r)
        self.qpos0 = data.qpos.copy()

    def _set_strap_rest_pose(self, r: int) -> None:
        """Weld relpose = the handle's pose in the hand frame now (the hand is strapped where it is)."""
        model, data = self.model, self.data
        eq = self.idx.strap[r]
        hand_body, handle_body = model.eq_obj1id[eq], model.eq_obj2id[eq]
        R_hand = data.xmat[hand_body].reshape(3, 3)
        R_handle = data.xmat[handle_body].reshape(3, 3)
        rel_pos = R_hand.T @ (data.xpos[handle_body] - data.xpos[hand_body])
        rel_quat = np.zeros(4)
        mujoco.mju_mat2Quat(rel_quat, (R_hand.T @ R_handle).ravel())
        model.eq_data[eq, 0:3] = 0.0
        model.eq_data[eq, 3:6] = rel_pos
        model.eq_data[eq, 6:10] = rel_quat

    # ------------------------------------------------------------------------------ an episode
    def reset(self) -> None:
        """The start pose, at rest, robots' servos on their start postures."""
        model, data = self.model, self.data
        mujoco.mj_resetData(model, data)
        data.qpos[:] = self.qpos0
        data.act[self.idx.act_adr] = self.robot_q0()
        mujoco.mj_forward(model, data)

    def robot_q0(self) -> np.ndarray:
        return np.concatenate([self.q_robot0[r] for r in ROLES])

    def robot_q(self) -> np.ndarray:
        """Both robots' joint positions now (12,), master first."""
        return np.concatenate([self.data.qpos[self.idx.robot_qpos[r]] for r in ROLES])

    def settle_and_tare(self) -> None:
        """Let the strapped arms settle at the start pose with no patient torque, then zero the sensors
        (standard practice); the clock restarts at 0."""
        n = int(round(SETTLE_TIME / self.timestep))
        self.data.qfrc_applied[:] = 0.0
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
        self.sensors.tare = self._raw_handle_force()
        self.data.time = 0.0
        self.data.warning.number[:] = 0

    def start_servo(self, q_target: np.ndarray) -> None:
        """Servo ramps at rest on ``q_target`` (12,), the sensor filter cleared."""
        self.ramps = ServoRamps.holding(q_target, self.dt, self.idx.act_adr, self.idx.actuators)
        self.sensors.reset_filter()
        self.data.act[self.idx.act_adr] = q_target
        self.data.ctrl[self.idx.actuators] = 0.0
        self._pos_buf[-1] = self.handle_positions()
        self.handle_velocity = np.zeros((2, 3))

    def _raw_handle_force(self) -> np.ndarray:
        """Patient force on each handle now, world frame (2, 3), untared. At rest the sensor's reading and
        the patient's push balance on the handle, less its weight and inertia, which the tare removes."""
        out = np.empty((1, 2, 3))
        handle_forces(self.data.sensordata[None], self.idx.sens_force, self.idx.sens_ft_quat, out)
        return out[0]

    def robot_targets(self, desired: np.ndarray, mirror_R: np.ndarray, mirror_t: np.ndarray, q_target: np.ndarray,
                      q_previous: np.ndarray) -> np.ndarray:
        """Both robots' joint targets (12,): the master's handle at ``desired[0]``, the slave's at the mirror
        image R desired[1] + t ((2, 3), master's frame), by the compiled IK seeded from the extrapolated
        last two targets."""
        return robot_targets(desired, mirror_R, mirror_t, HANDLE_ROT_WORLD, q_target, q_previous,
                             self.kin["master"].chain, self.kin["slave"].chain, IK_ITERS, IK_TOL, IK_DAMPING,
                             IK_MAX_STEP)

    def inverse_apparent_masses(self) -> np.ndarray:
        """Each robot's J_v M_q^-1 J_v^T at its handle now, world axes (2, 3, 3): the inverse of the
        apparent mass (000 eq. 5) from pinocchio's Jacobian and M_q^-1."""
        out = np.empty((2, 3, 3))
        for r, role in enumerate(ROLES):
            J, Minv_q = self.kin[role].inertia_terms(self.data.qpos[self.idx.robot_qpos[role]])
            inverse_task_inertia(J, Minv_q, self.base_rotations[r], out[r])
        return out

    def simulate_period(self, q_new: np.ndarray, step: int, patient: PatientModel, mirror_R: np.ndarray,
                        rng: np.random.Generator) -> PeriodResult:
        """The physics substeps of one loop period and their sensing (substeps.simulate_period).

        Each robot's new target ``q_new`` arrives after its link latency (servo.py) and is ramped
        servoj-style; the patient acts at its neural rate; every substep's sensors are recorded for the
        sensor model and the watchdog. Draws the latencies, then the sensor noise, from ``rng``.
        """
        model, data, idx = self.model, self.data, self.idx
        arrivals = arrival_substeps(self.configs.physics.link, rng, self.timestep, self.n_substeps)
        noise = self.sensors.draw_noise(rng, self.n_substeps)
        positions = self._pos_buf
        positions[0] = positions[-1]
        timing = PeriodTiming(self.n_substeps, model.opt.timestep, step * self.dt, self.neural_hold, self.servo_hold,
                              (-step * self.n_substeps) % self.servo_hold)
        s = self.sensors
        sensing = SensingState(s.tare, s.bias, noise, s.alpha, s.filter_state, self._force_buf, positions, mirror_R)
        ticks, measured, true, substep, check, value = simulate_period(
            MjViews.of(model, data), timing, self.substep_sensordata, arrivals, q_new, self.ramps, patient.tick,
            idx.arms, self._sensed, patient.params, patient.state, idx.channels, sensing, self.limits)
        first_tick = patient.tick
        patient.tick += ticks
        self.handle_velocity = self.substep_sensordata[-1, idx.sens_grip_vel]
        reason = instability(data.qpos, data.qvel, data.warning.number, self.configs.safety.stop_on_mujoco_warning)
        reason = reason or describe_violation(substep, check, value)
        reason = reason or range_violation(patient.params.spastic, patient.state.spastic, first_tick, ticks)
        return PeriodResult(measured, true, reason)

    # ------------------------------------------------------------------------------ readouts
    def handle_positions(self) -> np.ndarray:
        """Measured grip centres of (master, slave), world frame, (2, 3) copy."""
        return self.data.site_xpos[self.idx.grip_site].copy()

    def hand_positions(self) -> np.ndarray:
        """The patient's hand sites (unaffected, affected), world frame, (2, 3) copy."""
        return self.data.site_xpos[self.idx.hand_site].copy()

    def arm_joint_centres(self) -> np.ndarray:
        """The patient's shoulder, elbow and wrist centres (unaffected, affected), world frame, (2, 3, 3)
        copy: the points of the swivel angle (002 eqs. 1-2; swivel.py)."""
        return self.data.xpos[self.idx.arm_bodies].copy()

    def arm_angles(self) -> np.ndarray:
        """Patient joint angles in 002 Table 1's order (unaffected, affected), (2, 7) (arm.py)."""
        out = np.empty((2, 7))
        arm_angles(self.data.qpos[self.idx.all_arm_qpos], self.sides, out)
        return out


def _integer_ratio(long: float, short: float, long_name: str, short_name: str) -> int:
    ratio = long / short
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f"the {long_name} ({long} s) must be a whole number of {short_name}s ({short} s)")
    return int(round(ratio))
