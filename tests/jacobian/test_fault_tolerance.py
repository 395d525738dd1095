from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftrobot import fault_tolerance, optimal_k, post_failure_sigmas
from ftrobot.exceptions import InvalidJacobianError
from ftrobot.jacobian.fault_tolerance import stacked_fault_tolerance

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


@pytest.mark.parametrize("mn", [(3, 7), (6, 7), (2, 5)])
def test_stacked_equals_the_loop_of_single_jacobians_exactly(mn: tuple[int, int]) -> None:
    """Every field of a 4 x 5 stack, bit for bit, equals fault_tolerance of each Jacobian."""
    m, n = mn
    stack = np.random.default_rng(7).normal(size=(4, 5, m, n))
    stack[1, 2] = 0.0  # a rank-deficient one: K = 0, every sigma 0
    ft = stacked_fault_tolerance(stack)
    assert ft.k.shape == ft.bound.shape == ft.worst_joint.shape == (4, 5)
    assert ft.sigma_after_failure.shape == (4, 5, n)
    assert ft.singular_values.shape == (4, 5, m)
    sig = post_failure_sigmas(stack)
    for i, j in np.ndindex(4, 5):
        one = fault_tolerance(stack[i, j])
        assert ft.k[i, j] == one.k
        assert ft.worst_joint[i, j] == one.worst_joint
        assert ft.bound[i, j] == one.bound
        assert np.array_equal(ft.sigma_after_failure[i, j], one.sigma_after_failure)
        assert np.array_equal(ft.singular_values[i, j], one.singular_values)
        assert np.array_equal(sig[i, j], post_failure_sigmas(stack[i, j]))


def test_stacked_of_one_jacobian_has_scalar_fields() -> None:
    j = _random_jacobian(5, 6, 7)
    ft = stacked_fault_tolerance(j)
    assert ft.k.shape == () and ft.sigma_after_failure.shape == (7,)
    assert float(ft.k) == fault_tolerance(j).k


def test_stacked_rejects_bad_stacks() -> None:
    stack = np.random.default_rng(0).normal(size=(3, 6, 7))
    stack[2, 4, 1] = np.nan
    with pytest.raises(InvalidJacobianError, match=r"Jacobian \(2,\) of the stack"):
        stacked_fault_tolerance(stack)
    with pytest.raises(InvalidJacobianError, match="m < n"):
        post_failure_sigmas(np.ones((3, 7, 6)))
    with pytest.raises(InvalidJacobianError, match="non-empty"):
        post_failure_sigmas(np.ones((0, 6, 7)))
    with pytest.raises(InvalidJacobianError, match="numeric"):
        post_failure_sigmas([[["a"] * 7] * 6])
