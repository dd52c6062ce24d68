"""engine/stats.py, the one statistics module: the bootstrap, paired differences and tests, correlations.

The numbers on a fixed synthetic set are those the code gave before it was gathered here (the
benchmark's bootstrap_ci and paired_difference, compare's paired_test, at commit b014343), to the bit.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from conftest import synthetic_episodes

from engine import stats

PAIR_COLUMNS = ("env_id", "subject", "stage", "seed")


def test_the_numbers_are_the_old_codes_on_a_synthetic_set():
    rng = np.random.default_rng(22)
    a = rng.normal(0.6, 0.2, 30)
    b = a - rng.normal(0.05, 0.1, 30)
    assert stats.bootstrap_ci(a) == (0.5029852462389286, 0.6600152040659332)
    frame = synthetic_episodes([("f", "a", v) for v in a] + [("f", "b", v) for v in b])
    assert tuple(stats.paired_difference(frame, "a", "b", "raw", PAIR_COLUMNS)) == (
        "a", "b", 0.08791264637893186, (0.043758960007376925, 0.13003901680828597), 30)
    test = stats.paired_test(a, b)
    assert (test.n_pairs, test.mean_difference, test.sd_difference, test.wilcoxon_p, test.ttest_p) == (
        30, 0.08791264637893186, 0.1230739229196558, 0.0009517744183540344, 0.0005072024636846754)


def test_paired_values_refuse_an_episode_without_a_partner_or_run_twice():
    frame = synthetic_episodes([("f", "a", 1.0), ("f", "a", 2.0), ("f", "b", 1.0)])
    with pytest.raises(ValueError, match="1 episode\\(s\\) of 'a' have no 'b' partner"):
        stats.paired_values(frame, "a", "raw", "b", PAIR_COLUMNS, by="policy")
    twice = pd.concat([frame, frame])
    with pytest.raises(ValueError, match="more than one episode"):
        stats.paired_values(twice, "a", "raw", "b", PAIR_COLUMNS, by="policy")


def test_median_iqr_and_mean_sd():
    median, (q1, q3) = stats.median_iqr([1.0, 2.0, 3.0, 4.0, 100.0])
    assert (median, q1, q3) == (3.0, 2.0, 4.0)
    mean, sd = stats.mean_sd([1.0, 3.0])
    assert (mean, sd) == (2.0, math.sqrt(2.0))
    assert math.isnan(stats.mean_sd([1.0])[1])


def test_bootstrap_ci_is_scipys_percentile_interval():
    from scipy.stats import bootstrap

    x = np.random.default_rng(3).normal(1.0, 2.0, 40)
    kwargs = dict(n_resamples=10_000, method="percentile", confidence_level=0.95, vectorized=True)
    # the same generator draws the same resamples: scipy's interval to rounding
    same = bootstrap((x,), np.mean, rng=np.random.default_rng(stats.BOOTSTRAP_SEED), **kwargs).confidence_interval
    np.testing.assert_allclose(stats.bootstrap_ci(x), (same.low, same.high), rtol=0, atol=1e-12)
    # other resamples: within Monte Carlo error (~0.04 standard errors of the mean at 10,000 resamples)
    other = bootstrap((x,), np.mean, rng=np.random.default_rng(123), **kwargs).confidence_interval
    se = x.std(ddof=1) / math.sqrt(x.size)
    lo, hi = stats.bootstrap_ci(x)
    assert abs(lo - other.low) < 0.15 * se and abs(hi - other.high) < 0.15 * se
    assert lo < x.mean() < hi and (hi - lo) == pytest.approx(2 * 1.96 * se, rel=0.1)
    assert stats.bootstrap_ci([0.7]) == (0.7, 0.7)
    assert stats.bootstrap_ci(x) == stats.bootstrap_ci(x)  # fixed seed


def test_paired_difference_pairs_the_same_episodes():
    frame = synthetic_episodes([("f", "a", v) for v in (1.0, 2.0, 5.0)] + [("f", "b", v) for v in (0.5, 1.5, 4.5)])
    frame = pd.concat([frame, synthetic_episodes([("f", "b", 9.0)] * 4).iloc[3:]])  # b's seed 3: no pair, left out
    comparison = stats.paired_difference(frame, "a", "b", "raw", PAIR_COLUMNS)
    assert comparison.pairs == 3
    assert comparison.mean == pytest.approx(0.5)
    assert comparison.ci == pytest.approx((0.5, 0.5))  # every pair differs by 0.5


# ------------------------------------------------------------------------------------ paired statistics
def test_better_by_a_constant_on_every_pair_is_significant_with_the_right_difference():
    reference = np.random.default_rng(0).normal(0.7, 0.05, size=30)
    test = stats.paired_test(reference + 0.02, reference)
    assert test.n_pairs == 30
    assert test.mean_difference == pytest.approx(0.02, abs=1e-12)
    assert test.sd_difference == pytest.approx(0.0, abs=1e-12)
    assert test.wilcoxon_p < 1e-6          # 30 positive differences of one size
    assert test.ttest_p < 1e-6


def test_identical_policies_differ_by_zero_with_p_one():
    values = np.linspace(0.5, 0.9, 15)
    test = stats.paired_test(values, values.copy())
    assert (test.n_pairs, test.mean_difference, test.wilcoxon_p, test.ttest_p) == (15, 0.0, 1.0, 1.0)


def test_noise_without_an_effect_is_not_significant_and_nan_pairs_are_left_out():
    rng = np.random.default_rng(1)
    reference = rng.normal(0.7, 0.05, size=40)
    values = reference + rng.normal(0.0, 0.01, size=40)
    values[[3, 7]] = np.nan
    test = stats.paired_test(values, reference)
    d = np.delete(values - reference, [3, 7])
    assert test.n_pairs == 38
    assert test.mean_difference == pytest.approx(d.mean())
    assert test.wilcoxon_p > 0.05 and test.ttest_p > 0.05
    assert math.isnan(stats.paired_test([np.nan], [0.5]).wilcoxon_p)


def test_paired_test_matches_scipy_on_uneven_differences():
    import scipy.stats

    rng = np.random.default_rng(2)
    reference = rng.normal(0.7, 0.05, size=20)
    values = reference + rng.normal(0.01, 0.02, size=20)
    test = stats.paired_test(values, reference)
    assert test.wilcoxon_p == pytest.approx(scipy.stats.wilcoxon(values, reference).pvalue)
    assert test.ttest_p == pytest.approx(scipy.stats.ttest_rel(values, reference).pvalue)


