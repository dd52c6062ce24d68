"""The 6-DoF upper-limb model of paper 004 (Table I): FK to both orthoses, Jacobian, J^T IK, J^T force map.

Coordinates q = (d1, d2, theta3, theta4, theta5, theta6) (004 eq. 2): two shoulder translations and four
rotations, in the Denavit-Hartenberg frames of 004 Table I (standard DH: T_i = Rz(theta_i) Tz(D_i)
Tx(A_i) Rx(alpha_i); joint i acts along / about z_(i-1)). Frame F0 is the shoulder origin (004 Fig. 3).

Worked out from Table I as printed (and held by the tests): d1 moves the shoulder along z0, d2 along
x0; theta3 turns about x0, theta4 about y0 (after theta3), theta5 about the upper arm, theta6 is the
elbow. At q = 0 the upper arm hangs along -z0 and the forearm points along +x0, i.e. the elbow is at a
right angle. With F0 = the world's axes (x forward, y left, z up) at the left shoulder this is the
patient's left arm: theta4 > 0 is shoulder flexion, theta3 > 0 abduction, theta5 > 0 external
rotation, and the clinical elbow flexion (0 = straight) is theta6 + 90 deg (``elbow_flexion``).

The upper orthosis is F5b (L_u2 from the shoulder along the upper arm, near the elbow), the lower
orthosis F6 (L_l from the elbow along the forearm, near the wrist); L_u1 is shoulder to elbow
(004 Fig. 3). Only the orthoses' positions enter: their rotations are free (004 II.A.2, Fig. 1).

The kernels are compiled (numba) and take the arm as a named record (ArmParams).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..robots import damped_step

JOINTS = ("d1", "d2", "theta3", "theta4", "theta5", "theta6")
N_JOINTS = len(JOINTS)
PRISMATIC = (True, True, False, False, False, False)
# Clinical descriptors of 004 Fig. 3 (and the signs of this left arm, module docstring).
CLINICAL_NAMES = ("shoulder elevation", "shoulder protraction", "shoulder abduction", "shoulder flexion",
                  "humeral rotation", "elbow flexion")
NEWTON_DAMPING, NEWTON_MAX_STEP = 1e-12, 0.5   # newton_ik: a singular J only; steps (m | rad) capped
ELBOW_OFFSET = math.pi / 2   # clinical elbow flexion = theta6 + pi/2
SHOULDER_FLEXION, ELBOW = 3, 5   # indices of theta4 and theta6 (004 Table IV's main DoFs)

# 004 Table I: (alpha, A, theta offset, D) per link; D of links 1-2 and theta of links 3-6 are the variables.
TABLE_I_ALPHA = (math.pi / 2, 0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0.0)
TABLE_I_THETA_OFFSET = (math.pi / 2, math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0)
# cos and sin of Table I's constant angles (every alpha; theta of the prismatic links 1-2), taken once:
# arm_frames runs three times a tick.
ALPHA_COS_SIN = tuple((math.cos(a), math.sin(a)) for a in TABLE_I_ALPHA)
PRISMATIC_THETA_COS_SIN = tuple((math.cos(t), math.sin(t)) for t in TABLE_I_THETA_OFFSET[:2])


class ArmParams(NamedTuple):
    """One arm as the kernels read it: 004's calibration lengths and F0 in the world."""

    upper_arm: float          # L_u1, shoulder (F2) to elbow (F5a), m
    upper_orthosis: float     # L_u2, shoulder to the upper orthosis centre (F5b), m
    forearm_orthosis: float   # L_l, elbow to the lower orthosis centre (F6), m
    base_R: np.ndarray        # (3, 3) F0's axes in the world
    base_p: np.ndarray        # (3,) F0's origin (the shoulder) in the world


def arm_params(upper_arm: float, upper_orthosis: float, forearm_orthosis: float,
               base_p=(0.0, 0.0, 0.0), base_R=None) -> ArmParams:
    if not 0.0 < upper_orthosis <= upper_arm:
        raise ValueError(f"the upper orthosis ({upper_orthosis} m) must lie on the upper arm (0, {upper_arm}] m")
    if not forearm_orthosis > 0.0:
        raise ValueError(f"forearm_orthosis must be > 0, got {forearm_orthosis}")
    R = np.eye(3) if base_R is None else np.ascontiguousarray(base_R, dtype=float)
    return ArmParams(float(upper_arm), float(upper_orthosis), float(forearm_orthosis), R,
                     np.ascontiguousarray(base_p, dtype=float))


