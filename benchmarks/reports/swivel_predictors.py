"""002's redundancy resolutions that predict the arm's swivel angle (002 2.4), beside their report
(swivel_report.py); the angle itself, its inverse and its transmission are bilateral_env/swivel.py's.

- (I)   :func:`max_motion_efficiency_swivel`: the phi whose wrist manipulability ellipsoid points its
        longest axis at a virtual target on the head, the mouth (2.4.1; H. Kim et al.); no initial state.
- (II)  :class:`MinJointWork`: the next phi, within 0.5 deg of the last, that minimises the work of the
        four shoulder and elbow torques over the step (2.4.2, eqs. 51-53; T. Kang).
- (III) :class:`MinJointAngleChange`: the next phi that minimises the change in those four joint angles
        (2.4.3, eq. 54). II and III search [phi(k) - 0.5, phi(k) + 0.5] deg in 0.1 deg steps every
        10 ms (:func:`search_swivel_path`), from the posture measured at the start.

Joint angles are arm.py's (002 Table 1's order): flexion, abduction and humeral rotation of the shoulder,
R = Ry(-flex) Rx(s abd) Rz(s rot), then the elbow; :func:`shoulder_elbow_angles` recovers them from
(P_s, P_e, P_w), which fix all four when the elbow is bent. Conventions as bilateral_env/swivel.py's.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from bilateral_env.anthropometry import ArmGeometry, Segment, cylinder_inertia
from bilateral_env.swivel import elbow_from_swivel, wrap

# The virtual target of criterion I (002 2.4.1: "a good candidate ... is the position of the mouth"): the
# front of the scene's head (scene._add_furniture: a sphere of radius 0.1 m centred at (-0.06, 0, 0.2) in
# the patient frame), 3 cm below its centre.
MOUTH = np.array([0.03, 0.0, 0.17])
SEARCH_HALF_WIDTH = np.deg2rad(0.5)  # 002 2.4.3: the swivel changes by no more than 0.5 deg per 10 ms
SEARCH_STEP = np.deg2rad(0.1)        # ... searched in 0.1 deg steps
SEARCH_PERIOD = 0.01                 # s
N_JOINTS = 4                         # eqs. 53-54 sum over the shoulder's three joints and the elbow
MIN_ELBOW_FLEXION = 1e-6             # rad: a straight arm has no arm plane (the swivel is undefined)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


# ----------------------------------------------------------------------------- joint angles of a posture
def shoulder_elbow_angles(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray, side: float) -> np.ndarray:
    """arm.py's (flex, abd, rot, elbow) (..., 4) of the arm with these joint centres, ``side`` = -1 right,
    +1 left. In the upper arm's frame the arm hangs along -z and the elbow hinge is -y, so the forearm
    points along (sin q4, 0, -cos q4): the upper arm gives R e_z, the forearm R e_x; then the YXZ
    decomposition of R = Ry(-flex) Rx(s abd) Rz(s rot), as arm.shoulder_angles does for a quaternion."""
    upper = _unit(np.asarray(elbow, float) - np.asarray(shoulder, float))
    fore = _unit(np.asarray(wrist, float) - np.asarray(elbow, float))
    cos_elbow = np.clip(_dot(upper, fore), -1.0, 1.0)
    elbow_angle = np.arccos(cos_elbow)
    ez = -upper
    ex = (fore - cos_elbow[..., None] * upper) / np.maximum(np.sin(elbow_angle), MIN_ELBOW_FLEXION)[..., None]
    ey = np.cross(ez, ex)
    # R's columns are ex, ey, ez: R[i, j] = e_j[i]
    flex = -np.arctan2(ez[..., 0], ez[..., 2])
    abd = side * np.arcsin(np.clip(-ez[..., 1], -1.0, 1.0))
    rot = side * np.arctan2(ex[..., 1], ey[..., 1])
    return np.stack([flex, abd, rot, elbow_angle], axis=-1)


def _hinge_axes(side: float) -> tuple[tuple[float, float, float], ...]:
    """Axes of the four joints in their bodies' frames: Ry(-flex) Rx(s abd) Rz(s rot), elbow about -y
    (scene._add_arm)."""
    return (0.0, -1.0, 0.0), (side, 0.0, 0.0), (0.0, 0.0, side), (0.0, -1.0, 0.0)


# ----------------------------------------------------------------------------- the arm's dynamic model
class ArmDynamics:
    """Inverse dynamics of the arm's four shoulder and elbow joints (the torques of 002 eqs. 51-53):
    a MuJoCo serial chain of three shoulder hinges and the elbow, with the scene's segments (upper arm;
    forearm with the hand rigidly in line, the wrist straight), full gravity, no damping or armature.

    The model of the motor control that 002 2.4.2 resolves with, not the simulated patient's: it
    knows nothing of the robots' gravity support or the patient's tone."""

    def __init__(self, arm: ArmGeometry, side: float):
        self.arm, self.side = arm, float(side)
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        axes = _hinge_axes(side)
        upper = spec.worldbody.add_body(name="upper", **_inertial(arm.upper))
        for name, axis in zip(("flex", "abd", "rot"), axes[:3]):
            upper.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis)
        lower = upper.add_body(name="lower", pos=[0, 0, -arm.upper.length], **_inertial(arm.lower))
        lower.add_joint(name="elbow", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axes[3])
        lower.add_body(name="hand", pos=[0, 0, -arm.lower.length], **_inertial(arm.hand))
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)

    def torques(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Joint torques (n, 4) that give the accelerations ``qdd`` at (``q``, ``qd``), all (n, 4)."""
        q, qd, qdd = (np.atleast_2d(np.asarray(x, float)) for x in (q, qd, qdd))
        out = np.empty(q.shape)
        model, data = self.model, self.data
        for i in range(len(q)):
            data.qpos[:], data.qvel[:], data.qacc[:] = q[i], qd[i], qdd[i]
            mujoco.mj_inverse(model, data)
            out[i] = data.qfrc_inverse
        return out

    def joint_centres(self, q: np.ndarray) -> np.ndarray:
        """(shoulder, elbow, wrist) (n, 3, 3) of the chain at ``q`` (n, 4), its shoulder at the origin."""
        q = np.atleast_2d(np.asarray(q, float))
        out = np.empty((len(q), 3, 3))
        for i in range(len(q)):
            self.data.qpos[:] = q[i]
            mujoco.mj_kinematics(self.model, self.data)
            out[i] = self.data.xpos[1:4]
        return out


