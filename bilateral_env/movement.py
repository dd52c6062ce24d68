"""Paper 002's movement-training measures (eqs. 56-63) of a patient arm's joint angles, and its range of motion."""

from __future__ import annotations

from typing import Any

import numpy as np

from bilateral_env.series import DEG_PER_RAD, checked_series


def five_point_velocity(q: Any, dt: float) -> np.ndarray:
    """Joint velocity by the 5-point stencil of 002 eq. (60), (T - 4, n), at samples 2..T-3.

    (-q_{i+2} + 8 q_{i+1} - 8 q_{i-1} + q_{i-2}) / (12 T_s); exact for polynomials of degree <= 4.
    """
    q = checked_series("q", q, ndim=2)
    return (-q[4:] + 8 * q[3:-1] - 8 * q[1:-3] + q[:-4]) / (12 * dt)


def five_point_acceleration(q: Any, dt: float) -> np.ndarray:
    """Joint acceleration by the 5-point stencil of 002 eq. (61), (T - 4, n), at samples 2..T-3.

    (-q_{i+2} + 16 q_{i+1} - 30 q_i + 16 q_{i-1} - q_{i-2}) / (12 T_s^2); exact for degree <= 5.
    Eq. (61) is printed with 12 T_s in the denominator; the stencil's second derivative needs T_s^2
    (the printed form is not an acceleration dimensionally), so T_s^2 is used.
    """
    q = checked_series("q", q, ndim=2)
    return (-q[4:] + 16 * q[3:-1] - 30 * q[2:-2] + 16 * q[1:-3] - q[:-4]) / (12 * dt ** 2)


def rms_per_joint(rates: np.ndarray) -> np.ndarray:
    """RMS over samples of each joint's rate, (n,): the square root in 002 eqs. (59)-(61).

    The sum runs over the samples where the 5-point stencil fits (the paper does not say how its
    ends are handled), and 1/n counts those samples.
    """
    return np.sqrt(np.mean(rates ** 2, axis=0))


def joint_proportions(rms: np.ndarray) -> np.ndarray:
    """002 eq. (62): each joint's RMS over the sum over joints, so the proportions sum to 1 (eq. 57).

    NaN when no joint moves (0/0).
    """
    total = rms.sum()
    return rms / total if total > 0 else np.full_like(rms, np.nan)


def intensity(rms: np.ndarray) -> float:
    """002 eq. (63): I = (1/n_joints) sum_j RMS_j (the paper's arm has 7 joints)."""
    return float(np.mean(rms))


def movement_training_measures(q: Any, dt: float) -> dict[str, np.ndarray | float]:
    """Paper 002's measures (eqs. 60-63) of one arm's joint angles q (T, n), rad.

    Returns per-joint RMS velocity (rad/s) and acceleration (rad/s^2), their joint proportions and
    intensities. Needs T >= 5 samples for the 5-point stencils; ValueError otherwise.
    """
    q = checked_series("q", q, ndim=2)
    if len(q) < 5:
        raise ValueError(f"q: the 5-point stencils need at least 5 samples, got {len(q)}")
    out: dict[str, np.ndarray | float] = {}
    for kind, rates in (("vel", five_point_velocity(q, dt)), ("acc", five_point_acceleration(q, dt))):
        rms = rms_per_joint(rates)
        out[f"{kind}_rms"] = rms
        out[f"{kind}_proportions"] = joint_proportions(rms)
        out[f"{kind}_intensity"] = intensity(rms)
    return out


def range_of_motion_deg(q: Any) -> np.ndarray:
    """Each joint's range of motion over an episode, deg (n,): max - min of its angle (002 section 3's
    "range of motion", the measure in which bilateral training outdid unilateral)."""
    q = checked_series("q", q, ndim=2)
    return np.ptp(q, axis=0) * DEG_PER_RAD


def movement_training_flat(prefix: str, q: np.ndarray, dt: float) -> dict[str, float]:
    """Flat, degree-unit form of :func:`movement_training_measures`; NaN when T < 5."""
    n_joints = q.shape[1]
    if len(q) < 5:
        measures = {f"{k}_rms": np.full(n_joints, np.nan) for k in ("vel", "acc")}
        measures |= {f"{k}_proportions": np.full(n_joints, np.nan) for k in ("vel", "acc")}
        measures |= {f"{k}_intensity": np.nan for k in ("vel", "acc")}
    else:
        measures = movement_training_measures(q, dt)
    out = {}
    for kind, unit in (("vel", "deg_s"), ("acc", "deg_s2")):
        for j in range(n_joints):
            out[f"{prefix}_{kind}_rms_{unit}_q{j}"] = float(measures[f"{kind}_rms"][j] * DEG_PER_RAD)
            out[f"{prefix}_{kind}_proportion_q{j}"] = float(measures[f"{kind}_proportions"][j])
        out[f"{prefix}_{kind}_intensity_{unit}"] = float(measures[f"{kind}_intensity"] * DEG_PER_RAD)
    return out
