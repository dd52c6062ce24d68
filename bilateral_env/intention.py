"""The patient's intention: the hand paths a patient means to make (the ground truth of the metrics).

The paper's patient (v0 ids, the reproduction of 000's experiment): in the active protocol each hand
departs from the reference by smooth bounded pushes and a continuous wobble (000 II.C.2); in the self
protocols it draws the square itself (trajectories.square_path).

The adaptive patient (v1 ids, the benchmark; issue 11) does what a fixed gain handles badly: it rests
on the reference and then moves off it in minimum-jerk excursions with holds, sometimes changing its
target part-way (active); it draws the square at its own, varying pace with hesitations (self); its
affected arm has spasms and tires. Plain NumPy, drawn once per episode at reset from the env's
generator; the phase and effort are the ground truth in ``info``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .trajectories import SquareExercise, minimum_jerk, square_corners

if TYPE_CHECKING:
    from .patient import ActiveIntention, ActiveProgram, SelfProgram


def raised_cosine_bumps(t: np.ndarray, onsets: np.ndarray, durations: np.ndarray,
                        directions: np.ndarray) -> np.ndarray:
    """Sum of bumps (1 - cos)/2 over [onset, onset + duration], each along a 3-D direction; (T, 3)."""
    s = (t[:, None] - onsets[None, :]) / durations[None, :]
    inside = (s >= 0) & (s <= 1)
    shape = np.where(inside, 0.5 * (1 - np.cos(2 * np.pi * np.clip(s, 0, 1))), 0.0)
    return shape @ directions


def active_deviation(t: np.ndarray, cfg: ActiveIntention, amplitude: float, plane_axes: tuple[int, int],
                     rng: np.random.Generator) -> np.ndarray:
    """The active protocol's departure from the reference: smooth, bounded by ``amplitude`` (m)."""
    duration = float(t[-1]) if len(t) else 0.0
    n = max(1, int(round(cfg.bumps_per_minute * duration / 60.0)))
    lo, hi = cfg.bump_duration_range
    widths = rng.uniform(lo, hi, n)
    # Bumps are spread over the exercise without overlapping, so the sum stays within the amplitude.
    slots = np.linspace(0.0, max(duration - hi, 0.0), n + 1)
    onsets = slots[:-1] + rng.uniform(0, 1, n) * np.maximum(np.diff(slots) - widths + (hi - lo), 0.0)
    onsets = np.minimum(onsets, np.maximum(duration - widths, 0.0))
    directions = np.zeros((n, 3))
    angle = rng.uniform(0, 2 * np.pi, n)
    directions[:, plane_axes[0]] = np.cos(angle)
    directions[:, plane_axes[1]] = np.sin(angle)
    normal = 3 - plane_axes[0] - plane_axes[1]
    directions[:, normal] = cfg.out_of_plane_fraction * rng.uniform(-1, 1, n)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    bumps = raised_cosine_bumps(t, onsets, widths, directions * amplitude * rng.uniform(0.5, 1.0, n)[:, None])
    return bumps + wobble(t, cfg.wobble_rms, cfg.wobble_frequency, plane_axes, rng)


def wobble(t: np.ndarray, rms: float, frequency: float, plane_axes: tuple[int, int], rng: np.random.Generator,
           n_components: int = 6) -> np.ndarray:
    """A continuous smooth departure in the exercise plane: sums of sinusoids with random phases and
    frequencies in [0.5, 1.5] x ``frequency``, of total RMS ``rms`` per axis (the patient keeps
    pushing, 000 II.C.2, rather than only now and then). Faded in over 2 s so the episode starts at rest."""
    out = np.zeros((len(t), 3))
    for axis in plane_axes:
        f = rng.uniform(0.5, 1.5, n_components) * frequency
        phase = rng.uniform(0, 2 * np.pi, n_components)
        waves = np.sin(2 * np.pi * f[None] * t[:, None] + phase[None])
        out[:, axis] = rms * np.sqrt(2.0 / n_components) * waves.sum(axis=1)
    ramp = np.clip(t / 2.0, 0.0, 1.0)[:, None]  # fade in over 2 s
    return out * ramp


# ------------------------------------------------------------------ the adaptive patient (issue 11)
REST, MOVE, HOLD = 0, 1, 2
PHASES = ("rest", "move", "hold")   # info["phase"] codes: resting on the reference, moving, holding still
HESITATION_AT = (0.3, 0.7)          # fraction of a side at which a hesitation stops the hand


class Movement(NamedTuple):
    """One hand's intended movement relative to where it starts, sampled at times t (ground truth)."""

    offset: np.ndarray   # (n, 3) m, the intended hand position relative to the exercise's path
    phase: np.ndarray    # (n,) int, PHASES code
    effort: np.ndarray   # (n,) voluntary drive in [0, 1]: 0 while the arm rests


