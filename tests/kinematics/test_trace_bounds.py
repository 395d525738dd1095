"""The threshold mode's cheap certificates, from the corrector's Cholesky factor.

:func:`~ftrobot.kinematics.trace_kernel._rank_certified` (``sigma_6 / sigma_1``
above the rank tolerance) and :func:`~ftrobot.kinematics.trace_kernel._k_upper`
(an upper bound of K that lets the tracer skip a ``k_above`` it proves False)
against numpy's SVD, on realizable, near-singular and nearly dependent
Jacobians, with the position rows scaled as the tracer scales them.
"""

from __future__ import annotations

import numpy as np
import pytest

from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.k_kernel import (
    RANK_CERTIFY_MIN,
    k_measure,
    new_k_buffers,
    rank_above,
)

from conftest import random_realizable_jacobian

#: Length scales of the position rows (Robot 1's is about 5.6).
SCALES = (0.3, 1.0, 5.6)


def post_failure_sigmas(jac: np.ndarray) -> np.ndarray:
    """``^f sigma_6`` by numpy: the least singular value of ``jac`` without column ``f``."""
    return np.array(
        [np.linalg.svd(np.delete(jac, f, axis=1), compute_uv=False).min() for f in range(7)]
    )


def factor(jac: np.ndarray, length: float) -> tuple[np.ndarray, bool]:
    """The tracer's Cholesky factor of ``Jw Jw^T`` (``tk._factor``)."""
    a = np.empty((6, 6))
    ok = tk._factor(np.ascontiguousarray(jac), 1.0 / length, a)
    return a, bool(ok)


def certify(jac: np.ndarray, length: float, ratio: float) -> tuple[bool, float, np.ndarray]:
    """``_rank_certified`` of ``jac``; also ``tr(J J^T)`` and ``1 / diag(L)`` it wrote.

    Not certified where the factorisation fails (the tracer rejects that step).
    """
    a, ok = factor(jac, length)
    if not ok:
        return False, np.nan, np.empty(6)
    rd, x, ku = np.empty(6), np.empty(7), np.full(4, np.nan)
    got = bool(tk._rank_certified(1.0 / length, ratio, a, rd, x, ku))
    return got, float(ku[3]), rd


def k_upper(jac: np.ndarray, length: float) -> float:
    """``_k_upper`` of ``jac``, after the rank certificate it follows in the tracer."""
    a, ok = factor(jac, length)
    assert ok
    rd, x, ku = np.empty(6), np.empty(7), np.full(4, np.nan)
    assert tk._rank_certified(1.0 / length, RANK_CERTIFY_MIN, a, rd, x, ku)
    w = np.empty((8, 7))
    return float(tk._k_upper(np.ascontiguousarray(jac), 1.0 / length, a, rd, ku[3], w))


def conditioned(rng: np.random.Generator, i: int, decades: float = 9.0) -> np.ndarray:
    """A realizable Jacobian with its least singular value scaled down by up to ``10^decades``."""
    jac = random_realizable_jacobian(rng, scale=0.5 + i / 150)
    u, sv, vt = np.linalg.svd(jac, full_matrices=False)
    sv[-1] *= 10.0 ** -rng.uniform(0, decades)
    return np.ascontiguousarray((u * sv) @ vt)


@pytest.mark.parametrize("length", SCALES)
def test_rank_certificate_is_rank_aboves_criterion(length: float) -> None:
    """Certified only above twice the ratio (then rank_above certifies too); far above, always."""
    rng = np.random.default_rng(31)
    kb = new_k_buffers(7)
    rows = tk.POSE_ROWS
    certified = refused = 0
    for i in range(300):
        jac = conditioned(rng, i)
        sv = np.linalg.svd(jac, compute_uv=False)
        ratio = sv.min() / sv.max()
        for tol in (1e-6, 1e-4, 1e-2):
            got, tr, _rd = certify(jac, length, tol)
            if got:
                np.testing.assert_allclose(tr, np.sum(jac * jac), rtol=1e-12)
                certified += 1
                assert ratio > 2 * tol * (1 - 1e-9), (i, tol, ratio)
                assert rank_above(jac, rows, tol, kb), (i, tol, ratio)
                k_measure(jac, rows, kb)  # the ratio the tracer's stop test reads
                assert np.sqrt(max(kb.w[0], 0.0) / kb.w[5]) > tol
            else:
                refused += 1
                # |X D|_F^2 <= 6 / lambda_min and tr <= 6 lambda_max: certified above 12 tol
                assert ratio < 12.01 * tol, (i, tol, ratio)
    assert certified > 150 and refused > 100  # both answers were exercised
    assert not certify(random_realizable_jacobian(rng), length, RANK_CERTIFY_MIN / 2)[0]


@pytest.mark.parametrize("length", SCALES)
def test_k_upper_bounds_k_and_is_tight_where_k_is_small(length: float) -> None:
    """At least the SVD's K on every Jacobian; where K ~ 1e-7, within its rounding margin."""
    rng = np.random.default_rng(32)
    ratios = []
    for i in range(200):
        # ill-conditioned down to sigma_6 / sigma_1 ~ 1e-5, where the tracer still certifies
        jac = conditioned(rng, i, 4.0) if i % 2 else random_realizable_jacobian(rng)
        ref = post_failure_sigmas(jac).min()
        up = k_upper(np.ascontiguousarray(jac), length)
        assert up >= ref, (i, up, ref)
        ratios.append(up / ref)
    # a tangent of a convex function: close where the root is small against lambda_min(J J^T)
    assert np.median(ratios) < 1.2
    for _ in range(50):  # a column nearly dependent on another: K about 1e-7
        jac = random_realizable_jacobian(rng)
        d = rng.normal(size=6)
        jac[:, 5] = jac[:, 1] + 1e-6 * d / np.linalg.norm(d)
        ref = post_failure_sigmas(jac).min()
        up = k_upper(np.ascontiguousarray(jac), length)
        scale = max(length**2, 1.0 / length**2)
        margin = tk.UPPER_TRACE * float(np.sum(jac * jac)) * scale  # of K^2
        slopes = np.sum(np.linalg.solve(jac @ jac.T, jac) ** 2, axis=0)  # |(J J^T)^-1 j_f|^2
        zeta = tk.UPPER_ZETA / slopes.min()  # the largest zeta margin of a joint, in K^2
        assert ref <= up
        assert up**2 <= (ref**2 + zeta) * (1 + 1e-6) + 1.01 * margin


def test_k_upper_of_a_zero_column_is_near_zero() -> None:
    """A zero column: losing any other joint leaves five columns, so K = 0; the bound is tiny."""
    rng = np.random.default_rng(33)
    jac = random_realizable_jacobian(rng)
    jac[:, 3] = 0.0
    assert post_failure_sigmas(jac).min() < 1e-12
    s1 = np.linalg.norm(jac, 2)
    assert 0.0 <= k_upper(np.ascontiguousarray(jac), 1.0) < 1e-5 * s1