@njit(cache=True)
def dh_transform(theta, d, a, alpha, out):
    """out = Rz(theta) Tz(d) Tx(a) Rx(alpha), the standard DH link transform (4 x 4)."""
    dh_link(math.cos(theta), math.sin(theta), d, a, math.cos(alpha), math.sin(alpha), out)


@njit(cache=True)
def dh_link(ct, st, d, a, ca, sa, out):
    """dh_transform from the cosines and sines of theta (ct, st) and alpha (ca, sa)."""
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = ct, -st * ca, st * sa, a * ct
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = st, ct * ca, -ct * sa, a * st
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = 0.0, sa, ca, d
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def _chain(T, link, out):
    for i in range(4):
        for j in range(4):
            s = 0.0
            for k in range(4):
                s += T[i, k] * link[k, j]
            out[i, j] = s


@njit(cache=True)
def arm_frames(q, arm, axes, origins, p_upper, p_lower):
    """004 eq. 3: the joint axes z_0..z_5 and origins o_0..o_5 (world; joint i + 1 acts along / about
    axes[i] through origins[i]) and the two orthosis centres F5b, F6."""
    T, link, tmp = np.eye(4), np.empty((4, 4)), np.empty((4, 4))
    T[:3, :3] = arm.base_R
    T[:3, 3] = arm.base_p
    for i in range(3):
        axes[0, i], origins[0, i] = T[i, 2], T[i, 3]
    # links 1-4 of Table I: (theta, D) = (pi/2, d1), (pi/2, d2), (theta3, 0), (theta4 - pi/2, 0); A = 0
    for k in range(4):
        if k < 2:
            (ct, st), d = PRISMATIC_THETA_COS_SIN[k], q[k]
        else:
            theta = q[k] + TABLE_I_THETA_OFFSET[k]
            ct, st, d = math.cos(theta), math.sin(theta), 0.0
        ca, sa = ALPHA_COS_SIN[k]
        dh_link(ct, st, d, 0.0, ca, sa, link)
        _chain(T, link, tmp)
        T[:, :] = tmp
        for i in range(3):
            axes[k + 1, i], origins[k + 1, i] = T[i, 2], T[i, 3]
    # link 5b: the upper orthosis (eq. 3, first line)
    c5, s5 = math.cos(q[4]), math.sin(q[4])
    ca, sa = ALPHA_COS_SIN[4]
    dh_link(c5, s5, arm.upper_orthosis, 0.0, ca, sa, link)
    _chain(T, link, tmp)
    for i in range(3):
        p_upper[i] = tmp[i, 3]
    # link 5a, then 6: the elbow, then the lower orthosis (eq. 3, second line)
    dh_link(c5, s5, arm.upper_arm, 0.0, ca, sa, link)
    _chain(T, link, tmp)
    for i in range(3):
        axes[5, i], origins[5, i] = tmp[i, 2], tmp[i, 3]
    ca, sa = ALPHA_COS_SIN[5]
    dh_link(math.cos(q[5]), math.sin(q[5]), 0.0, arm.forearm_orthosis, ca, sa, link)
    _chain(tmp, link, T)
    for i in range(3):
        p_lower[i] = T[i, 3]


@njit(cache=True)
def orthosis_positions(q, arm, out):
    """004 eq. 2: out[:3] = the upper orthosis centre, out[3:] = the lower one (world, m)."""
    axes, origins = np.empty((6, 3)), np.empty((6, 3))
    pu, pl = np.empty(3), np.empty(3)
    arm_frames(q, arm, axes, origins, pu, pl)
    out[:3] = pu
    out[3:] = pl


@njit(cache=True)
def orthosis_jacobian(q, arm, J, p_out):
    """The 6 x 6 Jacobian d[p_upper; p_lower]/dq (world axes) and the positions themselves. Column i:
    axes[i] for the translations, axes[i] x (p - origins[i]) for the rotations; the upper orthosis does
    not move with the elbow (column 6, rows 0-2 = 0)."""
    axes, origins = np.empty((6, 3)), np.empty((6, 3))
    pu, pl = np.empty(3), np.empty(3)
    arm_frames(q, arm, axes, origins, pu, pl)
    p_out[:3] = pu
    p_out[3:] = pl
    for j in range(6):
        a, o = axes[j], origins[j]
        for r in range(2):
            p = pu if r == 0 else pl
            if r == 0 and j == 5:
                J[0, j], J[1, j], J[2, j] = 0.0, 0.0, 0.0
            elif j < 2:
                J[3 * r, j], J[3 * r + 1, j], J[3 * r + 2, j] = a[0], a[1], a[2]
            else:
                J[3 * r, j] = a[1] * (p[2] - o[2]) - a[2] * (p[1] - o[1])
                J[3 * r + 1, j] = a[2] * (p[0] - o[0]) - a[0] * (p[2] - o[2])
                J[3 * r + 2, j] = a[0] * (p[1] - o[1]) - a[1] * (p[0] - o[0])


