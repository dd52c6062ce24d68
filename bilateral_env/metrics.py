"""The one shared metric module: paper 000's criteria, the measures beyond it, and the composite score.

Pure numpy (scipy.stats for the reports' correlations); imported by the env (its reward), the evaluation
runner and the reports.

Conventions
-----------
- Inputs are SI (m, s, N, rad); position series are arrays (T, 3), per-arm series (T, 2, 3) with the
  arms ordered (master, slave) as in :mod:`bilateral_env.layout`.
- An error between two position series is the Euclidean norm of the 3-D difference per sample; its
  RMS and maximum absolute value are taken over the episode and reported in mm. Paper 000 (III.C)
  names "RMS and maximum absolute value" but does not say how the three axes combine; the Euclidean
  norm is this project's choice (DESIGN.md, Conventions).
- Reported units are in the metric names: ``_mm``, ``_n``, ``_j``, ``_m_s``, ``_m_s3``, ``_deg_s``.

The episode record
------------------
:func:`episode_metrics` takes one dict per episode, one sample per env step (the post-step state):

    t                 (T,)      time of each sample, s, uniformly spaced
    reference         (T, 3)    reference trajectory RT, m; None in the self protocols (no reference)
    desired           (T, 3)    the master's desired trajectory DT (000 eq. 7), m
    master            (T, 3)    measured master handle position, m
    slave_mapped      (T, 3)    measured slave handle position mapped into the master's frame, m
    force             (T, 2, 3) force the patient applies on each handle (master, slave), N
    intended          (T, 2, 3) the patient's intended hand paths, slave mapped into the master frame, m
                                (passive protocol: the producer passes the reference for both arms)
    velocity          (T, 2, 3) handle velocities, m/s, each arm in the same frame as its force
    arm_q_affected    (T, n)    joint angles of the patient's affected arm (on the slave), rad
    arm_q_unaffected  (T, n)    joint angles of the unaffected arm (on the master), rad
    safety_stop       str|None  the watchdog's reason when the last step was a protective stop
    protocol          str       the protocol's name, carried into the result
    n_nominal         int       the exercise's nominal number of steps (the score's denominator)

Other keys are ignored (a record may carry gains or rewards for plotting).

The benchmark's score (issue 11)
--------------------------------
Errors in physical units first, per step t: tracking (mm, handles vs the reference), intention (mm,
handles vs the patient's intended paths), master_slave (mm), force (N, the patient's push on the
handles), jerk (m/s^3, of the handles' paths); all means over the two handles. Each family (passive,
active, self) weighs them (configs/score.yaml, with the reasons): the step's cost is
c_t = sum_i w_i e_i,t / scale_i, linear, so no term saturates, and the step reward is
r_t = -c_t / n_nominal. A protective stop also forfeits every step the episode does not reach, at
``stop_cost`` each (the gate). An episode's score sum_t r_t <= 0 is minus its mean cost over the
nominal length; 0 only for a perfect, complete episode. The env calls :func:`step_errors` and
:func:`step_reward_terms` each step; :func:`episode_score` computes the same sums from whole-episode
arrays. The benchmark normalises the family's scores between its references (benchmarks/benchmark.py).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bilateral_env.config import ConfigError, bounds, config_path, from_mapping, load_yaml
from bilateral_env.training import handle_weights

MM_PER_M = 1000.0
DEG_PER_RAD = 180.0 / math.pi
MASTER, SLAVE = 0, 1  # arm index in (T, 2, 3) series, as bilateral_env.layout.ROLES
# The score's error terms and their units (configs/score.yaml), and the env's reward terms (the
# errors' and the protective stop's forfeit): info["reward_<term>"] for TERMS, info["metric_<term>_<unit>"].
ERROR_UNITS = {"tracking": "mm", "intention": "mm", "master_slave": "mm", "force": "n", "jerk": "m_s3"}
ERROR_TERMS = tuple(ERROR_UNITS)
TERMS = (*ERROR_TERMS, "stop")
SAFE_SPEED_M_S = 0.15   # affected hand: spasticity-safe speed (002; ~30 deg/s on a 0.27-0.3 m arc)
PAPER_CRITERIA = ("master_rms_mm", "ms_rms_mm", "deviation_rms_mm")  # 000 Table 10's rows/columns
RECORD_KEYS = ("t", "reference", "desired", "master", "slave_mapped", "force", "intended", "velocity",
               "arm_q_affected", "arm_q_unaffected", "safety_stop", "protocol", "n_nominal")


# --------------------------------------------------------------------------------------- validation

def _series(name: str, x: Any, tail: tuple[int, ...] | None = None, ndim: int | None = None) -> np.ndarray:
    """``x`` as a finite float64 array with trailing shape ``tail`` (or ``ndim`` dims); ValueError if not."""
    arr = np.asarray(x, dtype=np.float64)
    if tail is not None and (arr.ndim != len(tail) + 1 or arr.shape[1:] != tail):
        raise ValueError(f"{name}: expected shape (T, {', '.join(map(str, tail))}), got {arr.shape}")
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name}: expected {ndim} dimensions, got shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: empty series")
    bad = ~np.isfinite(arr)
    if bad.any():
        first = int(np.argwhere(bad)[0][0])
        raise ValueError(f"{name}: contains NaN or inf (first at sample {first})")
    return arr


def _same_length(**series: np.ndarray) -> int:
    lengths = {name: len(a) for name, a in series.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"series have different numbers of samples: {lengths}")
    return next(iter(lengths.values()))


def sample_period(t: Any) -> float:
    """Sample period of a uniformly spaced time series, s; ValueError if not uniform and increasing.

    A single sample has no period; 1.0 is returned then, and every finite difference of a one-sample
    series is zero whatever the period (the series is padded at rest, see :func:`backward_jerk`).
    """
    t = _series("t", t, ndim=1)
    if len(t) < 2:
        return 1.0
    steps = np.diff(t)
    dt = (t[-1] - t[0]) / (len(t) - 1)
    if dt <= 0 or not np.allclose(steps, dt, rtol=1e-6, atol=0.0):
        raise ValueError(f"t: samples must be uniformly spaced and increasing, got steps from "
                         f"{steps.min()!r} to {steps.max()!r} s")
    return float(dt)


# ------------------------------------------------------------------- paper 000 criteria (III.C)

def error_norms(a: Any, b: Any, names: tuple[str, str] = ("a", "b")) -> np.ndarray:
    """Per-sample Euclidean norm |a - b| of two position series (T, 3), m."""
    a = _series(names[0], a, tail=(3,))
    b = _series(names[1], b, tail=(3,))
    if a.shape != b.shape:
        raise ValueError(f"{names[0]} {a.shape} and {names[1]} {b.shape} have different shapes")
    return np.linalg.norm(a - b, axis=-1)


def _rms_max_mm(norms_m: np.ndarray) -> dict[str, float]:
    """RMS and maximum absolute value (000 III.C) of per-sample error norms, converted to mm."""
    return {"rms": float(np.sqrt(np.mean(norms_m ** 2)) * MM_PER_M),
            "max": float(np.max(np.abs(norms_m)) * MM_PER_M)}


def error_stats_mm(a: Any, b: Any, names: tuple[str, str] = ("a", "b")) -> dict[str, float]:
    """RMS and max abs over the episode of the per-sample Euclidean error |a - b|, in mm."""
    return _rms_max_mm(error_norms(a, b, names))


def master_error_mm(desired: Any, master: Any) -> dict[str, float]:
    """000's master error: desired trajectory DT vs the measured master trajectory, mm."""
    return error_stats_mm(desired, master, ("desired", "master"))


