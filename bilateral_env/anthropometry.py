"""Subjects and their arm segments (paper 000 Table 3; paper 004 Table V).

Segment lengths split the subject's arm length in the proportions of 004 Table V (upper arm 0.304,
lower arm 0.275, hand 0.191 m); centres of mass at the same fractions as Table V (0.132/0.304,
0.117/0.275, 0.07/0.191). Segment masses are 004 Table V's 2.1/1.2/0.4 kg scaled by body weight / 78 kg
(the 50th-percentile male of Table V) unless given explicitly. Inertias are those of solid cylinders
with a radius of 1/6 of the segment length (a stated assumption; the papers give none).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .config import ConfigError, bounds, config_path, from_mapping, load_yaml

TABLE_V_LENGTHS = (0.304, 0.275, 0.191)   # 004 Table V, m
TABLE_V_COM = (0.132, 0.117, 0.07)        # 004 Table V, m from the proximal end
TABLE_V_MASSES = (2.1, 1.2, 0.4)          # 004 Table V, kg
TABLE_V_BODY_MASS = 78.0                  # kg, 50th percentile male
SHOULDER_WIDTH_PER_HEIGHT = 0.222         # biacromial breadth / stature (Drillis & Contini range 0.22-0.26)
GRIP_FRACTION_OF_HAND = 0.37              # grip centre at the hand's CoM (0.07 / 0.191, 004 Table V)


@dataclass(frozen=True)
class Subject:
    height: float = field(metadata=bounds(1.2, 2.2))
    weight: float = field(metadata=bounds(30.0, 200.0))
    arm_length: float = field(metadata=bounds(0.5, 1.1))
    segment_masses: tuple[float, float, float] | None = field(default=None, metadata=bounds(0.05, 10.0))


@dataclass(frozen=True)
class SubjectSplit:
    """The benchmark's split of the subjects: learned schedulers and searched references are fitted on
    ``training``; every evaluation (compare, benchmark, the probe's test) runs ``held_out``."""

    training: tuple[str, ...]
    held_out: tuple[str, ...]


@dataclass(frozen=True)
class SubjectsConfig:
    subjects: dict[str, Subject]
    split: SubjectSplit
    stages: tuple[int, ...]          # the Brunnstrom stages of the affected arm (000 Table 2)

    def __post_init__(self) -> None:
        for name in ("training", "held_out"):
            unknown = [s for s in getattr(self.split, name) if s not in self.subjects]
            if unknown or not getattr(self.split, name):
                raise ConfigError(f"subjects.yaml split.{name}: {list(getattr(self.split, name))} must be "
                                  f"subjects of the config, unknown: {unknown}")
        shared = sorted(set(self.split.training) & set(self.split.held_out))
        if shared:
            raise ConfigError(f"subjects.yaml split: {shared} are both training and held out")
        if not self.stages or len(set(self.stages)) != len(self.stages):
            raise ConfigError(f"subjects.yaml stages: expected distinct Brunnstrom stages, got {list(self.stages)}")

    @classmethod
    def load(cls, path: str | Path | None = None) -> SubjectsConfig:
        return from_mapping(cls, load_yaml(path or config_path("subjects.yaml")), "subjects.yaml")

    def get(self, subject_id: str) -> Subject:
        if subject_id not in self.subjects:
            raise ConfigError(f"unknown subject {subject_id!r}; subjects in the config are "
                              f"{sorted(self.subjects)}")
        return self.subjects[subject_id]


@dataclass(frozen=True)
class Segment:
    length: float
    com: float       # from the proximal joint, m
    mass: float


@dataclass(frozen=True)
class ArmGeometry:
    upper: Segment
    lower: Segment
    hand: Segment
    shoulder_half_width: float

    @property
    def grip_distance(self) -> float:
        """Wrist to grip centre, m."""
        return GRIP_FRACTION_OF_HAND * self.hand.length

    @property
    def total_mass(self) -> float:
        return self.upper.mass + self.lower.mass + self.hand.mass


def arm_geometry(subject: Subject) -> ArmGeometry:
    scale = subject.arm_length / sum(TABLE_V_LENGTHS)
    masses = subject.segment_masses or tuple(m * subject.weight / TABLE_V_BODY_MASS for m in TABLE_V_MASSES)
    upper, lower, hand = (Segment(length * scale, com * scale, mass)
                          for length, com, mass in zip(TABLE_V_LENGTHS, TABLE_V_COM, masses))
    return ArmGeometry(upper, lower, hand, SHOULDER_WIDTH_PER_HEIGHT * subject.height / 2)


def cylinder_inertia(segment: Segment) -> tuple[float, float, float]:
    """Principal inertia (transverse, transverse, axial) about the segment's CoM, kg m^2."""
    r = segment.length / 6
    transverse = segment.mass * (3 * r**2 + segment.length**2) / 12
    return transverse, transverse, segment.mass * r**2 / 2


def subject_rng(subject_id: str) -> np.random.Generator:
    """A generator fixed by the subject id alone: subject-specific traits that no episode seed changes."""
    digest = hashlib.sha256(subject_id.encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))