@njit(cache=True)
def joint_forces(q, arm, force_world):
    """004 eq. 6: qF = J^T(q) 0F, the orthosis forces (f_x1..f_z2, world, N) as the arm's joint forces
    and torques (f_d1, f_d2 in N; tau_3..tau_6 in N m), by virtual work."""
    J, p = np.empty((6, 6)), np.empty(6)
    orthosis_jacobian(q, arm, J, p)
    out = np.zeros(6)
    for j in range(6):
        for i in range(6):
            out[j] += J[i, j] * force_world[i]
    return out


@njit(cache=True)
def _orthosis_error(q, arm, target, J, p, err):
    """J and p = FK(q) at q, err = target - p; returns |err| (m)."""
    orthosis_jacobian(q, arm, J, p)
    s = 0.0
    for i in range(6):
        err[i] = target[i] - p[i]
        s += err[i] * err[i]
    return math.sqrt(s)


@njit(cache=True)
def jt_ik(target, q_seed, arm, gain, tol, max_iter):
    """004 eq. 4: q_t = q_(t-1) + K J^T(q_(t-1)) (P - FK(q_(t-1))), from ``q_seed`` until the orthoses
    are within ``tol`` (m, Euclidean norm of the 6-vector) or ``max_iter`` steps are taken.

    Returns (q, residual, iterations). A residual above ``tol`` means the target was not reached
    (unreachable, or too few iterations): callers report it. K must satisfy K < 2 / lambda_max(J J^T)
    for the iteration not to oscillate (004 IV.B.4); ``stable_gain_bound`` gives that bound."""
    q = q_seed.copy()
    J, p, err = np.empty((6, 6)), np.empty(6), np.empty(6)
    residual, it = np.inf, 0
    for it in range(max_iter + 1):
        residual = _orthosis_error(q, arm, target, J, p, err)
        if residual < tol or it == max_iter:
            break
        for j in range(6):
            step = 0.0
            for i in range(6):
                step += J[i, j] * err[i]
            q[j] += gain * step
    return q, residual, it


@njit(cache=True)
def newton_ik(target, q_seed, arm, tol, max_iter, J):
    """Eq. 4's fixed point P = FK(q) by Newton steps (J is square, 6 x 6): the q that ``jt_ik``
    converges to, reached in 1-3 steps from a warm start where eq. 4's J^T iteration needs hundreds
    (its rate is set by J's weak mode, sigma_min ~0.02) and stops at the iteration cap short of the
    tolerance. Returns (q, residual, iterations) as jt_ik, and leaves the Jacobian at q in ``J`` (for
    eq. 6); the damping only guards a singular J."""
    q = q_seed.copy()
    p, err = np.empty(6), np.empty(6)
    residual, it = np.inf, 0
    for it in range(max_iter + 1):
        residual = _orthosis_error(q, arm, target, J, p, err)
        if residual < tol or it == max_iter:
            break
        q += damped_step(J, err, NEWTON_DAMPING, NEWTON_MAX_STEP)
    return q, residual, it


def stable_gain_bound(q: np.ndarray, arm: ArmParams) -> float:
    """2 / lambda_max(J J^T) at q: eq. 4's gain must stay below it (the iteration's stability bound)."""
    J, p = np.empty((6, 6)), np.empty(6)
    orthosis_jacobian(np.asarray(q, float), arm, J, p)
    return 2.0 / float(np.linalg.eigvalsh(J @ J.T).max())


def elbow_flexion(q: np.ndarray) -> np.ndarray:
    """Clinical elbow flexion (rad, 0 = straight arm) of arm coordinates (..., 6)."""
    return np.asarray(q)[..., ELBOW] + ELBOW_OFFSET


def clinical_degrees(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(shoulder flexion, elbow flexion) in degrees: the axes of 004 Fig. 6's cyclograms."""
    q = np.asarray(q, float)
    return np.rad2deg(q[..., SHOULDER_FLEXION]), np.rad2deg(elbow_flexion(q))
