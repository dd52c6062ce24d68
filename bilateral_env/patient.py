"""The simulated patient: passive impedance, voluntary effort toward an intended hand path,
spasticity, tremor and a reaction delay, acting through each arm's joint torques.

- passive (Brunnstrom 5, 000 II.C.1): no voluntary force. The arm's passive stiffness (004 Table V)
  pulls toward a rest posture that relaxes toward the arm's own posture (``relax_time``), its passive
  damping (MuJoCo joint damping) and its inertia load the handle, as does the share of its weight the
  patient does not carry (``gravity_support``).
- active (stage 6): the intended path departs from the reference by smooth bounded bumps; the patient
  pushes toward it with a hand-space impedance (stiffness, damping), bounded by the comfortable force
  (000 II.C.2), using hand feedback delayed by ``reaction_delay``.
- self (stage 7): the intended path is the square drawn with minimum-jerk sides.
The affected arm (slave) has its stage's strength, spasticity and tremor.

The voluntary hand force F becomes joint torques J_hand^T F (004 eq. 6 in reverse). All of this is
updated at ``neural_rate``; the physics in between holds the torques (muscles are low-pass).

The per-tick model is compiled (numba: arm_readouts, patient_torques, patient_tick) and reads named
records (PatientParams, PatientState, ArmReadouts, ArmIndices); its NumPy reference is in
tests/crosscheck_models.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
from numba import njit

from .anthropometry import subject_rng
from .arm import dof_parameters, posture_difference, relax_posture
from .config import ConfigError, bounds, config_path, from_mapping, interval, load_yaml
from .sensors import SensorModel
from .spasticity import SpasticModel, SpasticParams, SpasticStage, SpasticState, spastic_torques
from .spasticity import disabled as spastic_disabled

# Dofs of the arm (arm.py order) where spasticity acts: shoulder abduction, flexion, elbow.
SPASTIC_DOFS = (0, 1, 3)
N_BALL_DOF = 3   # the shoulder ball's angular velocity; the hinges follow


@dataclass(frozen=True)
class PassiveImpedance:
    stiffness: tuple[float, float, float, float, float, float, float] = field(metadata=bounds(0.0, 500.0))
    damping: tuple[float, float, float, float, float, float, float] = field(metadata=bounds(0.0, 50.0))
    relax_time: float = field(metadata=bounds(0.001, 100.0))
    swivel_stiffness: float = field(metadata=bounds(0.0, 100.0))
    postural_stiffness: tuple[float, float, float, float, float, float, float] = field(metadata=bounds(0.0, 500.0))
    # What the affected arm's swivel tone holds: its own start swivel, or the unaffected arm's swivel
    # mirrored (002 2.3's bilateral transmission), where the exercise mirrors the arms (swivel.py).
    swivel_target: Literal["start", "transmitted"] = "start"


@dataclass(frozen=True)
class Voluntary:
    hand_stiffness: float = field(metadata=bounds(0.0, 5000.0))
    hand_damping: float = field(metadata=bounds(0.0, 500.0))
    max_force: float = field(metadata=bounds(0.0, 200.0, open_lo=True))
    force_noise_cv: float = field(metadata=bounds(0.0, 1.0))        # signal-dependent motor noise
    force_noise_time: float = field(metadata=bounds(0.001, 10.0))   # s, its correlation time
    intrinsic_fraction: float = field(default=0.0, metadata=bounds(0.0, 1.0))   # undelayed share


@dataclass(frozen=True)
class SubjectVariation:
    """Seed-independent, subject-specific factors (drawn once per subject id) on the population values."""

    hand_stiffness_factor: tuple[float, float] = field(metadata=interval(0.1, 10.0))
    relax_time_factor: tuple[float, float] = field(metadata=interval(0.1, 10.0))
    force_noise_factor: tuple[float, float] = field(metadata=interval(0.0, 10.0))


@dataclass(frozen=True)
class ActiveIntention:
    amplitude_range: tuple[float, float] = field(metadata=interval(0.0, 0.2))
    bump_duration_range: tuple[float, float] = field(metadata=interval(0.1, 60.0))
    bumps_per_minute: float = field(metadata=bounds(0.0, 60.0))
    out_of_plane_fraction: float = field(metadata=bounds(0.0, 1.0))
    wobble_rms: float = field(metadata=bounds(0.0, 0.1))            # m, continuous exploration
    wobble_frequency: float = field(metadata=bounds(0.01, 5.0))     # Hz, its centre frequency


@dataclass(frozen=True)
class ArmProfile:
    strength: float = field(metadata=bounds(0.0, 2.0))
    gravity_support: float = field(metadata=bounds(0.0, 1.0))
    tremor_amplitude: float = field(metadata=bounds(0.0, 20.0))
    tremor_frequency: float = field(metadata=bounds(0.1, 20.0))
    # Bounded below the measured stability limit of the delayed stretch reflex: 2.9-3.4 N m s/rad at the
    # most sensitive threshold (0 rad/s), stage 5, held by the nominal (U = 0) or the stiffest (U = +1)
    # robot (scripts/stability_limits.py --params spasticity_gain; tests/test_stability.py runs the bound).
    spasticity_gain: float = field(metadata=bounds(0.0, 2.0))
    spasticity_threshold: float = field(metadata=bounds(0.0, 10.0))
    # Behaviours of the 'adaptive' patient (issue 11; the 'paper' patient has none of them):
    spasm_rate: float = field(default=0.0, metadata=bounds(0.0, 20.0))     # involuntary spasms per minute
    spasm_torque: float = field(default=0.0, metadata=bounds(0.0, 10.0))   # N m at the elbow, at their peak
    fatigue: float = field(default=0.0, metadata=bounds(0.0, 0.9))         # strength lost by the exercise's end


@dataclass(frozen=True)
class ActiveProgram:
    """The adaptive patient's active exercise (issue 11): rest on the reference, then voluntary excursions,
    each a minimum-jerk move to a target off the reference, a hold there, and a minimum-jerk return."""

    first_move: tuple[float, float] = field(metadata=interval(0.0, 60.0))        # s, onset of the first
    rest_duration: tuple[float, float] = field(metadata=interval(0.0, 60.0))     # s between excursions
    move_duration: tuple[float, float] = field(metadata=interval(0.2, 10.0))     # s, each minimum-jerk move
    hold_duration: tuple[float, float] = field(metadata=interval(0.0, 30.0))     # s at the target
    retarget_probability: float = field(metadata=bounds(0.0, 1.0))             # a move changes target
    retarget_fraction: tuple[float, float] = field(metadata=interval(0.05, 0.95))  # ... this far into it


@dataclass(frozen=True)
class SelfProgram:
    """The adaptive patient's square (issue 11): each side's pace and each corner's pause drawn per
    episode, and now and then a hesitation: a stop part-way along a side."""

    side_time_factor: tuple[float, float] = field(metadata=interval(0.2, 5.0))   # x the exercise's side time
    corner_pause: tuple[float, float] = field(metadata=interval(0.0, 10.0))      # s
    hesitation_probability: float = field(metadata=bounds(0.0, 1.0))           # per side
    hesitation_duration: tuple[float, float] = field(metadata=interval(0.0, 10.0))  # s


@dataclass(frozen=True)
class SpasmModel:
    """Involuntary spasms of the affected arm (adaptive patient): events at the stage's spasm_rate
    (Poisson), each a raised-cosine torque burst in the flexor synergy (Brunnstrom; shoulder abduction,
    elbow and wrist flexion), of the stage's spasm_torque at the elbow."""

    duration: tuple[float, float] = field(metadata=interval(0.1, 30.0))          # s
    pattern: tuple[float, float, float, float, float, float, float] = field(metadata=bounds(-1.0, 1.0))