def minimum_jerk_moves(t: np.ndarray, moves: list[tuple[float, float, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Superposed minimum-jerk moves (Flash & Hogan 1985), each (onset, duration, displacement): the
    position (n, 3) and whether any move is under way (n,). A target changed part-way through a move is
    a second move superposed on the first (Flash & Henis 1991's double-step model)."""
    offset = np.zeros((len(t), 3))
    moving = np.zeros(len(t), bool)
    for onset, duration, delta in moves:
        s = (t - onset) / duration
        offset += minimum_jerk(np.clip(s, 0.0, 1.0))[:, None] * delta
        moving |= (s >= 0.0) & (s < 1.0)
    return offset, moving


def _direction(rng: np.random.Generator, plane_axes: tuple[int, int], out_of_plane: float) -> np.ndarray:
    d = np.zeros(3)
    angle = rng.uniform(0, 2 * np.pi)
    d[plane_axes[0]], d[plane_axes[1]] = np.cos(angle), np.sin(angle)
    d[3 - plane_axes[0] - plane_axes[1]] = out_of_plane * rng.uniform(-1, 1)
    return d / np.linalg.norm(d)


def active_program(t: np.ndarray, cfg: ActiveProgram, amplitude: float, out_of_plane: float,
                   rng: np.random.Generator) -> Movement:
    """Rest on the reference, then excursions: a move to a target ``amplitude`` x U(0.5, 1) away
    (sometimes retargeted part-way), a hold, and a return; repeated to the exercise's end.

    The offsets are in the reference's moving frame (protocols.Protocol.path_frame: along the path,
    across it in the exercise plane, out of the plane) and have no component along the path: an
    excursion carries the hand across the arc, toward or away from the shoulder and sideways, never
    along it past the range the exercise already spans to its ends (the arm's range of motion, which
    the watchdog guards)."""
    def target_at(time: float) -> np.ndarray:
        d = _direction(rng, (0, 1), out_of_plane)
        d[0] = 0.0   # nothing along the path
        return amplitude * rng.uniform(0.5, 1.0) * d / np.linalg.norm(d)

    moves, time, end = [], rng.uniform(*cfg.first_move), float(t[-1])
    while time < end:
        target = target_at(time)
        duration = rng.uniform(*cfg.move_duration)
        moves.append((time, duration, target))
        arrival = time + duration
        if rng.random() < cfg.retarget_probability:
            switch = time + rng.uniform(*cfg.retarget_fraction) * duration
            new_target = target_at(switch)
            second = rng.uniform(*cfg.move_duration)
            moves.append((switch, second, new_target - target))
            target, arrival = new_target, max(arrival, switch + second)
        back = arrival + rng.uniform(*cfg.hold_duration)
        duration = rng.uniform(*cfg.move_duration)
        moves.append((back, duration, -target))
        time = back + duration + rng.uniform(*cfg.rest_duration)
    offset, moving = minimum_jerk_moves(t, moves)
    away = np.linalg.norm(offset, axis=1) > 1e-9
    phase = np.where(moving, MOVE, np.where(away, HOLD, REST))
    return Movement(offset, phase, (phase != REST).astype(float))


def self_program(t: np.ndarray, sq: SquareExercise, cfg: SelfProgram, side: float,
                 rng: np.random.Generator) -> Movement:
    """The square (trajectories.square_corners) with each side's pace, each corner's pause and the
    hesitations drawn per episode; the patient drives throughout (effort 1)."""
    corners = square_corners(sq, side)
    moves, time, end, k = [], 0.0, float(t[-1]), 0
    while time < end:
        delta = corners[k % 4 + 1] - corners[k % 4]
        duration = sq.side_time * rng.uniform(*cfg.side_time_factor)
        if rng.random() < cfg.hesitation_probability:
            part = rng.uniform(*HESITATION_AT)
            moves.append((time, part * duration, part * delta))
            time += part * duration + rng.uniform(*cfg.hesitation_duration)
            moves.append((time, (1 - part) * duration, (1 - part) * delta))
            time += (1 - part) * duration
        else:
            moves.append((time, duration, delta))
            time += duration
        time += rng.uniform(*cfg.corner_pause)
        k += 1
    offset, moving = minimum_jerk_moves(t, moves)
    return Movement(offset, np.where(moving, MOVE, HOLD), np.ones(len(t)))


def spasm_levels(t: np.ndarray, rate_per_minute: float, duration: tuple[float, float],
                 rng: np.random.Generator) -> np.ndarray:
    """Spasm level in [0, 1] at times t: Poisson events at ``rate_per_minute``, each a raised-cosine burst
    of a duration drawn from ``duration``; overlapping bursts saturate at 1."""
    span = float(t[-1]) if len(t) else 0.0
    n = rng.poisson(rate_per_minute * span / 60.0)
    onsets = rng.uniform(0.0, span, n)
    widths = rng.uniform(*duration, n)
    return np.minimum(raised_cosine_bumps(t, onsets, widths, np.ones((n, 1)))[:, 0], 1.0)


def fatigue_capacity(t: np.ndarray, fatigue: float, span: float) -> np.ndarray:
    """Fraction of the arm's strength left at times t: a linear loss of ``fatigue`` over ``span`` s."""
    return 1.0 - fatigue * np.clip(t / span, 0.0, 1.0)
