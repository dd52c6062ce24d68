"""Paper 004's upper-limb admittance (eq. 5) and its assistance levels (Table IV).

Eq. 5, q_d = q_p + qF / (k + c s), per joint of the arm model: the demand departs from the prescribed
movement q_p by the first-order lag x of the joint force qF (from the orthoses by eq. 6, arm_model).
c x' + k x = qF is integrated exactly over each 500 Hz tick with the force held (zero-order hold):
x <- e^(-k h / c) x + (1 - e^(-k h / c)) qF / k, stable for any positive k and c.

Table IV: the assistance value A scales the stiffness, k = A k_high, "low" is A = 0.1 (10 % of the
high stiffness), the damping c is constant. Table IV's key lists d1, d2 and theta3-theta5; theta6
(elbow, the DoF of case 3) is given theta3-theta5's values (004 is silent; stated assumption).

The scheduler's action is per-joint (damping, stiffness) in [-1, 1], mapped geometrically like
admittance.py's: k = k_high r_lo (r_hi / r_lo)^((u + 1) / 2) over the ratio range of ipam.yaml, so that
equal steps of u are equal ratios. For theta3-theta6, with the shipped range [0.01, 1] for k, A = 1 is
u = +1 and A = 0.1 (Table IV's low) is u = 0; with [0.5, 2] for c, Table IV's c is u = 0.

The shoulder's translations d1, d2 take k over [0.5, 1] of Table IV's 10 000 N/m. Table IV's key gives
them k = 10 000 N/m with no factor A (only theta3-theta5 have k = 3 A N m/deg), and its three cases keep
every DoF but shoulder and elbow flexion at "High: A = 1": in 004 the shoulder girdle is never made
compliant. Down to 1 % (100 N/m) the arm's weight on d1 (qF_d1 up to 120 N on hand-to-mouth, measured)
would move the demand by F / k = 1.2 m, against the demand's bound and at once faster than the
watchdog's 0.2 m/s; at 0.5 the deviation stays within F / k = 24 mm, about 004 VI's +-20 mm of
shoulder translation. The demand's speed is bounded besides (loop.bounded_demand).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..config import ConfigError, bounds
from .arm_model import ELBOW, N_JOINTS, PRISMATIC, SHOULDER_FLEXION

PER_DEG = 180.0 / math.pi   # (N m / deg) * PER_DEG = N m / rad
TABLE_IV_CASES = {           # 004 Table IV: A per joint (shoulder flexion theta4, elbow flexion theta6)
    1: {"shoulder": 1.0, "elbow": 1.0},
    2: {"shoulder": 0.1, "elbow": 1.0},
    3: {"shoulder": 1.0, "elbow": 0.1},
}
LOW_ASSISTANCE = 0.1         # 004 IV.A.2: k at 10 % of the high value


@dataclass(frozen=True)
class AssistanceConfig:
    """ipam.yaml ``assistance``: Table IV at A = 1 in 004's units, and the action's gain ranges."""

    damping_high: tuple[float, ...] = field(metadata=bounds(0.0, 1e5, open_lo=True))    # N s/m | N m s/deg
    stiffness_high: tuple[float, ...] = field(metadata=bounds(0.0, 1e6, open_lo=True))  # N/m | N m/deg
    stiffness_ratio_range: tuple[float, float] = field(metadata=bounds(0.0, 10.0, open_lo=True))
    damping_ratio_range: tuple[float, float] = field(metadata=bounds(0.0, 100.0, open_lo=True))
    # d1, d2 (the shoulder's translations) have a stiffness range of their own (module docstring).
    translation_stiffness_ratio_range: tuple[float, float] = field(metadata=bounds(0.0, 10.0, open_lo=True))

    def __post_init__(self) -> None:
        for name in ("damping_high", "stiffness_high"):
            if len(getattr(self, name)) != N_JOINTS:
                raise ConfigError(f"ipam.yaml: assistance.{name} needs {N_JOINTS} values (one per joint)")
        for name in ("stiffness_ratio_range", "damping_ratio_range", "translation_stiffness_ratio_range"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ConfigError(f"ipam.yaml: assistance.{name} must be increasing, got [{lo}, {hi}]")

    def si(self) -> tuple[np.ndarray, np.ndarray]:
        """(c_high, k_high) per joint in SI (N s/m, N/m; N m s/rad, N m/rad)."""
        scale = np.where(PRISMATIC, 1.0, PER_DEG)
        return np.asarray(self.damping_high) * scale, np.asarray(self.stiffness_high) * scale

    def ratio_ranges(self) -> tuple[np.ndarray, np.ndarray]:
        """(damping, stiffness) ratio ranges per joint, each (2, 6): row 0 the low end, row 1 the high."""
        trans, col = np.asarray(PRISMATIC)[None, :], lambda pair: np.asarray(pair, float)[:, None]
        return (np.repeat(col(self.damping_ratio_range), N_JOINTS, axis=1),
                np.where(trans, col(self.translation_stiffness_ratio_range), col(self.stiffness_ratio_range)))

    def table_iv(self, assistance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(c, k) for an assistance value A per joint (Table IV: k = A k_high, c constant)."""
        c_high, k_high = self.si()
        return c_high.copy(), k_high * np.asarray(assistance, float)

    @functools.cached_property
    def _scales(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(high, lo, hi / lo), each (2, 6): rows damping, stiffness; from si() and ratio_ranges() once
        (gains run every env step; read only, never handed out)."""
        (c_high, k_high), (c_range, k_range) = self.si(), self.ratio_ranges()
        lo = np.stack([c_range[0], k_range[0]])
        return np.stack([c_high, k_high]), lo, np.stack([c_range[1], k_range[1]]) / lo

    def gains(self, u_damping: np.ndarray, u_stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Denormalise the action's u in [-1, 1] per joint into (c, k), SI."""
        return self.action_gains(np.stack([np.asarray(u_damping, float), np.asarray(u_stiffness, float)]))

    def action_gains(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`gains` of u (2, 6), rows damping and stiffness (the action reshaped): geometric in u,
        c = c_high lo (hi / lo)^((u + 1) / 2), both gains in one pass of array operations."""
        g = geometric_gains(np.asarray(u, float), *self._scales)
        return g[0], g[1]

    def actions(self, damping: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`gains`; ValueError for gains outside the action's ranges."""
        (c_high, k_high), (c_range, k_range) = self.si(), self.ratio_ranges()
        return (_geometric_inverse(np.asarray(damping) / c_high, c_range, "damping"),
                _geometric_inverse(np.asarray(stiffness) / k_high, k_range, "stiffness"))


@dataclass(frozen=True)
class JointFuzzyRanges:
    """ipam.yaml ``fuzzy``: the joint-space fuzzy scheduler's input ranges per arm coordinate
    (controllers/joint_fuzzy.py): joint force at E = 1 (N | N m) and its rate at EC = 1 (N/s | N m/s)."""

    force_range: tuple[float, ...] = field(metadata=bounds(0.0, 1e4, open_lo=True))
    force_rate_range: tuple[float, ...] = field(metadata=bounds(0.0, 1e6, open_lo=True))

    def __post_init__(self) -> None:
        for name in ("force_range", "force_rate_range"):
            if len(getattr(self, name)) != N_JOINTS:
                raise ConfigError(f"ipam.yaml: fuzzy.{name} needs {N_JOINTS} values (one per joint)")


def case_assistance(case: int) -> np.ndarray:
    """A per joint of a Table IV test case: shoulder flexion (theta4) and elbow (theta6) as listed,
    the remaining DoFs high."""
    if case not in TABLE_IV_CASES:
        raise ValueError(f"Table IV has test cases {sorted(TABLE_IV_CASES)}, got {case!r}")
    a = np.ones(N_JOINTS)
    a[SHOULDER_FLEXION] = TABLE_IV_CASES[case]["shoulder"]
    a[ELBOW] = TABLE_IV_CASES[case]["elbow"]
    return a


def _geometric_inverse(ratio, range_: np.ndarray, name: str) -> np.ndarray:
    lo, hi = range_
    ratio = np.asarray(ratio, float)
    outside = (ratio < lo * (1 - 1e-12)) | (ratio > hi * (1 + 1e-12))
    if np.any(outside):
        j = int(np.flatnonzero(outside)[0])
        raise ValueError(f"{name} ratio {ratio[j]:.4g} of joint {j} is outside the action's range "
                         f"[{lo[j]:g}, {hi[j]:g}]")
    return 2.0 * np.log(ratio / lo) / np.log(hi / lo) - 1.0


@njit(cache=True)
def geometric_gains(u, high, lo, ratio):
    """high lo ratio^((u + 1) / 2) elementwise, each product in NumPy's order (the same values): one
    compiled call where the array expression was five NumPy calls, each a few us in an env step."""
    g = np.empty(u.shape)
    for i in range(u.shape[0]):
        for j in range(u.shape[1]):
            g[i, j] = high[i, j] * (lo[i, j] * ratio[i, j] ** ((u[i, j] + 1.0) / 2.0))
    return g


@njit(cache=True, inline='always')
def admittance_tick(x, force, damping, stiffness, h):
    """One exact ZOH step of c x' + k x = qF per joint (004 eq. 5's lag): the new deviation x of the
    demand from the prescribed movement. k = 0 (a pure damper, the robots passive) is the limit
    x + h qF / c."""
    out = np.empty_like(x)
    for j in range(x.shape[0]):
        out[j] = admittance_joint(x[j], force[j], damping[j], stiffness[j], h)
    return out


@njit(cache=True, inline='always')
def admittance_joint(x, force, c, k, h):
    """admittance_tick for one joint, on scalars (the iPAM loop's tick, without an array)."""
    if k == 0.0:
        return x + h * force / c
    decay = math.exp(-k * h / c)
    return decay * x + (1.0 - decay) * force / k


def step_response(t: np.ndarray, force: float, damping: float, stiffness: float) -> np.ndarray:
    """The analytic response of eq. 5 to a force step at t = 0: x(t) = F / k (1 - exp(-k t / c))."""
    return force / stiffness * (1.0 - np.exp(-stiffness * np.asarray(t, float) / damping))