def _inertial(segment: Segment) -> dict:
    return {"mass": segment.mass, "ipos": [0, 0, -segment.com], "inertia": cylinder_inertia(segment),
            "explicitinertial": True}


# ----------------------------------------------------------------------------- (I) motion efficiency
def wrist_jacobian(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray) -> np.ndarray:
    """The wrist's translational Jacobian (..., 3, 4) over the shoulder's angular velocity (3) and the
    elbow's rate: v = w x (P_w - P_s) + qd_e a_e x (P_w - P_e), a_e normal to the arm plane."""
    shoulder, elbow, wrist = np.broadcast_arrays(*(np.asarray(p, float) for p in (shoulder, elbow, wrist)))
    r, fore = wrist - shoulder, wrist - elbow
    a_elbow = _unit(np.cross(elbow - shoulder, fore))
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    zero = np.zeros_like(x)
    minus_r_cross = np.stack([np.stack([zero, z, -y], -1), np.stack([-z, zero, x], -1),
                              np.stack([y, -x, zero], -1)], -2)   # w x r = -[r]x w
    return np.concatenate([minus_r_cross, np.cross(a_elbow, fore)[..., None]], axis=-1)


def motion_efficiency(shoulder: np.ndarray, elbow: np.ndarray, wrist: np.ndarray,
                      target: np.ndarray = MOUTH) -> np.ndarray:
    """002 2.4.1's motion efficiency (...,): |projection| of the unit longest principal axis of the
    wrist's manipulability ellipsoid (J J^T) on the direction from the wrist to the virtual target."""
    jac = wrist_jacobian(shoulder, elbow, wrist)
    _, vectors = np.linalg.eigh(jac @ np.swapaxes(jac, -1, -2))
    return np.abs(_dot(vectors[..., :, -1], _unit(np.asarray(target, float) - np.asarray(wrist, float))))


