"""The patient's arm coordinates: a ball-joint shoulder reported in 002 Table 1's angles.

The shoulder is a MuJoCo ball joint (a quaternion; no gimbal lock anywhere in the workspace), the
elbow, pronation and wrist are hinges. For reports, metrics (002 eqs. 56-63) and the watchdog the
shoulder orientation is expressed as the three angles of 002 Table 1's serial chain, flexion (about
-y), abduction (about the side's outward x) and humeral rotation (about the arm's axis):
R = Ry(-flex) Rx(s abd) Rz(s rot), s = -1 on the right (master) side, +1 on the left. Those angles are
singular only at 90 deg of abduction, and only as a *report*; the dynamics never use them.

An arm "posture" is the arm's 8 qpos values: shoulder quaternion (w, x, y, z), then the 4 hinges.
"""

from __future__ import annotations

import numpy as np

# Angles: sh_flex, sh_abd, sh_rot, elbow, pronation, wrist_flex, wrist_dev (7); qpos: quaternion +
# 4 hinges (8); dofs: the ball's angular velocity (local x, y, z) + 4 hinges (7).
# The ball's local axes in the zero posture (arm hanging): x = abduction (times s), y = -flexion,
# z = humeral rotation (times s). Passive parameters given per 002 angle map onto them like this.
LOCAL_AXIS_OF_ANGLE = (1, 0, 2)   # flex -> local y, abd -> local x, rot -> local z


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (..., 4), w first (MuJoCo's order)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    out = np.empty(a.shape)
    w1, x1, y1, z1 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    w2, x2, y2, z2 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out[..., 0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    out[..., 1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    out[..., 2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    out[..., 3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    return out


def quat_conj(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    angle = np.asarray(angle, float)[..., None]
    return np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * np.asarray(axis, float)], axis=-1)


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


def shoulder_quat(flex: np.ndarray, abd: np.ndarray, rot: np.ndarray, side: float) -> np.ndarray:
    """Quaternion of R = Ry(-flex) Rx(s abd) Rz(s rot)."""
    qy = quat_axis_angle(np.array([0.0, 1.0, 0.0]), -np.asarray(flex))
    qx = quat_axis_angle(np.array([1.0, 0.0, 0.0]), side * np.asarray(abd))
    qz = quat_axis_angle(np.array([0.0, 0.0, 1.0]), side * np.asarray(rot))
    return quat_mul(quat_mul(qy, qx), qz)


def shoulder_angles(q: np.ndarray, side: float) -> np.ndarray:
    """(flex, abd, rot) of shoulder quaternions (..., 4): the YXZ decomposition of R (quat_to_matrix),
    from the five matrix entries it needs."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r12 = 2 * (y * z - w * x)
    r10 = 2 * (x * y + w * z)
    r11 = 1 - 2 * (x * x + z * z)
    r02 = 2 * (x * z + w * y)
    r22 = 1 - 2 * (x * x + y * y)
    theta = np.arcsin(np.clip(-r12, -1.0, 1.0))
    return np.stack([-np.arctan2(r02, r22), side * theta, side * np.arctan2(r10, r11)], axis=-1)


def angles_to_posture(angles: np.ndarray, side: float) -> np.ndarray:
    """7 angles (002 Table 1 order) -> 8 qpos values for one arm (kernels.arm_angles goes back)."""
    return np.concatenate([shoulder_quat(angles[0], angles[1], angles[2], side), angles[3:]])


def posture_difference(posture: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Generalised displacement (..., 7) of ``posture`` from ``reference`` in dof coordinates: the
    shoulder's rotation vector in its local frame, then the hinge angle differences."""
    rel = quat_mul(quat_conj(reference[..., :4]), posture[..., :4])
    return np.concatenate([quat_log(rel), posture[..., 4:] - reference[..., 4:]], axis=-1)


def dof_parameters(per_angle: np.ndarray) -> np.ndarray:
    """Per-angle parameters (7, 002 order) rearranged to the dof order (ball local x, y, z, hinges)."""
    per_angle = np.asarray(per_angle, float)
    shoulder = np.empty(3)
    for angle_index, local in enumerate(LOCAL_AXIS_OF_ANGLE):
        shoulder[local] = per_angle[angle_index]
    return np.concatenate([shoulder, per_angle[3:]])
