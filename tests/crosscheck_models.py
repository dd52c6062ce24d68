"""Readable NumPy cross-check models of the compiled ones, for the tests to hold them to (vectorised, plain)."""

from __future__ import annotations

import numpy as np


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (..., 4), w first (MuJoCo's order)."""
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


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


def pinocchio_ik(kin, p_world: np.ndarray, R_world: np.ndarray, q_seed: np.ndarray, *, iters: int = 50,
                 tol: float = 1e-10, damping: float = 1e-6, max_step: float = 0.3) -> tuple[np.ndarray, float]:
    """Damped least-squares IK for the full handle pose with pinocchio's own algebra, as its
    examples/inverse-kinematics.py (log6 error in the local frame): the reference for the compiled
    serial-chain IK of robots.py. ``kin`` is a robots.RobotKinematics; returns (q, final error norm)."""
    import pinocchio as pin

    model, data, frame = kin.model, kin.data, kin.handle_frame
    oMdes = pin.SE3(kin.base_rot.T @ R_world, kin.base_rot.T @ (np.asarray(p_world) - kin.base_pos))
    q = np.array(q_seed, dtype=float)
    err_norm = np.inf
    for _ in range(iters):
        pin.forwardKinematics(model, data, q)
        iMd = pin.updateFramePlacement(model, data, frame).actInv(oMdes)
        err = pin.log6(iMd).vector
        err_norm = float(np.sqrt(err @ err))
        if err_norm < tol:
            break
        J = pin.Jlog6(iMd.inverse()) @ pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), err)
        q = pin.integrate(model, q, dq * min(1.0, max_step / max(np.linalg.norm(dq), 1e-12)))
    return q, err_norm
