from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftrobot import fault_tolerance, optimal_k, post_failure_sigmas

from conftest import random_rotation, seeds


def _random_jacobian(seed: int, m: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(m, n))


def test_sigmas_match_direct_svd() -> None:
    j = _random_jacobian(3, 6, 7)
    direct = [np.linalg.svd(np.delete(j, f, axis=1), compute_uv=False).min() for f in range(7)]
    np.testing.assert_allclose(post_failure_sigmas(j), direct, rtol=1e-12)
    ft = fault_tolerance(j)
    assert ft.worst_joint == int(np.argmin(direct)) + 1
    assert ft.k == min(direct)


@settings(max_examples=60, deadline=None)
@given(seed=seeds, mn=st.sampled_from([(2, 3), (3, 5), (6, 7), (6, 8), (3, 4)]))
def test_k_invariant_under_column_permutation(seed: int, mn: tuple[int, int]) -> None:
    m, n = mn
    rng = np.random.default_rng(seed)
    j = rng.normal(size=(m, n))
    perm = rng.permutation(n)
    assert math.isclose(
        fault_tolerance(j[:, perm]).k, fault_tolerance(j).k, rel_tol=1e-9, abs_tol=1e-12
    )


@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_k_invariant_under_task_frame_rotation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    j = rng.normal(size=(6, 7))
    r = random_rotation(rng)
    big = np.block([[r, np.zeros((3, 3))], [np.zeros((3, 3)), r]])
    assert math.isclose(fault_tolerance(big @ j).k, fault_tolerance(j).k, rel_tol=1e-9)


@settings(max_examples=100, deadline=None)
@given(seed=seeds, mn=st.sampled_from([(1, 2), (2, 3), (3, 5), (6, 7), (6, 9)]))
def test_k_never_exceeds_eq4_bound(seed: int, mn: tuple[int, int]) -> None:
    m, n = mn
    j = np.random.default_rng(seed).normal(size=(m, n))
    ft = fault_tolerance(j)
    assert ft.k <= ft.bound * (1 + 1e-12)
    assert ft.bound == optimal_k(m, n, float(np.linalg.norm(j, 2)))


@settings(max_examples=40, deadline=None)
@given(seed=seeds)
def test_isotropic_equal_norm_columns_attain_bound(seed: int) -> None:
    """Any orthogonal Q times Eq. (5) stays optimal: Q J has the same K."""
    from ftrobot import canonical_jacobian, is_optimally_fault_tolerant

    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    j = 2.5 * q @ canonical_jacobian(6, 7)
    assert is_optimally_fault_tolerant(j)
    assert math.isclose(fault_tolerance(j).k, 2.5 * math.sqrt(1 / 7), rel_tol=1e-9)