def master_slave_error_mm(master: Any, slave_mapped: Any) -> dict[str, float]:
    """000's master-slave error: measured master vs measured slave mapped into the master frame, mm."""
    return error_stats_mm(master, slave_mapped, ("master", "slave_mapped"))


def trajectory_deviation_mm(reference: Any | None, master: Any) -> dict[str, float] | None:
    """000's trajectory deviation D: reference RT vs measured master, mm; None without a reference.

    The self protocols have no reference, so "there is no trajectory deviation" (000 III.C).
    """
    if reference is None:
        return None
    return error_stats_mm(reference, master, ("reference", "master"))


# ------------------------------------------------------------------- correlations (000 Table 10)

@dataclass(frozen=True)
class PearsonTable:
    """Pearson's r and two-sided p-values between criteria across subjects (000 Table 10 layout)."""

    criteria: tuple[str, ...]
    r: np.ndarray  # (k, k), rows and columns in `criteria` order; diagonal 1
    p: np.ndarray  # (k, k); diagonal 0

    def at(self, a: str, b: str) -> tuple[float, float]:
        """(r, p) between criteria ``a`` and ``b``."""
        i, j = self.criteria.index(a), self.criteria.index(b)
        return float(self.r[i, j]), float(self.p[i, j])


def pearson_table(data: Any, criteria: tuple[str, ...] = PAPER_CRITERIA) -> PearsonTable:
    """Pearson correlations (scipy.stats.pearsonr) between ``criteria`` across subjects.

    ``data`` maps each criterion name to per-subject values (a dict of arrays or a pandas DataFrame);
    000 Table 10 correlates the RMS master error, M-S error and deviation of the ten subjects.
    """
    columns = {c: _series(c, data[c], ndim=1) for c in criteria}
    n = _same_length(**columns)
    if n < 3:
        raise ValueError(f"need at least 3 subjects for a correlation, got {n}")
    for c, v in columns.items():
        if np.ptp(v) == 0:
            raise ValueError(f"{c}: constant across subjects, its correlation is undefined")
    from scipy.stats import pearsonr  # the reports' only need of scipy.stats: kept out of the env's import

    k = len(criteria)
    r, p = np.eye(k), np.zeros((k, k))
    for i in range(k):
        for j in range(i + 1, k):
            res = pearsonr(columns[criteria[i]], columns[criteria[j]])
            r[i, j] = r[j, i] = res.statistic
            p[i, j] = p[j, i] = res.pvalue
    return PearsonTable(tuple(criteria), r, p)


