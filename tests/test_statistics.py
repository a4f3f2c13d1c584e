"""Interval estimates over seeds: IQM, probability of improvement, bootstrap intervals."""

import numpy as np
import pytest
from conftest import shipped

from pcrl.analysis.statistics import (
    improvement,
    interval,
    iqm,
    mean,
    probability_of_improvement,
    score_intervals,
    verdict,
)
from pcrl.config import StatisticsConfig

CFG = shipped(StatisticsConfig, resamples=2000)


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm(np.array([0.0, 10, 1, 2, 3, 4, 100, -50])) == pytest.approx(2.5)  # 1, 2, 3, 4
    assert iqm(np.array([0.0, 1, 5])) == pytest.approx(2.0)  # under 4 seeds nothing is trimmed


def test_probability_of_improvement_counts_pairs_and_halves_ties():
    assert probability_of_improvement(np.array([1.0, 2]), np.array([1.0, 0])) == 0.875  # 0.5 + 1 + 1 + 1
    assert probability_of_improvement(np.array([0.0, 0]), np.array([1.0])) == 0.0
    batched = probability_of_improvement(np.array([[1.0, 2], [0, 0]]), np.array([[1.0, 0], [0, 0]]))
    assert batched.tolist() == [0.875, 0.5]  # the bootstrap calls it on a batch of resamples


def test_intervals_cover_the_true_mean_at_about_their_level():
    rng = np.random.default_rng(0)
    covered = [
        (ci := interval((rng.normal(1.0, 1.0, size=20),), mean, CFG))["low"] <= 1.0 <= ci["high"] for _ in range(200)
    ]
    assert 0.88 <= np.mean(covered) <= 0.99  # nominal 0.95; the percentile bootstrap runs a little narrow


def test_intervals_are_repeatable_and_points_where_nothing_varies():
    values = [0.2, 0.9, 0.4, 1.0, 0.7]
    assert score_intervals(values, CFG) == score_intervals(values, CFG)
    other = score_intervals(values, shipped(StatisticsConfig, resamples=2000, seed=1))["mean"]
    assert other != score_intervals(values, CFG)["mean"]  # the seed drives the resampling
    assert interval((np.ones(3),), mean, CFG) == {"estimate": 1.0, "low": 1.0, "high": 1.0}
    assert interval((np.array([0.3]),), mean, CFG) == {"estimate": 0.3, "low": 0.3, "high": 0.3}


def test_improvement_tells_a_clear_gain_from_noise():
    clear = improvement([0.9, 1.0, 0.95, 0.85, 1.0], [0.1, 0.0, 0.2, 0.05, 0.1], CFG)
    assert clear["estimate"] == 1.0 and verdict(clear["low"], clear["high"]) == "better"
    noise = improvement([0.5, 0.9, 0.2, 0.7, 0.4], [0.6, 0.3, 0.8, 0.5, 0.45], CFG)
    assert noise["low"] < 0.5 < noise["high"] and verdict(noise["low"], noise["high"]) == "within noise"
    worse = improvement([0.0, 0.1, 0.0], [0.9, 1.0, 0.8], CFG)
    assert verdict(worse["low"], worse["high"]) == "worse"
