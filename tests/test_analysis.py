"""What the analysis stages accept as embeddings."""

import numpy as np
import pytest

from pcrl.errors import DataError
from pcrl.representation.cpc import usable_embeddings


def test_usable_embeddings_refuse_nan_and_a_single_point_of_distinct_states():
    z = np.random.default_rng(0).normal(size=(50, 8)).astype(np.float32)
    assert usable_embeddings(z, "cpc.pt") is z
    with pytest.raises(DataError, match="cpc.pt: the encoder gives non-finite"):
        usable_embeddings(np.where(np.arange(50)[:, None] == 7, np.nan, z), "cpc.pt")
    one_point = np.repeat(z[:1], 50, axis=0)
    with pytest.raises(DataError, match="cpc.pt: all 50 embeddings are the same point"):
        usable_embeddings(one_point, "cpc.pt")
    assert usable_embeddings(one_point, "cpc.pt", distinct=False) is one_point  # one goal state, repeated


def test_band_fits_report_each_third_of_the_range_and_see_a_flat_far_band():
    from pcrl.analysis.geometry import band_fits

    path = np.arange(1.0, 31.0)  # 1..30: thirds [0, 10), [10, 20), [20, 30]
    latent = np.minimum(path, 12.0)  # tracks the true distance, then saturates
    bands = band_fits(path, latent)
    assert [(b["from"], b["to"], b["pairs"]) for b in bands.values()] == [(0, 10, 9), (10, 20, 10), (20, 30, 11)]
    assert bands["near"]["spearman"] == pytest.approx(1.0)
    assert bands["far"]["spearman"] is None  # flat: no ranking at all where a reward needs one
    assert bands["middle"]["pearson"] < 1.0


def test_order_accuracy_counts_only_clearly_different_pairs():
    from pcrl.analysis.geometry import order_accuracy

    path = np.array([0.0, 1.0, 10.0, 11.0])
    right = order_accuracy(path, path * 2, seed=0, samples=2000)
    assert right["fraction_right"] == 1.0 and right["margin"] == 0.25
    swapped = np.array([0.0, 20.0, 10.0, 11.0])  # pair 1 (true 1.0) looks farther than pairs 2, 3
    result = order_accuracy(path, swapped, seed=0, samples=2000)
    assert 0.2 < result["fraction_right"] < 0.8  # the near-ties 0~1 and 10~11 are never compared
    assert order_accuracy(path, np.zeros(4), seed=0, samples=2000)["fraction_right"] == 0.0  # ties are wrong