# ----------------------------------------------------------------------- beyond the paper: cooperation

def intention_error_norms(intended: Any, handles: Any) -> np.ndarray:
    """Per-sample, per-arm |intended hand path - measured handle|, (T, 2), m (slave mapped)."""
    intended = _series("intended", intended, tail=(2, 3))
    handles = _series("handles", handles, tail=(2, 3))
    if intended.shape != handles.shape:
        raise ValueError(f"intended {intended.shape} and handles {handles.shape} have different shapes")
    return np.linalg.norm(intended - handles, axis=-1)


def mechanical_work(force: Any, velocity: Any, dt: float) -> dict[str, float]:
    """The patient's mechanical work on one handle, W = integral of f . v dt, J (trapezoidal rule).

    Positive work: the patient drives the handle; negative: the robot drives the patient's hand. The
    positive and negative parts integrate max(P, 0) and min(P, 0) of the sampled power P = f . v, so
    they sum to the total.
    """
    force = _series("force", force, tail=(3,))
    velocity = _series("velocity", velocity, tail=(3,))
    _same_length(force=force, velocity=velocity)
    power = np.einsum("ti,ti->t", force, velocity)
    positive = float(np.trapezoid(np.maximum(power, 0.0), dx=dt))
    negative = float(np.trapezoid(np.minimum(power, 0.0), dx=dt))
    return {"total": positive + negative, "positive": positive, "negative": negative}


def interaction_effort(force: Any, velocity: Any, dt: float) -> dict[str, float]:
    """Mean and peak |f| per arm, N, and the patient's work on each handle, J; keys name arm and unit."""
    force = _series("force", force, tail=(2, 3))
    velocity = _series("velocity", velocity, tail=(2, 3))
    _same_length(force=force, velocity=velocity)
    out = {}
    for arm, name in ((MASTER, "master"), (SLAVE, "slave")):
        magnitude = np.linalg.norm(force[:, arm], axis=-1)
        work = mechanical_work(force[:, arm], velocity[:, arm], dt)
        out[f"force_{name}_mean_n"] = float(magnitude.mean())
        out[f"force_{name}_peak_n"] = float(magnitude.max())
        out[f"work_{name}_j"] = work["total"]
        out[f"work_{name}_pos_j"] = work["positive"]
        out[f"work_{name}_neg_j"] = work["negative"]
    return out


# ---------------------------------------------------------------------- beyond the paper: smoothness

