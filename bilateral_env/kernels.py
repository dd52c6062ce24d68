"""Compiled inner loops (numba): everything the env does around MuJoCo's substeps.

The env spends its time in 50 MuJoCo substeps per 10 Hz step; what runs between and around them must
cost a fraction of the physics (issue 2 section 10). NumPy on arrays of 2 x 7 spends microseconds per
call on dispatch, so these are plain loops, compiled once and cached on disk: the substep loop itself
(mj_step called from compiled code, the patient's ticks, the servo's command arrivals), the patient
model, the F/T sensor model and the watchdog scan, the admittance's exact ZOH, and the robots'
per-step IK. The modules that own each model (patient.py, arm.py, safety.py, admittance.py, servo.py,
robots.py) describe and cite it; tests hold every kernel to an independent implementation (NumPy,
scipy, MuJoCo's own Jacobians and mj_step loop, pinocchio's kinematics and IK).

Conventions: MuJoCo's quaternions are (w, x, y, z); ``cdof`` rows are (angular, linear) motion axes;
arrays are float64 and written in place where an ``out`` is given.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import mujoco
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

# Dofs of the arm (arm.py order) where spasticity acts: shoulder abduction, flexion, elbow.
SPASTIC_DOFS = (0, 1, 3)
N_BALL_DOF = 3   # the shoulder ball's angular velocity; the hinges follow


# ----------------------------------------------------------------------------- quaternion algebra
@njit(cache=True)
def _quat_conj_mul(a, b, out):
    """out = conj(a) * b (Hamilton product, w first)."""
    w1, x1, y1, z1 = a[0], -a[1], -a[2], -a[3]
    w2, x2, y2, z2 = b[0], b[1], b[2], b[3]
    out[0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    out[1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    out[2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    out[3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2


@njit(cache=True)
def _quat_log(q, out):
    """Rotation vector of a unit quaternion, the short way round (arm.quat_log)."""
    sign = -1.0 if q[0] < 0 else 1.0
    w, x, y, z = sign * q[0], sign * q[1], sign * q[2], sign * q[3]
    s = math.sqrt(x * x + y * y + z * z)
    scale = 2.0 * math.atan2(s, w) / s if s > 1e-12 else 2.0
    out[0], out[1], out[2] = x * scale, y * scale, z * scale


@njit(cache=True)
def posture_difference(posture, reference, out):
    """arm.posture_difference for one arm: shoulder rotation vector (local frame), hinge differences."""
    rel = np.empty(4)
    _quat_conj_mul(reference, posture, rel)
    _quat_log(rel, out)
    for i in range(4):
        out[3 + i] = posture[4 + i] - reference[4 + i]


@njit(cache=True)
def relax_posture(reference, difference, fraction):
    """arm.relax_posture in place for one arm: move ``reference`` a ``fraction`` of the way along
    ``difference`` (slerp for the shoulder quaternion)."""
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


@njit(cache=True)
def shoulder_angles(q, side, out):
    """arm.shoulder_angles for one quaternion: (flex, abd, rot) of R = Ry(-flex) Rx(s abd) Rz(s rot)."""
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
def _quat_rotate(q, v, out):
    """scene.quat_rotate for one vector: v + 2 w (u x v) + 2 u x (u x v)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    out[0] = v[0] + w * tx + (y * tz - z * ty)
    out[1] = v[1] + w * ty + (z * tx - x * tz)
    out[2] = v[2] + w * tz + (x * ty - y * tx)


@njit(cache=True)
def arm_angles(postures, sides, out):
    """arm.posture_to_angles for both arms: 002 Table 1 angles (2, 7) of postures (2, 8)."""
    for r in range(postures.shape[0]):
        shoulder_angles(postures[r, :4], sides[r], out[r, :3])
        for i in range(4):
            out[r, 3 + i] = postures[r, 4 + i]


