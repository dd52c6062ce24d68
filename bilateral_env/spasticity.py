"""The spastic patient's physiology (v2 ids, ``behaviour="spastic"``; issue 20): what makes a robot pay
for stretching a spastic arm too fast, too far or against a contraction, and what makes an arm slack.

Each element acts on the affected arm (the unaffected arm's parameters are zero), with its clinical
definition, its source and its numbers in configs/patient.yaml (``spastic:``):

- **Stretch reflex** as spasticity is defined (Lance 1980: a velocity-dependent increase in tonic stretch
  reflexes) and measured: the tonic stretch reflex threshold (TSRT) model of Levin & Feldman (1994;
  Calota, Feldman & Levin 2008): the muscle is recruited once its stretch x exceeds a threshold that
  falls with the stretch velocity v, x > lambda - mu v (Powers, Campbell & Rymer 1989: a lowered,
  position-dependent threshold). Activation G (x + mu v - lambda)+ (reflex stiffness G; McPherson et al.
  2018: reflex stiffness explains ~74 % of the velocity-dependent resistance at 15-150 deg/s), seen
  ``reflex_delay`` late. A stretch that passes lambda - mu v below lambda catches and releases when it
  pauses (v = 0: Modified Tardieu grade 2); one held beyond lambda stays recruited and, at stage 5,
  beats in a fatigable clonus (grade 3: < 10 s), a driven oscillation that decays (stable by design).
- **Muscle mechanics**: the reflex's and the spasm's forces scale with force-velocity (Hill 1938's
  hyperbola shortening; an eccentric plateau lengthening, Katz 1939) and the spasm's elbow torque with
  the flexors' length too, so a robot that keeps stretching a contracting flexor raises the force, one
  that yields lowers it.
- **End-range resistance**: passive torque rising exponentially toward the range's limit (Riener &
  Edrich 1999's double-exponential joint moments), the limit moved in by a contracture per stage.
- **Tone** that declines over repeated passive movements (Nuyens et al. 2002: thixotropy; the
  resistance falls most over the first repetitions), as a factor on passive stiffness, reflex gain and
  end-range torque that falls with the arm's cumulative stretch; passive tone that relaxes ten times
  slower than the adaptive patient's (0.3 s against 30 ms, patient.yaml).
- **Slacking** (Reinkensmeyer et al. 2007, 2009; Emken et al. 2007: the motor system trades error
  against effort and forgets effort the error does not demand): the affected arm's drive, and with it
  the share of its weight it carries, relaxes toward the error it perceives; its unsupported weight
  loads the slave handle.

Coordinates. The shoulder's stretch is the angle of the shoulder-to-hand direction from its start,
about the exercise's stretch axis (raising the hand, or carrying it outward in the horizontal plane):
the goniometric angle of a clinical test, not a dof. The elbow's is its extension from the start. The
thresholds and the range's end are set per episode from the exercise's own span of that angle
(``catch_fraction``, ``end_range_fraction``): the catch lies inside the exercise's arc, and a contracture
cuts the same share off a short arc (the self protocols' square, ~25 deg) as off a long one (~115 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from .anthropometry import subject_rng
from .config import bounds, interval

SHOULDER, ELBOW = 0, 1          # the two spastic joints of SpasticParams' (2, 2) arrays
END_RANGE_MAX_NM = 60.0         # the end range's torque cap: beyond the shoulder's strength, past any guard
ELBOW_QPOS, ELBOW_DOF = 4, 3    # the elbow hinge in an arm's posture (8) and dofs (7), arm.py
AFFECTED = 1                    # the affected arm's row (master's arm 0 is the unaffected one)


@dataclass(frozen=True)
class SpasticStage:
    """The affected arm's spasticity at one Brunnstrom stage (configs/patient.yaml spastic.stages)."""

    reflex_stiffness: tuple[float, float] = field(metadata=bounds(0.0, 20.0))      # N m/rad, shoulder, elbow
    reflex_max_torque: tuple[float, float] = field(metadata=bounds(0.0, 20.0))     # N m, the group's strength
    catch_fraction: float = field(metadata=bounds(0.05, 1.5))                      # lambda / the exercise's span
    elbow_threshold_deg: float = field(metadata=bounds(0.0, 90.0))                 # elbow extension to lambda
    clonus_torque: float = field(metadata=bounds(0.0, 5.0))                        # N m, its first beat
    end_range_fraction: float = field(metadata=bounds(0.7, 3.0))                   # limit / the exercise's span
    slack_floor: float = field(metadata=bounds(0.0, 1.0))                          # the least drive left


