"""Issue 21's criterion for each trained agent in a benchmark run: does it close the gap to the oracle?

Per agent (a policy the registry does not name) and family, on the run's normalised scale (the report's,
benchmarks/benchmark.py) and over the episodes the agent and the references both ran:

- ``vs best scheduler``: agent - max(fuzzy, best_fixed) (the better by mean), paired, with its CI; the
  issue asks >= 0.05;
- ``gap closed``: (agent - best_fixed) / (oracle - best_fixed), from the paired means; the issue asks
  >= 0.5;
- Wilcoxon signed-rank p against best_fixed and against fuzzy (engine.stats.paired_test); the issue asks
  p < 0.01 against the better scheduler (both are shown);
- stops: the agent's against fuzzy's on the same episodes; the issue asks no more.

A family without a normalised scale, or without the three references, gives the reason instead.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from engine.stats import paired_difference, paired_series, paired_test

SCHEDULERS = ("fuzzy", "best_fixed")
LEAST_OVER_SCHEDULER, LEAST_GAP, MOST_P = 0.05, 0.5, 0.01


class AgentCheck(NamedTuple):
    agent: str
    scheduler: str                 # the better of fuzzy and best_fixed
    over_scheduler: float
    over_scheduler_ci: tuple[float, float]
    gap_closed: float
    p_best_fixed: float
    p_fuzzy: float
    stops: int
    fuzzy_stops: int
    pairs: int

    @property
    def met(self) -> dict[str, bool]:
        p_scheduler = self.p_fuzzy if self.scheduler == "fuzzy" else self.p_best_fixed
        return {"over_scheduler": self.over_scheduler >= LEAST_OVER_SCHEDULER, "gap": self.gap_closed >= LEAST_GAP,
                "wilcoxon": p_scheduler < MOST_P, "stops": self.stops <= self.fuzzy_stops}


def _paired_values(rows, a: str, b: str, column: str, pair_columns: Sequence[str]):
    left, right = (paired_series(rows, name, column, pair_columns, "policy") for name in (a, b))
    joined = left.to_frame("a").join(right.to_frame("b"), how="inner").dropna()
    return joined["a"].to_numpy(), joined["b"].to_numpy()


def agent_check(rows, agent: str, means: Mapping[str, float], column: str,
                pair_columns: Sequence[str]) -> AgentCheck:
    scheduler = max(SCHEDULERS, key=lambda name: means[name])
    over = paired_difference(rows, agent, scheduler, column, pair_columns)
    agent_fixed = paired_difference(rows, agent, "best_fixed", column, pair_columns)
    oracle_fixed = paired_difference(rows, "oracle", "best_fixed", column, pair_columns)
    tests = {name: paired_test(*_paired_values(rows, agent, name, column, pair_columns)) for name in SCHEDULERS}
    agent_stops, fuzzy_stops = _paired_values(rows, agent, "fuzzy", "stopped", pair_columns)
    return AgentCheck(agent, scheduler, over.mean, over.ci, agent_fixed.mean / oracle_fixed.mean,
                      tests["best_fixed"].wilcoxon_p, tests["fuzzy"].wilcoxon_p, int(agent_stops.sum()),
                      int(fuzzy_stops.sum()), over.pairs)


def family_agent_checks(rows, agents: Sequence[str], column: str,
                        pair_columns: Sequence[str]) -> list[AgentCheck] | str:
    """The family's agents' checks, or why there are none (no agent, no scale, a reference missing)."""
    if not agents:
        return "no trained agent in the run"
    if column != "normalised":
        return "no normalised scale"
    means = rows.groupby("policy")[column].mean().to_dict()
    missing = [name for name in (*SCHEDULERS, "oracle") if name not in means]
    if missing:
        return f"{' and '.join(missing)} not in the run"
    if not means["oracle"] > means["best_fixed"]:
        return "the oracle is not above best_fixed: no gap to close"
    return [agent_check(rows, agent, means, column, pair_columns) for agent in agents]


def learned_document(checks: Mapping[str, list[AgentCheck] | str]) -> dict[str, Any]:
    out = {}
    for family, found in checks.items():
        out[family] = {"reason": found} if isinstance(found, str) else {
            c.agent: {"scheduler": c.scheduler, "over_scheduler": c.over_scheduler,
                      "over_scheduler_ci": list(c.over_scheduler_ci), "gap_closed": c.gap_closed,
                      "wilcoxon_p_best_fixed": c.p_best_fixed, "wilcoxon_p_fuzzy": c.p_fuzzy, "stops": c.stops,
                      "fuzzy_stops": c.fuzzy_stops, "pairs": c.pairs, "met": c.met} for c in found}
    return {"criterion": f"issue 21: agent - max(fuzzy, best_fixed) >= {LEAST_OVER_SCHEDULER}, gap closed >= "
                         f"{LEAST_GAP}, Wilcoxon p < {MOST_P} against that scheduler, stops <= fuzzy's",
            "families": out}


def learned_markdown(found: list[AgentCheck] | str) -> list[str]:
    """The report's lines for one family's agents (none when the run has no agent)."""
    if isinstance(found, str):
        return [] if found == "no trained agent in the run" else [f"Trained agents (issue 21): {found}.", ""]
    lines = [f"Trained agents against issue 21's criterion (>= {LEAST_OVER_SCHEDULER} over the better scheduler, "
             f">= {LEAST_GAP} of the best_fixed-to-oracle gap, Wilcoxon p < {MOST_P}, stops <= fuzzy's):", "",
             "| agent | - better scheduler [95 % CI] | gap closed | p vs best_fixed | p vs fuzzy | stops (fuzzy) | "
             "met |", "|---|---|---|---|---|---|---|"]
    for c in found:
        met = ", ".join(name for name, ok in c.met.items() if not ok)
        lines.append(f"| {c.agent} | {c.over_scheduler:+.3f} [{c.over_scheduler_ci[0]:+.3f}, "
                     f"{c.over_scheduler_ci[1]:+.3f}] ({c.scheduler}) | {c.gap_closed:.2f} | {c.p_best_fixed:.1e} | "
                     f"{c.p_fuzzy:.1e} | {c.stops} ({c.fuzzy_stops}) | {'all' if not met else 'not: ' + met} |")
    return lines + [""]
