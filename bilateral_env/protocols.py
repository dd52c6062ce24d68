"""The bilateral training protocols of paper 000 II.C: one task class per protocol.

A protocol owns what differs between them (dm_control's Task): the exercise's reference (RT) and
length, the patient's intended hand paths, the stiffness the admittance can use, and the mirror map.
The env asks; it never branches on the protocol.

Desired trajectory, 000 eq. (7): DT = RT + (MT change) + (ST change), where each change is that arm's
admittance output; an arm with no force contributes a zero change, so eq. (7)'s four cases are one sum.
The self protocol has no reference: DT starts where the handles are and moves only by the admittance.

The slave follows the master at all times: its target is DT through the exercise's mirror map, an
affine map p_slave = R p_master + t in the patient frame. R is an involution (R = R^T = R^-1), so
slave forces and paths map back into the master's frame with the same R.
- bilateral flexion/extension and abduction/adduction are symmetric: reflection across the sagittal
  plane y = 0 (both arms flex, both abduct);
- self-mimic: both handles move the same way: a translation from the master's shoulder to the slave's;
- self-cooperative: Y reversed (000 III.B, Fig. 6(e)): the sagittal reflection.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .anthropometry import subject_rng
from .intention import MOVE, REST, Movement, active_deviation, active_program, self_program
from .layout import side_sign
from .trajectories import ExercisesConfig, arc_angle, arc_point, square_path

if TYPE_CHECKING:
    from .patient import PatientConfig

SAGITTAL_REFLECTION = np.diag([1.0, -1.0, 1.0])
# The patient of 000's experiment (v0 ids); the adaptive patient (v1 ids, issue 11); the spastic patient
# (v2 ids, issue 20: the adaptive patient's schedule with spasticity.py's physiology).
BEHAVIOURS = ("paper", "adaptive", "spastic")
SCHEDULED = ("adaptive", "spastic")   # behaviours with the adaptive patient's schedule (intention.py)
ENVELOPE_END_DEG, ENVELOPE_TAPER_DEG = 10.0, 20.0   # adaptive excursions fade out near the arc's ends
PLANE_AXES = {"sagittal": (0, 2), "horizontal": (0, 1), "frontal": (1, 2)}


@dataclass(frozen=True)
class MirrorMap:
    R: np.ndarray
    t: np.ndarray

    def to_slave(self, p_master: np.ndarray) -> np.ndarray:
        return p_master @ self.R.T + self.t

    def to_master(self, p_slave: np.ndarray) -> np.ndarray:
        return (p_slave - self.t) @ self.R.T

    def vector_to_master(self, v_slave: np.ndarray) -> np.ndarray:
        """Forces and velocities (free vectors) of the slave in the master's frame."""
        return v_slave @ self.R.T

    vector_to_slave = vector_to_master  # R is an involution


class Intention(NamedTuple):
    """Both hands' intended paths (master hand, slave hand; both in the master's frame) and their phase
    and voluntary effort, at times t (the ground truth of the metrics and the oracle)."""

    master: np.ndarray   # (n, 3)
    slave: np.ndarray    # (n, 3)
    phase: np.ndarray    # (n, 2) int, intention.PHASES codes
    effort: np.ndarray   # (n, 2) in [0, 1]

    @staticmethod
    def of(reference: np.ndarray, master: Movement, slave: Movement) -> Intention:
        return Intention(reference + master.offset, reference + slave.offset,
                         np.stack([master.phase, slave.phase], axis=1), np.stack([master.effort, slave.effort], axis=1))

    @staticmethod
    def constant(master: np.ndarray, slave: np.ndarray, phase: int, effort: float) -> Intention:
        n = len(master)
        return Intention(master, slave, np.full((n, 2), phase), np.full((n, 2), effort))