@dataclass(frozen=True)
class SpasticSubjectVariation:
    """Seed-independent factors drawn once per subject id on the stage's values."""

    catch_factor: tuple[float, float] = field(metadata=interval(0.5, 2.0))
    reflex_factor: tuple[float, float] = field(metadata=interval(0.0, 1.5))
    end_range_factor: tuple[float, float] = field(default=(1.0, 1.0), metadata=interval(0.8, 1.2))


@dataclass(frozen=True)
class SpasticModel:
    reflex_velocity_gain: float = field(metadata=bounds(0.0, 0.2))        # s, mu of the TSRT model
    max_shortening_speed: float = field(metadata=bounds(0.5, 30.0))       # rad/s, Hill's v_max
    hill_curvature: float = field(metadata=bounds(0.1, 1.0))              # a / F0
    eccentric_max: float = field(metadata=bounds(1.0, 2.0))               # lengthening force plateau / F0
    eccentric_speed: float = field(metadata=bounds(0.01, 10.0))           # rad/s to half the plateau
    spasm_length_gain: float = field(metadata=bounds(0.0, 3.0))           # per rad of stretch
    clonus_frequency: float = field(metadata=bounds(3.0, 10.0))           # Hz
    clonus_decay: float = field(metadata=bounds(0.1, 10.0))               # s (fatigable: grade 3)
    hold_speed: float = field(metadata=bounds(0.0, 1.0))                  # rad/s below which a stretch is held
    end_range_stiffness: float = field(metadata=bounds(0.0, 100.0))       # N m/rad at the limit
    end_range_width_deg: float = field(metadata=bounds(2.0, 30.0))        # exponential's width
    tone_decline: float = field(metadata=bounds(0.0, 0.9))                # the most tone repetition removes
    tone_decline_stretch_deg: float = field(metadata=bounds(1.0, 10000.0))  # cumulative stretch to 63 %
    relax_time: float = field(metadata=bounds(0.001, 5.0))              # s, passive tone's relaxation
    slack_time: float = field(metadata=bounds(0.1, 60.0))                 # s, effort's forgetting
    recover_time: float = field(metadata=bounds(0.01, 10.0))              # s, effort's return on error
    slack_error_mm: float = field(metadata=bounds(0.1, 100.0))            # the error that keeps full drive
    side_time_factor: tuple[float, float] = field(metadata=interval(1.0, 5.0))  # the square's pace (x side_time)
    rom_guard_deg: float = field(metadata=bounds(0.0, 30.0))              # the watchdog's margin past the end range
    stages: dict[str, SpasticStage] = field(default_factory=dict)
    subject_variation: SpasticSubjectVariation | None = None


