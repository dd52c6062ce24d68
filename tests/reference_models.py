"""Readable NumPy references of the compiled models, for the tests to hold them to (vectorised, plain)."""

from __future__ import annotations

import numpy as np

from bilateral_env.arm import quat_mul


def quat_conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, angle in [0, pi]) of unit quaternions (..., 4)."""
    q = np.where(q[..., :1] < 0, -q, q)           # the short way round
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(s, q[..., :1])
    return np.where(s > 1e-12, v / np.maximum(s, 1e-300) * angle, 2 * v)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def shoulder_angles(q: np.ndarray, side: float) -> np.ndarray:
    """(flex, abd, rot) of shoulder quaternions (..., 4): R = Ry(-flex) Rx(s abd) Rz(s rot), from the
    full rotation matrix."""
    R = quat_to_matrix(q)
    flex = -np.arctan2(R[..., 0, 2], R[..., 2, 2])
    abd = side * np.arcsin(np.clip(-R[..., 1, 2], -1.0, 1.0))
    rot = side * np.arctan2(R[..., 1, 0], R[..., 1, 1])
    return np.stack([flex, abd, rot], axis=-1)


def posture_difference(posture: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Generalised displacement (..., 7) of ``posture`` from ``reference`` in dof coordinates."""
    rel = quat_mul(quat_conj(reference[..., :4]), posture[..., :4])
    return np.concatenate([quat_log(rel), posture[..., 4:] - reference[..., 4:]], axis=-1)


def relax_posture(reference: np.ndarray, posture: np.ndarray, fraction: float,
                  difference: np.ndarray | None = None) -> np.ndarray:
    """Move ``reference`` a ``fraction`` of the way toward ``posture`` (slerp for the shoulder)."""
    if difference is None:
        difference = posture_difference(posture, reference)
    step = difference * fraction
    rv = step[..., :3]
    angle = np.linalg.norm(rv, axis=-1, keepdims=True)
    axis = np.where(angle > 1e-12, rv / np.maximum(angle, 1e-300), 0.0)
    dq = np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * axis], axis=-1)
    quat = quat_mul(reference[..., :4], dq)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    return np.concatenate([quat, reference[..., 4:] + step[..., 3:]], axis=-1)
