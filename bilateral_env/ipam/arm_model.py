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

from ..robots import damped_step_into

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
def _dh_row(t0, t1, t2, t3, ct, st, d, a, ca, sa):
    """One row of T dh_link(ct, st, d, a, ca, sa), (t0 .. t3) that row of T: the 4 x 4 product's sums
    without the terms of the link's zero entries, in the same order (so the same values)."""
    return (t0 * ct + t1 * st, t0 * (-st * ca) + t1 * (ct * ca) + t2 * sa, t0 * (st * sa) + t1 * (-ct * sa) + t2 * ca,
            t0 * (a * ct) + t1 * (a * st) + t2 * d + t3)


@njit(cache=True)
def _dh_chain(T, ct, st, d, a, ca, sa):
    """T dh_link(ct, st, d, a, ca, sa) for a rigid transform T given as its top three rows, a 12-tuple
    (row-major; the bottom row 0 0 0 1 stays so). Tuples, not arrays: FK runs three times a tick, and
    an array costs an allocation and its reference counting there."""
    link = (ct, st, d, a, ca, sa)
    return _dh_row(*T[0:4], *link) + _dh_row(*T[4:8], *link) + _dh_row(*T[8:12], *link)


@njit(cache=True)
def _z_axis(T):
    return T[2], T[6], T[10]


@njit(cache=True)
def _origin(T):
    return T[3], T[7], T[11]


@njit(cache=True)
def arm_frames(q, arm):
    """004 eq. 3: the joint axes z_0..z_5 and origins o_0..o_5 (world; joint i + 1 acts along / about
    axes[i] through origins[i]) and the two orthosis centres F5b, F6: (axes, origins, p_upper,
    p_lower), tuples of 3-tuples."""
    R, p = arm.base_R, arm.base_p
    T0 = (R[0, 0], R[0, 1], R[0, 2], p[0], R[1, 0], R[1, 1], R[1, 2], p[1], R[2, 0], R[2, 1], R[2, 2], p[2])
    # links 1-4 of Table I: (theta, D) = (pi/2, d1), (pi/2, d2), (theta3, 0), (theta4 - pi/2, 0); A = 0
    (c1, s1), (c2, s2) = PRISMATIC_THETA_COS_SIN
    T1 = _dh_chain(T0, c1, s1, q[0], 0.0, *ALPHA_COS_SIN[0])
    T2 = _dh_chain(T1, c2, s2, q[1], 0.0, *ALPHA_COS_SIN[1])
    theta3, theta4 = q[2] + TABLE_I_THETA_OFFSET[2], q[3] + TABLE_I_THETA_OFFSET[3]
    T3 = _dh_chain(T2, math.cos(theta3), math.sin(theta3), 0.0, 0.0, *ALPHA_COS_SIN[2])
    T4 = _dh_chain(T3, math.cos(theta4), math.sin(theta4), 0.0, 0.0, *ALPHA_COS_SIN[3])
    # link 5b: the upper orthosis (eq. 3, first line); link 5a, then 6: the elbow, then the lower
    # orthosis (eq. 3, second line)
    c5, s5 = math.cos(q[4]), math.sin(q[4])
    T5b = _dh_chain(T4, c5, s5, arm.upper_orthosis, 0.0, *ALPHA_COS_SIN[4])
    T5 = _dh_chain(T4, c5, s5, arm.upper_arm, 0.0, *ALPHA_COS_SIN[4])
    T6 = _dh_chain(T5, math.cos(q[5]), math.sin(q[5]), 0.0, arm.forearm_orthosis, *ALPHA_COS_SIN[5])
    axes = (_z_axis(T0), _z_axis(T1), _z_axis(T2), _z_axis(T3), _z_axis(T4), _z_axis(T5))
    origins = (_origin(T0), _origin(T1), _origin(T2), _origin(T3), _origin(T4), _origin(T5))
    return axes, origins, _origin(T5b), _origin(T6)


@njit(cache=True)
def orthosis_positions(q, arm, out):
    """004 eq. 2: out[:3] = the upper orthosis centre, out[3:] = the lower one (world, m)."""
    _, _, pu, pl = arm_frames(q, arm)
    for i in range(3):
        out[i], out[3 + i] = pu[i], pl[i]


@njit(cache=True, inline='always')
def orthosis_jacobian(q, arm, J, p_out):
    """The 6 x 6 Jacobian d[p_upper; p_lower]/dq (world axes) and the positions themselves. Column i:
    axes[i] for the translations, axes[i] x (p - origins[i]) for the rotations; the upper orthosis does
    not move with the elbow (column 6, rows 0-2 = 0)."""
    axes, origins, pu, pl = arm_frames(q, arm)
    for i in range(3):
        p_out[i], p_out[3 + i] = pu[i], pl[i]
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


@njit(cache=True, inline='always')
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


class NewtonWork(NamedTuple):
    """newton_ik_into's work arrays: the Jacobian (6, 6) and FK's positions, eq. 4's error (6,), and
    damped_step_into's A, L (6, 6) and y (6,) and the step (6,)."""

    J: np.ndarray
    p: np.ndarray
    err: np.ndarray
    A: np.ndarray
    L: np.ndarray
    y: np.ndarray
    dq: np.ndarray


@njit(cache=True, inline='always')
def newton_work(J):
    """NewtonWork around the caller's Jacobian ``J``, the other arrays new."""
    return NewtonWork(J, np.empty(6), np.empty(6), np.empty((6, 6)), np.empty((6, 6)), np.empty(6), np.empty(6))


@njit(cache=True, inline='always')
def newton_ik(target, q_seed, arm, tol, max_iter, J):
    """Eq. 4's fixed point P = FK(q) by Newton steps (J is square, 6 x 6): the q that ``jt_ik``
    converges to, reached in 1-3 steps from a warm start where eq. 4's J^T iteration needs hundreds
    (its rate is set by J's weak mode, sigma_min ~0.02) and stops at the iteration cap short of the
    tolerance. Returns (q, residual, iterations) as jt_ik, and leaves the Jacobian at q in ``J`` (for
    eq. 6); the damping only guards a singular J."""
    q = q_seed.copy()
    residual, it = newton_ik_into(target, q, arm, tol, max_iter, newton_work(J))
    return q, residual, it


@njit(cache=True, inline='always')
def newton_ik_into(target, q, arm, tol, max_iter, work):
    """newton_ik on ``q`` in place (the seed in, the estimate out) with ``work`` (NewtonWork; the
    Jacobian at q is left in work.J): the iPAM loop's tick runs it without allocating. Returns
    (residual, iterations)."""
    residual, it = np.inf, 0
    for it in range(max_iter + 1):
        residual = _orthosis_error(q, arm, target, work.J, work.p, work.err)
        if residual < tol or it == max_iter:
            break
        damped_step_into(work.J, work.err, NEWTON_DAMPING, NEWTON_MAX_STEP, work.A, work.L, work.y, work.dq)
        for j in range(6):
            q[j] += work.dq[j]
    return residual, it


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


def posture_degrees(q: np.ndarray) -> tuple[float, float]:
    """clinical_degrees of one posture (6,), as floats: on scalars, as the env's info takes it every step
    (math.degrees multiplies by 180 / pi as NumPy's rad2deg does: the same values)."""
    return math.degrees(q[SHOULDER_FLEXION]), math.degrees(q[ELBOW] + ELBOW_OFFSET)
