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

The composite score
-------------------
Per step t each term i has an error e_i,t >= 0 and a normalised score s_i,t = exp(-e_i,t / scale_i);
the step reward is r_t = sum_i w_i s_i,t / n_nominal with sum_i w_i = 1, so an episode's score
sum_t r_t lies in [0, 1], 1 for a perfect complete episode. A protective stop ends the episode: the
steps it never reaches give nothing, and the stop step's safety score is 0. The env calls
:func:`step_reward_terms` each step; :func:`episode_score` computes the same sums from whole-episode
arrays. Weights and scales: ``configs/score.yaml``. Per step, the env does::

    sig = sample_signals(desired=dt_now, master=p_m, slave_mapped=p_s_mapped, force=f, intended=x_int,
                         velocity=v)                      # shapes (3,) and (2, 3) for one step
    jerk = np.linalg.norm(desired_jerk(dt_history[-4:], dt)[-1])   # history of post-step DT samples
    terms = step_reward_terms(cfg, n_nominal=n, jerk=jerk, stopped=stopped, **sig)
    reward = sum(terms.values())                          # info["reward_<term>"] = terms[term]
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

MM_PER_M = 1000.0
DEG_PER_RAD = 180.0 / math.pi
MASTER, SLAVE = 0, 1  # arm index in (T, 2, 3) series, as bilateral_env.layout.ROLES
TERMS = ("tracking", "master_slave", "intention", "effort", "smoothness", "safety")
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
    series is zero whatever the period (the series is padded at rest, see :func:`desired_jerk`).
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

def desired_jerk(desired: Any, dt: float) -> np.ndarray:
    """Jerk vectors of the desired trajectory, (T, 3), m/s^3, from the backward 3rd difference.

    j_t = (p_t - 3 p_{t-1} + 3 p_{t-2} - p_{t-3}) / dt^3 uses only the last 4 samples, so the env can
    compute it causally each step (:func:`last_jerk`). It is exact for a cubic; for a general
    trajectory it is the jerk at t - 1.5 dt to O(dt^2). Before the first sample the trajectory is
    taken at rest at its first value (the robots start at rest), so the first three samples are
    defined too.
    """
    desired = _series("desired", desired, tail=(3,))
    padded = np.concatenate([np.repeat(desired[:1], 3, axis=0), desired])
    return _third_difference(padded[3:], padded[2:-1], padded[1:-2], padded[:-3], dt)


def last_jerk(p_t: np.ndarray, p_t1: np.ndarray, p_t2: np.ndarray, p_t3: np.ndarray, dt: float) -> float:
    """|j_t| of :func:`desired_jerk` from the last four samples p_t, p_{t-1}, p_{t-2}, p_{t-3} (the env's
    per-step smoothness; before the start the samples repeat the first, as desired_jerk pads)."""
    return float(_norm(_third_difference(p_t, p_t1, p_t2, p_t3, dt)))


