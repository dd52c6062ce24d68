"""Small dense algebra for the compiled models: 3-D rotations, quaternions, tiny matrix products.

Plain loops compiled with numba: NumPy on 3 x 3 arrays spends microseconds per call on dispatch, and
numba's ``@`` would load scipy's BLAS (memory). MuJoCo's conventions: quaternions (w, x, y, z),
Hamilton product. Arrays are float64 and written in place where an ``out`` is given.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def quat_mul(a, b, out):
    """out = a * b (Hamilton product, w first); out must not be a or b."""
    w1, x1, y1, z1 = a[0], a[1], a[2], a[3]
    w2, x2, y2, z2 = b[0], b[1], b[2], b[3]
    out[0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    out[1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    out[2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    out[3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2


@njit(cache=True)
def quat_conj_mul(a, b, out):
    """out = conj(a) * b."""
    conj = np.empty(4)
    conj[0], conj[1], conj[2], conj[3] = a[0], -a[1], -a[2], -a[3]
    quat_mul(conj, b, out)


@njit(cache=True)
def quat_log(q, out):
    """Rotation vector (axis x angle, angle in [0, pi]) of a unit quaternion, the short way round."""
    sign = -1.0 if q[0] < 0 else 1.0
    w, x, y, z = sign * q[0], sign * q[1], sign * q[2], sign * q[3]
    s = math.sqrt(x * x + y * y + z * z)
    scale = 2.0 * math.atan2(s, w) / s if s > 1e-12 else 2.0
    out[0], out[1], out[2] = x * scale, y * scale, z * scale


@njit(cache=True)
def quat_rotate(q, v, out):
    """The vector v rotated by the unit quaternion q: v + 2 w (u x v) + 2 u x (u x v)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    out[0] = v[0] + w * tx + (y * tz - z * ty)
    out[1] = v[1] + w * ty + (z * tx - x * tz)
    out[2] = v[2] + w * tz + (x * ty - y * tx)


@njit(cache=True)
def axis_rotation(axis, angle, out):
    """Rotation matrix of ``angle`` about the unit ``axis`` (Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    v = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v


@njit(cache=True)
def matmul(a, b, out):
    """out = a @ b."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            s = 0.0
            for k in range(a.shape[1]):
                s += a[i, k] * b[k, j]
            out[i, j] = s


@njit(cache=True)
def matvec_add(A, x, b, out):
    """out = b + A x for a 3 x 3 A (out may be b)."""
    y0 = b[0] + A[0, 0] * x[0] + A[0, 1] * x[1] + A[0, 2] * x[2]
    y1 = b[1] + A[1, 0] * x[0] + A[1, 1] * x[1] + A[1, 2] * x[2]
    y2 = b[2] + A[2, 0] * x[0] + A[2, 1] * x[1] + A[2, 2] * x[2]
    out[0], out[1], out[2] = y0, y1, y2


@njit(cache=True)
def rotate_into(R, v, out):
    """out = R v for a 3 x 3 R (a free vector into another frame)."""
    matvec_add(R, v, np.zeros(3), out)