def backward_jerk(path: Any, dt: float) -> np.ndarray:
    """Jerk vectors of a path (T, 3) (the desired trajectory, a hand's), m/s^3, from the backward 3rd difference.

    j_t = (p_t - 3 p_{t-1} + 3 p_{t-2} - p_{t-3}) / dt^3 uses only the last 4 samples, so the env can
    compute it causally each step (:func:`last_jerk`). It is exact for a cubic; for a general
    trajectory it is the jerk at t - 1.5 dt to O(dt^2). Before the first sample the trajectory is
    taken at rest at its first value (the robots start at rest), so the first three samples are
    defined too.
    """
    path = _series("path", path, tail=(3,))
    padded = np.concatenate([np.repeat(path[:1], 3, axis=0), path])
    return _third_difference(padded[3:], padded[2:-1], padded[1:-2], padded[:-3], dt)


def last_jerk(p_t: np.ndarray, p_t1: np.ndarray, p_t2: np.ndarray, p_t3: np.ndarray, dt: float) -> float:
    """|j_t| of :func:`backward_jerk` from the last four samples p_t, p_{t-1}, p_{t-2}, p_{t-3} (the env's
    per-step jerk; before the start the samples repeat the first, as backward_jerk pads)."""
    return float(_norm(_third_difference(p_t, p_t1, p_t2, p_t3, dt)))


