"""What the analysis stages accept as embeddings."""

import numpy as np
import pytest

from pcrl.cpc import usable_embeddings
from pcrl.errors import DataError


def test_usable_embeddings_refuse_nan_and_a_single_point_of_distinct_states():
    z = np.random.default_rng(0).normal(size=(50, 8)).astype(np.float32)
    assert usable_embeddings(z, "cpc.pt") is z
    with pytest.raises(DataError, match="cpc.pt: the encoder gives non-finite"):
        usable_embeddings(np.where(np.arange(50)[:, None] == 7, np.nan, z), "cpc.pt")
    one_point = np.repeat(z[:1], 50, axis=0)
    with pytest.raises(DataError, match="cpc.pt: all 50 embeddings are the same point"):
        usable_embeddings(one_point, "cpc.pt")
    assert usable_embeddings(one_point, "cpc.pt", distinct=False) is one_point  # one goal state, repeated
