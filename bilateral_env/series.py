"""Conventions of the metric modules (score, metrics, movement): checked series, sampling, units.

- Inputs are SI (m, s, N, rad); position series are arrays (T, 3), per-arm series (T, 2, 3) with the
  arms ordered (master, slave) as in :mod:`bilateral_env.layout`.
- An error between two position series is the Euclidean norm of the 3-D difference per sample; its
  RMS and maximum absolute value are taken over the episode and reported in mm. Paper 000 (III.C)
  names "RMS and maximum absolute value" but does not say how the three axes combine; the Euclidean
  norm is this project's choice (docs/design.md, Conventions).
- Reported units are in the metric names: ``_mm``, ``_n``, ``_j``, ``_m_s``, ``_m_s3``, ``_deg_s``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

MM_PER_M = 1000.0
DEG_PER_RAD = 180.0 / math.pi
MASTER, SLAVE = 0, 1  # arm index in (T, 2, 3) series, as bilateral_env.layout.ROLES


def checked_series(name: str, x: Any, tail: tuple[int, ...] | None = None, ndim: int | None = None) -> np.ndarray:
    """``x`` as a finite float64 array with trailing shape ``tail`` (or ``ndim`` dims); ValueError if not."""
    arr = np.asarray(x, dtype=np.float64)
    if tail is not None and (arr.ndim != len(tail) + 1 or arr.shape[1:] != tail):
        raise ValueError(f"{name}: expected shape (T, {', '.join(map(str, tail))}), got {arr.shape}")
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name}: expected {ndim} dimensions, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: empty series")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = int(np.argwhere(bad)[0][0])
        raise ValueError(f"{name}: contains NaN or inf (first at sample {first})")
    return arr


def same_length(**series: np.ndarray) -> int:
    lengths = {name: len(a) for name, a in series.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"series have different numbers of samples: {lengths}")
    return next(iter(lengths.values()))


def sample_period(t: Any) -> float:
    """Sample period of a uniformly spaced time series, s; ValueError if not uniform and increasing.

    A single sample has no period; 1.0 is returned then, and every finite difference of a one-sample
    series is zero whatever the period (the series is padded at rest, see :func:`backward_jerk`).
    """
    t = checked_series("t", t, ndim=1)
    if len(t) < 2:
        return 1.0
    steps = np.diff(t)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    if dt <= 0 or not np.allclose(steps, dt, rtol=1e-6, atol=0.0):
        raise ValueError(f"t: samples must be uniformly spaced and increasing, got steps from "
                         f"{steps.min()!r} to {steps.max()!r} s")
    return float(dt)


def vector_norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (np.linalg.norm's checks cost more than the sum on a step)."""
    return np.sqrt(np.einsum("...i,...i->...", x, x))
