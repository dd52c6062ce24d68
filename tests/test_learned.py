"""Issue 21's criterion per trained agent (benchmarks/learned.py): known answers on synthetic episodes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import synthetic_episodes

from benchmarks import learned
from benchmarks.benchmark import PAIR_COLUMNS


def frame_of(values: dict[str, list[float]], stopped: dict[str, list[bool]] | None = None):
    frame = synthetic_episodes([("active", p, v) for p, vs in values.items() for v in vs])
    frame["normalised"] = frame["raw"]
    for policy, flags in (stopped or {}).items():
        frame.loc[frame["policy"] == policy, "stopped"] = flags
    return frame


def test_an_agent_closing_six_tenths_of_the_gap_with_spread_meets_every_part():
    rng = np.random.default_rng(1)
    n = 30
    fixed = 0.8 + 0.02 * rng.standard_normal(n)
    values = {"best_fixed": list(fixed), "fuzzy": list(fixed - 0.05), "oracle": list(fixed + 0.2),
              "agent.zip": list(fixed + 0.12 + 0.01 * rng.standard_normal(n))}
    (check,) = learned.family_agent_checks(frame_of(values), ["agent.zip"], "normalised", PAIR_COLUMNS)
    agent = np.array(values["agent.zip"])
    assert check.scheduler == "best_fixed" and check.pairs == n
    assert check.over_scheduler == pytest.approx(np.mean(agent - fixed))
    assert check.gap_closed == pytest.approx(np.mean(agent - fixed) / 0.2)
    assert check.p_best_fixed < 1e-6 and check.p_fuzzy < 1e-6
    assert check.met == {"over_scheduler": True, "gap": True, "wilcoxon": True, "stops": True}


def test_an_agent_that_stops_more_than_fuzzy_or_closes_little_of_the_gap_is_named():
    n = 10
    values = {"best_fixed": [0.8] * n, "fuzzy": [0.85] * n, "oracle": [1.0] * n,
              "agent.zip": [0.87, 0.89] * (n // 2)}
    stopped = {"agent.zip": [True] + [False] * (n - 1), "fuzzy": [False] * n}
    (check,) = learned.family_agent_checks(frame_of(values, stopped), ["agent.zip"], "normalised", PAIR_COLUMNS)
    assert check.scheduler == "fuzzy" and check.over_scheduler == pytest.approx(0.03)
    assert check.gap_closed == pytest.approx(0.4) and (check.stops, check.fuzzy_stops) == (1, 0)
    assert check.met == {"over_scheduler": False, "gap": False, "wilcoxon": True, "stops": False}
    lines = learned.learned_markdown([check])
    assert any(line.startswith("| agent.zip | +0.030") and line.endswith("| not: over_scheduler, gap, stops |")
               for line in lines)


def test_no_checks_without_an_agent_a_scale_or_a_reference():
    frame = frame_of({"best_fixed": [0.8] * 6, "fuzzy": [0.7] * 6, "oracle": [1.0] * 6})
    assert learned.family_agent_checks(frame, [], "normalised", PAIR_COLUMNS) == "no trained agent in the run"
    assert learned.learned_markdown("no trained agent in the run") == []
    assert learned.family_agent_checks(frame, ["a.zip"], "raw", PAIR_COLUMNS) == "no normalised scale"
    without = frame[frame["policy"] != "oracle"]
    assert learned.family_agent_checks(without, ["a.zip"], "normalised", PAIR_COLUMNS) == "oracle not in the run"
