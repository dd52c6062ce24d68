"""The patient's arm coordinates: a ball-joint shoulder reported in 002 Table 1's angles.

The shoulder is a MuJoCo ball joint (a quaternion; no gimbal lock anywhere in the workspace), the
elbow, pronation and wrist are hinges. For reports, metrics (002 eqs. 56-63) and the watchdog the
shoulder orientation is expressed as the three angles of 002 Table 1's serial chain, flexion (about
-y), abduction (about the side's outward x) and humeral rotation (about the arm's axis):
R = Ry(-flex) Rx(s abd) Rz(s rot), s = -1 on the right (master) side, +1 on the left. Those angles are
singular only at 90 deg of abduction, and only as a *report*; the dynamics never use them.

An arm "posture" is the arm's 8 qpos values: shoulder quaternion (w, x, y, z), then the 4 hinges.
The per-tick functions are compiled (numba) for one arm; their NumPy references are in
tests/crosscheck_models.py.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .algebra import quat_conj_mul, quat_log, quat_mul

# Angles: sh_flex, sh_abd, sh_rot, elbow, pronation, wrist_flex, wrist_dev (7); qpos: quaternion +
# 4 hinges (8); dofs: the ball's angular velocity (local x, y, z) + 4 hinges (7).
# The ball's local axes in the zero posture (arm hanging): x = abduction (times s), y = -flexion,
# z = humeral rotation (times s). Passive parameters given per 002 angle map onto them like this.
LOCAL_AXIS_OF_ANGLE = (1, 0, 2)   # flex -> local y, abd -> local x, rot -> local z


def axis_quat(axis: int, angle: float) -> np.ndarray:
    """Quaternion of a rotation by ``angle`` about the coordinate axis ``axis`` (0, 1, 2 = x, y, z)."""
    q = np.zeros(4)
    q[0], q[1 + axis] = np.cos(angle / 2), np.sin(angle / 2)
    return q


def shoulder_quat(flex: float, abd: float, rot: float, side: float) -> np.ndarray:
    """Quaternion of R = Ry(-flex) Rx(s abd) Rz(s rot)."""
    qyx, q = np.empty(4), np.empty(4)
    quat_mul(axis_quat(1, -flex), axis_quat(0, side * abd), qyx)
    quat_mul(qyx, axis_quat(2, side * rot), q)
    return q


def angles_to_posture(angles: np.ndarray, side: float) -> np.ndarray:
    """7 angles (002 Table 1 order) -> 8 qpos values for one arm (arm_angles goes back)."""
    return np.concatenate([shoulder_quat(angles[0], angles[1], angles[2], side), angles[3:]])


def dof_parameters(per_angle: np.ndarray) -> np.ndarray:
    """Per-angle parameters (7, 002 order) rearranged to the dof order (ball local x, y, z, hinges)."""
    per_angle = np.asarray(per_angle, float)
    shoulder = np.empty(3)
    for angle_index, local in enumerate(LOCAL_AXIS_OF_ANGLE):
        shoulder[local] = per_angle[angle_index]
    return np.concatenate([shoulder, per_angle[3:]])


@njit(cache=True)
def shoulder_angles(q, side, out):
    """(flex, abd, rot) of one shoulder quaternion: the YXZ decomposition of R = Ry(-flex) Rx(s abd)
    Rz(s rot), from the five matrix entries it needs."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r12 = 2 * (y * z - w * x)
    r10 = 2 * (x * y + w * z)
    r11 = 1 - 2 * (x * x + z * z)
    r02 = 2 * (x * z + w * y)
    r22 = 1 - 2 * (x * x + y * y)
    out[0] = -math.atan2(r02, r22)
    out[1] = side * math.asin(min(max(-r12, -1.0), 1.0))
    out[2] = side * math.atan2(r10, r11)


@njit(cache=True)
def arm_angles(postures, sides, out):
    """002 Table 1 angles (n, 7) of postures (n, 8), one side sign per row."""
    for r in range(postures.shape[0]):
        shoulder_angles(postures[r, :4], sides[r], out[r, :3])
        for i in range(4):
            out[r, 3 + i] = postures[r, 4 + i]


@njit(cache=True)
def posture_difference(posture, reference, out):
    """Generalised displacement (7,) of one arm's ``posture`` from ``reference`` in dof coordinates:
    the shoulder's rotation vector in its local frame, then the hinge angle differences."""
    rel = np.empty(4)
    quat_conj_mul(reference, posture, rel)
    quat_log(rel, out)
    for i in range(4):
        out[3 + i] = posture[4 + i] - reference[4 + i]


@njit(cache=True)
def relax_posture(reference, difference, fraction):
    """Move one arm's ``reference`` posture, in place, a ``fraction`` of the way along ``difference``
    (posture_difference of the target from it; slerp for the shoulder quaternion)."""
    rx, ry, rz = difference[0] * fraction, difference[1] * fraction, difference[2] * fraction
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    c = math.cos(angle / 2)
    s = math.sin(angle / 2) / angle if angle > 1e-12 else 0.0
    w2, x2, y2, z2 = c, s * rx, s * ry, s * rz
    w1, x1, y1, z1 = reference[0], reference[1], reference[2], reference[3]
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    reference[0], reference[1], reference[2], reference[3] = w / norm, x / norm, y / norm, z / norm
    for i in range(4):
        reference[4 + i] += difference[3 + i] * fraction
