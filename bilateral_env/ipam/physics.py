"""The assembled iPAM world: config, MuJoCo model and data, the robots' kinematics, named readouts.

As the bilateral env's physics.Physics: the env and the controller read the simulator only through
the readouts here (orthosis forces, the robots' orthosis positions, the arm's true coordinates).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from ..anthropometry import ArmGeometry, Subject, SubjectsConfig, arm_geometry
from ..config import ConfigError, bounds, config_path, from_mapping, load_yaml
from ..mujoco_c import MJ_STEP
from ..robots import (
    IK_DAMPING,
    IK_MAX_STEP,
    JOINT_NAMES,
    RobotKinematics,
    RobotsConfig,
    SerialChain,
    UrGeometry,
    serial_chain_ik,
    ur_geometry,
    ur_joint6_rotation,
)
from .arm_model import N_JOINTS, PRISMATIC, ArmParams, arm_params, orthosis_positions
from .control import PER_DEG, AssistanceConfig, JointFuzzyRanges
from .rawdata import RawData, raw_data
from .scene import ROBOTS, ArmBody, IpamSceneConfig, build_scene
from .watchdog import PatientStopConfig, WatchdogConfig

SEED_IK_ITERS, SEED_IK_TOL = 300, 1e-10
TRACK_IK_ITERS = 8   # per tick, warm-started from the last targets (robot_targets' default)
# The compiled loop's per-tick IK is the UR5's closed form (robots.ur_analytic_ik: exact, a quarter of
# one Newton step's cost). Near its singularities (the wrist's sin q5 = 0, out of reach) or where it
# lands on another branch than the last targets' (a jump above TRACK_IK_MAX_JUMP), one Newton step from
# the last tick's targets instead: it leaves up to 3e-8 m on P50M's hand-to-mouth (measured), and the
# next tick corrects it.
TRACK_IK_STEPS, TRACK_IK_TOL = 1, 0.0
TRACK_IK_MAX_JUMP = 0.1   # rad in one 2 ms tick: 50 rad/s, far above any UR5 joint's speed limit


class DataIndex(NamedTuple):
    """Where the compiled tick reads and writes MjData (loop.control_tick)."""

    arm_qpos: np.ndarray
    robot_qpos: np.ndarray
    robot_dof: np.ndarray
    actuators: np.ndarray
    orthosis_sites: np.ndarray   # the robots' orthosis centres, upper then lower
    cuffs: np.ndarray            # the connect equalities, upper then lower


class RobotIK(NamedTuple):
    """Both UR5s' per-tick IK as the compiled tick runs it: closed form (robots.ur_analytic_ik), one
    Newton step (robots.serial_chain_ik) where the closed form does not apply (TRACK_IK_MAX_JUMP)."""

    upper: SerialChain
    lower: SerialChain
    upper_geometry: UrGeometry
    lower_geometry: UrGeometry
    upper_joint6_R: np.ndarray   # (3, 3) joint 6's rotation at tool_R (robots.ur_joint6_rotation), taken once
    lower_joint6_R: np.ndarray
    max_jump: float
    tool_R: np.ndarray
    iters: int
    tol: float
    damping: float
    max_step: float


@dataclass(frozen=True)
class ArmConfig:
    """ipam.yaml ``arm``: where the orthoses sit (004 II.A.2: "by the elbow and wrist") and 004 Table V's
    passive joint impedance, in 004's units (N s/m, N/m for d1, d2; N m s/deg, N m/deg for the rest)."""

    upper_orthosis_fraction: float = field(metadata=bounds(0.3, 1.0))     # L_u2 / L_u1
    forearm_orthosis_fraction: float = field(metadata=bounds(0.3, 1.0))   # L_l / forearm length
    passive_damping: tuple[float, ...] = field(metadata=bounds(0.0, 1e5))
    passive_stiffness: tuple[float, ...] = field(metadata=bounds(0.0, 1e6))
    voluntary_support: float = field(metadata=bounds(0.0, 1.0))
    rest_posture: tuple[float, ...] = field(metadata=bounds(-180.0, 180.0))   # m, m, deg x 4 (the springs' rest)

    def __post_init__(self) -> None:
        for name in ("passive_damping", "passive_stiffness", "rest_posture"):
            if len(getattr(self, name)) != N_JOINTS:
                raise ConfigError(f"ipam.yaml: arm.{name} needs {N_JOINTS} values (one per joint)")

    def si(self, values: tuple[float, ...]) -> np.ndarray:
        return np.asarray(values, float) * np.where(PRISMATIC, 1.0, PER_DEG)

    @property
    def rest_q(self) -> np.ndarray:
        return np.where(PRISMATIC, 1.0, np.pi / 180) * np.asarray(self.rest_posture, float)


