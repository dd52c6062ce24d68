"""Issue 20's criterion on the headroom scale (benchmarks/headroom.py): known answers on synthetic episodes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import synthetic_episodes

from benchmarks import headroom
from benchmarks.benchmark import PAIR_COLUMNS


def episodes(raws: dict[str, list[float]]):
    return synthetic_episodes([("passive", policy, raw) for policy, values in raws.items() for raw in values])


def test_constant_differences_give_the_known_fractions_of_the_headroom_and_of_d4rls_span():
    # limp -4 (the extreme that does not compete), stiff -1, best_fixed -0.8, oracle -0.5: O - E = 0.5
    n = 12
    checks = headroom.family_checks(episodes({"limp": [-4.0] * n, "stiff": [-1.0] * n,
                                              "best_fixed": [-0.8] * n, "oracle": [-0.5] * n}), PAIR_COLUMNS)
    by_pair = {(c.a, c.b): c for c in checks}
    oracle = by_pair["oracle", "best_fixed"]
    assert oracle.mean == pytest.approx(0.6) and oracle.ci == pytest.approx((0.6, 0.6))
    assert oracle.d4rl_mean == pytest.approx(0.3 / 3.5) and oracle.pairs == n
    assert by_pair["best_fixed", "stiff"].mean == pytest.approx(0.4)
    assert by_pair["best_fixed", "limp"].mean == pytest.approx(6.4)
    assert all(c.met for c in checks)
    # on D4RL's scale the same run would fail both: 0.3 / 3.5 < 0.15 and 0.2 / 3.5 < 0.10
    assert by_pair["best_fixed", "stiff"].d4rl_mean < 0.10 and oracle.d4rl_mean < 0.15


def test_an_extreme_within_a_tenth_of_the_headroom_of_best_fixed_fails_the_trade_off():
    n = 12   # best_fixed - stiff = 0.04 of O - E = 0.5: 0.08 < 0.10
    checks = headroom.family_checks(episodes({"limp": [-3.0] * n, "stiff": [-1.0] * n,
                                              "best_fixed": [-0.96] * n, "oracle": [-0.5] * n}), PAIR_COLUMNS)
    met = {(c.a, c.b): c.met for c in checks}
    assert met == {("oracle", "best_fixed"): True, ("best_fixed", "limp"): True, ("best_fixed", "stiff"): False}
    assert not headroom.criterion_document({"passive": checks})["families"]["passive"]["met"]


def test_a_mean_above_015_with_a_ci_lower_bound_below_010_is_not_met():
    rng = np.random.default_rng(0)
    n = 30   # oracle - best_fixed = 0.1 raw on average (0.2 of O - E = 0.5), spread 0.3 raw per episode
    best, noise = [-0.8] * n, 0.3 * rng.standard_normal(n)
    oracle = list(-0.7 + noise - noise.mean())
    checks = headroom.family_checks(episodes({"limp": [-1.2] * n, "stiff": [-3.0] * n, "best_fixed": best,
                                              "oracle": oracle}), PAIR_COLUMNS)
    first = checks[0]
    assert (first.a, first.b) == ("oracle", "best_fixed")
    assert first.mean == pytest.approx(0.2) and first.ci[0] < 0.10 and not first.met


def test_the_better_extreme_is_the_zero_whichever_it_is_and_a_missing_reference_is_named():
    n = 4
    scale = headroom.family_scale({"limp": -0.9, "stiff": -3.7, "best_fixed": -0.8, "oracle": -0.6})
    assert scale == headroom.Scale("limp", -0.9, -3.7, -0.6)
    assert headroom.family_checks(episodes({"limp": [-1.0] * n, "stiff": [-2.0] * n, "oracle": [-0.5] * n}),
                                  PAIR_COLUMNS) == "best_fixed not in the run"
    assert "no headroom" in headroom.family_scale({"limp": -0.9, "stiff": -3.7, "best_fixed": -0.8, "oracle": -1.0})
    assert "no headroom" in headroom.family_scale({"limp": -0.9, "stiff": -3.7, "best_fixed": -0.8,
                                                   "oracle": float("nan")})
