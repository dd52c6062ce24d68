"""Issue 20's criterion (benchmarks/headroom.py): known answers on synthetic episodes, on both scales."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import synthetic_episodes

from benchmarks import headroom
from benchmarks.benchmark import PAIR_COLUMNS
from engine.stats import MIN_PAIRS, bootstrap_column_means, percentile_ci


def episodes(raws: dict[str, list[float]]):
    return synthetic_episodes([("passive", policy, raw) for policy, values in raws.items() for raw in values])


def checks_of(raws):
    return {(c.a, c.b): c for c in headroom.family_checks(episodes(raws), PAIR_COLUMNS)}


def test_constant_differences_give_the_known_fractions_of_each_span():
    # limp -4 (the extreme that does not compete), stiff -1, best_fixed -0.8, oracle -0.5: O - E = 0.5, O - W = 3.5
    n = 12
    by_pair = checks_of({"limp": [-4.0] * n, "stiff": [-1.0] * n, "best_fixed": [-0.8] * n, "oracle": [-0.5] * n})
    oracle, stiff, limp = by_pair["oracle", "best_fixed"], by_pair["best_fixed", "stiff"], by_pair["best_fixed", "limp"]
    assert oracle.headroom.mean == pytest.approx(0.6) and oracle.headroom.ci == pytest.approx((0.6, 0.6))
    assert oracle.d4rl.mean == pytest.approx(0.3 / 3.5) and oracle.d4rl.ci == pytest.approx((0.3 / 3.5,) * 2)
    assert stiff.headroom.mean == pytest.approx(0.4) and stiff.d4rl.mean == pytest.approx(0.2 / 3.5)
    assert limp.headroom.mean == pytest.approx(6.4) and limp.d4rl.mean == pytest.approx(3.2 / 3.5)
    assert oracle.pairs == n
    assert all(c.met("headroom") for c in by_pair.values())
    # the same run fails D4RL's scale: 0.3 / 3.5 < 0.15 and 0.2 / 3.5 < 0.10
    assert not oracle.met("d4rl") and not stiff.met("d4rl") and limp.met("d4rl")


def test_an_extreme_within_a_tenth_of_the_headroom_of_best_fixed_fails_the_trade_off():
    n = 12   # best_fixed - stiff = 0.04 of O - E = 0.5: 0.08 < 0.10
    by_pair = checks_of({"limp": [-3.0] * n, "stiff": [-1.0] * n, "best_fixed": [-0.96] * n, "oracle": [-0.5] * n})
    assert {pair: c.met("headroom") for pair, c in by_pair.items()} == {
        ("oracle", "best_fixed"): True, ("best_fixed", "limp"): True, ("best_fixed", "stiff"): False}
    document = headroom.criterion_document({"passive": list(by_pair.values())}, {"held_out_design": True})
    assert document["families"]["passive"]["met"] == {"headroom": False, "d4rl": False}


def test_the_ci_resamples_numerator_and_span_together():
    rng = np.random.default_rng(0)
    n = 30
    raws = {"limp": list(-1.2 + 0.2 * rng.standard_normal(n)), "stiff": [-3.0] * n,
            "best_fixed": list(-0.8 + 0.1 * rng.standard_normal(n)),
            "oracle": list(-0.7 + 0.3 * rng.standard_normal(n))}
    check = checks_of(raws)["oracle", "best_fixed"]
    table = np.column_stack([raws[p] for p in headroom.REFERENCES])
    means = bootstrap_column_means(table)
    expected = percentile_ci((means[:, 3] - means[:, 2]) / (means[:, 3] - means[:, 0]))
    assert check.headroom.ci == pytest.approx(expected, rel=1e-12)
    point = table.mean(axis=0)
    assert check.headroom.mean == pytest.approx((point[3] - point[2]) / (point[3] - point[0]), rel=1e-12)
    # not the CI of the numerator over a fixed span (the oracle's mean is in both: they move together)
    fixed_span = percentile_ci((means[:, 3] - means[:, 2]) / (point[3] - point[0]))
    assert abs(check.headroom.ci[0] - fixed_span[0]) > 1e-3 or abs(check.headroom.ci[1] - fixed_span[1]) > 1e-3
    assert check.headroom.mean >= 0.15 and check.headroom.ci[0] < 0.10 and not check.met("headroom")


def test_a_resample_without_headroom_counts_against_the_lower_bound():
    n = 8   # the oracle ties the better extreme in most episodes: many resamples have no positive span
    raws = {"limp": [-1.0] * n, "stiff": [-3.0] * n, "best_fixed": [-1.05] * (n - 1) + [-0.9],
            "oracle": [-1.0] * (n - 1) + [-0.2]}
    check = checks_of(raws)["oracle", "best_fixed"]
    assert check.headroom.mean > 0.15 and check.headroom.ci[0] == -np.inf and not check.met("headroom")


def test_no_verdict_below_min_pairs_or_without_a_reference_or_headroom():
    few = MIN_PAIRS - 1
    assert "fewer than" in headroom.family_checks(
        episodes({p: [-1.0 + 0.1 * j] * few for j, p in enumerate(headroom.REFERENCES)}), PAIR_COLUMNS)
    n = 8
    assert headroom.family_checks(episodes({"limp": [-1.0] * n, "stiff": [-2.0] * n, "oracle": [-0.5] * n}),
                                  PAIR_COLUMNS) == "best_fixed not in the run"
    assert "no headroom" in headroom.family_checks(
        episodes({"limp": [-0.9] * n, "stiff": [-3.7] * n, "best_fixed": [-0.8] * n, "oracle": [-1.0] * n}),
        PAIR_COLUMNS)
    # an episode a reference lacks (NaN raw) leaves the pairs; too few left means no verdict
    raws = {"limp": [-1.0] * n, "stiff": [-2.0] * n, "best_fixed": [-0.8] * n, "oracle": [-0.5] * n}
    raws["stiff"][:3] = [float("nan")] * 3
    assert "5 episodes that every reference ran" in headroom.family_checks(episodes(raws), PAIR_COLUMNS)


def test_the_better_extreme_is_the_zero_whichever_it_is():
    assert headroom.ordered_extremes({"limp": -0.9, "stiff": -3.7}) == ("limp", "stiff")
    assert headroom.ordered_extremes({"limp": -4.7, "stiff": -0.7}) == ("stiff", "limp")


def test_the_report_table_gives_both_scales_and_a_verdict_only_on_the_held_out_design():
    n = 12
    judged = headroom.family_checks(episodes({"limp": [-4.0] * n, "stiff": [-1.0] * n, "best_fixed": [-0.8] * n,
                                              "oracle": [-0.5] * n}), PAIR_COLUMNS)
    lines = headroom.criterion_markdown("passive", judged, held_out=True)
    assert lines[0].startswith("Issue 20's criterion (benchmarks/headroom.py): headroom scale met, D4RL scale not met.")
    assert "| oracle - best_fixed | 0.600 [0.600, 0.600] (met) | 0.086 [0.086, 0.086] (not met) | 12 | " \
           ">= 0.15, CI lower >= 0.1 |" in lines
    assert "no verdict (not the held-out design)" in headroom.criterion_markdown("passive", judged, held_out=False)[0]
    document = headroom.criterion_document({"passive": judged}, {"held_out_design": False})
    assert "met" not in document["families"]["passive"]
    assert document["families"]["passive"]["checks"][0]["headroom"] == {"mean": pytest.approx(0.6),
                                                                         "ci": pytest.approx([0.6, 0.6]), "met": True}
