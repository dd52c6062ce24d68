"""The statistics of every report: bootstrap CIs, paired differences and tests, correlations, medians.

One module, so that the benchmark, compare, training-modes, swivel and reproduce reports state their
uncertainty the same way:

- :func:`bootstrap_ci`: the percentile bootstrap CI of a mean (resampling episodes, a fixed seed, so a
  report regenerates to the same digits);
- :func:`bootstrap_column_means`: the resampled means of several paired columns at once, for a CI of a
  ratio of means (issue 20's criterion, benchmarks/headroom.py);
- :func:`paired_difference`: a - b over the episodes both policies ran, with its bootstrap CI;
- :func:`paired_test`: the two-sided Wilcoxon signed-rank test (the verdict) and the paired t-test;
  below :data:`MIN_PAIRS` pairs the exact signed-rank test cannot reach p < :data:`ALPHA` whatever the
  data (its smallest two-sided p on n pairs is 2 / 2^n, 0.0625 at n = 5);
- :func:`pearson_table`: Pearson's r and p between criteria across subjects (000 Table 10);
- :func:`median_iqr`: the median and quartiles of per-episode values (002 Fig. 9's summary).

SDs are sample SDs (ddof = 1) unless a caller says otherwise.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

N_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0
CI_LEVEL = 0.95
ALPHA = 0.05
MIN_PAIRS = 6  # the fewest pairs whose exact two-sided Wilcoxon p can fall below ALPHA (2 / 2^6 = 0.031)


# ------------------------------------------------------------------------------------- bootstrap

def bootstrap_ci(values: Sequence[float], n_resamples: int = N_RESAMPLES, level: float = CI_LEVEL,
                 seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean: ``n_resamples`` resamples of the values with replacement."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return math.nan, math.nan
    return percentile_ci(bootstrap_column_means(values[:, None], n_resamples, seed)[:, 0], level)


def bootstrap_column_means(matrix: Any, n_resamples: int = N_RESAMPLES, seed: int = BOOTSTRAP_SEED) -> np.ndarray:
    """(n_resamples, k) means of the k columns of ``matrix`` (n rows, k columns) over resamples of its
    rows with replacement: a ratio of means, whose numerator and denominator share rows, resampled
    jointly. Its column j's percentiles are :func:`bootstrap_ci` of that column (the same draws)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    rng = np.random.default_rng(seed)
    return matrix[rng.integers(0, matrix.shape[0], size=(n_resamples, matrix.shape[0]))].mean(axis=1)


def percentile_ci(samples: Any, level: float = CI_LEVEL) -> tuple[float, float]:
    alpha = (1.0 - level) / 2.0
    lo, hi = np.percentile(np.asarray(samples, np.float64), [100.0 * alpha, 100.0 * (1.0 - alpha)])
    return float(lo), float(hi)


def ci_excludes_zero(ci: tuple[float, float]) -> bool:
    return ci[0] > 0 or ci[1] < 0


class Difference(NamedTuple):
    """a - b over the paired episodes, with the bootstrap CI of its mean."""

    a: str
    b: str
    mean: float
    ci: tuple[float, float]
    pairs: int


def paired_series(frame, label: str, column: str, pair_columns: Sequence[str], by: str):
    """``column`` of ``label``'s rows (``frame[by] == label``) indexed by the pair columns."""
    series = frame[frame[by] == label].set_index(list(pair_columns))[column]
    if series.index.has_duplicates:
        raise ValueError(f"{by} {label!r} has more than one episode per {tuple(pair_columns)}")
    return series


def paired_difference(frame, a: str, b: str, column: str, pair_columns: Sequence[str],
                      by: str = "policy") -> Difference:
    """a - b of ``column`` over the episodes both ran (rows matched on ``pair_columns``; a pair with a NaN
    is left out), with its bootstrap CI."""
    left = paired_series(frame, a, column, pair_columns, by)
    right = paired_series(frame, b, column, pair_columns, by)
    diff = (left - right).dropna().to_numpy(dtype=np.float64)
    mean = float(diff.mean()) if diff.size else math.nan
    return Difference(a, b, mean, bootstrap_ci(diff), int(diff.size))


# ------------------------------------------------------------------------------------- paired tests

@dataclass(frozen=True)
class PairedTest:
    """values - against over paired samples: the mean difference and the two tests' p-values."""

    n_pairs: int
    mean_difference: float
    sd_difference: float
    wilcoxon_p: float
    ttest_p: float