@dataclass(frozen=True)
class PatientConfig:
    passive: PassiveImpedance
    voluntary_joints: tuple[int, ...] = field(metadata=bounds(0, 6))
    neural_rate: float = field(metadata=bounds(1.0, 500.0))
    reaction_delay: float = field(metadata=bounds(0.0, 0.5))
    reflex_delay: float = field(metadata=bounds(0.0, 0.5))
    voluntary: Voluntary
    active_intention: ActiveIntention
    sensor: SensorModel
    unaffected: ArmProfile
    stages: dict[str, ArmProfile]
    subject_variation: SubjectVariation
    active_program: ActiveProgram
    self_program: SelfProgram
    spasm: SpasmModel
    spastic: SpasticModel | None = None   # the spastic patient (v2 ids; spasticity.py)

    @classmethod
    def load(cls, path: str | Path | None = None) -> PatientConfig:
        return from_mapping(cls, load_yaml(path or config_path("patient.yaml")), "patient.yaml")

    def spastic_stage(self, stage: int) -> SpasticStage:
        if self.spastic is None:
            raise ConfigError("patient.yaml has no 'spastic' section: the spastic patient (v2 ids) needs it")
        if str(stage) not in self.spastic.stages:
            raise ConfigError(f"patient.yaml spastic.stages: no Brunnstrom stage {stage!r}; stages are "
                              f"{sorted(int(s) for s in self.spastic.stages)}")
        return self.spastic.stages[str(stage)]

    def stage(self, stage: int) -> ArmProfile:
        if str(stage) not in self.stages:
            raise ConfigError(f"unknown Brunnstrom stage {stage!r}; stages in the config are "
                              f"{sorted(int(s) for s in self.stages)}")
        return self.stages[str(stage)]


