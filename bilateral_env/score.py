"""The env's reward and the benchmark's score (issue 11): ScoreConfig and the errors it weighs.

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
from bilateral_env.series import MM_PER_M, checked_series, same_length, vector_norm
from bilateral_env.training_modes import handle_weights

# The score's error terms and their units (configs/score.yaml), and the env's reward terms (the
# errors' and the protective stop's forfeit): info["reward_<term>"] for TERMS, info["metric_<term>_<unit>"].
ERROR_UNITS = {"tracking": "mm", "intention": "mm", "master_slave": "mm", "force": "n", "jerk": "m_s3"}
ERROR_TERMS = tuple(ERROR_UNITS)
TERMS = (*ERROR_TERMS, "stop")


# ------------------------------------------------------------------- the hands' jerk (a score term)

def backward_jerk(path: Any, dt: float) -> np.ndarray:
    """Jerk vectors of a path (T, 3) (the desired trajectory, a hand's), m/s^3, from the backward 3rd difference.

    j_t = (p_t - 3 p_{t-1} + 3 p_{t-2} - p_{t-3}) / dt^3 uses only the last 4 samples, so the env can
    compute it causally each step (:func:`last_jerk`). It is exact for a cubic; for a general
    trajectory it is the jerk at t - 1.5 dt to O(dt^2). Before the first sample the trajectory is
    taken at rest at its first value (the robots start at rest), so the first three samples are
    defined too.
    """
    path = checked_series("path", path, tail=(3,))
    padded = np.concatenate([np.repeat(path[:1], 3, axis=0), path])
    return _third_difference(padded[3:], padded[2:-1], padded[1:-2], padded[:-3], dt)


def last_jerk(p_t: np.ndarray, p_t1: np.ndarray, p_t2: np.ndarray, p_t3: np.ndarray, dt: float) -> float:
    """|j_t| of :func:`backward_jerk` from the last four samples p_t, p_{t-1}, p_{t-2}, p_{t-3} (the env's
    per-step jerk; before the start the samples repeat the first, as backward_jerk pads)."""
    return float(vector_norm(_third_difference(p_t, p_t1, p_t2, p_t3, dt)))


def _third_difference(p_t, p_t1, p_t2, p_t3, dt: float) -> np.ndarray:
    return (p_t - 3 * p_t1 + 3 * p_t2 - p_t3) / dt ** 3


# ---------------------------------------------------------------------------- the score and reward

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
def default_score_config() -> ScoreConfig:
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
    ``handle_weights`` (master, slave; bilateral_env.training_modes.handle_weights: both alike, or the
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
    lengths = vector_norm(np.concatenate(vectors, axis=-2))   # (..., 5 or 7), normed in one go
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


def check_nominal(n_nominal: int) -> None:
    if isinstance(n_nominal, bool) or not isinstance(n_nominal, int | np.integer) or n_nominal < 1:
        raise ValueError(f"n_nominal: must be a positive integer number of steps, got {n_nominal!r}")


def _scale(cfg: ScoreConfig, term: str) -> float:
    return getattr(cfg.scales, f"{term}_{ERROR_UNITS[term]}")


def step_reward_terms(cfg: ScoreConfig, family: str, errors: Mapping[str, float], *, n_nominal: int,
                      step: int, stopped: bool) -> dict[str, float]:
    """One step's reward terms -w_i e_i / (scale_i n_nominal), and at a protective stop the forfeit of
    every step not reached, -stop_cost (n_nominal - step) / n_nominal; their sum is the step reward.
    ``step`` counts from 1; ``errors`` are :func:`step_errors` of this step (floats)."""
    check_nominal(n_nominal)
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
    check_nominal(n_nominal)
    arrays = {term: checked_series(term, np.atleast_1d(np.asarray(_term_error(cfg, term, errors), np.float64)), ndim=1)
              for term in ERROR_TERMS}
    n_steps = same_length(**arrays)
    if n_steps > n_nominal:
        raise ValueError(f"episode has {n_steps} steps, more than n_nominal = {n_nominal}")
    weights = cfg.weights(family)
    parts = {f"score_{term}": -float(np.sum(getattr(weights, term) * arrays[term] / _scale(cfg, term) / n_nominal))
             for term in ERROR_TERMS}
    parts["score_stop"] = -cfg.stop_cost * (n_nominal - n_steps) / n_nominal if stopped else 0.0
    return {"score": sum(parts.values()), **parts}


def record_errors(rec: Mapping[str, Any], dt: float, force_comfort: float | None = None) -> dict[str, np.ndarray]:
    """Per-step score errors (T,) of a validated record, as the env computes them per step (the jerk's
    norm by vector_norm, as last_jerk takes it: equal to the bit on this NumPy build)."""
    jerk = np.stack([vector_norm(backward_jerk(rec[key], dt)) for key in ("master", "slave_mapped")], axis=-1)
    return step_errors(reference=rec["reference"], master=rec["master"], slave_mapped=rec["slave_mapped"],
                       intended=rec["intended"], force=rec["force"], jerk=jerk,
                       handle_weights=handle_weights(rec["mode"]), force_comfort=force_comfort)


def family_of(protocol: str) -> str:
    """The benchmark family of a protocol name (protocols.Protocol.family)."""
    from bilateral_env.protocols import get_protocol

    return get_protocol(protocol).family
