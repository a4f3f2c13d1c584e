"""Interval estimates over seeds (Agarwal et al. 2021, "Deep RL at the edge of the statistical
precipice"): the mean and the interquartile mean of a score, the probability that one scheme's run
beats another's, each with a percentile-bootstrap confidence interval whose resamples draw the
seeds of each scheme independently (the stratified bootstrap of ``rliable``, one task per env).

scipy's ``bootstrap``, not ``rliable``: rliable imports ``arch``, whose latest release (7.2) does
not import under pandas 3 (``deprecate_kwarg`` changed its signature). The statistics are rliable's:
IQM is ``scipy.stats.trim_mean(x, 0.25)`` (with fewer than 4 seeds it trims nothing: the mean), and
the probability of improvement is the Mann-Whitney U statistic over n × m, ties counting one half.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from scipy import stats

from pcrl.config import StatisticsConfig


def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean: the mean of the middle half (25 % trimmed from each end)."""
    return stats.trim_mean(x, 0.25, axis=axis)


def mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis)


def probability_of_improvement(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """P(X > Y) + ½ P(X = Y) for a run X of one scheme and Y of the other, over all pairs of seeds."""
    x, y = np.moveaxis(x, axis, -1)[..., :, None], np.moveaxis(y, axis, -1)[..., None, :]
    return ((x > y) + 0.5 * (x == y)).mean(axis=(-2, -1))


STATISTICS = {"mean": mean, "iqm": iqm}


def interval(samples: tuple[np.ndarray, ...], statistic, cfg: StatisticsConfig) -> dict[str, float]:
    """``statistic(*samples)`` and its ``cfg.confidence`` percentile-bootstrap interval, each sample
    resampled on its own (``cfg.resamples`` times, seeded by ``cfg.seed``: the same numbers on every
    run). One seed per sample gives a point interval."""
    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    estimate = float(statistic(*samples))
    if min(len(s) for s in samples) < 2 or all(np.ptp(s) == 0 for s in samples):
        return {"estimate": estimate, "low": estimate, "high": estimate}
    with warnings.catch_warnings():  # a resample of identical values is a degenerate distribution
        warnings.simplefilter("ignore")
        result = stats.bootstrap(
            samples,
            statistic,
            n_resamples=cfg.resamples,
            confidence_level=cfg.confidence,
            method="percentile",
            vectorized=True,
            rng=np.random.default_rng(cfg.seed),
        )
    ci = result.confidence_interval
    return {"estimate": estimate, "low": float(ci.low), "high": float(ci.high)}


def score_intervals(values: list[float], cfg: StatisticsConfig) -> dict[str, dict[str, float]]:
    """Mean and IQM of a score over seeds, each with its interval."""
    return {name: interval((np.asarray(values),), fn, cfg) for name, fn in STATISTICS.items()}


def improvement(values: list[float], baseline: list[float], cfg: StatisticsConfig) -> dict[str, Any]:
    """Probability that a run of the scheme scores above a run of the baseline, with its interval."""
    return interval((np.asarray(values), np.asarray(baseline)), probability_of_improvement, cfg)


def verdict(low: float, high: float, neutral: float = 0.5) -> str:
    """"better" / "worse" when the interval excludes ``neutral``, else "within noise"."""
    return "better" if low > neutral else "worse" if high < neutral else "within noise"
