"""The arm's swivel angle (002 eqs. 1-2), its inverse, and its transmission to the affected arm (002 2.3).

A 7-DoF arm holding its wrist at P_w can still swing its elbow about the shoulder-wrist axis; the swivel
angle phi says where the elbow is on that circle. 002 predicts it for the unilateral mode (2.4: the
predictors beside their report, benchmarks/reports/swivel_predictors.py) and, in the bilateral mode,
transmits the unaffected arm's swivel to the affected arm (2.3):

- (T)   :func:`transmitted_swivel`: the swivel of the unaffected arm mirrored across the mid-sagittal
        plane, the affected arm's target where the exercise mirrors the arms (002 2.3).

Conventions. Points are (..., 3) arrays in the patient (world) frame; angles are radians. 002 eq. 1's
axis runs from the shoulder to the WRIST, and its angle is the unsigned angle between P_e - P_c and u
(eq. 2). Here the angle is signed, right-handed about n: phi = atan2(n . (u x (P_e - P_c)), u . (P_e -
P_c)), so that it is a coordinate on the whole circle; |phi| is 002's angle. With a = [0, 0, -1] the
elbow at its lowest point is 0; a left (affected) elbow swung outward is positive, a right one negative.
The patient model's tone (patient.shoulder_hand_swivel) uses the same formula about the shoulder-HAND axis (the
grip site, beyond the wrist): :func:`shoulder_wrist_swivel` with ``wrist`` = the hand gives that angle;
the two axes differ whenever the elbow is bent, so the evaluation measures 002's (shoulder-wrist) angle.
"""

from __future__ import annotations

import numpy as np

from .protocols import SAGITTAL_REFLECTION

DOWN = np.array([0.0, 0.0, -1.0])   # 002's reference vector a: phi = 0 with the elbow at its lowest


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


# ----------------------------------------------------------------------------- 002 eqs. 1-2 and back
def swivel_frame(shoulder: np.ndarray, wrist: np.ndarray,
                 reference: np.ndarray = DOWN) -> tuple[np.ndarray, np.ndarray]:
    """n, the unit shoulder-wrist axis (eq. 1), and u, the reference vector a projected on the plane
    normal to n and normalised (eq. 2); (..., 3) each. u is undefined when a is parallel to n."""
    n = _unit(np.asarray(wrist, float) - np.asarray(shoulder, float))
    a = _unit(np.asarray(reference, float))
    return n, _unit(a - _dot(a, n)[..., None] * n)


def shoulder_wrist_swivel(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
                 reference: np.ndarray = DOWN) -> np.ndarray:
    """The swivel angle (...,) of the elbow about the shoulder-wrist axis from u (002 eqs. 1-2), signed
    right-handed about n (module docstring)."""
    n, u = swivel_frame(shoulder, wrist, reference)
    e = np.asarray(elbow, float) - np.asarray(shoulder, float)
    elbow_from_centre = e - _dot(e, n)[..., None] * n      # P_e - P_c
    return np.arctan2(_dot(n, np.cross(u, elbow_from_centre)), _dot(u, elbow_from_centre))


def elbow_from_swivel(shoulder: np.ndarray, wrist: np.ndarray, phi: np.ndarray, upper_length: float,
                      lower_length: float, reference: np.ndarray = DOWN) -> np.ndarray:
    """The elbow centre (..., 3) of an arm with the given segment lengths, its wrist at ``wrist`` and
    swivel ``phi`` (the inverse of :func:`shoulder_wrist_swivel`; shapes broadcast). The circle the elbow lies on
    has its centre P_c on the axis at the law-of-cosines distance from the shoulder (002 eqs. 5-6); a
    wrist out of reach is put on the edge of the reachable shell."""
    shoulder = np.asarray(shoulder, float)
    reach = np.linalg.norm(np.asarray(wrist, float) - shoulder, axis=-1)
    reach = np.clip(reach, abs(upper_length - lower_length) + 1e-9, upper_length + lower_length - 1e-9)
    n, u = swivel_frame(shoulder, wrist, reference)
    along = (upper_length**2 - lower_length**2 + reach**2) / (2 * reach)
    radius = np.sqrt(np.maximum(upper_length**2 - along**2, 0.0))
    phi = np.asarray(phi, float)[..., None]
    return shoulder + along[..., None] * n + radius[..., None] * (np.cos(phi) * u + np.sin(phi) * np.cross(n, u))


def sagittal_mirror(points: np.ndarray) -> np.ndarray:
    """Points reflected across the patient's mid-sagittal plane y = 0 (protocols.SAGITTAL_REFLECTION)."""
    return np.asarray(points, float) @ SAGITTAL_REFLECTION


def transmitted_swivel(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
                       reference: np.ndarray = DOWN) -> np.ndarray:
    """(T) The swivel 002's bilateral mode gives the affected arm: that of the unaffected arm (the points
    given) mirrored across the mid-sagittal plane. a lies in that plane, so it is minus the unaffected
    arm's signed angle: the same elbow height, on the mirrored side."""
    return shoulder_wrist_swivel(sagittal_mirror(shoulder), sagittal_mirror(elbow), sagittal_mirror(wrist),
                        sagittal_mirror(reference))


def transmission_sign(mirror_R: np.ndarray) -> float | None:
    """The factor that carries the unaffected arm's signed swivel to the affected arm's under an
    exercise's mirror map p_slave = R p_master + t (protocols.MirrorMap): -1 for the reflection across the
    mid-sagittal plane (the arms mirror each other, 002's bilateral mode), None for any other map (the
    self-mimic translation moves both hands the same way: the arms do not mirror each other)."""
    return -1.0 if np.array_equal(mirror_R, SAGITTAL_REFLECTION) else None