def subject_traits(variation: SubjectVariation, subject_id: str) -> dict[str, float]:
    """Subject-specific factors, uniform within each configured range, fixed by the subject id."""
    rng = subject_rng(subject_id + "/traits")
    return {name: float(rng.uniform(*getattr(variation, name))) for name in
            ("hand_stiffness_factor", "relax_time_factor", "force_noise_factor")}


def motor_noise(n: int, cv: float, correlation_time: float, dt: float, rng: np.random.Generator) -> np.ndarray:
    """Signal-dependent motor noise (Harris & Wolpert 1998): a relative force error per arm, (n, 2),
    a first-order Gauss-Markov process with standard deviation ``cv`` and the given correlation time."""
    a = np.exp(-dt / correlation_time)
    white = rng.normal(0.0, cv * np.sqrt(1 - a * a), (n, 2))
    out = np.empty((n, 2))
    x = rng.normal(0.0, cv, 2)
    for i in range(n):
        x = a * x + white[i]
        out[i] = x
    return out


class PatientParams(NamedTuple):
    """One episode's patient parameters, both arms (unaffected, affected), as the compiled tick reads them."""

    h: float                      # s, the neural period
    stiffness: np.ndarray         # (2, 7) passive stiffness per dof (004 Table V)
    postural: np.ndarray          # (2, 7) postural tone about the starting posture
    relax: np.ndarray             # (2,) fraction of the way each arm's rest posture relaxes per tick
    q_rest: np.ndarray            # (2, 8) the starting postures
    swivel_stiffness: float       # N m/rad about the shoulder-hand axis
    swivel_mirror: float          # x the unaffected arm's swivel = the affected arm's tone target; 0: its start
    spastic_gain: np.ndarray      # (2,)
    spastic_threshold: np.ndarray # (2,) rad/s
    strength: np.ndarray          # (2,)
    tremor_amp: np.ndarray        # (2,) N
    tremor_omega: np.ndarray      # (2,) rad/s
    tremor_phase: np.ndarray      # (2,)
    tremor_dir: np.ndarray        # (2, 3) unit
    hand_stiffness: float         # N/m, voluntary
    hand_damping: float           # N s/m
    max_force: float              # N, the comfortable force
    intrinsic: float              # share of the hand impedance without the reaction delay
    force_noise: np.ndarray       # (n_ticks, 2) relative, signal-dependent
    voluntary_mask: np.ndarray    # (7,) bool, dofs the voluntary force acts through
    reaction_lag: int             # ticks
    reflex_lag: int               # ticks
    intended: np.ndarray          # (n, 2, 3) world; length 0 for no voluntary effort
    intended_vel: np.ndarray      # (n, 2, 3)
    effort: np.ndarray            # (n_ticks, 2) voluntary drive in [0, 1] (0: the arm rests)
    capacity: np.ndarray          # (n_ticks, 2) fraction of strength left (fatigue)
    spasm: np.ndarray             # (n_ticks, 2) spasm level in [0, 1]
    spasm_dofs: np.ndarray        # (2, 7) N m per dof at spasm level 1
    spastic: SpasticParams        # the spastic physiology (enabled only for the v2 patient)