class SpasticParams(NamedTuple):
    """One episode's spastic physiology, both arms (the unaffected arm's gains are zero)."""

    enabled: bool
    h: float                     # s, the neural period
    stretch_axis: np.ndarray     # (2, 3) world unit axis: + rotation of the hand about the shoulder stretches
    start_dir: np.ndarray        # (2, 3) the start's unit shoulder-to-hand direction
    elbow_rest: np.ndarray       # (2,) rad, the elbow at the start
    threshold: np.ndarray        # (2, 2) rad, lambda (shoulder, elbow)
    gain: np.ndarray             # (2, 2) N m/rad
    max_torque: np.ndarray       # (2, 2) N m
    mu: float                    # s
    v_max: float                 # rad/s
    hill_k: float
    ecc_max: float
    ecc_speed: float             # rad/s
    length_gain: float           # per rad
    clonus_torque: np.ndarray    # (2,) N m
    clonus_omega: float          # rad/s
    clonus_decay: float          # s
    hold_speed: float            # rad/s
    end_limit: np.ndarray        # (2,) rad, the shoulder's stretch at the range's limit
    end_stiffness: np.ndarray    # (2,) N m/rad at the limit
    end_width: float             # rad
    tone_decline: np.ndarray     # (2,)
    tone_stretch: float          # rad
    slack_floor: np.ndarray      # (2,) 1: no slacking
    slack_rate: float            # per tick, toward less drive
    recover_rate: float          # per tick, toward more
    slack_error: float           # m
    reflex_lag: int              # ticks
    rom_guard: float             # rad past end_limit at which the watchdog stops the robots


class SpasticState(NamedTuple):
    """Written in place by spastic_torques; also the ground truth the env's info reports."""

    stretch_hist: np.ndarray     # (n_ticks, 2, 2) rad, the joints' stretch (the reflex's delayed input)
    reflex: np.ndarray           # (2,) N m, the reflex torque at the shoulder + elbow, last tick
    end_range: np.ndarray        # (2,) N m, the end-range torque, last tick
    held: np.ndarray             # (2,) s the stretch has been held beyond lambda (counted only where clonus is on)
    stretched: np.ndarray        # (2,) rad, cumulative shoulder stretch (the tone's decline)
    drive: np.ndarray            # (2,) the voluntary drive and weight support left (1: no slacking)
    tone: np.ndarray             # (2,) the passive stiffness's and reflex gain's factor left (1: none lost)


def disabled() -> tuple[SpasticParams, SpasticState]:
    """The records of a patient without the spastic physiology (v0, v1): nothing is computed."""
    z2, z22, z23 = np.zeros(2), np.zeros((2, 2)), np.zeros((2, 3))
    params = SpasticParams(False, 1.0, z23, z23, z2, z22, z22, z22, 0.0, 1.0, 0.25, 1.0, 1.0, 0.0, z2, 0.0, 1.0,
                           0.0, z2, z2, 1.0, z2, 1.0, np.ones(2), 0.0, 0.0, 1.0, 0, 0.0)
    return params, empty_state(1)


def empty_state(n_ticks: int) -> SpasticState:
    return SpasticState(np.zeros((n_ticks, 2, 2)), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2),
                        np.ones(2))


# ----------------------------------------------------------------------------- geometry (NumPy)
def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def stretch_axis(start_dir: np.ndarray, plane: str, side: float) -> np.ndarray:
    """The axis about which a + rotation of the hand stretches the arm's spastic group: raising the hand
    (shoulder extensors and adductors: latissimus, teres major) for the sagittal and frontal exercises,
    carrying it outward for the horizontal one (horizontal adductors: pectoralis major); the groups
    most often spastic after stroke at the shoulder (Brunnstrom's flexor synergy holds the arm in)."""
    direction = np.array([0.0, side, 0.0]) if plane == "horizontal" else np.array([0.0, 0.0, 1.0])
    return unit(np.cross(start_dir, direction))


