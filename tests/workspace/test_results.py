"""Per-sample results: the kernel's arrays, chunks joined, storage round trip."""

from __future__ import annotations

import numpy as np

from ftrobot.workspace.classify import SampleArrays
from ftrobot.workspace.results import FIELDS, SampleResults


def _filled(count: int, seed: int) -> SampleResults:
    rng = np.random.default_rng(seed)
    res = SampleResults.empty(count)
    res.flags[:] = rng.integers(0, 64, count)
    res.k_design[::2] = rng.uniform(0, 1, (count + 1) // 2)
    res.k_any[:] = rng.uniform(0, 1, count)
    res.kmin_path[1::3] = 0.0
    res.crossed[:] = rng.integers(-1, 2, count)
    res.iterations[:] = rng.integers(0, 2000, count)
    return res


def test_fields_are_the_kernel_outputs() -> None:
    assert FIELDS == SampleArrays._fields


def test_arrays_are_the_same_memory() -> None:
    """The kernel writes into the results through :attr:`SampleResults.arrays`."""
    res = SampleResults.empty(5)
    arrays = res.arrays
    arrays.flags[2] = 9
    arrays.k_design[1] = 0.5
    assert res.flags[2] == 9 and res.k_design[1] == 0.5
    for field in FIELDS:
        assert getattr(arrays, field) is getattr(res, field)


def test_empty_means_not_reached() -> None:
    res = SampleResults.empty(3)
    assert len(res) == 3
    assert np.all(res.flags == 0) and np.all(res.crossed == -1) and np.all(res.iterations == 0)
    assert np.all(np.isnan(res.k_design)) and np.all(np.isnan(res.k_any))


def test_concatenate_and_head() -> None:
    a, b = _filled(7, 1), _filled(4, 2)
    both = SampleResults.concatenate([a, b])
    assert len(both) == 11
    head = both.head(7)
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(head, field), getattr(a, field))
        np.testing.assert_array_equal(getattr(both, field)[7:], getattr(b, field))


def test_storage_round_trip() -> None:
    """Everything exactly, K included (a resumed run must equal an uninterrupted one)."""
    res = _filled(50, 3)
    back = SampleResults.from_arrays(res.to_arrays())
    for field in ("flags", "crossed", "iterations", "k_design", "k_any", "kmin_path"):
        np.testing.assert_array_equal(getattr(back, field), getattr(res, field))
