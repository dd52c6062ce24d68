"""Reference trajectories of the exercises (paper 000 III.B, Fig. 6) and minimum-jerk segments.

All paths are for the master's hand, relative to the master's shoulder, in the patient frame; all
functions are vectorised over time. Sweeps use a cruise speed with raised-cosine velocity blends at
the turnarounds, so velocity and acceleration are continuous and jerk is bounded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from .config import ConfigError, bounds, config_path, from_mapping, load_yaml


@dataclass(frozen=True)
class ArcExercise:
    plane: Literal["sagittal", "horizontal"]
    angle_min_deg: float = field(metadata=bounds(-90.0, 90.0))
    angle_max_deg: float = field(metadata=bounds(-90.0, 90.0))
    speed_deg_s: float = field(metadata=bounds(0.0, 90.0, open_lo=True))
    repetitions: int = field(metadata=bounds(1, 50))


@dataclass(frozen=True)
class SquareExercise:
    side_length: float = field(metadata=bounds(0.02, 0.4))
    side_time: float = field(metadata=bounds(0.5, 30.0))
    corner_pause: float = field(metadata=bounds(0.0, 10.0))
    repetitions: int = field(metadata=bounds(1, 50))


@dataclass(frozen=True)
class ExercisesConfig:
    arc_radius: float = field(metadata=bounds(0.1, 0.7))
    turnaround_time: float = field(metadata=bounds(0.0, 10.0))
    exercises: dict[str, ArcExercise]
    square: SquareExercise

    @classmethod
    def load(cls, path: str | Path | None = None) -> ExercisesConfig:
        cfg = from_mapping(cls, load_yaml(path or config_path("exercises.yaml")), "exercises.yaml")
        for name, ex in cfg.exercises.items():
            if ex.angle_max_deg <= ex.angle_min_deg:
                raise ConfigError(f"exercises.yaml.exercises.{name}: angle_max_deg must exceed angle_min_deg")
        return cfg

    def arc(self, name: str) -> ArcExercise:
        if name not in self.exercises:
            raise ConfigError(f"unknown exercise {name!r}; valid exercises are {sorted(self.exercises)}")
        return self.exercises[name]


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Flash & Hogan (1985) position profile 10 s^3 - 15 s^4 + 6 s^5 for s in [0, 1] (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _ramp_distance(t: np.ndarray, speed: float, blend: float) -> np.ndarray:
    """Distance covered from rest with a raised-cosine velocity ramp of length ``blend`` to ``speed``."""
    if blend == 0.0:
        return speed * t
    tb = np.minimum(t, blend)
    ramp = speed / 2 * (tb - blend / np.pi * np.sin(np.pi * tb / blend))
    return ramp + speed * np.maximum(t - blend, 0.0)


def sweep_duration(distance: float, speed: float, blend: float) -> float:
    """A sweep of ``distance`` at cruise ``speed``, starting and ending at rest: distance / speed + blend."""
    if distance / speed < blend:
        raise ConfigError(f"a sweep of {distance} at {speed}/s is shorter than the turnaround blend {blend} s")
    return distance / speed + blend


def sweep_position(t: np.ndarray, distance: float, speed: float, blend: float) -> np.ndarray:
    """Rest-to-rest sweep: accelerate, cruise, decelerate (symmetric), as a function of time."""
    duration = sweep_duration(distance, speed, blend)
    t = np.clip(t, 0.0, duration)
    first_half = _ramp_distance(np.minimum(t, duration / 2), speed, blend)
    second_half = distance - _ramp_distance(np.maximum(duration - t, 0.0), speed, blend)
    return np.where(t <= duration / 2, first_half, second_half)


def arc_angle(t: np.ndarray, ex: ArcExercise, blend: float) -> np.ndarray:
    """Joint angle (rad) of an arc exercise: min -> max -> min, ``repetitions`` times, then hold."""
    span = np.deg2rad(ex.angle_max_deg - ex.angle_min_deg)
    speed = np.deg2rad(ex.speed_deg_s)
    t_sweep = sweep_duration(span, speed, blend)
    t = np.asarray(t, dtype=float)
    t_total = 2 * t_sweep * ex.repetitions
    tc = np.clip(t, 0.0, t_total)
    in_rep = np.mod(tc, 2 * t_sweep)
    going_out = in_rep <= t_sweep
    travelled = np.where(going_out, sweep_position(in_rep, span, speed, blend),
                         span - sweep_position(in_rep - t_sweep, span, speed, blend))
    travelled = np.where(t >= t_total, 0.0, travelled)
    return np.deg2rad(ex.angle_min_deg) + travelled


def arc_duration(ex: ArcExercise, blend: float) -> float:
    span = np.deg2rad(ex.angle_max_deg - ex.angle_min_deg)
    return 2 * sweep_duration(span, np.deg2rad(ex.speed_deg_s), blend) * ex.repetitions


def arc_point(angle: np.ndarray, plane: str, radius: float, side: float) -> np.ndarray:
    """Hand position relative to the shoulder for the arc angle; ``side`` -1 right arm, +1 left arm.

    Sagittal (flexion/extension): angle from the horizontal forward direction, positive up.
    Horizontal (abduction/adduction): angle from straight ahead, positive outward.
    """
    angle = np.asarray(angle, dtype=float)
    c, s = radius * np.cos(angle), radius * np.sin(angle)
    zero = np.zeros_like(angle)
    if plane == "sagittal":
        return np.stack([c, zero, s], axis=-1)
    if plane == "horizontal":
        return np.stack([c, side * s, zero], axis=-1)
    raise ConfigError(f"unknown exercise plane {plane!r}")


def square_corners(sq: SquareExercise, side: float) -> np.ndarray:
    """Corners (5, 3) relative to the start point: inward (toward the midline) along y, up, back, down."""
    a = sq.side_length
    return np.array([[0, 0, 0], [0, -side * a, 0], [0, -side * a, a], [0, 0, a], [0, 0, 0]], dtype=float)


def square_duration(sq: SquareExercise) -> float:
    return 4 * (sq.side_time + sq.corner_pause) * sq.repetitions


def square_path(t: np.ndarray, sq: SquareExercise, side: float) -> np.ndarray:
    """The intended hand path of the self protocol: minimum-jerk sides with corner pauses."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, square_duration(sq))
    corners = square_corners(sq, side)
    seg_time = sq.side_time + sq.corner_pause
    seg = np.minimum((t // seg_time).astype(int), 4 * sq.repetitions - 1)
    local = t - seg * seg_time
    k = seg % 4
    frac = minimum_jerk(local / sq.side_time)[..., None]
    return corners[k] + (corners[k + 1] - corners[k]) * frac


def path_length(points: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=-1)))


def exercise_duration(cfg: ExercisesConfig, exercise: str) -> float:
    """Nominal length of an exercise, s: the square's (self protocols) or an arc's."""
    return square_duration(cfg.square) if exercise == "square" else arc_duration(cfg.arc(exercise), cfg.turnaround_time)


def episode_steps(cfg: ExercisesConfig, exercise: str, control_rate: float) -> int:
    """Control steps of an exercise: the registered ``max_episode_steps`` and the score's n_nominal."""
    return int(math.ceil(exercise_duration(cfg, exercise) * control_rate - 1e-9))
