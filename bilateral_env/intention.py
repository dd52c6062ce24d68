"""The patient's intention: the hand paths a patient means to make (the ground truth of the metrics).

Active protocol (000 II.C.2): each hand departs from the reference by smooth bounded pushes and a
continuous wobble. Self protocols: the square itself (trajectories.square_path). Plain NumPy, drawn
once per episode at reset from the env's generator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .patient import ActiveIntention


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