@dataclass(frozen=True)
class ControlConfig:
    """ipam.yaml ``control``: 004 III.A's 500 Hz loop, the scheduler's rate, eq. 4's IK."""

    control_rate: float = field(metadata=bounds(50.0, 2000.0))     # Hz, 004 III.A: 500
    scheduler_rate: float = field(metadata=bounds(0.5, 100.0))     # Hz, the env step (the gains' update)
    ik_gain: float = field(metadata=bounds(0.0, 2.0, open_lo=True))  # K of eq. 4 (< 2 / lambda_max)
    ik_tol: float = field(metadata=bounds(0.0, 1e-2, open_lo=True))  # m
    ik_iters_per_tick: int = field(metadata=bounds(1, 100000))
    demand_range_deg: tuple[tuple[float, float], ...]   # 004 III.C.2's bounded demand, theta3-theta6
    demand_translation: tuple[float, float] = field(metadata=bounds(-0.2, 0.2))   # m, d1 and d2
    settle_time: float = field(metadata=bounds(0.0, 5.0))   # s held at the start before the episode
    demand_speed_fraction: float = field(metadata=bounds(0.1, 1.0, open_hi=True))   # of watchdog.soft_speed

    def demand_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if len(self.demand_range_deg) != 4:
            raise ConfigError("ipam.yaml: control.demand_range_deg needs 4 ranges (theta3-theta6)")
        lo = np.r_[[self.demand_translation[0]] * 2, np.deg2rad([r[0] for r in self.demand_range_deg])]
        hi = np.r_[[self.demand_translation[1]] * 2, np.deg2rad([r[1] for r in self.demand_range_deg])]
        return lo, hi


@dataclass(frozen=True)
class IpamConfig:
    arm: ArmConfig
    assistance: AssistanceConfig
    fuzzy: JointFuzzyRanges
    control: ControlConfig
    scene: IpamSceneConfig
    watchdog: WatchdogConfig
    patient_stop: PatientStopConfig
    percentile_arms: dict[str, Subject]

    @classmethod
    def load(cls, path: str | Path | None = None) -> IpamConfig:
        return from_mapping(cls, load_yaml(path or config_path("ipam.yaml")), "ipam.yaml")


@functools.cache
def default_config() -> IpamConfig:
    return IpamConfig.load()


def subject_arm(subject: str, subjects: SubjectsConfig | None = None) -> ArmGeometry:
    return arm_geometry((subjects or SubjectsConfig.load()).get(subject))


def shoulder_of(geo: ArmGeometry) -> np.ndarray:
    """The left shoulder in the world (the bilateral scene's convention)."""
    return np.array([0.0, geo.shoulder_half_width, 0.0])


def arm_of(geo: ArmGeometry, cfg: ArmConfig) -> ArmParams:
    """004's calibration parameters (L_u1, L_u2, L_l) of an arm, F0 at its left shoulder."""
    return arm_params(geo.upper.length, cfg.upper_orthosis_fraction * geo.upper.length,
                      cfg.forearm_orthosis_fraction * geo.lower.length, base_p=shoulder_of(geo))