# ----------------------------------------------------------------------------- arm readouts
@njit(cache=True)
def arm_readouts(qpos, qvel, site_xpos, xpos, cdof, subtree_com, arm_qpos, arm_dof, hand_site, chain_body,
                 root_body, hands, q, qd, jac, joints, jac_upper):
    """Everything the patient model reads from MjData, for both arms, into the given arrays.

    hands (2, 3) hand-site positions; q (2, 8) postures; qd (2, 7) dof velocities; jac (2, 3, 7) the
    hand's translational Jacobian; joints (2, 2, 3) shoulder and elbow centres; jac_upper (2, 3, 7)
    the upper arm's rotational Jacobian over the arm dofs (the order of PatientModel.torques).
    The Jacobians are mj_jac's formula (engine_support.c): column i = cdof_lin + cdof_ang x
    (point - subtree_com[root]) over the dofs of the chain; the arm's chain is its 7 dofs (the torso
    is fixed), the upper arm's the ball's 3.
    """
    for r in range(2):
        for i in range(8):
            q[r, i] = qpos[arm_qpos[r, i]]
        for i in range(7):
            qd[r, i] = qvel[arm_dof[r, i]]
        for a in range(3):
            hands[r, a] = site_xpos[hand_site[r], a]
            joints[r, 0, a] = xpos[chain_body[r, 0], a]
            joints[r, 1, a] = xpos[chain_body[r, 1], a]
        com = subtree_com[root_body[r]]
        ox, oy, oz = hands[r, 0] - com[0], hands[r, 1] - com[1], hands[r, 2] - com[2]
        for i in range(7):
            d = cdof[arm_dof[r, i]]
            jac[r, 0, i] = d[3] + (d[1] * oz - d[2] * oy)
            jac[r, 1, i] = d[4] + (d[2] * ox - d[0] * oz)
            jac[r, 2, i] = d[5] + (d[0] * oy - d[1] * ox)
            for a in range(3):
                jac_upper[r, a, i] = d[a] if i < N_BALL_DOF else 0.0


# ----------------------------------------------------------------------------- patient model
@njit(cache=True)
def swivel_angle(shoulder, elbow, hand, axis):
    """Swivel angle of the elbow about the shoulder-hand axis (002 eq. 1) for one arm, measured from the
    downward direction projected on the plane normal to that axis; writes the unit axis to ``axis``.

    With u the axis, e the shoulder-to-elbow vector and d = (0, 0, -1): the angle between the parts of
    d and e normal to u is atan2(u . (d x e), d . e - (d . u)(e . u)).
    """
    ax, ay, az = hand[0] - shoulder[0], hand[1] - shoulder[1], hand[2] - shoulder[2]
    n = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / n, ay / n, az / n
    ex, ey, ez = elbow[0] - shoulder[0], elbow[1] - shoulder[1], elbow[2] - shoulder[2]
    eu = ex * ax + ey * ay + ez * az
    du = -az
    axis[0], axis[1], axis[2] = ax, ay, az
    return math.atan2(ax * ey - ay * ex, -ez - du * eu)   # u . (d x e) with d x e = (e_y, -e_x, 0)


