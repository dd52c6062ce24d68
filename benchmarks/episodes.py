"""Roll out one episode with a policy and collect what the metrics and the plots need.

:func:`run_episode` returns three things:

- ``record``: the dict of :func:`bilateral_env.metrics.episode_metrics`'s contract (one sample per env
  step, the post-step state);
- ``series``: the full time series of the episode, as numpy arrays, for plots and later analysis
  (:data:`SERIES_KEYS`; ``reference`` is absent in the self protocols, which have none);
- ``scores``: the env's score, its terms and metric means (engine.rollout.episode_scores, the one path).

The env already gives, in the passive protocol, the reference as the intended path of both arms
(docs/design.md: "in the passive protocol the patient intends nothing"), so ``intended`` is passed through
unchanged; tests/test_runner.py holds the env to that.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bilateral_env.score import TERMS
from engine.rollout import Policy, episode_scores, rollout_by_id

# Per-step info keys copied into the series as arrays (the env's _info), plus the actions and rewards.
INFO_ARRAYS = ("desired", "desired_slave", "master", "slave", "slave_mapped", "force", "force_measured",
               "intended", "velocity", "damping", "stiffness", "arm_q")
SERIES_KEYS = ("t", "reference", *INFO_ARRAYS, "action", "reward", *(f"reward_{term}" for term in TERMS))
ARM_Q_UNAFFECTED, ARM_Q_AFFECTED = 0, 1  # rows of info["arm_q"]: master side, slave side


def run_episode(env_id: str, policy: Policy, seed: int,
                **env_kwargs: Any) -> tuple[dict[str, Any], dict[str, Any], dict[str, float]]:
    """Run one episode of ``env_id`` (made with ``env_kwargs``) under ``policy``; (record, series, scores)."""
    episode = rollout_by_id(env_id, policy, seed, **env_kwargs)
    series = _series_from_steps(episode.infos, episode.actions)
    record = record_from_series(series, episode.protocol, episode.infos[-1]["n_nominal"], episode.safety_stop,
                                mode=env_kwargs.get("mode", "bilateral"))
    return record, series, episode_scores(episode)


def _series_from_steps(steps: list[dict[str, Any]], actions: np.ndarray) -> dict[str, Any]:
    series: dict[str, Any] = {"t": np.array([s["time"] for s in steps], dtype=np.float64)}
    if steps[0]["reference"] is not None:  # the self protocols have no reference (000 III.C)
        series["reference"] = np.array([s["reference"] for s in steps], dtype=np.float64)
    for key in INFO_ARRAYS:
        series[key] = np.array([s[key] for s in steps], dtype=np.float64)
    series["action"] = actions
    for term in TERMS:
        series[f"reward_{term}"] = np.array([s[f"reward_{term}"] for s in steps], dtype=np.float64)
    series["reward"] = sum(series[f"reward_{term}"] for term in TERMS)
    return series


def record_from_series(series: dict[str, Any], protocol: str, n_nominal: int,
                       safety_stop: str | None, mode: str = "bilateral") -> dict[str, Any]:
    """The metrics.episode_metrics record (its module docstring) from an episode's series; ``mode``: the
    env's training mode (bilateral_env.training_modes), which weighs the score's hands."""
    return {
        "t": series["t"], "reference": series.get("reference"), "desired": series["desired"],
        "master": series["master"], "slave_mapped": series["slave_mapped"], "force": series["force"],
        "intended": series["intended"], "velocity": series["velocity"],
        "arm_q_affected": series["arm_q"][:, ARM_Q_AFFECTED], "arm_q_unaffected": series["arm_q"][:, ARM_Q_UNAFFECTED],
        "safety_stop": safety_stop, "protocol": protocol, "n_nominal": int(n_nominal), "mode": mode,
    }
