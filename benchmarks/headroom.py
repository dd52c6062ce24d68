"""Issue 20's criterion per family, on two scales: the benchmark's (D4RL: 0 = the worse of limp and stiff)
and the headroom scale (0 = the better of limp and stiff); 1 = the oracle on both.

What the criterion asks, per family, on the held-out design:

- ``oracle - best_fixed >= 0.15``, the lower bound of its 95 % CI ``>= 0.10``: the references leave room
  a scheduler can fill;
- ``best_fixed - limp >= 0.10`` and ``best_fixed - stiff >= 0.10``: a real trade-off, no extreme that wins.

The issue states it on the benchmark's normalised (D4RL) scale. On that scale it cannot be met in the
passive and self families by any patient: each has an extreme that does not compete (in passive a
limp robot never moves the relaxed arm; in self a stiff master never yields to the unaffected hand
that must drive it, 000's self-training protocol having no reference trajectory), whose distance sets
D4RL's 0. Adding the two conditions gives ``O >= (E - W / 4) / 0.75`` (E the better, W the worse
extreme's raw mean, O the oracle's): +0.64 raw in passive, where every score is a cost (<= 0), and
-0.006 in self, an exercise without error (docs/results/search_v2/README.md). Measured from the better
extreme, the same fractions ask what the criterion means: the best constant beats both extremes by a
tenth of the oracle's headroom over the better one, and the oracle keeps 0.15 of that headroom above
the best constant. Both verdicts are reported, side by side; the headroom scale asks less in raw terms
(its span, O - E, is the smaller).

Each check is a ratio of paired means over the episodes all four references ran (the same env id,
subject, stage and seed): (mean a - mean b) / (mean O - mean E) (or / (mean O - mean W)). Its CI
resamples those episodes jointly for numerator and span (engine.stats.bootstrap_column_means), since a
span of a few tenths raw is itself uncertain; a resample whose span is not positive counts as -inf.
Below engine.stats.MIN_PAIRS episodes there is no verdict, as the report's comparisons give none.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from engine.stats import CI_LEVEL, MIN_PAIRS, bootstrap_column_means, percentile_ci

EXTREMES = ("limp", "stiff")
REFERENCES = ("limp", "stiff", "best_fixed", "oracle")   # the columns of a family's paired matrix
# (a, b, least mean, least CI lower bound or None): issue 20, "What it must show".
CHECKS = (("oracle", "best_fixed", 0.15, 0.10), ("best_fixed", "limp", 0.10, None),
          ("best_fixed", "stiff", 0.10, None))
SCALES = ("headroom", "d4rl")


def ordered_extremes(raw_means: Mapping[str, float]) -> tuple[str, str]:
    """(the better, the worse) of limp and stiff by mean raw score."""
    better = max(EXTREMES, key=lambda name: raw_means[name])
    return better, EXTREMES[1] if better == EXTREMES[0] else EXTREMES[0]


def missing_references(present: Sequence[str], needed: Sequence[str]) -> str | None:
    """The reason a scale cannot be built from the policies ``present``, or None."""
    missing = [name for name in needed if name not in present]
    return f"{' and '.join(missing)} not in the run" if missing else None


class Ratio(NamedTuple):
    mean: float
    ci: tuple[float, float]


class Check(NamedTuple):
    """a - b on each scale, and whether it meets the least mean (and CI lower bound) there."""

    a: str
    b: str
    pairs: int
    headroom: Ratio
    d4rl: Ratio
    least_mean: float
    least_lower: float | None

    def met(self, scale: str) -> bool:
        r = getattr(self, scale)
        return bool(r.mean >= self.least_mean and (self.least_lower is None or r.ci[0] >= self.least_lower))


def paired_matrix(rows, pair_columns: Sequence[str]):
    """(episodes, REFERENCES) raw scores over the episodes every reference ran, or the reason there is none."""
    reason = missing_references(set(rows["policy"]), REFERENCES)
    if reason:
        return reason
    wide = rows[rows["policy"].isin(REFERENCES)].pivot_table(index=list(pair_columns), columns="policy",
                                                               values="raw", aggfunc="first")
    wide = wide[list(REFERENCES)].dropna()
    if len(wide) < MIN_PAIRS:
        return f"{len(wide)} episodes that every reference ran, fewer than {MIN_PAIRS}: no verdict"
    return wide


def _ratio(means: np.ndarray, a: int, b: int, zero: int, one: int) -> np.ndarray:
    span = means[..., one] - means[..., zero]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(span > 0, (means[..., a] - means[..., b]) / span, -np.inf)


def _ratio_ci(samples: np.ndarray) -> tuple[float, float]:
    """The percentile CI of resampled ratios, those without a span (-inf) below every other: a lower
    bound of -inf where they are more than the CI's lower tail."""
    finite = np.isfinite(samples)
    if not finite.any():
        return -np.inf, -np.inf
    lo, hi = percentile_ci(np.where(finite, samples, samples[finite].min() - 1.0))
    return (-np.inf if (~finite).mean() > (1.0 - CI_LEVEL) / 2.0 else lo), hi