@dataclass(frozen=True)
class Protocol:
    """A protocol of 000 II.C. Subclasses say what the patient intends and whether there is a reference."""

    name: str
    default_stage: int          # Brunnstrom stage the protocol is designed for (000 Table 2)
    exercises: tuple[str, ...]
    has_reference = True
    voluntary = True            # the patient pushes toward an intention of its own
    family = "passive"          # the benchmark's episode family (bilateral_env.FAMILIES)

    def mirror_map(self, shoulder_master: np.ndarray, shoulder_slave: np.ndarray) -> MirrorMap:
        """Reflection across the patient's mid-sagittal plane (y = 0 of the patient frame)."""
        return MirrorMap(SAGITTAL_REFLECTION.copy(), np.zeros(3))

    def plane(self, cfg: ExercisesConfig, exercise: str) -> str:
        return cfg.arc(exercise).plane

    def reference_at(self, t: np.ndarray, cfg: ExercisesConfig, exercise: str,
                     shoulder_master: np.ndarray) -> np.ndarray:
        """RT for the master hand (world), (n, 3): the arc about the shoulder (000 III.B)."""
        arc = cfg.arc(exercise)
        angle = arc_angle(t, arc, cfg.turnaround_time)
        return shoulder_master + arc_point(angle, arc.plane, cfg.arc_radius, side_sign("master"))

    def effective_stiffness(self, k: np.ndarray | float) -> np.ndarray:
        return np.asarray(k, float)

    def reference_sample(self, reference_path: np.ndarray, k: int) -> np.ndarray | None:
        """RT at loop sample k (a copy), or None where the protocol has no reference."""
        return reference_path[k].copy() if self.has_reference else None

    def voluntary_path(self, intended: np.ndarray) -> np.ndarray | None:
        """The path the patient's voluntary effort pursues: the intention, or None without effort."""
        return intended if self.voluntary else None

    def range_envelope(self, t: np.ndarray, cfg: ExercisesConfig, exercise: str) -> np.ndarray:
        """1 in the middle of the arc, fading (smoothstep) to 0 over ENVELOPE_TAPER_DEG toward
        ENVELOPE_END_DEG from its ends: the patient does not push the arm at the ends of its range,
        where the exercise already takes it close to its limits (the watchdog's range of motion)."""
        arc = cfg.arc(exercise)
        half = (arc.angle_max_deg - arc.angle_min_deg) / 2
        from_middle = np.abs(np.rad2deg(arc_angle(t, arc, cfg.turnaround_time)) - (arc.angle_min_deg + half))
        s = np.clip((half - ENVELOPE_END_DEG - from_middle) / ENVELOPE_TAPER_DEG, 0.0, 1.0)
        return s * s * (3 - 2 * s)

    def path_frame(self, t: np.ndarray, reference: np.ndarray, cfg: ExercisesConfig, exercise: str) -> np.ndarray:
        """The reference's moving frame at times t, (n, 3, 3): columns along the arc, across it in the
        exercise plane (from the shoulder out), and normal to the plane."""
        arc = cfg.arc(exercise)
        side = side_sign("master")
        shoulder = reference[0] - arc_point(arc_angle(t[:1], arc, cfg.turnaround_time), arc.plane,
                                            cfg.arc_radius, side)[0]
        radial = (reference - shoulder) / cfg.arc_radius
        normal = np.zeros(3)
        normal[3 - sum(PLANE_AXES[arc.plane])] = 1.0
        along = np.cross(normal, radial)
        return np.stack([along, radial, np.broadcast_to(normal, radial.shape)], axis=-1)

    def intention(self, t: np.ndarray, reference: np.ndarray, cfg: ExercisesConfig, exercise: str,
                  patient: PatientConfig, subject: str, behaviour: str, rng: np.random.Generator) -> Intention:
        """What the patient means to do at times t, for the ``behaviour`` (BEHAVIOURS) of the patient."""
        return Intention.constant(reference, reference, REST, 0.0)


@dataclass(frozen=True)
class PassiveProtocol(Protocol):
    """000 II.C.1: the robot moves the arm along the reference; the patient intends nothing (the
    intended path is the reference, for the metrics)."""

    voluntary = False


@dataclass(frozen=True)
class ActiveProtocol(Protocol):
    """000 II.C.2: the patient pushes; each hand departs from the reference on its own (the two arms do
    not push in unison), with the subject's comfortable amplitude."""

    family = "active"

    def intention(self, t, reference, cfg, exercise, patient, subject, behaviour, rng):
        ia = patient.active_intention
        amplitude = subject_rng(subject).uniform(*ia.amplitude_range)
        axes = PLANE_AXES[self.plane(cfg, exercise)]
        if behaviour in SCHEDULED:
            # Both hands make the same excursion (symmetric bilateral movement, mirrored by the map):
            # the two robots share one desired trajectory (000 eq. 7), so hands with different
            # intentions could never both be followed.
            local = active_program(t, patient.active_program, amplitude, ia.out_of_plane_fraction, rng)
            frame = self.path_frame(t, reference, cfg, exercise)
            offset = np.einsum("nij,nj->ni", frame, local.offset) * self.range_envelope(t, cfg, exercise)[:, None]
            return Intention.of(reference, *[local._replace(offset=offset)] * 2)
        return Intention.constant(reference + active_deviation(t, ia, amplitude, axes, rng),
                                  reference + active_deviation(t, ia, amplitude, axes, rng), MOVE, 1.0)


@dataclass(frozen=True)
class SelfProtocol(Protocol):
    """000 II.C.3: the patient leads with both hands (the square, 000 III.B); no reference, so no spring
    back to one (docs/design.md): K has no effect. ``translation``: mimic; else the sagittal reflection."""

    translation: bool = False
    has_reference = False

    def mirror_map(self, shoulder_master, shoulder_slave):
        if self.translation:
            return MirrorMap(np.eye(3), np.asarray(shoulder_slave, float) - np.asarray(shoulder_master, float))
        return super().mirror_map(shoulder_master, shoulder_slave)

    def plane(self, cfg, exercise):
        return "frontal"

    def reference_at(self, t, cfg, exercise, shoulder_master):
        """No reference: the fixed start point in front of the shoulder, (n, 3)."""
        return shoulder_master + arc_point(np.zeros_like(t), "sagittal", cfg.arc_radius, side_sign("master"))

    def effective_stiffness(self, k):
        return np.zeros_like(np.asarray(k, float))

    family = "self"

    def intention(self, t, reference, cfg, exercise, patient, subject, behaviour, rng):
        if behaviour in SCHEDULED:
            program = patient.self_program
            if behaviour == "spastic":   # a wider pace range: some sides fast (spasticity.py)
                program = replace(program, side_time_factor=patient.spastic.side_time_factor)
            move = self_program(t, cfg.square, program, side_sign("master"), rng)
            return Intention.of(reference, move, move)   # both hands draw the same square
        path = reference + square_path(t, cfg.square, side_sign("master"))
        return Intention.constant(path, path, MOVE, 1.0)


PROTOCOLS: dict[str, Protocol] = {
    "passive": PassiveProtocol("passive", 5, ("flexion", "abduction")),
    "active": ActiveProtocol("active", 6, ("flexion", "abduction")),
    "self_mimic": SelfProtocol("self_mimic", 7, ("square",), translation=True),
    "self_cooperative": SelfProtocol("self_cooperative", 7, ("square",)),
}


def get_protocol(name: str) -> Protocol:
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; valid protocols are {sorted(PROTOCOLS)}")
    return PROTOCOLS[name]