class PatientState(NamedTuple):
    """The patient's state arrays, written in place by the compiled tick."""

    q_eq: np.ndarray              # (2, 8) the relaxing rest posture
    hand_hist: np.ndarray         # (n_ticks, 2, 3) hand positions seen
    hand_vel_hist: np.ndarray     # (n_ticks, 2, 3)
    qd_hist: np.ndarray           # (n_ticks, 2, 7) dof velocities (the reflex's delayed input)
    swivel_rest: np.ndarray       # (2,) rad, NaN until the first tick
    tau: np.ndarray               # (2, 7) the last torques
    spastic: SpasticState


class ArmReadouts(NamedTuple):
    """What the patient reads from MjData each tick, both arms (arm_readouts fills it)."""

    hands: np.ndarray             # (2, 3) hand-site positions
    q: np.ndarray                 # (2, 8) postures
    qd: np.ndarray                # (2, 7) dof velocities
    jac: np.ndarray               # (2, 3, 7) the hands' translational Jacobians over the arm dofs
    joints: np.ndarray            # (2, 2, 3) shoulder and elbow centres
    jac_upper: np.ndarray         # (2, 3, 7) the upper arms' rotational Jacobians
    gravcomp: np.ndarray          # (2, 7) the weight each arm's muscles carry (MuJoCo's qfrc_gravcomp)

    @staticmethod
    def empty() -> ArmReadouts:
        return ArmReadouts(np.empty((2, 3)), np.empty((2, 8)), np.empty((2, 7)), np.empty((2, 3, 7)),
                           np.empty((2, 2, 3)), np.empty((2, 3, 7)), np.empty((2, 7)))


class ArmIndices(NamedTuple):
    """Addresses of the patient's arms in MjModel (physics.Indices builds them)."""

    qpos: np.ndarray              # (2, 8)
    dof: np.ndarray               # (2, 7)
    hand_site: np.ndarray         # (2,)
    chain_body: np.ndarray        # (2, 2) upper and lower arm bodies
    root_body: np.ndarray         # (2,) the body each arm hangs from


def spasm_dofs(pattern: tuple[float, ...], torque: float, side: float) -> np.ndarray:
    """A spasm's torques at level 1 on one arm's dofs (7,), from its pattern per 002 angle (arm.py: the
    ball's local x is abduction times the side sign, y is minus flexion, z rotation times the side sign)."""
    signs = np.array([-1.0, side, side, 1.0, 1.0, 1.0, 1.0])   # flex, abd, rot, then the hinges
    return dof_parameters(np.asarray(pattern, float) * signs) * torque


class Behaviour(NamedTuple):
    """The patient's drive over an episode, at the neural rate (the adaptive patient's ground truth)."""

    effort: np.ndarray       # (n_ticks, 2)
    capacity: np.ndarray     # (n_ticks, 2)
    spasm: np.ndarray        # (n_ticks, 2)
    spasm_dofs: np.ndarray   # (2, 7)

    @staticmethod
    def none(n_ticks: int) -> Behaviour:
        """The paper's patient: full effort and strength throughout, no spasms."""
        return Behaviour(np.ones((n_ticks, 2)), np.ones((n_ticks, 2)), np.zeros((n_ticks, 2)), np.zeros((2, 7)))


