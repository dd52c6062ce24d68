"""The end-of-training evaluation: the learned policy and the fuzzy baseline on the same episodes.

Episodes are fixed by (env id, patient, seed) alone, never by the training seed, so every agent of a
family is scored on the same held-out patients. An episode's score is the sum of its rewards, which is
the benchmark's composite score (bilateral_env.metrics).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .config import AgentConfig
from .population import PatientVariant, out_of_range_variants

if TYPE_CHECKING:
    from engine.rollout import Policy, Rollout


@dataclass(frozen=True)
class EpisodeSpec:
    env_id: str
    variant: PatientVariant
    seed: int


def heldout_episodes(config: AgentConfig) -> list[EpisodeSpec]:
    ev = config.evaluation
    return [EpisodeSpec(env_id, PatientVariant(subject, stage, name=subject), seed)
            for env_id in config.env_ids for subject in ev.subjects for stage in ev.stages for seed in ev.seeds]


def out_of_range_episodes(config: AgentConfig) -> list[EpisodeSpec]:
    ev = config.evaluation
    variants = out_of_range_variants(config.population, ev.subjects[0], ev.stages[0])
    return [EpisodeSpec(env_id, variant, ev.seeds[0]) for env_id in config.env_ids for variant in variants]


def rollout_spec(policy: Policy, spec: EpisodeSpec, max_steps: int | None = None) -> Rollout:
    """The episode of ``spec`` (its first ``max_steps`` steps when given) under ``policy``."""
    from engine.rollout import rollout_by_id

    return rollout_by_id(spec.env_id, policy, spec.seed, max_steps=max_steps, **spec.variant.env_kwargs())


def _summary(results: list[Rollout]) -> dict[str, Any]:
    scores = np.array([r.score for r in results])
    return {"mean_score": float(scores.mean()), "sd_score": float(scores.std(ddof=1)) if len(scores) > 1 else 0.0,
            "safety_stops": sum(r.safety_stop is not None for r in results), "scores": scores.tolist()}


def compare_with_fuzzy(policy: Policy, specs: list[EpisodeSpec], max_steps: int | None = None,
                       on_episode: Callable[[], Any] = lambda: None) -> dict[str, Any]:
    """Both policies on every episode of ``specs``; per-episode scores are paired by position.
    ``on_episode()`` is called after each of the ``2 * len(specs)`` episodes."""
    from engine.policies import load_policy

    def run(p: Policy) -> list[Rollout]:
        results = []
        for spec in specs:
            results.append(rollout_spec(p, spec, max_steps))
            on_episode()
        return results

    learned, baseline = run(policy), run(load_policy("fuzzy"))
    return {"episodes": [{"env_id": s.env_id, "subject": s.variant.subject, "stage": s.variant.stage,
                          "variant": s.variant.name, "seed": s.seed} for s in specs],
            "learned": _summary(learned), "fuzzy": _summary(baseline),
            "mean_difference": float(np.mean([a.score - b.score for a, b in zip(learned, baseline)]))}


def evaluate(policy: Policy, config: AgentConfig, progress: bool = False) -> dict[str, Any]:
    """Held-out subjects, and (if configured) the out-of-range patients, learned vs fuzzy; with
    ``progress``, a bar over the episodes (hidden when stderr is not a terminal, as training's)."""
    from tqdm.auto import tqdm

    ev = config.evaluation
    groups = {"heldout": heldout_episodes(config)}
    if ev.out_of_range:
        groups["out_of_range"] = out_of_range_episodes(config)
    report: dict[str, Any] = {"max_steps": ev.max_steps}
    with tqdm(total=2 * sum(map(len, groups.values())), desc="held-out evaluation", unit="ep",
              dynamic_ncols=True, disable=None if progress else True) as bar:
        for name, specs in groups.items():
            report[name] = compare_with_fuzzy(policy, specs, ev.max_steps, bar.update)
    return report