class IpamPhysics:
    """The world of one env: model, data, the arm's parameters, the robots' pinocchio models, readouts."""

    def __init__(self, cfg: IpamConfig, geometry: ArmGeometry, start_q: np.ndarray):
        self.cfg = cfg
        self.geometry = geometry
        self.arm = arm_of(geometry, cfg.arm)
        robots_cfg = RobotsConfig.load()
        self.ur5 = robots_cfg.ur5
        self.kinematics = {r: RobotKinematics("ur5", cfg.scene.orthosis, np.array(cfg.scene.placement(r).base),
                                              np.eye(3)) for r in ROBOTS}
        self.tool_R = cfg.scene.tool_R
        seeds = {r: np.array(cfg.scene.placement(r).seed_q) for r in ROBOTS}
        inertia = {r: np.diag(self.kinematics[r].mass_matrix(seeds[r])) for r in ROBOTS}
        body = ArmBody(geometry, self.arm.upper_orthosis, self.arm.forearm_orthosis, self.arm.base_p,
                       cfg.arm.si(cfg.arm.passive_damping), cfg.arm.si(cfg.arm.passive_stiffness), cfg.arm.rest_q,
                       cfg.arm.voluntary_support)
        self.model = build_scene(cfg.scene, body, self.ur5, inertia)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.arm_qpos = np.array([m.jnt_qposadr[m.joint(f"{j}").id] for j in
                                  ("d1", "d2", "theta3", "theta4", "theta5", "theta6")])
        self.arm_dof = np.array([m.jnt_dofadr[m.joint(f"{j}").id] for j in
                                 ("d1", "d2", "theta3", "theta4", "theta5", "theta6")])
        self.robot_qpos = np.array([m.jnt_qposadr[m.joint(f"{r}_{j}").id] for r in ROBOTS for j in JOINT_NAMES])
        self.robot_dof = np.array([m.jnt_dofadr[m.joint(f"{r}_{j}").id] for r in ROBOTS for j in JOINT_NAMES])
        self.actuators = np.array([m.actuator(f"{r}_{j}").id for r in ROBOTS for j in JOINT_NAMES])
        self.orthosis_sites = np.array([m.site(f"{r}_orthosis_robot").id for r in ROBOTS])
        self.arm_sites = np.array([m.site(f"arm_{r}_orthosis").id for r in ROBOTS])
        self.cuffs = np.array([m.equality(f"{r}_cuff").id for r in ROBOTS])
        self.dt = m.opt.timestep
        self.index = DataIndex(self.arm_qpos, self.robot_qpos, self.robot_dof, self.actuators, self.orthosis_sites,
                               self.cuffs)
        chains = [self.kinematics[r].chain for r in ROBOTS]
        tool_R, geometries = np.ascontiguousarray(self.tool_R, dtype=float), [ur_geometry(c) for c in chains]
        self.robot_ik = RobotIK(*chains, *geometries, *(ur_joint6_rotation(tool_R, g) for g in geometries),
                                TRACK_IK_MAX_JUMP, tool_R, TRACK_IK_STEPS, TRACK_IK_TOL, IK_DAMPING, IK_MAX_STEP)
        self.q_robot_seed = self.robot_targets(start_q, np.concatenate([seeds[r] for r in ROBOTS]),
                                               iters=SEED_IK_ITERS)
        self.start_q = np.asarray(start_q, float).copy()
        self._raw: RawData | None = None
        self._loop_data: tuple | None = None

    @property
    def raw(self) -> RawData:
        """The live views of this MjData that the compiled loop reads (rawdata.py), built on first use:
        building them costs more than a tenth of an env step, and they stay valid for the MjData's life."""
        if self._raw is None:
            self._raw = raw_data(self.model, self.data)
        return self._raw

    @property
    def loop_data(self) -> tuple:
        """run_period's first arguments after the tick count: mj_step's, the model's and the data's
        addresses, the raw views, qpos, qvel, ctrl, site_xpos and the index; built on first use (the
        bindings make a new view of an MjData array on each access, about 3 us each every env step)."""
        if self._loop_data is None:
            m, d = self.model, self.data
            self._loop_data = (MJ_STEP, m._address, d._address, self.raw, d.qpos, d.qvel, d.ctrl, d.site_xpos,
                               self.index)
        return self._loop_data

    def __getstate__(self) -> dict:
        # the views point into this process's MjData; a pickle would carry a dead copy of them
        state = self.__dict__.copy()
        state["_raw"] = state["_loop_data"] = None
        return state

    def robot_targets(self, q_arm: np.ndarray, seed: np.ndarray, iters: int = TRACK_IK_ITERS) -> np.ndarray:
        """Both UR5s' joint targets (12,) that put their orthosis centres at FK(q_arm) (004 eq. 2)."""
        p = np.empty(6)
        orthosis_positions(np.asarray(q_arm, float), self.arm, p)
        return self.robot_targets_at(p, seed, iters)

    def robot_targets_at(self, p: np.ndarray, seed: np.ndarray, iters: int = TRACK_IK_ITERS) -> np.ndarray:
        """Joint targets (12,) putting the orthosis centres at p (6,), world, the tool at its fixed
        orientation; damped least squares from ``seed`` (robots.serial_chain_ik)."""
        out = np.empty(12)
        for r, robot in enumerate(ROBOTS):
            q, _ = serial_chain_ik(seed[6 * r:6 * r + 6], self.tool_R, p[3 * r:3 * r + 3],
                                   self.kinematics[robot].chain, iters, SEED_IK_TOL, IK_DAMPING, IK_MAX_STEP)
            out[6 * r:6 * r + 6] = q
        return out

    def reset(self) -> None:
        """The arm at the movement's start, the robots at the IK of its orthosis centres."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.arm_qpos] = self.start_q
        self.data.qpos[self.robot_qpos] = self.q_robot_seed
        self.data.ctrl[self.actuators] = self.q_robot_seed
        mujoco.mj_forward(self.model, self.data)

    def set_robot_targets(self, q12: np.ndarray) -> None:
        self.data.ctrl[self.actuators] = q12

    def apply_arm_torques(self, tau: np.ndarray) -> None:
        """Joint forces / torques on the arm's six coordinates (the therapist's hands), held until changed."""
        self.data.qfrc_applied[self.arm_dof] = tau

    def gravity_torques(self) -> np.ndarray:
        """The arm's gravity and velocity-product forces at its coordinates (MuJoCo's bias forces)."""
        return self.data.qfrc_bias[self.arm_dof].copy()

    def step(self) -> None:
        mujoco.mj_step(self.model, self.data)

    # -- readouts ------------------------------------------------------------------------------------
    def orthosis_forces(self) -> np.ndarray:
        """0F of 004 eq. 6 (6,): the force each orthosis takes from the arm (upper, lower), world, N.
        The connect constraint's force acts on the arm's site (its first object) as +f, so the robot's
        orthosis takes -f."""
        d = self.data
        out = np.empty(6)
        eq_rows = d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        for r, eq_id in enumerate(self.cuffs):
            rows = np.flatnonzero(eq_rows & (d.efc_id[:d.nefc] == eq_id))
            out[3 * r:3 * r + 3] = -d.efc_force[rows]
        return out

    def robot_orthosis_positions(self) -> np.ndarray:
        """The robots' orthosis centres (6,), world: what iPAM measures with its robots' kinematics."""
        return self.data.site_xpos[self.orthosis_sites].reshape(6).copy()

    def arm_orthosis_positions(self) -> np.ndarray:
        return self.data.site_xpos[self.arm_sites].reshape(6).copy()

    def arm_q(self) -> np.ndarray:
        """The arm's true coordinates (ground truth; the controller estimates them by eq. 4)."""
        return self.data.qpos[self.arm_qpos].copy()

    def arm_qd(self) -> np.ndarray:
        return self.data.qvel[self.arm_dof].copy()

    def robot_q(self) -> np.ndarray:
        return self.data.qpos[self.robot_qpos].copy()

    def robot_qd(self) -> np.ndarray:
        return self.data.qvel[self.robot_dof].copy()

    def robot_command(self) -> np.ndarray:
        return self.data.ctrl[self.actuators].copy()

    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel)))