def max_motion_efficiency_swivel(shoulder: np.ndarray, wrist: np.ndarray, arm: ArmGeometry,
                                 target: np.ndarray = MOUTH, coarse: float = np.deg2rad(1.0),
                                 fine: float = SEARCH_STEP) -> np.ndarray:
    """(I) The swivel (n,) of maximum motion efficiency toward ``target`` for each wrist position (n, 3):
    a search over the whole circle at ``coarse`` steps, refined at ``fine`` steps about the best.

    With the shoulder's Jacobian over its angular velocity the ellipsoid's longest axis lies in the arm
    plane, tilted from the shoulder-wrist axis by an angle that does not depend on phi, so the optimum
    puts the elbow on the plane (P_s, P_w, P_m) (002 2.4.1, Fig. 6), on the side where the tilt adds to
    the projection (tests/test_swivel.py holds the search to that)."""
    shoulder = np.broadcast_to(np.asarray(shoulder, float), np.shape(wrist))
    best = _best_swivel(shoulder, wrist, np.arange(-np.pi, np.pi, coarse)[None], arm, target)
    grid = best[:, None] + np.arange(-coarse, coarse + fine / 2, fine)[None]
    return wrap(_best_swivel(shoulder, wrist, grid, arm, target))


def _best_swivel(shoulder, wrist, phis, arm, target):
    elbows = elbow_from_swivel(shoulder[:, None], wrist[:, None], phis, arm.upper.length, arm.lower.length)
    score = motion_efficiency(shoulder[:, None], elbows, wrist[:, None], target)
    return np.take_along_axis(np.broadcast_to(phis, score.shape), np.argmax(score, axis=1)[:, None], 1)[:, 0]