@njit(cache=True)
def wrap_angle(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@njit(cache=True)
def hand_force(p_int, v_int, p_hand, v_hand, stiffness, damping, max_force, strength, out):
    """Voluntary hand force toward the intended path for one arm: an impedance (stiffness, damping)
    scaled by the arm's strength, bounded in norm by strength x the comfortable force (000 II.C.2)."""
    nn = 0.0
    for a in range(3):
        out[a] = (stiffness * (p_int[a] - p_hand[a]) + damping * (v_int[a] - v_hand[a])) * strength
        nn += out[a] * out[a]
    scale = min(1.0, max_force * strength / max(math.sqrt(nn), 1e-12))
    for a in range(3):
        out[a] *= scale


@njit(cache=True)
def spasticity(qd_delayed, gain, threshold, tau):
    """Velocity-dependent resistance above a threshold speed (stretch reflex) on SPASTIC_DOFS:
    T = -gain (|qd| - threshold) sign(qd), added to one arm's ``tau`` (7,)."""
    for i in SPASTIC_DOFS:
        v = qd_delayed[i]
        tau[i] -= gain * max(abs(v) - threshold, 0.0) * np.sign(v)


@njit(cache=True)
def patient_torques(tick, h, hands, q, qd, jac, joints, jac_upper,
                    stiffness, postural, relax, q_rest, swivel_stiffness, spastic_gain, spastic_threshold,
                    strength, tremor_amp, tremor_omega, tremor_phase, tremor_dir, vol_gains, force_noise,
                    voluntary_mask, reaction_lag, reflex_lag, intended, intended_vel,
                    q_eq, hand_hist, hand_vel_hist, qd_hist, swivel_rest, tau):
    """The patient's joint torques ``tau`` (2, 7) for one neural tick; updates the state arrays
    (q_eq, the histories, swivel_rest). The model is patient.PatientModel's.

    ``vol_gains`` = (hand stiffness, hand damping, max force); ``intended`` has length 0 when the
    patient makes no voluntary effort; ``swivel_rest`` is NaN until the first tick sets it.
    """
    k = min(tick, hand_hist.shape[0] - 1)
    to_eq, to_rest = np.empty(7), np.empty(7)
    axis, f, f_vol = np.empty(3), np.empty(3), np.empty(3)
    jr, js = max(k - reaction_lag, 0), max(k - reflex_lag, 0)
    for r in range(2):
        hand_hist[k, r] = hands[r]
        qd_hist[k, r] = qd[r]
        if k > 0:
            hand_vel_hist[k, r] = (hands[r] - hand_hist[k - 1, r]) / h
        # Passive stiffness toward a rest posture that relaxes toward the current one (slerp leaves
        # exactly (1 - relax) of the displacement), and postural tone about the starting posture.
        posture_difference(q[r], q_eq[r], to_eq)
        relax_posture(q_eq[r], to_eq, relax)
        posture_difference(q[r], q_rest[r], to_rest)
        for i in range(7):
            tau[r, i] = -stiffness[r, i] * (1.0 - relax) * to_eq[i] - postural[r, i] * to_rest[i]
        # Tone holds the elbow's swivel about the shoulder-hand axis (002 eqs. 1-2, 51-55): a torque
        # about that axis, applied to the upper arm.
        swivel = swivel_angle(joints[r, 0], joints[r, 1], hands[r], axis)
        if math.isnan(swivel_rest[r]):
            swivel_rest[r] = swivel
        m = -swivel_stiffness * wrap_angle(swivel - swivel_rest[r])
        for i in range(7):
            tau[r, i] += m * (jac_upper[r, 0, i] * axis[0] + jac_upper[r, 1, i] * axis[1]
                              + jac_upper[r, 2, i] * axis[2])
        spasticity(qd_hist[js, r], spastic_gain[r], spastic_threshold[r], tau[r])
        # The hand force: tremor, plus the voluntary push toward the intention with the hand's state
        # seen reaction_lag ticks ago and signal-dependent noise; joint torques J^T F.
        amp = tremor_amp[r] * math.sin(tremor_omega[r] * k * h + tremor_phase[r])
        for a in range(3):
            f[a] = amp * tremor_dir[r, a]
        if intended.shape[0] > 0:
            ki = min(k, intended.shape[0] - 1)
            hand_force(intended[ki, r], intended_vel[ki, r], hand_hist[jr, r], hand_vel_hist[jr, r],
                       vol_gains[0], vol_gains[1], vol_gains[2], strength[r], f_vol)
            for a in range(3):
                f[a] += f_vol[a] * (1.0 + force_noise[k, r])
        for i in range(7):
            if voluntary_mask[i]:
                tau[r, i] += jac[r, 0, i] * f[0] + jac[r, 1, i] * f[1] + jac[r, 2, i] * f[2]


@njit(cache=True)
def patient_tick(tick, h, qpos, qvel, site_xpos, xpos, cdof, subtree_com, qfrc_applied,
                 arm_qpos, arm_dof, hand_site, chain_body, root_body, hands, q, qd, jac, joints, jac_upper,
                 stiffness, postural, relax, q_rest, swivel_stiffness, spastic_gain, spastic_threshold,
                 strength, tremor_amp, tremor_omega, tremor_phase, tremor_dir, vol_gains, force_noise,
                 voluntary_mask, reaction_lag, reflex_lag, intended, intended_vel,
                 q_eq, hand_hist, hand_vel_hist, qd_hist, swivel_rest, tau):
    """One neural tick straight from MjData: arm_readouts, patient_torques, and the torques written into
    ``qfrc_applied`` (one call from Python per tick)."""
    arm_readouts(qpos, qvel, site_xpos, xpos, cdof, subtree_com, arm_qpos, arm_dof, hand_site, chain_body,
                 root_body, hands, q, qd, jac, joints, jac_upper)
    patient_torques(tick, h, hands, q, qd, jac, joints, jac_upper,
                    stiffness, postural, relax, q_rest, swivel_stiffness, spastic_gain, spastic_threshold,
                    strength, tremor_amp, tremor_omega, tremor_phase, tremor_dir, vol_gains, force_noise,
                    voluntary_mask, reaction_lag, reflex_lag, intended, intended_vel,
                    q_eq, hand_hist, hand_vel_hist, qd_hist, swivel_rest, tau)
    scatter(tau, arm_dof, qfrc_applied)


@njit(cache=True)
def scatter(values, index, out):
    """out[index[r, i]] = values[r, i]: the torques into qfrc_applied."""
    for r in range(values.shape[0]):
        for i in range(values.shape[1]):
            out[index[r, i]] = values[r, i]


# ----------------------------------------------------------------------------- sensors and watchdog
@njit(cache=True)
def handle_forces(sens, force_idx, quat_idx, out):
    """The patient's force on each handle, world frame, for every substep of a buffer (n, 2, 3).

    MuJoCo's force sensor reads the force the sensor body exerts on the handle, in the site frame;
    the patient's push is its opposite, rotated by the site orientation.
    """
    f_site = np.empty(3)
    quat = np.empty(4)
    rotated = np.empty(3)
    for t in range(sens.shape[0]):
        for r in range(2):
            for a in range(3):
                f_site[a] = sens[t, force_idx[r, a]]
            for a in range(4):
                quat[a] = sens[t, quat_idx[r, a]]
            _quat_rotate(quat, f_site, rotated)
            for a in range(3):
                out[t, r, a] = -rotated[a]


@njit(cache=True)
def sensor_filter(force, tare, bias, noise, alpha, state):
    """The F/T sensor model over a buffer of substeps: reading = force - tare + bias + noise, then a
    first-order low-pass y = alpha x + (1 - alpha) y_prev, in scipy.signal.lfilter's transposed form
    (``state`` (2, 3) = (1 - alpha) y_prev, updated). Returns the last output (2, 3)."""
    y = np.empty((2, 3))
    for t in range(force.shape[0]):
        for r in range(2):
            for a in range(3):
                x = force[t, r, a] - tare[r, a] + bias[r, a] + noise[t, r, a]
                y[r, a] = alpha * x + state[r, a]
                state[r, a] = (1.0 - alpha) * y[r, a]
    return y


# Watchdog checks in the order safety.first_violation reports them.
CHECK_NAMES = ("force", "handle_speed", "workspace", "robot_joint_limit", "robot_joint_speed", "affected_arm_rom")
CHECK_HAS_VALUE = (True, True, True, False, False, False)


@njit(cache=True)
def watchdog_scan(force, handle_pos, shoulders, robot_q, robot_qd, affected_posture, affected_side, dt,
                  force_limit, speed_limit, dist_lo, dist_hi, q_lo, q_hi, qd_limit, rom_lo, rom_hi):
    """The first substep at which any limit is broken: (substep, check, value) or (-1, -1, 0).

    ``handle_pos`` has one more row than the other buffers (the last position of the previous
    period first), so the speed of substep t is |p[t + 1] - p[t]| / dt. At one substep the checks are
    taken in CHECK_NAMES order; the value is the largest over the arms (force, speed, distance).
    """
    n = force.shape[0]
    angles = np.empty(3)
    for t in range(n):
        peak_force, peak_speed, far, out_of_range = 0.0, 0.0, 0.0, False
        for r in range(2):
            fr = math.sqrt(force[t, r, 0] ** 2 + force[t, r, 1] ** 2 + force[t, r, 2] ** 2)
            peak_force = max(peak_force, fr)
            dx = handle_pos[t + 1, r, 0] - handle_pos[t, r, 0]
            dy = handle_pos[t + 1, r, 1] - handle_pos[t, r, 1]
            dz = handle_pos[t + 1, r, 2] - handle_pos[t, r, 2]
            peak_speed = max(peak_speed, math.sqrt(dx * dx + dy * dy + dz * dz) / dt)
            sx = handle_pos[t + 1, r, 0] - shoulders[r, 0]
            sy = handle_pos[t + 1, r, 1] - shoulders[r, 1]
            sz = handle_pos[t + 1, r, 2] - shoulders[r, 2]
            dist = math.sqrt(sx * sx + sy * sy + sz * sz)
            far = max(far, dist)
            out_of_range |= dist < dist_lo[r] or dist > dist_hi[r]
        if peak_force > force_limit:
            return t, 0, peak_force
        if peak_speed > speed_limit:
            return t, 1, peak_speed
        if out_of_range:
            return t, 2, far
        for j in range(robot_q.shape[1]):
            if robot_q[t, j] < q_lo[j] or robot_q[t, j] > q_hi[j]:
                return t, 3, 0.0
        for j in range(robot_qd.shape[1]):
            if abs(robot_qd[t, j]) > qd_limit[j]:
                return t, 4, 0.0
        shoulder_angles(affected_posture[t], affected_side, angles)
        for j in range(7):
            a = angles[j] if j < 3 else affected_posture[t, 1 + j]
            if a < rom_lo[j] or a > rom_hi[j]:
                return t, 5, 0.0
    return -1, -1, 0.0


@njit(cache=True)
def all_finite(a, b):
    """Whether every entry of both arrays is finite (the watchdog's instability check)."""
    for x in a:
        if not math.isfinite(x):
            return False
    for x in b:  # noqa: SIM110 - numba compiles this loop, not a generator in all()
        if not math.isfinite(x):
            return False
    return True


@njit(cache=True)
def measure_period(sens, force_idx, quat_idx, grip_idx, robot_q_idx, robot_qd_idx, posture_idx,
                   tare, bias, noise, alpha, filter_state, force_world, positions, mirror_R,
                   shoulders, affected_side, dt, force_limit, speed_limit, dist_lo, dist_hi, q_lo, q_hi,
                   qd_limit, rom_lo, rom_hi):
    """One loop period's sensing in one call: the handle forces of every substep (``force_world``),
    the sensor model's filtered reading (returned), and the watchdog scan of safety.first_violation.

    ``sens`` (n, nsensordata) holds every substep's sensordata; ``positions`` (n + 1, 2, 3) comes with
    its row 0 set to the previous period's last handle position and is filled from the buffer.
    Returns (measured force, true force, substep, check, value): the forces (2, 3) at the period's end
    in the master's frame (the slave's through the mirror rotation ``mirror_R``: v R^T), the measured
    one filtered, the true one tared; substep is -1 when no limit is broken.
    """
    n = sens.shape[0]
    handle_forces(sens, force_idx, quat_idx, force_world)
    filtered = sensor_filter(force_world, tare, bias, noise, alpha, filter_state)
    tared = np.empty((n, 2, 3))
    robot_q = np.empty((n, robot_q_idx.shape[0]))
    robot_qd = np.empty((n, robot_qd_idx.shape[0]))
    posture = np.empty((n, posture_idx.shape[0]))
    for t in range(n):
        for r in range(2):
            for a in range(3):
                tared[t, r, a] = force_world[t, r, a] - tare[r, a]
                positions[t + 1, r, a] = sens[t, grip_idx[r, a]]
        for j in range(robot_q_idx.shape[0]):
            robot_q[t, j] = sens[t, robot_q_idx[j]]
        for j in range(robot_qd_idx.shape[0]):
            robot_qd[t, j] = sens[t, robot_qd_idx[j]]
        for j in range(posture_idx.shape[0]):
            posture[t, j] = sens[t, posture_idx[j]]
    substep, check, value = watchdog_scan(tared, positions, shoulders, robot_q, robot_qd, posture, affected_side,
                                          dt, force_limit, speed_limit, dist_lo, dist_hi, q_lo, q_hi, qd_limit,
                                          rom_lo, rom_hi)
    measured, true = np.empty((2, 3)), np.empty((2, 3))
    measured[0], true[0] = filtered[0], tared[n - 1, 0]
    _matvec_add(mirror_R, filtered[1], np.zeros(3), measured[1])
    _matvec_add(mirror_R, tared[n - 1, 1], np.zeros(3), true[1])
    return measured, true, substep, check, value


# ----------------------------------------------------------------------------- admittance
@njit(cache=True)
def _matmul(a, b, out):
    """out = a @ b by hand: numba's @ would load scipy's BLAS (memory, issue 2 section 10)."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            s = 0.0
            for k in range(a.shape[1]):
                s += a[i, k] * b[k, j]
            out[i, j] = s


@njit(cache=True)
def zoh_transition(A, G, terms):
    """(Phi, Gamma) = the top rows of exp([[A, G], [0, 0]]) for a 6 x 6 A and 6 x 3 G, already scaled
    by the period: the zero-order-hold transition and input matrices. A scaling-and-squaring Taylor
    series (scaled to norm <= 0.25, where ``terms`` = 12 leave a relative truncation error below
    1e-16), using the block structure: the k-th power's top rows are [A^k, A^(k-1) G],
    and [Phi, Gamma]^2 = [Phi^2, Phi Gamma + Gamma]."""
    norm = 0.0
    for i in range(6):
        row = 0.0
        for j in range(6):
            row += abs(A[i, j])
        for j in range(3):
            row += abs(G[i, j])
        norm = max(norm, row)
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    scale = 2.0 ** squarings
    As, Gs = A / scale, G / scale
    Phi, Gamma = np.eye(6) + As, Gs.copy()
    term_A, next_A, next_G = As.copy(), np.empty((6, 6)), np.empty((6, 3))
    for k in range(2, terms + 1):
        _matmul(term_A, As, next_A)
        _matmul(term_A, Gs, next_G)
        for i in range(6):
            for j in range(6):
                term_A[i, j] = next_A[i, j] / k
                Phi[i, j] += term_A[i, j]
            for j in range(3):
                Gamma[i, j] += next_G[i, j] / k
    for _ in range(squarings):
        _matmul(Phi, Gamma, next_G)
        _matmul(Phi, Phi, next_A)
        Phi[:, :] = next_A
        Gamma += next_G
    return Phi, Gamma


@njit(cache=True)
def zoh_step(dp, dv, force, Minv, B, K, h, terms):
    """admittance.zoh_step for a batch of arms (n, 3) given the inverse mass Minv (n, 3, 3):
    x' = A x + G f with A = [[0, I], [-M^-1 K, -M^-1 B]], G = [0; M^-1], exact over h."""
    n = dp.shape[0]
    dp_new, dv_new = np.empty_like(dp), np.empty_like(dv)
    A, G = np.zeros((6, 6)), np.zeros((6, 3))
    for r in range(n):
        for i in range(3):
            A[i, 3 + i] = h
            for j in range(3):
                A[3 + i, j] = -Minv[r, i, j] * K[r, j] * h
                A[3 + i, 3 + j] = -Minv[r, i, j] * B[r, j] * h
                G[3 + i, j] = Minv[r, i, j] * h
        Phi, Gamma = zoh_transition(A, G, terms)
        for i in range(6):
            s = 0.0
            for j in range(3):
                s += Phi[i, j] * dp[r, j] + Phi[i, 3 + j] * dv[r, j] + Gamma[i, j] * force[r, j]
            if i < 3:
                dp_new[r, i] = s
            else:
                dv_new[r, i - 3] = s
    return dp_new, dv_new


@njit(cache=True)
def inverse_task_inertia(J, Minv_upper, R, out):
    """out = (R J_v) M_q^-1 (R J_v)^T: the inverse of the apparent mass at a point (000 eq. 5) from its
    6 x n frame Jacobian J (linear rows first), the upper triangle of M_q^-1 (as pinocchio's
    computeMinverse fills it) and the base rotation R to world axes."""
    n = J.shape[1]
    Jw = np.zeros((3, n))
    for a in range(3):
        for b in range(3):
            for j in range(n):
                Jw[a, j] += R[a, b] * J[b, j]
    for a in range(3):
        for b in range(3):
            s = 0.0
            for i in range(n):
                for j in range(n):
                    m = Minv_upper[i, j] if i <= j else Minv_upper[j, i]
                    s += Jw[a, i] * m * Jw[b, j]
            out[a, b] = s


@njit(cache=True)
def admittance_period(J, Minv_q, base_R, mirror_R, mass_scale, dp, dv, force, B, K, h, terms):
    """Both arms' admittance over one period: each robot's inverse apparent mass at its handle from its
    frame Jacobian J[r] (6 x n) and the upper triangle of M_q^-1 (inverse_task_inertia, world axes),
    the slave's rotated into the master's frame (R Minv R^T with the mirror rotation), divided by the
    mass scale, then zoh_step. Returns (dp, dv) (2, 3)."""
    Minv = np.empty((2, 3, 3))
    inverse_task_inertia(J[0], Minv_q[0], base_R[0], Minv[0])
    world = np.empty((3, 3))
    inverse_task_inertia(J[1], Minv_q[1], base_R[1], world)
    tmp = np.empty((3, 3))
    _matmul(mirror_R, world, tmp)
    _matmul(tmp, mirror_R.T, Minv[1])
    for r in range(2):
        for i in range(3):
            for j in range(3):
                Minv[r, i, j] /= mass_scale
    return zoh_step(dp, dv, force, Minv, B, K, h, terms)


# ----------------------------------------------------------------------------- inverse kinematics
@njit(cache=True)
def damped_step(J, err, damping, max_step):
    """The damped least-squares step J^T (J J^T + damping I)^-1 err (pinocchio's IK example), its
    norm capped at ``max_step``; J J^T + damping I is symmetric positive definite (Cholesky)."""
    n, m = J.shape
    A = np.empty((n, n))
    _matmul(J, J.T, A)
    for i in range(n):
        A[i, i] += damping
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = math.sqrt(s) if i == j else s / L[j, j]
    y = np.empty(n)
    for i in range(n):
        s = err[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]
    dq = np.zeros(m)
    for k in range(m):
        for i in range(n):
            dq[k] += J[i, k] * y[i]
    norm = math.sqrt(np.sum(dq * dq))
    return dq * min(1.0, max_step / max(norm, 1e-12))


# ----------------------------------------------------------------------------- the period's substeps
def _mujoco_function_address(name: str) -> int:
    """Address of a function of the MuJoCo library that the Python bindings have loaded (the same
    shared object, so the same global state; checked by asking it its version)."""
    folder = Path(mujoco.__file__).parent
    candidates = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib")) \
        + sorted(folder.glob("mujoco*.dll"))
    if not candidates:
        raise ImportError(f"no MuJoCo shared library next to the bindings in {folder}; the compiled substep "
                          "loop (kernels.simulate_period) calls mj_step from it")
    library = ctypes.CDLL(str(candidates[0]))
    library.mj_version.restype = ctypes.c_int
    if library.mj_version() != mujoco.mj_version():
        raise ImportError(f"{candidates[0]} is MuJoCo {library.mj_version()}, the bindings are "
                          f"{mujoco.mj_version()}: the compiled substep loop would call the wrong library")
    return ctypes.cast(getattr(library, name), ctypes.c_void_p).value


MJ_STEP = _mujoco_function_address("mj_step")


@intrinsic
def _call_model_data(typingctx, function, model, data):
    """Call ``void f(const mjModel*, mjData*)`` at address ``function`` (addresses as integers): a plain
    C call, so the compiled function caches (a ctypes global would not). The callee writes MjData
    arrays that the caller holds as NumPy views; that is sound because numba treats the call as opaque
    and does not mark array arguments noalias (do not compile these kernels with no_alias)."""
    sig = types.void(types.uintp, types.uintp, types.uintp)

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fn_type = ir.FunctionType(ir.VoidType(), [ptr, ptr])
        fn = builder.inttoptr(args[0], fn_type.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True)
def ramp_position(start, target, t0, duration, t, out):
    """servo.py's command ramp at time t: start + (target - start) max((t - t0) / duration, 0), which
    keeps the ramp's velocity past its goal until the next command arrives."""
    s = max((t - t0) / duration, 0.0)
    for j in range(start.shape[0]):
        out[j] = start[j] + (target[j] - start[j]) * s


@njit(cache=True)
def _servo_tick(i, t, arrivals, q_new, ramp_start, ramp_target, ramp_t0, duration, act, ctrl, act_adr, ctrl_idx,
                held):
    """At substep i: commands arriving now restart their robot's ramp from where its target is (servoj);
    at 500 Hz the arriving robot's actuators take the ramp (activation = target, control = rate), at
    125 Hz both robots' targets are set and held (zero rate)."""
    here = np.empty(6)
    for r in range(2):
        if arrivals[r] != i:
            continue
        ramp_position(ramp_start[r], ramp_target[r], ramp_t0[r], duration, t, here)
        ramp_start[r] = here
        ramp_target[r] = q_new[6 * r:6 * r + 6]
        ramp_t0[r] = t
        if not held:
            for j in range(6):
                act[act_adr[6 * r + j]] = ramp_start[r, j]
                ctrl[ctrl_idx[6 * r + j]] = (ramp_target[r, j] - ramp_start[r, j]) / duration
    if held:
        for r in range(2):
            ramp_position(ramp_start[r], ramp_target[r], ramp_t0[r], duration, t, here)
            for j in range(6):
                act[act_adr[6 * r + j]] = here[j]
                ctrl[ctrl_idx[6 * r + j]] = 0.0


@njit(cache=True)
def simulate_period(mujoco_args, period, servo, tick, patient, measure):
    """One loop period of physics and sensing in one call: ``n_substeps`` calls of mj_step, with the
    patient's neural ticks (patient_tick, every ``neural_hold`` substeps from the first), the robots'
    command arrivals and, at 125 Hz, the servo's ticks (every ``servo_hold`` from ``servo_phase``);
    each substep's sensordata goes to ``sens_buf``; then measure_period over the buffer.

    Arguments are grouped (the env builds the tuples):
    - mujoco_args = (step_address, model_address, data_address, sensordata, sens_buf): mj_step's
      address (MJ_STEP; an argument, since a compiled constant would outlive the process that loaded
      the library), the structs' addresses, and the NumPy view of MjData.sensordata;
    - period = (n_substeps, h, t0, neural_hold, servo_hold, servo_phase);
    - servo = _servo_tick's arguments after (i, t);
    - tick: the patient's next tick; patient = patient_tick's arguments after (tick, ...) ;
    - measure = measure_period's arguments after the buffer.
    Returns (neural ticks done, then measure_period's results).

    The MjData arrays are NumPy views of the memory mj_step writes. mj_step is MuJoCo's own; a MuJoCo
    error inside it (only an arena overflow, which a scene without contacts cannot reach after its
    first step) would end the process instead of raising.
    """
    step_address, model_address, data_address, sensordata, sens_buf = mujoco_args
    n_substeps, h, t0, neural_hold, servo_hold, servo_phase = period
    arrivals = servo[0]
    held = servo_hold > 1
    ticks = 0
    for i in range(n_substeps):
        if i % neural_hold == 0:
            patient_tick(tick + ticks, *patient)
            ticks += 1
        servo_tick = held and i >= servo_phase and (i - servo_phase) % servo_hold == 0
        if servo_tick or i == arrivals[0] or i == arrivals[1]:
            _servo_tick(i, t0 + i * h, *servo, held)
        _call_model_data(step_address, model_address, data_address)
        sens_buf[i] = sensordata
    measured, true, substep, check, value = measure_period(sens_buf, *measure)
    return ticks, measured, true, substep, check, value


# ----------------------------------------------------------------------------- the robots' per-step IK
@njit(cache=True)
def _axis_rotation(axis, angle, out):
    """Rotation matrix of ``angle`` about the unit ``axis`` (Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = axis[0], axis[1], axis[2]
    v = 1.0 - c
    out[0, 0], out[0, 1], out[0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
    out[1, 0], out[1, 1], out[1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
    out[2, 0], out[2, 1], out[2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v


@njit(cache=True)
def serial_chain_pose(q, joint_R, joint_p, axes, frame_R, frame_p, base_R, base_p, R_out, p_out, joint_pos,
                      joint_axis):
    """Forward kinematics of a serial chain of revolute joints, world frame: the frame's rotation and
    position, and each joint's origin and axis (for the Jacobian). The chain is pinocchio's model of
    the robot (robots.py): joint i sits at placement (joint_R[i], joint_p[i]) in joint i-1 and turns
    about its local ``axes[i]``; the frame is fixed to the last joint."""
    R = base_R.copy()
    p = base_p.copy()
    Rj, tmp = np.empty((3, 3)), np.empty((3, 3))
    for i in range(q.shape[0]):
        _matvec_add(R, joint_p[i], p, p)
        _matmul(R, joint_R[i], tmp)
        _axis_rotation(axes[i], q[i], Rj)
        _matmul(tmp, Rj, R)
        joint_pos[i] = p
        _matvec_add(R, axes[i], np.zeros(3), joint_axis[i])
    _matvec_add(R, frame_p, p, p_out)
    _matmul(R, frame_R, R_out)


@njit(cache=True)
def _matvec_add(A, x, b, out):
    """out = b + A x for 3 x 3 A (out may be b)."""
    y0 = b[0] + A[0, 0] * x[0] + A[0, 1] * x[1] + A[0, 2] * x[2]
    y1 = b[1] + A[1, 0] * x[0] + A[1, 1] * x[1] + A[1, 2] * x[2]
    y2 = b[2] + A[2, 0] * x[0] + A[2, 1] * x[1] + A[2, 2] * x[2]
    out[0], out[1], out[2] = y0, y1, y2


@njit(cache=True)
def _pose_error(R, p, R_des, p_des, err):
    """World-frame pose error [p_des - p; log3(R_des R^T)] (rotation vector of the remaining turn)."""
    for a in range(3):
        err[a] = p_des[a] - p[a]
    E = np.empty((3, 3))
    _matmul(R_des, R.T, E)
    cos_angle = min(max((E[0, 0] + E[1, 1] + E[2, 2] - 1.0) / 2.0, -1.0), 1.0)
    angle = math.acos(cos_angle)
    wx, wy, wz = E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]
    scale = 0.5 if angle < 1e-8 else angle / (2.0 * math.sin(angle))   # small angles: log3 -> (E - E^T)/2
    err[3], err[4], err[5] = scale * wx, scale * wy, scale * wz


@njit(cache=True)
def serial_chain_ik(q_seed, R_des, p_des, joint_R, joint_p, axes, frame_R, frame_p, base_R, base_p, iters, tol,
                    damping, max_step):
    """Damped least-squares IK for the frame's full pose from a nearby seed: Newton steps on the
    world-frame pose error with the world-aligned Jacobian (column i: [a_i x (p - o_i); a_i]).
    Returns (q, error norm before the last step taken)."""
    n = q_seed.shape[0]
    q = q_seed.copy()
    R, p = np.empty((3, 3)), np.empty(3)
    joint_pos, joint_axis = np.empty((n, 3)), np.empty((n, 3))
    err, J = np.empty(6), np.empty((6, n))
    err_norm = np.inf
    for _ in range(iters):
        serial_chain_pose(q, joint_R, joint_p, axes, frame_R, frame_p, base_R, base_p, R, p, joint_pos, joint_axis)
        _pose_error(R, p, R_des, p_des, err)
        err_norm = math.sqrt(np.sum(err * err))
        if err_norm < tol:
            break
        for i in range(n):
            a, o = joint_axis[i], joint_pos[i]
            J[0, i] = a[1] * (p[2] - o[2]) - a[2] * (p[1] - o[1])
            J[1, i] = a[2] * (p[0] - o[0]) - a[0] * (p[2] - o[2])
            J[2, i] = a[0] * (p[1] - o[1]) - a[1] * (p[0] - o[0])
            J[3, i], J[4, i], J[5, i] = a[0], a[1], a[2]
        q += damped_step(J, err, damping, max_step)
    return q, err_norm


@njit(cache=True)
def robot_targets(desired, mirror_R, mirror_t, R_des, q_target, q_previous, master_chain, slave_chain, iters, tol,
                  damping, max_step):
    """Both robots' joint targets for one period (12,): the master's handle at DT, the slave's at DT
    through the mirror map (R DT + t), each solved by serial_chain_ik from the extrapolation of its
    last two targets (DT is smooth)."""
    q_new = np.empty(12)
    slave_target = np.empty(3)
    _matvec_add(mirror_R, desired, mirror_t, slave_target)
    for r in range(2):
        seed = 2.0 * q_target[6 * r:6 * r + 6] - q_previous[6 * r:6 * r + 6]
        chain = master_chain if r == 0 else slave_chain
        target = desired if r == 0 else slave_target
        q, _ = serial_chain_ik(seed, R_des, target, chain[0], chain[1], chain[2], chain[3], chain[4], chain[5],
                               chain[6], iters, tol, damping, max_step)
        q_new[6 * r:6 * r + 6] = q
    return q_new