def stretch_angle(hand_dirs: np.ndarray, start_dir: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Signed angle (rad) of unit shoulder-to-hand directions (n, 3) from ``start_dir`` about ``axis``,
    the projections on the plane normal to the axis compared (the compiled tick's formula)."""
    a = start_dir - axis * (start_dir @ axis)
    b = hand_dirs - axis[None] * (hand_dirs @ axis)[:, None]
    return np.arctan2(np.cross(a, b) @ axis, b @ a)


def spastic_params(model: SpasticModel, stage: SpasticStage, subject: str, h: float, reflex_lag: int,
                   shoulders: np.ndarray, q_rest: np.ndarray, path_hands: np.ndarray, plane: str,
                   sides: np.ndarray) -> SpasticParams:
    """The episode's SpasticParams. ``path_hands`` (n, 2, 3): the exercise's nominal hand paths (world),
    whose span of stretch sets the catch and the range's end; the affected arm is row 1."""
    rng = subject_rng(subject + "/spastic")
    var = model.subject_variation
    catch_f, reflex_f, end_f = ((rng.uniform(*var.catch_factor), rng.uniform(*var.reflex_factor),
                                 rng.uniform(*var.end_range_factor)) if var else (1.0, 1.0, 1.0))
    start = unit(path_hands[0] - shoulders)
    axes = np.stack([stretch_axis(start[r], plane, sides[r]) for r in range(2)])
    span = np.array([stretch_angle(unit(path_hands[:, r] - shoulders[r]), start[r], axes[r]).max() for r in range(2)])
    span = np.maximum(span, np.deg2rad(5.0))
    affected = np.array([0.0, 1.0])
    threshold = np.zeros((2, 2))
    threshold[:, SHOULDER] = stage.catch_fraction * catch_f * span
    threshold[:, ELBOW] = np.deg2rad(stage.elbow_threshold_deg) * catch_f
    return SpasticParams(
        enabled=True, h=h, stretch_axis=axes, start_dir=start, elbow_rest=q_rest[:, ELBOW_QPOS].copy(),
        threshold=threshold, gain=affected[:, None] * np.array(stage.reflex_stiffness) * reflex_f,
        max_torque=affected[:, None] * np.array(stage.reflex_max_torque), mu=model.reflex_velocity_gain,
        v_max=model.max_shortening_speed, hill_k=model.hill_curvature, ecc_max=model.eccentric_max,
        ecc_speed=model.eccentric_speed, length_gain=model.spasm_length_gain,
        clonus_torque=affected * stage.clonus_torque, clonus_omega=2 * np.pi * model.clonus_frequency,
        clonus_decay=model.clonus_decay, hold_speed=model.hold_speed,
        end_limit=span * stage.end_range_fraction * end_f,
        end_stiffness=affected * model.end_range_stiffness,
        end_width=np.deg2rad(model.end_range_width_deg), tone_decline=affected * model.tone_decline,
        tone_stretch=np.deg2rad(model.tone_decline_stretch_deg),
        slack_floor=1.0 - affected * (1.0 - stage.slack_floor),
        slack_rate=float(1.0 - np.exp(-h / model.slack_time)),
        recover_rate=float(1.0 - np.exp(-h / model.recover_time)), slack_error=model.slack_error_mm / 1000.0,
        reflex_lag=reflex_lag, rom_guard=np.deg2rad(model.rom_guard_deg))



def range_violation(p: SpasticParams, s: SpasticState, first_tick: int, n_ticks: int) -> str | None:
    """The watchdog's guard of the affected arm's own range (the patient's, with its contracture): the
    reason of a stop if its shoulder's stretch passed the end range's limit by more than rom_guard in the
    ticks [first_tick, first_tick + n_ticks), else None. A therapist sets a rehabilitation robot's range
    to the patient's measured range; a robot that drags the arm past it is stopped, whatever its gains."""
    if not p.enabled or p.end_stiffness[AFFECTED] == 0.0:
        return None
    last = min(first_tick + n_ticks, len(s.stretch_hist))
    stretch = s.stretch_hist[first_tick:last, AFFECTED, SHOULDER]
    over = np.flatnonzero(stretch > p.end_limit[AFFECTED] + p.rom_guard)
    if len(over) == 0:
        return None
    deg = np.rad2deg
    return (f"affected_range_of_motion (shoulder stretch {deg(stretch[over[0]]):.1f} deg, limit "
            f"{deg(p.end_limit[AFFECTED] + p.rom_guard):.1f} deg: its end of range "
            f"{deg(p.end_limit[AFFECTED]):.1f} + guard {deg(p.rom_guard):.1f}) at tick {first_tick + over[0]}")


# ----------------------------------------------------------------------------- the compiled tick
@njit(cache=True)
def force_velocity(v, p):
    """Force / isometric force of a muscle lengthening at ``v`` rad/s (< 0: shortening): Hill's hyperbola
    (1 - u/v_max)/(1 + u/(k v_max)) shortening at u = -v, 1 + (e - 1) v/(v + v_e) lengthening."""
    if v >= 0.0:
        return 1.0 + (p.ecc_max - 1.0) * v / (v + p.ecc_speed)
    u = -v
    if u >= p.v_max:
        return 0.0
    return (1.0 - u / p.v_max) / (1.0 + u / (p.hill_k * p.v_max))


@njit(cache=True)
def shoulder_stretch(shoulder, hand, p, r):
    """The shoulder's stretch angle of arm r (stretch_angle's formula for one direction)."""
    ax, start = p.stretch_axis[r], p.start_dir[r]
    d0, d1, d2 = hand[0] - shoulder[0], hand[1] - shoulder[1], hand[2] - shoulder[2]   # no allocation per tick
    n = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    d0, d1, d2 = d0 / n, d1 / n, d2 / n
    da = d0 * ax[0] + d1 * ax[1] + d2 * ax[2]
    sa = start[0] * ax[0] + start[1] * ax[1] + start[2] * ax[2]
    a0, a1, a2 = start[0] - ax[0] * sa, start[1] - ax[1] * sa, start[2] - ax[2] * sa
    b0, b1, b2 = d0 - ax[0] * da, d1 - ax[1] * da, d2 - ax[2] * da
    cross = (a1 * b2 - a2 * b1) * ax[0] + (a2 * b0 - a0 * b2) * ax[1] + (a0 * b1 - a1 * b0) * ax[2]
    return math.atan2(cross, a0 * b0 + a1 * b1 + a2 * b2)


@njit(cache=True)
def reflex_torque(x_seen, v_seen, v_now, j, p, r, tone):
    """TSRT reflex of joint j (SHOULDER, ELBOW) of arm r: recruited by the delayed stretch beyond
    lambda - mu v, the recruitment bounded by the group's isometric strength, then scaled by the muscle's
    force-velocity on the stretch now (up to eccentric_max lengthening)."""
    excess = x_seen + p.mu * v_seen - p.threshold[r, j]
    if excess <= 0.0 or p.gain[r, j] == 0.0:
        return 0.0
    return min(tone * p.gain[r, j] * excess, p.max_torque[r, j]) * force_velocity(v_now, p)


@njit(cache=True)
def spastic_torques(k, sensed, spasm_level, spasm_dofs, error, gravcomp, p, s, tau):
    """The spastic physiology's torques of tick k, added to ``tau`` (2, 7); updates ``s``. ``error``
    (2,) m: each hand's perceived intention error (NaN: no voluntary effort, no slacking); ``gravcomp``
    (2, 7): the share of each arm's weight its muscles carry (MuJoCo's qfrc_gravcomp)."""
    js = max(k - p.reflex_lag, 0)
    for r in range(2):
        x_s = shoulder_stretch(sensed.joints[r, 0], sensed.hands[r], p, r)
        x_e = p.elbow_rest[r] - sensed.q[r, ELBOW_QPOS]
        s.stretch_hist[k, r, SHOULDER] = x_s
        s.stretch_hist[k, r, ELBOW] = x_e
        v_now_s = (x_s - s.stretch_hist[k - 1, r, SHOULDER]) / p.h if k > 0 else 0.0
        v_now_e = -sensed.qd[r, ELBOW_DOF]
        if v_now_s > 0.0:
            s.stretched[r] += v_now_s * p.h
        tone = 1.0 - p.tone_decline[r] * (1.0 - math.exp(-s.stretched[r] / p.tone_stretch))
        s.tone[r] = tone
        seen_s, seen_e = s.stretch_hist[js, r, SHOULDER], s.stretch_hist[js, r, ELBOW]
        v_seen_s = (seen_s - s.stretch_hist[js - 1, r, SHOULDER]) / p.h if js > 0 else 0.0
        v_seen_e = (seen_e - s.stretch_hist[js - 1, r, ELBOW]) / p.h if js > 0 else 0.0
        m_s = reflex_torque(seen_s, v_seen_s, v_now_s, SHOULDER, p, r, tone)
        m_e = reflex_torque(seen_e, v_seen_e, v_now_e, ELBOW, p, r, tone)
        # Grade 3: a stretch held beyond lambda beats in a clonus that fatigues (decays).
        if seen_s > p.threshold[r, SHOULDER] and abs(v_seen_s) < p.hold_speed and p.clonus_torque[r] > 0.0:
            s.held[r] += p.h
            m_s += p.clonus_torque[r] * math.exp(-s.held[r] / p.clonus_decay) * math.sin(p.clonus_omega * s.held[r])
        else:
            s.held[r] = 0.0
        # End range: stiffness end_stiffness at the limit, rising exponentially toward it.
        m_end = 0.0
        if p.end_stiffness[r] > 0.0:
            # Capped where no watchdog lets a robot go (END_RANGE_MAX_NM): the integrator stays finite
            # within the period before the range guard stops it.
            m_end = min(tone * p.end_stiffness[r] * p.end_width * math.exp((x_s - p.end_limit[r]) / p.end_width),
                        END_RANGE_MAX_NM)
        s.reflex[r] = m_s + m_e
        s.end_range[r] = m_end
        # The shoulder's torques resist the stretch about the stretch axis, on the upper arm.
        m = -(m_s + m_end)
        for i in range(7):
            tau[r, i] += m * (sensed.jac_upper[r, 0, i] * p.stretch_axis[r, 0] + sensed.jac_upper[r, 1, i]
                              * p.stretch_axis[r, 1] + sensed.jac_upper[r, 2, i] * p.stretch_axis[r, 2])
        tau[r, ELBOW_DOF] += m_e   # flexion resists the elbow's extension
        # The spasm as a muscle: its torque on each dof scales with the dof's stretch from the start and
        # the speed at which the spasm's own direction is being undone (lengthening) or followed.
        if spasm_level[r] > 0.0:
            for i in range(7):
                if spasm_dofs[r, i] != 0.0:
                    sign = 1.0 if spasm_dofs[r, i] > 0.0 else -1.0
                    length = 1.0 + p.length_gain * (-sign) * _dof_stretch(sensed, p, r, i)
                    length = min(max(length, 0.5), 1.5)
                    tau[r, i] += spasm_level[r] * spasm_dofs[r, i] * length * force_velocity(-sign * sensed.qd[r, i], p)
        # Slacking (Emken et al. 2007): the drive relaxes toward the error it perceives, returns fast;
        # without voluntary effort (no error signal) it holds. The weight it no longer carries loads the
        # arm whenever it is below 1 (so info["drive"] is the drive acting).
        if not math.isnan(error[r]):
            target = min(max(error[r] / p.slack_error, p.slack_floor[r]), 1.0)
            rate = p.slack_rate if target < s.drive[r] else p.recover_rate
            s.drive[r] += rate * (target - s.drive[r])
        if s.drive[r] < 1.0:
            for i in range(7):
                tau[r, i] -= (1.0 - s.drive[r]) * gravcomp[r, i]


@njit(cache=True)
def _dof_stretch(sensed, p, r, i):
    """A dof's displacement from the start, for the spasm's force-length: the elbow's hinge angle (the
    flexors' torque-angle curve, patient.yaml spasm_length_gain); the shoulder's dofs get no length term."""
    if i == ELBOW_DOF:
        return sensed.q[r, ELBOW_QPOS] - p.elbow_rest[r]
    return 0.0