class PatientModel:
    """One episode's patient: its parameters and state as named records, and its clock (``tick``)."""

    def __init__(self, cfg: PatientConfig, profiles: tuple[ArmProfile, ArmProfile], neural_dt: float,
                 q_rest: np.ndarray, intended: np.ndarray | None, rng: np.random.Generator, n_ticks: int,
                 subject_id: str, behaviour: Behaviour | None = None, swivel_mirror: float = 0.0,
                 spastic: tuple[SpasticParams, SpasticState] | None = None):
        traits = subject_traits(cfg.subject_variation, subject_id)
        vol = cfg.voluntary
        tremor_phase = rng.uniform(0, 2 * np.pi, 2)
        direction = rng.normal(size=(2, 3))
        force_noise = motor_noise(n_ticks, vol.force_noise_cv * traits["force_noise_factor"], vol.force_noise_time,
                                  neural_dt, rng)
        intended = np.zeros((0, 2, 3)) if intended is None else np.ascontiguousarray(intended, dtype=float)
        intended_vel = np.gradient(intended, neural_dt, axis=0) if len(intended) > 1 else np.zeros_like(intended)
        q_rest = np.array(q_rest, dtype=float)
        spastic_params, spastic_state = spastic or spastic_disabled()
        # The spastic patient's affected arm's tone relaxes ten times slower (spasticity.py), the other arms'
        # in tens of ms.
        relax_time = np.full(2, cfg.passive.relax_time)
        if spastic_params.enabled:
            relax_time[1] = cfg.spastic.relax_time
        # Stiffnesses are given per 002 angle (configs/patient.yaml); the torques act on the dofs.
        self.params = PatientParams(
            h=neural_dt, stiffness=dof_parameters(cfg.passive.stiffness)[None].repeat(2, 0),
            postural=dof_parameters(cfg.passive.postural_stiffness)[None].repeat(2, 0),
            relax=1.0 - np.exp(-neural_dt / (relax_time * traits["relax_time_factor"])),
            q_rest=q_rest, swivel_stiffness=cfg.passive.swivel_stiffness, swivel_mirror=float(swivel_mirror),
            spastic_gain=np.array([p.spasticity_gain for p in profiles]),
            spastic_threshold=np.array([p.spasticity_threshold for p in profiles]),
            strength=np.array([p.strength for p in profiles]),
            tremor_amp=np.array([p.tremor_amplitude for p in profiles]),
            tremor_omega=2 * np.pi * np.array([p.tremor_frequency for p in profiles]), tremor_phase=tremor_phase,
            tremor_dir=direction / np.linalg.norm(direction, axis=1, keepdims=True),
            hand_stiffness=float(vol.hand_stiffness * traits["hand_stiffness_factor"]),
            hand_damping=float(vol.hand_damping), max_force=float(vol.max_force),
            intrinsic=float(vol.intrinsic_fraction), force_noise=force_noise,
            voluntary_mask=np.isin(np.arange(7), cfg.voluntary_joints),
            reaction_lag=int(round(cfg.reaction_delay / neural_dt)),
            reflex_lag=int(round(cfg.reflex_delay / neural_dt)),
            intended=intended, intended_vel=intended_vel, **(behaviour or Behaviour.none(n_ticks))._asdict(),
            spastic=spastic_params)
        self.state = PatientState(q_eq=q_rest.copy(), hand_hist=np.zeros((n_ticks, 2, 3)),
                                  hand_vel_hist=np.zeros((n_ticks, 2, 3)), qd_hist=np.zeros((n_ticks, 2, 7)),
                                  swivel_rest=np.full(2, np.nan), tau=np.zeros((2, 7)), spastic=spastic_state)
        self.tick = 0

    def start(self, hands: np.ndarray) -> None:
        """The hands seen before the first tick (the reaction delay looks back at them)."""
        self.state.hand_hist[:] = hands[None]


# ----------------------------------------------------------------------------- the compiled tick
@njit(cache=True)
def arm_readouts(mj, arms, out):
    """Everything the patient model reads from MjData (``mj``, substeps.MjViews), both arms, into
    ``out`` (ArmReadouts). The Jacobians are mj_jac's formula (engine_support.c): column i = cdof_lin
    + cdof_ang x (point - subtree_com[root]) over the dofs of the chain; the arm's chain is its 7
    dofs (the torso is fixed, physics.Physics checks it), the upper arm's the ball's 3."""
    for r in range(2):
        for i in range(8):
            out.q[r, i] = mj.qpos[arms.qpos[r, i]]
        for i in range(7):
            out.qd[r, i] = mj.qvel[arms.dof[r, i]]
        for a in range(3):
            out.hands[r, a] = mj.site_xpos[arms.hand_site[r], a]
            out.joints[r, 0, a] = mj.xpos[arms.chain_body[r, 0], a]
            out.joints[r, 1, a] = mj.xpos[arms.chain_body[r, 1], a]
        com = mj.subtree_com[arms.root_body[r]]
        ox, oy, oz = out.hands[r, 0] - com[0], out.hands[r, 1] - com[1], out.hands[r, 2] - com[2]
        for i in range(7):
            d = mj.cdof[arms.dof[r, i]]
            out.jac[r, 0, i] = d[3] + (d[1] * oz - d[2] * oy)
            out.jac[r, 1, i] = d[4] + (d[2] * ox - d[0] * oz)
            out.jac[r, 2, i] = d[5] + (d[0] * oy - d[1] * ox)
            for a in range(3):
                out.jac_upper[r, a, i] = d[a] if i < N_BALL_DOF else 0.0
            out.gravcomp[r, i] = mj.qfrc_gravcomp[arms.dof[r, i]]


