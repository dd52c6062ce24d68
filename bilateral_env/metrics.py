"""Paper 000's episode metrics and the measures beyond it, from an episode's saved series.

The score and the env's reward are bilateral_env/score.py, 002's movement measures bilateral_env/movement.py,
the series conventions (SI inputs, Euclidean errors, units in the names) bilateral_env/series.py;
:func:`episode_metrics` gathers them all for one episode. Pure numpy; imported by the evaluation runner
and the reports (the statistics across episodes, 000 Table 10's correlations included, are engine/stats.py).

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
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from bilateral_env.movement import movement_training_flat, range_of_motion_deg
from bilateral_env.score import (
    ERROR_UNITS,
    ScoreConfig,
    backward_jerk,
    check_nominal,
    default_score_config,
    episode_score,
    family_of,
    record_errors,
)
from bilateral_env.series import MASTER, MM_PER_M, SLAVE, checked_series, same_length, sample_period
from bilateral_env.training_modes import handle_weights

SAFE_SPEED_M_S = 0.15   # affected hand: spasticity-safe speed (002; ~30 deg/s on a 0.27-0.3 m arc)
RECORD_KEYS = ("t", "reference", "desired", "master", "slave_mapped", "force", "intended", "velocity",
               "arm_q_affected", "arm_q_unaffected", "safety_stop", "protocol", "n_nominal")


# ------------------------------------------------------------------- paper 000 criteria (III.C)

def error_norms(a: Any, b: Any, names: tuple[str, str] = ("a", "b")) -> np.ndarray:
    """Per-sample Euclidean norm |a - b| of two position series (T, 3), m."""
    a = checked_series(names[0], a, tail=(3,))
    b = checked_series(names[1], b, tail=(3,))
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


# ----------------------------------------------------------------------- beyond the paper: cooperation

def intention_error_norms(intended: Any, handles: Any) -> np.ndarray:
    """Per-sample, per-arm |intended hand path - measured handle|, (T, 2), m (slave mapped)."""
    intended = checked_series("intended", intended, tail=(2, 3))
    handles = checked_series("handles", handles, tail=(2, 3))
    if intended.shape != handles.shape:
        raise ValueError(f"intended {intended.shape} and handles {handles.shape} have different shapes")
    return np.linalg.norm(intended - handles, axis=-1)


def mechanical_work(force: Any, velocity: Any, dt: float) -> dict[str, float]:
    """The patient's mechanical work on one handle, W = integral of f . v dt, J (trapezoidal rule).

    Positive work: the patient drives the handle; negative: the robot drives the patient's hand. The
    positive and negative parts integrate max(P, 0) and min(P, 0) of the sampled power P = f . v, so
    they sum to the total.
    """
    force = checked_series("force", force, tail=(3,))
    velocity = checked_series("velocity", velocity, tail=(3,))
    same_length(force=force, velocity=velocity)
    power = np.einsum("ti,ti->t", force, velocity)
    positive = float(np.trapezoid(np.maximum(power, 0.0), dx=dt))
    negative = float(np.trapezoid(np.minimum(power, 0.0), dx=dt))
    return {"total": positive + negative, "positive": positive, "negative": negative}


def interaction_effort(force: Any, velocity: Any, dt: float) -> dict[str, float]:
    """Mean and peak |f| per arm, N, and the patient's work on each handle, J; keys name arm and unit."""
    force = checked_series("force", force, tail=(2, 3))
    velocity = checked_series("velocity", velocity, tail=(2, 3))
    same_length(force=force, velocity=velocity)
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


# ------------------------------------------------------------------ beyond the paper: smoothness, safety

def jerk_stats(desired: Any, dt: float) -> dict[str, float]:
    """RMS and peak of |jerk| of the desired trajectory, m/s^3."""
    magnitude = np.linalg.norm(backward_jerk(desired, dt), axis=-1)
    return {"jerk_rms_m_s3": float(np.sqrt(np.mean(magnitude ** 2))),
            "jerk_peak_m_s3": float(magnitude.max())}


