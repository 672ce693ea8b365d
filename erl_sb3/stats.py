"""Statistics for comparing methods over seeds: for small samples of a discrete score (G), with one
baseline shared by several comparisons. Each function takes the per-seed scores of two methods."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
from scipy import stats

BOOTSTRAP_RESAMPLES = 2000
ALTERNATIVES = ("greater", "less", "two-sided")


def iqm(x: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% (scipy's 25%-trimmed mean)."""
    return float(stats.trim_mean(x, 0.25))


def iqm_ci(x: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """95% percentile-bootstrap CI of the IQM. The bootstrap is stratified by task: with one
    scenario per experiment there is one stratum, so runs are resampled with replacement."""
    if len(x) < 2 or np.all(x == x[0]):
        return float(iqm(x)), float(iqm(x))
    res = stats.bootstrap((x,), iqm, n_resamples=BOOTSTRAP_RESAMPLES, method="percentile",
                          rng=np.random.default_rng(seed), vectorized=False)  # fmt: skip
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


@contextmanager
def _quiet() -> Iterator[None]:
    """SciPy warns of precision loss when one sample is constant (G often is); the result stands."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def welch_p(x: np.ndarray, y: np.ndarray, alternative: str = "two-sided") -> float:
    """Welch's t-test p-value (NaN when it is undefined: fewer than 2 runs or no variance)."""
    if len(x) < 2 or len(y) < 2 or (np.var(x) == 0 and np.var(y) == 0):
        return float("nan")
    with _quiet():
        return float(stats.ttest_ind(x, y, equal_var=False, alternative=alternative).pvalue)


def mannwhitney_p(x: np.ndarray, y: np.ndarray, alternative: str = "two-sided") -> float:
    """Mann-Whitney U p-value (SciPy's: exact without ties, else the normal approximation with the
    tie correction, as G's many ties need); NaN for an empty sample or when every score is equal."""
    if len(x) == 0 or len(y) == 0 or np.all(np.concatenate([x, y]) == x[0]):
        return float("nan")
    return float(stats.mannwhitneyu(x, y, alternative=alternative).pvalue)


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) as rliable defines it: over every pair of runs, 1 when x wins, 1/2 on a tie, 0 else
    (the Mann-Whitney U of ``x`` over n·m)."""
    x, y = np.asarray(x, float)[:, None], np.asarray(y, float)[None, :]
    return float(((x > y) + 0.5 * (x == y)).mean())  # compared, not subtracted: inf ties inf


def probability_of_improvement_ci(x: np.ndarray, y: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """95% percentile-bootstrap CI of :func:`probability_of_improvement`, resampling each method's
    runs on their own (stratified by task; one stratum here)."""
    rng = np.random.default_rng(seed)
    x, y = np.asarray(x, float), np.asarray(y, float)
    xs = x[rng.integers(len(x), size=(BOOTSTRAP_RESAMPLES, len(x)))]
    ys = y[rng.integers(len(y), size=(BOOTSTRAP_RESAMPLES, len(y)))]
    xs, ys = xs[:, :, None], ys[:, None, :]
    p = ((xs > ys) + 0.5 * (xs == ys)).mean((1, 2))
    return float(np.quantile(p, 0.025)), float(np.quantile(p, 0.975))


def mean_difference_ci(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """(mean(x) - mean(y), 95% CI low, high): Welch's t interval, the one that matches Welch's test
    (NaN bounds when it is undefined)."""
    diff = float(np.mean(x) - np.mean(y))
    if len(x) < 2 or len(y) < 2 or (np.var(x) == 0 and np.var(y) == 0):
        return diff, float("nan"), float("nan")
    with _quiet():
        ci = stats.ttest_ind(x, y, equal_var=False).confidence_interval(0.95)
    return diff, float(ci.low), float(ci.high)


def holm(pvalues: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values for comparisons that share one family (reject where the
    adjusted p < alpha). NaN p-values are left out of the family and stay NaN."""
    p = np.asarray(pvalues, float)
    valid = np.flatnonzero(~np.isnan(p))
    order = valid[np.argsort(p[valid], kind="stable")]
    m = len(order)
    adjusted = np.full(len(p), np.nan)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted.tolist()