@njit(cache=True)
def shoulder_hand_swivel(shoulder, elbow, hand, axis):
    """Swivel angle of the elbow about the shoulder-hand axis (002 eq. 1) for one arm, measured from the
    downward direction projected on the plane normal to that axis; writes the unit axis to ``axis``.

    With u the axis, e the shoulder-to-elbow vector and d = (0, 0, -1): the angle between the parts of
    d and e normal to u is atan2(u . (d x e), d . e - (d . u)(e . u)).
    """
    ax, ay, az = hand[0] - shoulder[0], hand[1] - shoulder[1], hand[2] - shoulder[2]
    n = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / n, ay / n, az / n
    ex, ey, ez = elbow[0] - shoulder[0], elbow[1] - shoulder[1], elbow[2] - shoulder[2]
    eu = ex * ax + ey * ay + ez * az
    du = -az
    axis[0], axis[1], axis[2] = ax, ay, az
    return math.atan2(ax * ey - ay * ex, -ez - du * eu)   # u . (d x e) with d x e = (e_y, -e_x, 0)


@njit(cache=True)
def wrap_angle(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def hand_force(p_int, v_int, p_hand, v_hand, stiffness, damping, max_force, strength, out):
    """Voluntary hand force toward the intended path for one arm: an impedance (stiffness, damping)
    scaled by the arm's strength, bounded in norm by strength x the comfortable force (000 II.C.2)."""
    nn = 0.0
    for a in range(3):
        out[a] = (stiffness * (p_int[a] - p_hand[a]) + damping * (v_int[a] - v_hand[a])) * strength
        nn += out[a] * out[a]
    scale = min(1.0, max_force * strength / max(math.sqrt(nn), 1e-12))
    for a in range(3):
        out[a] *= scale


@njit(cache=True)
def spasticity(qd_delayed, gain, threshold, tau):
    """Velocity-dependent resistance above a threshold speed (stretch reflex) on SPASTIC_DOFS:
    T = -gain (|qd| - threshold) sign(qd), added to one arm's ``tau`` (7,)."""
    for i in SPASTIC_DOFS:
        v = qd_delayed[i]
        tau[i] -= gain * max(abs(v) - threshold, 0.0) * np.sign(v)


@njit(cache=True)
def patient_torques(tick, sensed, p, s):
    """The patient's joint torques ``s.tau`` (2, 7) for one neural tick from the readouts ``sensed``
    (ArmReadouts), the parameters ``p`` (PatientParams); updates the state ``s`` (PatientState)."""
    k = min(tick, s.hand_hist.shape[0] - 1)
    to_eq, to_rest = np.empty(7), np.empty(7)
    axis, f, f_vol, seen_p, seen_v = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    error = np.full(2, np.nan)   # each hand's perceived intention error (the spastic patient's slacking)
    spastic = p.spastic.enabled
    jr, js = max(k - p.reaction_lag, 0), max(k - p.reflex_lag, 0)
    hands, tau = sensed.hands, s.tau
    unaffected_swivel = 0.0
    for r in range(2):
        s.hand_hist[k, r] = hands[r]
        s.qd_hist[k, r] = sensed.qd[r]
        if k > 0:
            s.hand_vel_hist[k, r] = (hands[r] - s.hand_hist[k - 1, r]) / p.h
        # Passive stiffness toward a rest posture that relaxes toward the current one (slerp leaves
        # exactly (1 - relax) of the displacement), and postural tone about the starting posture.
        posture_difference(sensed.q[r], s.q_eq[r], to_eq)
        relax_posture(s.q_eq[r], to_eq, p.relax[r])
        posture_difference(sensed.q[r], p.q_rest[r], to_rest)
        for i in range(7):
            tau[r, i] = -p.stiffness[r, i] * (1.0 - p.relax[r]) * to_eq[i] - p.postural[r, i] * to_rest[i]
        if spastic:   # tone declines over repeated movements (spasticity.py)
            for i in range(7):
                tau[r, i] -= (s.spastic.tone[r] - 1.0) * p.stiffness[r, i] * (1.0 - p.relax[r]) * to_eq[i]
        # Tone holds the elbow's swivel about the shoulder-hand axis (002 eqs. 1-2, 51-55): a torque
        # about that axis, applied to the upper arm.
        swivel = shoulder_hand_swivel(sensed.joints[r, 0], sensed.joints[r, 1], hands[r], axis)
        if math.isnan(s.swivel_rest[r]):
            s.swivel_rest[r] = swivel
        if r == 0:
            unaffected_swivel = swivel
        elif p.swivel_mirror != 0.0:   # 002 2.3: the affected arm takes the unaffected arm's swivel
            s.swivel_rest[r] = p.swivel_mirror * unaffected_swivel
        m = -p.swivel_stiffness * wrap_angle(swivel - s.swivel_rest[r])
        for i in range(7):
            tau[r, i] += m * (sensed.jac_upper[r, 0, i] * axis[0] + sensed.jac_upper[r, 1, i] * axis[1]
                              + sensed.jac_upper[r, 2, i] * axis[2])
        if not spastic:   # the v0/v1 reflex; the spastic patient's is spasticity.reflex_torque
            spasticity(s.qd_hist[js, r], p.spastic_gain[r], p.spastic_threshold[r], tau[r])
        # The hand force: tremor, plus the voluntary push toward the intention with the hand's state
        # seen reaction_lag ticks ago and signal-dependent noise; joint torques J^T F.
        amp = p.tremor_amp[r] * math.sin(p.tremor_omega[r] * k * p.h + p.tremor_phase[r])
        for a in range(3):
            f[a] = amp * p.tremor_dir[r, a]
        if p.intended.shape[0] > 0:
            ki = min(k, p.intended.shape[0] - 1)
            # The hand state the impedance acts on: the intrinsic share of the muscles' impedance sees the
            # hand now, the rest (voluntary, feedback) sees it reaction_lag ticks ago.
            for a in range(3):
                seen_p[a] = p.intrinsic * hands[r, a] + (1.0 - p.intrinsic) * s.hand_hist[jr, r, a]
                seen_v[a] = p.intrinsic * s.hand_vel_hist[k, r, a] + (1.0 - p.intrinsic) * s.hand_vel_hist[jr, r, a]
            hand_force(p.intended[ki, r], p.intended_vel[ki, r], seen_p, seen_v,
                       p.hand_stiffness, p.hand_damping, p.max_force, p.strength[r] * p.capacity[k, r], f_vol)
            drive = s.spastic.drive[r] if spastic else 1.0
            for a in range(3):
                f[a] += f_vol[a] * (1.0 + p.force_noise[k, r]) * p.effort[k, r] * drive
            if spastic and p.effort[k, r] > 0.0:
                error[r] = math.sqrt((p.intended[ki, r, 0] - seen_p[0]) ** 2 + (p.intended[ki, r, 1] - seen_p[1]) ** 2
                                     + (p.intended[ki, r, 2] - seen_p[2]) ** 2)
        jac = sensed.jac
        for i in range(7):
            if not spastic:   # the spastic patient's spasm is a muscle (spasticity.spastic_torques)
                tau[r, i] += p.spasm[k, r] * p.spasm_dofs[r, i]
            if p.voluntary_mask[i]:
                tau[r, i] += jac[r, 0, i] * f[0] + jac[r, 1, i] * f[1] + jac[r, 2, i] * f[2]
    if spastic:
        spastic_torques(k, sensed, p.spasm[k], p.spasm_dofs, error, sensed.gravcomp, p.spastic, s.spastic, tau)


@njit(cache=True)
def patient_tick(tick, mj, arms, sensed, p, s):
    """One neural tick straight from MjData: arm_readouts, patient_torques, and the torques written
    into ``qfrc_applied``."""
    arm_readouts(mj, arms, sensed)
    patient_torques(tick, sensed, p, s)
    for r in range(2):
        for i in range(7):
            mj.qfrc_applied[arms.dof[r, i]] = s.tau[r, i]