def _third_difference(p_t, p_t1, p_t2, p_t3, dt: float) -> np.ndarray:
    return (p_t - 3 * p_t1 + 3 * p_t2 - p_t3) / dt ** 3


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (np.linalg.norm's checks cost more than the sum on a step)."""
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def jerk_stats(desired: Any, dt: float) -> dict[str, float]:
    """RMS and peak of |jerk| of the desired trajectory, m/s^3."""
    magnitude = np.linalg.norm(backward_jerk(desired, dt), axis=-1)
    return {"jerk_rms_m_s3": float(np.sqrt(np.mean(magnitude ** 2))),
            "jerk_peak_m_s3": float(magnitude.max())}


# --------------------------------------------------------------------------- beyond the paper: safety

def speed_stats(velocity: Any, safe_speed: float) -> dict[str, float]:
    """Peak hand speed, m/s, and the fraction of samples above the spasticity-safe bound (paper 002)."""
    speed = np.linalg.norm(_series("velocity", velocity, tail=(3,)), axis=-1)
    return {"peak_m_s": float(speed.max()), "frac_above_safe": float(np.mean(speed > safe_speed))}


# ----------------------------------------------------- paper 002 movement-training measures (56-63)

def five_point_velocity(q: Any, dt: float) -> np.ndarray:
    """Joint velocity by the 5-point stencil of 002 eq. (60), (T - 4, n), at samples 2..T-3.

    (-q_{i+2} + 8 q_{i+1} - 8 q_{i-1} + q_{i-2}) / (12 T_s); exact for polynomials of degree <= 4.
    """
    q = _series("q", q, ndim=2)
    return (-q[4:] + 8 * q[3:-1] - 8 * q[1:-3] + q[:-4]) / (12 * dt)


def five_point_acceleration(q: Any, dt: float) -> np.ndarray:
    """Joint acceleration by the 5-point stencil of 002 eq. (61), (T - 4, n), at samples 2..T-3.

    (-q_{i+2} + 16 q_{i+1} - 30 q_i + 16 q_{i-1} - q_{i-2}) / (12 T_s^2); exact for degree <= 5.
    Eq. (61) is printed with 12 T_s in the denominator; the stencil's second derivative needs T_s^2
    (the printed form is not an acceleration dimensionally), so T_s^2 is used.
    """
    q = _series("q", q, ndim=2)
    return (-q[4:] + 16 * q[3:-1] - 30 * q[2:-2] + 16 * q[1:-3] - q[:-4]) / (12 * dt ** 2)


def rms_per_joint(rates: np.ndarray) -> np.ndarray:
    """RMS over samples of each joint's rate, (n,): the square root in 002 eqs. (59)-(61).

    The sum runs over the samples where the 5-point stencil fits (the paper does not say how its
    ends are handled), and 1/n counts those samples.
    """
    return np.sqrt(np.mean(rates ** 2, axis=0))


def joint_proportions(rms: np.ndarray) -> np.ndarray:
    """002 eq. (62): each joint's RMS over the sum over joints, so the proportions sum to 1 (eq. 57).

    NaN when no joint moves (0/0).
    """
    total = rms.sum()
    return rms / total if total > 0 else np.full_like(rms, np.nan)


def intensity(rms: np.ndarray) -> float:
    """002 eq. (63): I = (1/n_joints) sum_j RMS_j (the paper's arm has 7 joints)."""
    return float(np.mean(rms))


def movement_training_measures(q: Any, dt: float) -> dict[str, np.ndarray | float]:
    """Paper 002's measures (eqs. 60-63) of one arm's joint angles q (T, n), rad.

    Returns per-joint RMS velocity (rad/s) and acceleration (rad/s^2), their joint proportions and
    intensities. Needs T >= 5 samples for the 5-point stencils; ValueError otherwise.
    """
    q = _series("q", q, ndim=2)
    if len(q) < 5:
        raise ValueError(f"q: the 5-point stencils need at least 5 samples, got {len(q)}")
    out: dict[str, np.ndarray | float] = {}
    for kind, rates in (("vel", five_point_velocity(q, dt)), ("acc", five_point_acceleration(q, dt))):
        rms = rms_per_joint(rates)
        out[f"{kind}_rms"] = rms
        out[f"{kind}_proportions"] = joint_proportions(rms)
        out[f"{kind}_intensity"] = intensity(rms)
    return out


def range_of_motion_deg(q: Any) -> np.ndarray:
    """Each joint's range of motion over an episode, deg (n,): max - min of its angle (002 section 3's
    "range of motion", the measure in which bilateral training outdid unilateral)."""
    q = _series("q", q, ndim=2)
    return np.ptp(q, axis=0) * DEG_PER_RAD


def _movement_training_flat(prefix: str, q: np.ndarray, dt: float) -> dict[str, float]:
    """Flat, degree-unit form of :func:`movement_training_measures`; NaN when T < 5."""
    n_joints = q.shape[1]
    if len(q) < 5:
        measures = {f"{k}_rms": np.full(n_joints, np.nan) for k in ("vel", "acc")}
        measures |= {f"{k}_proportions": np.full(n_joints, np.nan) for k in ("vel", "acc")}
        measures |= {f"{k}_intensity": np.nan for k in ("vel", "acc")}
    else:
        measures = movement_training_measures(q, dt)
    out = {}
    for kind, unit in (("vel", "deg_s"), ("acc", "deg_s2")):
        for j in range(n_joints):
            out[f"{prefix}_{kind}_rms_{unit}_q{j}"] = float(measures[f"{kind}_rms"][j] * DEG_PER_RAD)
            out[f"{prefix}_{kind}_proportion_q{j}"] = float(measures[f"{kind}_proportions"][j])
        out[f"{prefix}_{kind}_intensity_{unit}"] = float(measures[f"{kind}_intensity"] * DEG_PER_RAD)
    return out


# ---------------------------------------------------------------------------- the benchmark's score

_FRACTION = bounds(0.0, 1.0)
_POSITIVE = bounds(0.0, open_lo=True)


@dataclass(frozen=True)
class TermWeights:
    """Weight w_i of each error term in one family's score; they sum to 1 (checked by ScoreConfig)."""

    tracking: float = field(default=0.0, metadata=_FRACTION)
    intention: float = field(default=0.0, metadata=_FRACTION)
    master_slave: float = field(default=0.0, metadata=_FRACTION)
    force: float = field(default=0.0, metadata=_FRACTION)
    jerk: float = field(default=0.0, metadata=_FRACTION)


@dataclass(frozen=True)
class TermScales:
    """The error that costs one unit (configs/score.yaml: what each is and why)."""

    tracking_mm: float = field(metadata=_POSITIVE)
    intention_mm: float = field(metadata=_POSITIVE)
    master_slave_mm: float = field(metadata=_POSITIVE)
    force_n: float = field(metadata=_POSITIVE)
    jerk_m_s3: float = field(metadata=_POSITIVE)


@dataclass(frozen=True)
class ScoreConfig:
    """configs/score.yaml: per family the weights of the error terms, their scales, the stop's cost."""

    families: dict[str, TermWeights]
    scales: TermScales
    stop_cost: float = field(metadata=_POSITIVE)
    # v2 (score_v2.yaml): each step a hand's force is above this comfort force costs that force again
    # (the force term counts the time above comfort beside the mean); None: the mean force alone.
    force_comfort_n: float | None = field(default=None, metadata=_POSITIVE)

    def __post_init__(self) -> None:
        for family, weights in self.families.items():
            total = sum(getattr(weights, term) for term in ERROR_TERMS)
            if not math.isclose(total, 1.0, abs_tol=1e-9):
                raise ConfigError(f"score.yaml: the weights of family {family!r} must sum to 1, got {total!r}")

    def weights(self, family: str) -> TermWeights:
        if family not in self.families:
            raise ConfigError(f"score.yaml: no weights for family {family!r}; families: {sorted(self.families)}")
        return self.families[family]


def load_score_config(path: str | Path | None = None) -> ScoreConfig:
    """ScoreConfig from ``path`` (default: the shipped configs/score.yaml)."""
    return from_mapping(ScoreConfig, load_yaml(path or config_path("score.yaml")), "score.yaml")


@functools.lru_cache(maxsize=1)
def _default_score_config() -> ScoreConfig:
    return load_score_config()


# Each patient's score: the paper's and the adaptive patient's (v0, v1) score.yaml; the spastic
# patient's (v2) score_v2.yaml, reviewed once before any policy was scored on it (issue 20).
SCORE_FILES = {"paper": "score.yaml", "adaptive": "score.yaml", "spastic": "score_v2.yaml"}


def score_config_of(env_id: str) -> ScoreConfig:
    """The score of a bilateral env id's patient (its version suffix)."""
    from bilateral_env import BEHAVIOUR_OF_VERSION, patient_of

    return score_config_for(BEHAVIOUR_OF_VERSION[patient_of(env_id)])


@functools.lru_cache(maxsize=4)
def score_config_for(behaviour: str) -> ScoreConfig:
    """The shipped score of a patient behaviour (protocols.BEHAVIOURS)."""
    if behaviour not in SCORE_FILES:
        raise ValueError(f"no score for behaviour {behaviour!r}; behaviours: {sorted(SCORE_FILES)}")
    name = SCORE_FILES[behaviour]
    return from_mapping(ScoreConfig, load_yaml(config_path(name)), name)


def step_errors(*, reference: Any | None, master: Any, slave_mapped: Any, intended: Any, force: Any,
                jerk: Any, handle_weights: tuple[float, float] = (0.5, 0.5),
                force_comfort: float | None = None) -> dict[str, Any]:
    """The score's errors in physical units (ERROR_UNITS) of one step or of a series of steps.

    Shapes: positions (..., 3), intended paths and forces per handle (..., 2, 3), the hands' jerk
    magnitudes (..., 2) (:func:`backward_jerk` of each handle's path). ``reference`` None (the self
    protocols) gives a tracking error of 0. Each error is the mean over the two handles weighted by
    ``handle_weights`` (master, slave; bilateral_env.training.handle_weights: both alike, or the
    affected hand only in unilateral training), the slave's mapped into the master's frame, except
    master_slave, which is their distance. With ``force_comfort`` (N) also ``force_above``: the hands'
    weighted share above that force (ScoreConfig.force_comfort_n).
    """
    w_master, w_slave = handle_weights
    master, slave_mapped = np.asarray(master, np.float64), np.asarray(slave_mapped, np.float64)
    handles = np.stack([master, slave_mapped], axis=-2)
    vectors = [np.asarray(intended, np.float64) - handles, np.asarray(force, np.float64),
               (master - slave_mapped)[..., None, :]]
    if reference is not None:
        vectors.append(np.asarray(reference, np.float64)[..., None, :] - handles)
    lengths = _norm(np.concatenate(vectors, axis=-2))   # (..., 5 or 7), normed in one go
    def per_hand(master_value, slave_value):   # (a + b) / 2, bit for bit, under equal weights
        return w_master * master_value + w_slave * slave_value

    tracking = per_hand(lengths[..., 5], lengths[..., 6]) if reference is not None else np.zeros_like(lengths[..., 0])
    jerk = np.asarray(jerk, np.float64)
    errors = {"tracking": tracking * MM_PER_M, "intention": per_hand(lengths[..., 0], lengths[..., 1]) * MM_PER_M,
              "master_slave": lengths[..., 4] * MM_PER_M, "force": per_hand(lengths[..., 2], lengths[..., 3]),
              "jerk": per_hand(jerk[..., 0], jerk[..., 1])}
    if force_comfort is not None:
        above = (lengths[..., 2:4] > force_comfort).astype(np.float64)
        errors["force_above"] = per_hand(above[..., 0], above[..., 1])
    return errors


def _term_error(cfg: ScoreConfig, term: str, errors: Mapping[str, Any]) -> Any:
    """The error a term costs: the force's with its time above comfort (score v2), else as measured."""
    if term == "force" and cfg.force_comfort_n is not None:
        if "force_above" not in errors:
            raise ValueError("this score counts the time above the comfort force: give step_errors force_comfort")
        return np.asarray(errors["force"], np.float64) + cfg.force_comfort_n * np.asarray(errors["force_above"])
    return errors[term]


def _check_nominal(n_nominal: int) -> None:
    if isinstance(n_nominal, bool) or not isinstance(n_nominal, int | np.integer) or n_nominal < 1:
        raise ValueError(f"n_nominal: must be a positive integer number of steps, got {n_nominal!r}")


def _scale(cfg: ScoreConfig, term: str) -> float:
    return getattr(cfg.scales, f"{term}_{ERROR_UNITS[term]}")


def step_reward_terms(cfg: ScoreConfig, family: str, errors: Mapping[str, float], *, n_nominal: int,
                      step: int, stopped: bool) -> dict[str, float]:
    """One step's reward terms -w_i e_i / (scale_i n_nominal), and at a protective stop the forfeit of
    every step not reached, -stop_cost (n_nominal - step) / n_nominal; their sum is the step reward.
    ``step`` counts from 1; ``errors`` are :func:`step_errors` of this step (floats)."""
    _check_nominal(n_nominal)
    weights = cfg.weights(family)
    terms = {}
    for term in ERROR_TERMS:
        value = float(_term_error(cfg, term, errors))
        if not math.isfinite(value):
            raise ValueError(f"{term} error: must be finite, got {value!r}")
        terms[term] = -getattr(weights, term) * value / _scale(cfg, term) / n_nominal
    terms["stop"] = -cfg.stop_cost * (n_nominal - step) / n_nominal if stopped else 0.0
    return terms


def episode_score(cfg: ScoreConfig, family: str, errors: Mapping[str, Any], *, n_nominal: int,
                  stopped: bool) -> dict[str, float]:
    """The episode's score and its parts from per-step error arrays (T,): the sum of
    :func:`step_reward_terms` over its steps, ``score`` <= 0 and ``score_<term>`` summing to it.
    ``stopped``: whether its last step was a protective stop. More than ``n_nominal`` steps is refused."""
    _check_nominal(n_nominal)
    arrays = {term: _series(term, np.atleast_1d(np.asarray(_term_error(cfg, term, errors), np.float64)), ndim=1)
              for term in ERROR_TERMS}
    n_steps = _same_length(**arrays)
    if n_steps > n_nominal:
        raise ValueError(f"episode has {n_steps} steps, more than n_nominal = {n_nominal}")
    weights = cfg.weights(family)
    parts = {f"score_{term}": -float(np.sum(getattr(weights, term) * arrays[term] / _scale(cfg, term) / n_nominal))
             for term in ERROR_TERMS}
    parts["score_stop"] = -cfg.stop_cost * (n_nominal - n_steps) / n_nominal if stopped else 0.0
    return {"score": sum(parts.values()), **parts}


# ------------------------------------------------------------------------------- episode metrics

def _validated_record(record: Mapping[str, Any]) -> dict[str, Any]:
    """The record's arrays as float64, with shapes, lengths and finiteness checked."""
    missing = [k for k in RECORD_KEYS if k not in record]
    if missing:
        raise ValueError(f"episode record is missing key(s) {missing}")
    rec: dict[str, Any] = {"t": _series("t", record["t"], ndim=1)}
    for key in ("desired", "master", "slave_mapped"):
        rec[key] = _series(key, record[key], tail=(3,))
    for key in ("force", "intended", "velocity"):
        rec[key] = _series(key, record[key], tail=(2, 3))
    for key in ("arm_q_affected", "arm_q_unaffected"):
        rec[key] = _series(key, record[key], ndim=2)
    rec["reference"] = (None if record["reference"] is None
                        else _series("reference", record["reference"], tail=(3,)))
    arrays = {k: v for k, v in rec.items() if v is not None}
    _same_length(**arrays)
    for key in ("safety_stop", "protocol"):
        value = record[key]
        if not (isinstance(value, str) or (key == "safety_stop" and value is None)):
            raise ValueError(f"{key}: expected a string{' or None' if key == 'safety_stop' else ''}, "
                             f"got {value!r}")
    _check_nominal(record["n_nominal"])
    rec |= {k: record[k] for k in ("safety_stop", "protocol", "n_nominal")}
    rec["mode"] = record.get("mode", "bilateral")   # records from before 002's modes are bilateral
    handle_weights(rec["mode"])                      # validates it
    return rec


def record_errors(rec: Mapping[str, Any], dt: float, force_comfort: float | None = None) -> dict[str, np.ndarray]:
    """Per-step score errors (T,) of a validated record, exactly as the env computes them per step."""
    jerk = np.stack([np.linalg.norm(backward_jerk(rec[key], dt), axis=-1) for key in ("master", "slave_mapped")],
                    axis=-1)
    return step_errors(reference=rec["reference"], master=rec["master"], slave_mapped=rec["slave_mapped"],
                       intended=rec["intended"], force=rec["force"], jerk=jerk,
                       handle_weights=handle_weights(rec["mode"]), force_comfort=force_comfort)


def _named_stats(prefix: str, stats_mm: dict[str, float] | None) -> dict[str, float]:
    if stats_mm is None:  # no reference: "no trajectory deviation" (000 III.C)
        return {f"{prefix}_rms_mm": math.nan, f"{prefix}_max_mm": math.nan}
    return {f"{prefix}_rms_mm": stats_mm["rms"], f"{prefix}_max_mm": stats_mm["max"]}


def episode_metrics(record: Mapping[str, Any], cfg: ScoreConfig | None = None) -> dict[str, Any]:
    """All metrics of one episode as a flat dict (keys carry units); the record is described above.

    Paper 000: master_*, ms_*, deviation_* (NaN without a reference). Beyond it: intention error per
    arm, force and work per arm, jerk of DT, the affected arm's speed, safety stops, paper 002's
    measures of both patient arms (NaN below 5 samples), and the composite score with its terms.
    """
    cfg = cfg or _default_score_config()
    rec = _validated_record(record)
    dt = sample_period(rec["t"])
    handles = np.stack([rec["master"], rec["slave_mapped"]], axis=1)
    intention = intention_error_norms(rec["intended"], handles)
    speed = speed_stats(rec["velocity"][:, SLAVE], SAFE_SPEED_M_S)

    out: dict[str, Any] = {"protocol": rec["protocol"], "n_steps": len(rec["t"]),
                           "duration_s": len(rec["t"]) * dt}
    out |= _named_stats("master", master_error_mm(rec["desired"], rec["master"]))
    out |= _named_stats("ms", master_slave_error_mm(rec["master"], rec["slave_mapped"]))
    out |= _named_stats("deviation", trajectory_deviation_mm(rec["reference"], rec["master"]))
    out |= _named_stats("intention_master", _rms_max_mm(intention[:, MASTER]))
    out |= _named_stats("intention_slave", _rms_max_mm(intention[:, SLAVE]))
    out |= interaction_effort(rec["force"], rec["velocity"], dt)
    out |= jerk_stats(rec["desired"], dt)
    out |= {"affected_speed_peak_m_s": speed["peak_m_s"],
            "affected_speed_frac_above_safe": speed["frac_above_safe"]}
    out |= {"safety_stops": int(rec["safety_stop"] is not None), "safety_stop_reason": rec["safety_stop"]}
    out |= {f"affected_rom_deg_q{j}": float(v) for j, v in enumerate(range_of_motion_deg(rec["arm_q_affected"]))}
    out |= _movement_training_flat("affected", rec["arm_q_affected"], dt)
    out |= _movement_training_flat("unaffected", rec["arm_q_unaffected"], dt)
    errors = record_errors(rec, dt, cfg.force_comfort_n)
    out |= {f"metric_{term}_{unit}": float(np.mean(errors[term])) for term, unit in ERROR_UNITS.items()}
    out |= episode_score(cfg, family_of(rec["protocol"]), errors, n_nominal=rec["n_nominal"],
                         stopped=rec["safety_stop"] is not None)
    return out


def family_of(protocol: str) -> str:
    """The benchmark family of a protocol name (protocols.Protocol.family)."""
    from bilateral_env.protocols import get_protocol

    return get_protocol(protocol).family