def paired_test(values: Any, against: Any) -> PairedTest:
    """Two-sided Wilcoxon signed-rank and paired t-test of ``values - against``, pair by pair.

    Pairs with a NaN are left out; no pair left gives NaN throughout. Identical values (every difference
    0) give p = 1; a constant non-zero difference gives a paired-t p of 0 (t is infinite).
    """
    from scipy import stats

    values, against = np.asarray(values, dtype=np.float64), np.asarray(against, dtype=np.float64)
    if values.shape != against.shape or values.ndim != 1:
        raise ValueError(f"paired samples must be two 1-D arrays of one length, got {values.shape} and "
                         f"{against.shape}")
    d = (values - against)[np.isfinite(values) & np.isfinite(against)]
    if d.size == 0:
        return PairedTest(0, math.nan, math.nan, math.nan, math.nan)
    mean, sd = float(d.mean()), float(d.std(ddof=1)) if d.size > 1 else math.nan
    if not d.any():
        return PairedTest(d.size, 0.0, 0.0 if d.size > 1 else math.nan, 1.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # scipy's normal approximation at tiny n
        wilcoxon_p = float(stats.wilcoxon(d).pvalue)
        if d.size < 2:
            ttest_p = math.nan
        elif sd == 0.0:
            ttest_p = 0.0
        else:
            ttest_p = float(stats.ttest_1samp(d, 0.0).pvalue)
    return PairedTest(int(d.size), mean, sd, wilcoxon_p, ttest_p)


def paired_values(frame, label: str, column: str, against: str, pair_columns: Sequence[str],
                  by: str = "label") -> tuple[np.ndarray, np.ndarray]:
    """``column`` of ``label``'s episodes and of ``against``'s matching ones, in one order; ValueError
    when an episode of ``label`` has no partner."""
    mine = paired_series(frame, label, column, pair_columns, by)
    theirs = paired_series(frame, against, column, pair_columns, by)
    missing = mine.index.difference(theirs.index)
    if len(missing):
        raise ValueError(f"{len(missing)} episode(s) of {label!r} have no {against!r} partner, e.g. "
                         f"{missing[0]}")
    return mine.to_numpy(dtype=float), theirs.loc[mine.index].to_numpy(dtype=float)


def mean_sd(values: Any) -> tuple[float, float]:
    """The mean and the sample SD (NaN below two values)."""
    values = np.asarray(values, dtype=np.float64)
    return float(values.mean()), float(values.std(ddof=1)) if values.size > 1 else math.nan


# ------------------------------------------------------------------------------------- correlations

@dataclass(frozen=True)
class PearsonTable:
    """Pearson's r and two-sided p-values between criteria across subjects (000 Table 10 layout)."""

    criteria: tuple[str, ...]
    r: np.ndarray  # (k, k), rows and columns in `criteria` order; diagonal 1
    p: np.ndarray  # (k, k); diagonal 0

    def at(self, a: str, b: str) -> tuple[float, float]:
        """(r, p) between criteria ``a`` and ``b``."""
        i, j = self.criteria.index(a), self.criteria.index(b)
        return float(self.r[i, j]), float(self.p[i, j])


def pearson_table(data: Any, criteria: tuple[str, ...]) -> PearsonTable:
    """Pearson correlations (scipy.stats.pearsonr) between ``criteria`` across subjects.

    ``data`` maps each criterion name to per-subject values (a dict of arrays or a pandas DataFrame);
    000 Table 10 correlates the RMS master error, M-S error and deviation of the ten subjects.
    """
    from scipy.stats import pearsonr

    from bilateral_env.series import checked_series, same_length

    columns = {c: checked_series(c, data[c], ndim=1) for c in criteria}
    n = same_length(**columns)
    if n < 3:
        raise ValueError(f"need at least 3 subjects for a correlation, got {n}")
    for c, v in columns.items():
        if np.ptp(v) == 0:
            raise ValueError(f"{c}: constant across subjects, its correlation is undefined")
    k = len(criteria)
    r, p = np.eye(k), np.zeros((k, k))
    for i in range(k):
        for j in range(i + 1, k):
            res = pearsonr(columns[criteria[i]], columns[criteria[j]])
            r[i, j] = r[j, i] = res.statistic
            p[i, j] = p[j, i] = res.pvalue
    return PearsonTable(tuple(criteria), r, p)


# ------------------------------------------------------------------------------------- medians

def median_iqr(values: Any) -> tuple[float, np.ndarray]:
    """The median and the (25th, 75th) percentiles of the values."""
    values = np.asarray(values, dtype=np.float64)
    return float(np.median(values)), np.percentile(values, [25, 75])
