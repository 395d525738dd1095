"""Tests of ftrobot.studies.k_histogram: K counted on the fixed bins."""

from __future__ import annotations

import numpy as np

from ftrobot.studies.k_histogram import K_BINS, KHistogram


def test_histogram_fixed_bins() -> None:
    h = KHistogram.of(np.array([0.0, 1e-9, 0.3, 7.0, np.nan]))
    assert h.total == 4 and h.counts[0] == 2 and h.counts[-1] == 1
    assert h.counts[K_BINS.index(0.2)] == 1
    assert h.to_dict() == {"bins": list(K_BINS), "counts": list(h.counts)}


def test_fractions_sum_to_one_or_are_zero() -> None:
    h = KHistogram.of(np.random.default_rng(0).uniform(0.0, 1.0, 50))
    assert h.total == 50
    np.testing.assert_allclose(h.fractions(), np.asarray(h.counts) / 50, rtol=0, atol=0)
    assert KHistogram.of(np.array([np.nan])).fractions().sum() == 0.0