def family_checks(rows, pair_columns: Sequence[str]) -> list[Check] | str:
    """One family's rows of episodes.csv (raw per policy and episode) -> its checks, or why none."""
    wide = paired_matrix(rows, pair_columns)
    if isinstance(wide, str):
        return wide
    means = wide.mean().to_dict()
    better, worse = ordered_extremes(means)
    if not means["oracle"] > means[better]:
        return (f"the oracle's mean raw score {means['oracle']:.6g} is not above {better}'s {means[better]:.6g}: "
                "no headroom")
    column = {name: j for j, name in enumerate(REFERENCES)}
    point, resampled = wide.to_numpy().mean(axis=0), bootstrap_column_means(wide.to_numpy())
    checks = []
    for a, b, least_mean, least_lower in CHECKS:
        ratios = {}
        for scale, zero in (("headroom", better), ("d4rl", worse)):
            ij = (column[a], column[b], column[zero], column["oracle"])
            ratios[scale] = Ratio(float(_ratio(point, *ij)), _ratio_ci(_ratio(resampled, *ij)))
        checks.append(Check(a, b, len(wide), ratios["headroom"], ratios["d4rl"], least_mean, least_lower))
    return checks


def design_record(design: Any, held_out: bool) -> dict[str, Any]:
    return {"patient": design.patient, "subjects": list(design.subjects), "stages": list(design.stages),
            "seeds": len(design.seeds), "max_steps": design.max_steps, "held_out_design": held_out}


def criterion_document(checks: Mapping[str, list[Check] | str], design: dict[str, Any]) -> dict[str, Any]:
    """criterion.json: the run's design, per family its checks on both scales (or why there are none) and
    each scale's verdict; a verdict only on the held-out design (a smoke or cut run gives none)."""
    families = {}
    for family, judged in checks.items():
        if isinstance(judged, str):
            families[family] = {"reason": judged}
            continue
        entry = {"checks": [{"a": c.a, "b": c.b, "pairs": c.pairs, "least_mean": c.least_mean,
                             "least_lower": c.least_lower,
                             **{s: {"mean": getattr(c, s).mean, "ci": list(getattr(c, s).ci), "met": c.met(s)}
                                for s in SCALES}} for c in judged]}
        if design["held_out_design"]:
            entry["met"] = {s: all(c.met(s) for c in judged) for s in SCALES}
        families[family] = entry
    return {"scales": {"headroom": "0 = the better of limp and stiff, 1 = the oracle",
                       "d4rl": "0 = the worse of limp and stiff, 1 = the oracle (the benchmark's)"},
            "design": design, "families": families}


def _verdict(judged: list[Check], scale: str) -> str:
    return "met" if all(c.met(scale) for c in judged) else "not met"


def criterion_markdown(family: str, judged: list[Check] | str, held_out: bool) -> list[str]:
    """The report's lines for one family's criterion."""
    title = "Issue 20's criterion (benchmarks/headroom.py)"
    if isinstance(judged, str):
        return [f"{title}: not judged, {judged}.", ""]
    verdict = (f"headroom scale {_verdict(judged, 'headroom')}, D4RL scale {_verdict(judged, 'd4rl')}" if held_out
               else "no verdict (not the held-out design)")
    lines = [f"{title}: {verdict}. Headroom scale: 0 = the better of limp and stiff; D4RL: 0 = the worse; "
             "1 = the oracle on both.", "",
             "| a - b | headroom [95 % CI] | D4RL [95 % CI] | pairs | needs |", "|---|---|---|---|---|"]
    for c in judged:
        needs = f">= {c.least_mean:g}" + (f", CI lower >= {c.least_lower:g}" if c.least_lower is not None else "")
        cells = [f"{r.mean:.3f} [{r.ci[0]:.3f}, {r.ci[1]:.3f}] ({'met' if c.met(s) else 'not met'})"
                 for s, r in (("headroom", c.headroom), ("d4rl", c.d4rl))]
        lines.append(f"| {c.a} - {c.b} | {cells[0]} | {cells[1]} | {c.pairs} | {needs} |")
    return lines + [""]