# ----------------------------------------------------------------------------- (II) and (III): local search
def joint_work(torque_start: np.ndarray, torque_end: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """The work W_i of each joint over a step (002 eqs. 51-52), torques varying linearly with the angle.

    Without a sign change (eq. 51) it is the trapezoid (T_k + T_k+1) dq / 2. With one (eq. 52) it is
    (|dq| - h) T_k+1 / 2 - h T_k / 2, h = |T_k| |dq| / |T_k+1 - T_k| the angle to the zero crossing: both
    lobes count with the sign of T_k+1, so |W_i| is the unsigned area, the positive and the negative work
    both a cost, where the net work would let them cancel."""
    t0, t1, dq = np.broadcast_arrays(*(np.asarray(x, float) for x in (torque_start, torque_end, dq)))
    abs_dq = np.abs(dq)
    h = np.abs(t0) * abs_dq / np.maximum(np.abs(t1 - t0), 1e-300)
    crossing = t0 * t1 < 0
    return np.where(crossing, (abs_dq - h) * t1 / 2 - h * t0 / 2, (t0 + t1) * dq / 2)


class ArmPath(NamedTuple):
    """Shoulder and wrist centres along a movement, sampled every ``dt`` s: the task the arm's
    redundancy resolution is given (002 2.4.3: 'the expected positions of the wrist and the shoulder')."""

    shoulder: np.ndarray   # (n, 3)
    wrist: np.ndarray      # (n, 3)
    dt: float


def resample_path(shoulder: np.ndarray, wrist: np.ndarray, dt: float, period: float = SEARCH_PERIOD) -> ArmPath:
    """Samples every ``dt`` s, linearly interpolated to ``period`` (the search's 10 ms; dt must be a whole
    number of periods): sample k of the input is sample k dt / period of the result."""
    ratio = int(round(dt / period))
    if ratio < 1 or abs(ratio * period - dt) > 1e-9:
        raise ValueError(f"the sample time ({dt} s) must be a whole number of search periods ({period} s)")
    n = len(wrist)
    s = np.arange((n - 1) * ratio + 1) / ratio
    k = np.minimum(s.astype(int), n - 2)
    frac = (s - k)[:, None]

    def interpolate(p):
        p = np.asarray(p, float)
        return p[k] + frac * (p[k + 1] - p[k]) if n > 1 else p.copy()
    return ArmPath(interpolate(shoulder), interpolate(wrist), period)


class MinJointAngleChange:
    """(III) 002 eq. 54: the candidate whose four joint angles are nearest (Euclidean norm, radians) to
    the current ones."""

    def start(self, angles: np.ndarray) -> None:
        self.angles = angles

    def evaluate(self, candidates: np.ndarray) -> np.ndarray:
        self._candidates = candidates
        return np.linalg.norm(wrap(candidates - self.angles), axis=-1)

    def accept(self, index: int) -> None:
        self.angles = self._candidates[index]


class MinJointWork:
    """(II) 002 eqs. 51-53: the candidate of least sum over the four joints of |W_i| over the step, the
    torques from :class:`ArmDynamics` with the velocity and acceleration of the candidate step (backward
    differences at the search period); the step starts from the current state and torques."""

    def __init__(self, dynamics: ArmDynamics, dt: float):
        self.dynamics, self.dt = dynamics, dt

    def start(self, angles: np.ndarray) -> None:
        self.angles, self.velocity = angles, np.zeros(N_JOINTS)
        self.torque = self.dynamics.torques(angles, self.velocity, np.zeros(N_JOINTS))[0]

    def evaluate(self, candidates: np.ndarray) -> np.ndarray:
        dq = wrap(candidates - self.angles)
        velocity = dq / self.dt
        torque = self.dynamics.torques(candidates, velocity, (velocity - self.velocity) / self.dt)
        self._step = (candidates, velocity, torque)
        return np.abs(joint_work(self.torque, torque, dq)).sum(axis=-1)

    def accept(self, index: int) -> None:
        candidates, velocity, torque = self._step
        self.angles, self.velocity, self.torque = candidates[index], velocity[index], torque[index]


def search_offsets(half_width: float = SEARCH_HALF_WIDTH, step: float = SEARCH_STEP) -> np.ndarray:
    """The candidate changes of the swivel per search period, [-0.5, 0.5] deg by 0.1 deg, in order of
    size (0 first) so that a tie keeps the smaller change."""
    n = int(round(half_width / step))
    offsets = np.arange(-n, n + 1) * step
    return offsets[np.argsort(np.abs(offsets), kind="stable")]


def search_swivel_path(path: ArmPath, phi_start: float, arm: ArmGeometry, side: float,
                       criterion: MinJointAngleChange | MinJointWork) -> np.ndarray:
    """The swivel (n,) along ``path`` chosen step by step by ``criterion`` (II or III): from the measured
    ``phi_start``, each step picks phi(k+1) among phi(k) + :func:`search_offsets` (002 2.4.3)."""
    offsets = search_offsets()
    phis = np.empty(len(path.wrist))
    phis[0] = phi_start
    criterion.start(_angles(path.shoulder[0], path.wrist[0], np.array([phi_start]), arm, side)[0])
    for k in range(1, len(phis)):
        candidates = phis[k - 1] + offsets
        best = int(np.argmin(criterion.evaluate(_angles(path.shoulder[k], path.wrist[k], candidates, arm, side))))
        criterion.accept(best)
        phis[k] = candidates[best]
    return wrap(phis)


def _angles(shoulder, wrist, phis, arm, side):
    elbows = elbow_from_swivel(shoulder, wrist, phis, arm.upper.length, arm.lower.length)
    return shoulder_elbow_angles(shoulder, elbows, wrist, side)