def _third_difference(p_t, p_t1, p_t2, p_t3, dt: float) -> np.ndarray:
    return (p_t - 3 * p_t1 + 3 * p_t2 - p_t3) / dt ** 3


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (np.linalg.norm's checks cost more than the sum on a step)."""
    return np.sqrt(np.einsum("...i,...i->...", x, x))


def jerk_stats(desired: Any, dt: float) -> dict[str, float]:
    """RMS and peak of |jerk| of the desired trajectory, m/s^3."""
    magnitude = np.linalg.norm(desired_jerk(desired, dt), axis=-1)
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


# ---------------------------------------------------------------------------- the composite score

_FRACTION = bounds(0.0, 1.0)
_POSITIVE = bounds(0.0, open_lo=True)

@dataclass(frozen=True)
class ScoreWeights:
    """Weight w_i of each term; they sum to 1 (checked by ScoreConfig)."""

    tracking: float = field(metadata=_FRACTION)
    master_slave: float = field(metadata=_FRACTION)
    intention: float = field(metadata=_FRACTION)
    effort: float = field(metadata=_FRACTION)
    smoothness: float = field(metadata=_FRACTION)
    safety: float = field(metadata=_FRACTION)


@dataclass(frozen=True)
class ScoreScales:
    """The error at which a term's score s = exp(-e / scale) falls to 1/e."""

    tracking_mm: float = field(metadata=_POSITIVE)
    master_slave_mm: float = field(metadata=_POSITIVE)
    intention_mm: float = field(metadata=_POSITIVE)
    effort_n: float = field(metadata=_POSITIVE)
    smoothness_m_s3: float = field(metadata=_POSITIVE)


@dataclass(frozen=True)
class SafetyMargins:
    """Soft safety margins of the safety term (the watchdog's hard limits are the env's)."""

    safe_speed_m_s: float = field(metadata=_POSITIVE)  # affected hand, paper 002
    speed_excess_scale_m_s: float = field(metadata=_POSITIVE)
    force_soft_limit_n: float = field(metadata=_POSITIVE)
    force_excess_scale_n: float = field(metadata=_POSITIVE)


@dataclass(frozen=True)
class ScoreConfig:
    """Weights, scales and safety margins of the composite score (configs/score.yaml)."""

    weights: ScoreWeights
    scales: ScoreScales
    safety: SafetyMargins

    def __post_init__(self) -> None:
        total = sum(getattr(self.weights, term) for term in TERMS)
        if not math.isclose(total, 1.0, abs_tol=1e-9):
            raise ConfigError(f"ScoreConfig.weights: must sum to 1, got {total!r}")


def load_score_config(path: str | Path | None = None) -> ScoreConfig:
    """ScoreConfig from ``path`` (default: the shipped configs/score.yaml)."""
    return from_mapping(ScoreConfig, load_yaml(path or config_path("score.yaml")))


@functools.lru_cache(maxsize=1)
def _default_score_config() -> ScoreConfig:
    return load_score_config()


def sample_signals(*, desired: Any, master: Any, slave_mapped: Any, force: Any, intended: Any,
                   velocity: Any) -> dict[str, np.ndarray]:
    """The score's per-step signals (SI) from one sample or a series of samples.

    Shapes: positions (..., 3); per-arm force, intended path and velocity (..., 2, 3). Works on a
    single step (3,)/(2, 3) or a whole episode (T, 3)/(T, 2, 3). Returns master_err, ms_err (m),
    intention_err (m, mean of both arms), force_mean, force_peak (N, mean and max over the two
    handles) and affected_speed (m/s, the slave-side hand). The jerk comes from :func:`desired_jerk`.
    """
    desired, master, slave_mapped = (np.asarray(x, dtype=np.float64) for x in (desired, master, slave_mapped))
    force, intended, velocity = (np.asarray(x, dtype=np.float64) for x in (force, intended, velocity))
    handles = np.stack([master, slave_mapped], axis=-2)
    # All seven vectors whose lengths the signals are, normed in one go (the env calls this every step).
    vectors = np.concatenate([(desired - master)[..., None, :], (master - slave_mapped)[..., None, :],
                              intended - handles, force, velocity[..., SLAVE:SLAVE + 1, :]], axis=-2)
    lengths = _norm(vectors)   # (..., 7)
    return {
        "master_err": lengths[..., 0],
        "ms_err": lengths[..., 1],
        "intention_err": (lengths[..., 2] + lengths[..., 3]) / 2,
        "force_mean": (lengths[..., 4] + lengths[..., 5]) / 2,
        "force_peak": np.maximum(lengths[..., 4], lengths[..., 5]),
        "affected_speed": lengths[..., 6],
    }


def _positive_part(x: Any) -> Any:
    """max(x, 0) of a float (the env's step) or elementwise of an array (an episode)."""
    return max(x, 0.0) if isinstance(x, float) else np.maximum(np.asarray(x, dtype=np.float64), 0.0)


def _exp_neg(x: Any) -> Any:
    return math.exp(-x) if isinstance(x, float) else np.exp(-np.asarray(x, dtype=np.float64))


def safety_excess(cfg: ScoreConfig, affected_speed: Any, force_peak: Any) -> Any:
    """Dimensionless excess over the soft safety margins (configs/score.yaml, safety)."""
    s = cfg.safety
    speed_over = _positive_part(affected_speed - s.safe_speed_m_s) / s.speed_excess_scale_m_s
    force_over = _positive_part(force_peak - s.force_soft_limit_n) / s.force_excess_scale_n
    return speed_over + force_over


def term_scores(cfg: ScoreConfig, *, master_err: Any, ms_err: Any, intention_err: Any, force_mean: Any,
                force_peak: Any, jerk: Any, affected_speed: Any, stopped: Any) -> dict[str, Any]:
    """Normalised scores s_i = exp(-e_i / scale_i) in [0, 1] of each term, elementwise over steps.

    Inputs in SI: errors in m, forces in N, jerk magnitude in m/s^3, speed in m/s; ``stopped`` is
    True at a protective stop (its safety score is 0). Floats in, floats out (one step, plain math);
    arrays in, arrays out (an episode).
    """
    sc = cfg.scales
    errors_over_scale = {
        "tracking": master_err * MM_PER_M / sc.tracking_mm,
        "master_slave": ms_err * MM_PER_M / sc.master_slave_mm,
        "intention": intention_err * MM_PER_M / sc.intention_mm,
        "effort": force_mean / sc.effort_n,
        "smoothness": jerk / sc.smoothness_m_s3,
        "safety": safety_excess(cfg, affected_speed, force_peak),
    }
    scores = {term: _exp_neg(e) for term, e in errors_over_scale.items()}
    if isinstance(stopped, bool):
        scores["safety"] = 0.0 if stopped else scores["safety"]
    else:
        scores["safety"] = np.where(np.asarray(stopped, dtype=bool), 0.0, scores["safety"])
    return scores


def _check_nominal(n_nominal: int) -> None:
    if isinstance(n_nominal, bool) or not isinstance(n_nominal, int | np.integer) or n_nominal < 1:
        raise ValueError(f"n_nominal: must be a positive integer number of steps, got {n_nominal!r}")


def step_reward_terms(cfg: ScoreConfig, *, n_nominal: int, master_err: float, ms_err: float,
                      intention_err: float, force_mean: float, force_peak: float, jerk: float,
                      affected_speed: float, stopped: bool) -> dict[str, float]:
    """One step's weighted contributions w_i s_i / n_nominal; their sum is the step reward.

    The signals are those of :func:`sample_signals` for this step, ``jerk`` = |desired_jerk(last
    4 DT samples, dt)[-1]|, ``stopped`` whether the watchdog stopped this step.
    """
    _check_nominal(n_nominal)
    signals = {"master_err": master_err, "ms_err": ms_err, "intention_err": intention_err,
               "force_mean": force_mean, "force_peak": force_peak, "jerk": jerk,
               "affected_speed": affected_speed}
    for name, value in signals.items():
        if not math.isfinite(value):
            raise ValueError(f"{name}: must be finite, got {value!r}")
    scores = term_scores(cfg, stopped=bool(stopped), **{k: float(v) for k, v in signals.items()})
    return {term: getattr(cfg.weights, term) * scores[term] / n_nominal for term in TERMS}


def episode_score(cfg: ScoreConfig, *, n_nominal: int, master_err: Any, ms_err: Any, intention_err: Any,
                  force_mean: Any, force_peak: Any, jerk: Any, affected_speed: Any,
                  stopped: Any) -> dict[str, float]:
    """The episode's composite score and its per-term parts, from per-step arrays (T,).

    Equals the sum of :func:`step_reward_terms` over the steps: ``score`` in [0, 1] and
    ``score_<term>`` summing to it. An episode longer than ``n_nominal`` is refused (the score would
    exceed 1).
    """
    _check_nominal(n_nominal)
    signals = {"master_err": master_err, "ms_err": ms_err, "intention_err": intention_err,
               "force_mean": force_mean, "force_peak": force_peak, "jerk": jerk,
               "affected_speed": affected_speed, "stopped": stopped}
    arrays = {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in signals.items()}
    for name, a in arrays.items():
        _series(name, a, ndim=1)
    n_steps = _same_length(**arrays)
    if n_steps > n_nominal:
        raise ValueError(f"episode has {n_steps} steps, more than n_nominal = {n_nominal}")
    scores = term_scores(cfg, **arrays)
    parts = {f"score_{term}": float(np.sum(getattr(cfg.weights, term) * scores[term] / n_nominal))
             for term in TERMS}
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
    return rec


def record_step_signals(rec: Mapping[str, Any], dt: float) -> dict[str, np.ndarray]:
    """Per-step score signals (T,) of a validated record, exactly as the env computes them per step."""
    signals = sample_signals(desired=rec["desired"], master=rec["master"], slave_mapped=rec["slave_mapped"],
                             force=rec["force"], intended=rec["intended"], velocity=rec["velocity"])
    signals["jerk"] = np.linalg.norm(desired_jerk(rec["desired"], dt), axis=-1)
    stopped = np.zeros(len(rec["t"]), dtype=bool)
    stopped[-1] = rec["safety_stop"] is not None
    signals["stopped"] = stopped
    return signals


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
    speed = speed_stats(rec["velocity"][:, SLAVE], cfg.safety.safe_speed_m_s)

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
    out |= _movement_training_flat("affected", rec["arm_q_affected"], dt)
    out |= _movement_training_flat("unaffected", rec["arm_q_unaffected"], dt)
    out |= episode_score(cfg, n_nominal=rec["n_nominal"], **record_step_signals(rec, dt))
    return out