def speed_stats(velocity: Any, safe_speed: float) -> dict[str, float]:
    """Peak hand speed, m/s, and the fraction of samples above the spasticity-safe bound (paper 002)."""
    speed = np.linalg.norm(checked_series("velocity", velocity, tail=(3,)), axis=-1)
    return {"peak_m_s": float(speed.max()), "frac_above_safe": float(np.mean(speed > safe_speed))}


# ------------------------------------------------------------------------------- episode metrics

def _validated_record(record: Mapping[str, Any]) -> dict[str, Any]:
    """The record's arrays as float64, with shapes, lengths and finiteness checked."""
    missing = [k for k in RECORD_KEYS if k not in record]
    if missing:
        raise ValueError(f"episode record is missing key(s) {missing}")
    rec: dict[str, Any] = {"t": checked_series("t", record["t"], ndim=1)}
    for key in ("desired", "master", "slave_mapped"):
        rec[key] = checked_series(key, record[key], tail=(3,))
    for key in ("force", "intended", "velocity"):
        rec[key] = checked_series(key, record[key], tail=(2, 3))
    for key in ("arm_q_affected", "arm_q_unaffected"):
        rec[key] = checked_series(key, record[key], ndim=2)
    rec["reference"] = (None if record["reference"] is None
                        else checked_series("reference", record["reference"], tail=(3,)))
    arrays = {k: v for k, v in rec.items() if v is not None}
    same_length(**arrays)
    for key in ("safety_stop", "protocol"):
        value = record[key]
        if not (isinstance(value, str) or (key == "safety_stop" and value is None)):
            raise ValueError(f"{key}: expected a string{' or None' if key == 'safety_stop' else ''}, "
                             f"got {value!r}")
    check_nominal(record["n_nominal"])
    rec |= {k: record[k] for k in ("safety_stop", "protocol", "n_nominal")}
    rec["mode"] = record.get("mode", "bilateral")   # records from before 002's modes are bilateral
    handle_weights(rec["mode"])                      # validates it
    return rec


def _named_stats(prefix: str, stats_mm: dict[str, float] | None) -> dict[str, float]:
    if stats_mm is None:  # no reference: "no trajectory deviation" (000 III.C)
        return {f"{prefix}_rms_mm": math.nan, f"{prefix}_max_mm": math.nan}
    return {f"{prefix}_rms_mm": stats_mm["rms"], f"{prefix}_max_mm": stats_mm["max"]}


def episode_metrics(record: Mapping[str, Any]) -> dict[str, Any]:
    """The physical measures of one episode as a flat dict (keys carry units); the record is described above.

    Paper 000: master_*, ms_*, deviation_* (NaN without a reference). Beyond it: intention error per
    arm, force and work per arm, jerk of DT, the affected arm's speed, safety stops and paper 002's
    measures of both patient arms (NaN below 5 samples). The score is not here: it is the env's
    (engine.rollout.episode_scores; :func:`series_score` recomputes it from the series).
    """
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
    out |= movement_training_flat("affected", rec["arm_q_affected"], dt)
    out |= movement_training_flat("unaffected", rec["arm_q_unaffected"], dt)
    return out


def series_score(record: Mapping[str, Any], cfg: ScoreConfig | None = None) -> dict[str, float]:
    """The composite score, its terms and the ``metric_<term>_<unit>`` means recomputed from a saved series.

    Not the commands' score: theirs is the env's per-step decomposition summed over the steps
    (engine.rollout.episode_scores); this independent recomputation is what tests hold it to (within
    rounding) and what a saved series alone can give.
    """
    cfg = cfg or default_score_config()
    rec = _validated_record(record)
    errors = record_errors(rec, sample_period(rec["t"]), cfg.force_comfort_n)
    out = {f"metric_{term}_{unit}": float(np.mean(errors[term])) for term, unit in ERROR_UNITS.items()}
    return out | episode_score(cfg, family_of(rec["protocol"]), errors, n_nominal=rec["n_nominal"],
                               stopped=rec["safety_stop"] is not None)
