"""Issue 20's criterion, judged on the headroom scale: 0 = the better constant extreme, 1 = the oracle.

What the criterion asks, per family, on the held-out design:

- ``oracle - best_fixed >= 0.15``, the lower bound of its paired 95 % CI ``>= 0.10``: the references leave
  room a scheduler can fill;
- ``best_fixed - limp >= 0.10`` and ``best_fixed - stiff >= 0.10``: a real trade-off, no extreme that wins.

The scale (decided on 18 December 2026 from the held-out extremes, docs/results/search_v2/README.md,
before any searched reference was scored on held-out episodes). The report's scores keep D4RL's scale
(0 = the worse of limp and stiff, benchmarks/benchmark.py), but each protocol has one extreme that
does not compete: in passive a limp robot never moves the relaxed arm (93 mm of tracking error on the
spastic patient), in self a stiff master never yields to the unaffected hand that must drive it (000,
the self-training protocol: "the reference trajectory is not provided ... all trajectories are to be
created by themselves"). That extreme sets D4RL's 0, 4-6x farther from the
oracle than the better extreme, so that fractions of its span ask for the impossible: adding the two
conditions gives ``O >= (E - W / 4) / 0.75`` (E the better, W the worse extreme's raw mean, O the
oracle's), +0.64 raw in passive where every score is a cost (<= 0), -0.006 in self, an exercise without
error. Measured from the better extreme, the same fractions ask what the criterion means: the best
constant beats both extremes by a tenth of the oracle's headroom over them, and the oracle keeps at
least 0.15 of it above the best constant.

A difference normalises by the span alone (the scale is affine), so each check is a paired raw difference
(engine/stats.py, the episodes matched as the report pairs them) divided by ``O - E``; the table gives the
D4RL value (divided by ``O - W``) beside it.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from engine.stats import paired_difference

EXTREMES = ("limp", "stiff")
NEEDED = ("limp", "stiff", "best_fixed", "oracle")
# (a, b, least mean, least CI lower bound or None): issue 20, "What it must show".
CHECKS = (("oracle", "best_fixed", 0.15, 0.10), ("best_fixed", "limp", 0.10, None),
          ("best_fixed", "stiff", 0.10, None))


class Check(NamedTuple):
    """a - b on the headroom scale (mean and paired CI), the D4RL scale's mean, and whether it is met."""

    a: str
    b: str
    mean: float
    ci: tuple[float, float]
    d4rl_mean: float
    pairs: int
    least_mean: float
    least_lower: float | None
    met: bool


class Scale(NamedTuple):
    better: str        # the better extreme: the headroom scale's 0
    better_raw: float
    worse_raw: float   # D4RL's 0
    oracle_raw: float


def family_scale(raw_means: dict[str, float]) -> Scale | str:
    """The family's headroom scale from the policies' mean raw scores, or why there is none."""
    missing = [name for name in NEEDED if name not in raw_means]
    if missing:
        return f"{' and '.join(missing)} not in the run"
    better = max(EXTREMES, key=lambda name: raw_means[name])
    worse = min(EXTREMES, key=lambda name: raw_means[name])
    scale = Scale(better, float(raw_means[better]), float(raw_means[worse]), float(raw_means["oracle"]))
    if not scale.oracle_raw > scale.better_raw:   # also NaN
        return (f"the oracle's mean raw score {scale.oracle_raw:.6g} is not above {better}'s "
                f"{scale.better_raw:.6g}: no headroom")
    return scale


def family_checks(rows, pair_columns) -> list[Check] | str:
    """One family's rows of episodes.csv (raw per policy and episode) -> its checks, or why none."""
    scale = family_scale(rows.groupby("policy")["raw"].mean().to_dict())
    if isinstance(scale, str):
        return scale
    span, d4rl_span = scale.oracle_raw - scale.better_raw, scale.oracle_raw - scale.worse_raw
    checks = []
    for a, b, least_mean, least_lower in CHECKS:
        d = paired_difference(rows, a, b, "raw", pair_columns)
        mean, ci = d.mean / span, (d.ci[0] / span, d.ci[1] / span)
        met = bool(mean >= least_mean and (least_lower is None or ci[0] >= least_lower))
        checks.append(Check(a, b, mean, ci, d.mean / d4rl_span, d.pairs, least_mean, least_lower, met))
    return checks


def criterion_document(checks: dict[str, list[Check] | str]) -> dict[str, Any]:
    """criterion.json: per family its checks (or the reason there are none) and whether all are met."""
    families = {}
    for family, found in checks.items():
        if isinstance(found, str):
            families[family] = {"met": False, "reason": found}
            continue
        families[family] = {"met": all(c.met for c in found), "checks": [
            {"a": c.a, "b": c.b, "mean": c.mean, "ci": list(c.ci), "d4rl_mean": c.d4rl_mean, "pairs": c.pairs,
             "least_mean": c.least_mean, "least_lower": c.least_lower, "met": c.met} for c in found]}
    return {"scale": "0 = the better of limp and stiff, 1 = the oracle (benchmarks/headroom.py)",
            "families": families}


def criterion_markdown(family: str, found: list[Check] | str) -> list[str]:
    """The report's lines for one family's criterion."""
    title = "Issue 20's criterion (headroom scale: 0 = the better of limp and stiff, 1 = the oracle)"
    if isinstance(found, str):
        return [f"{title}: not judged, {found}.", ""]
    lines = [f"{title}: {'met' if all(c.met for c in found) else 'not met'}.", "",
             "| a - b | headroom mean [95 % CI] | D4RL mean | pairs | needs | met |", "|---|---|---|---|---|---|"]
    for c in found:
        needs = f">= {c.least_mean:g}" + (f", CI lower >= {c.least_lower:g}" if c.least_lower is not None else "")
        lines.append(f"| {c.a} - {c.b} | {c.mean:.3f} [{c.ci[0]:.3f}, {c.ci[1]:.3f}] | {c.d4rl_mean:.3f} | "
                     f"{c.pairs} | {needs} | {'yes' if c.met else 'no'} |")
    return lines + [""]
