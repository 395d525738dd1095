"""The compiled K, eigen-solver and post-failure determinant signs against numpy."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from ftrobot import load_robot
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.k_kernel import (
    RANK_CERTIFY_MIN,
    TaskRows,
    _sym_eig,
    det_signs,
    k_above,
    k_measure,
    new_k_buffers,
    new_track_buffers,
    rank_above,
    track_start,
    track_step,
)

from conftest import random_realizable_jacobian

ROWS = {"pose": TaskRows(0, 6), "position": TaskRows(0, 3), "orientation": TaskRows(3, 3)}


def post_failure_sigmas(jac: np.ndarray) -> np.ndarray:
    """``^f sigma_m`` by numpy: the least singular value of ``jac`` without column ``f``."""
    return np.array(
        [
            np.linalg.svd(np.delete(jac, f, axis=1), compute_uv=False).min()
            for f in range(jac.shape[1])
        ]
    )


@pytest.mark.parametrize("task", sorted(ROWS))
def test_k_matches_svd_of_every_post_failure_jacobian(task: str) -> None:
    rng = np.random.default_rng(1)
    rows = ROWS[task]
    kb = new_k_buffers(7)
    for i in range(200):
        jac = random_realizable_jacobian(rng, scale=0.3 + i / 100)
        k, worst = k_measure(jac, rows, kb)
        ref = post_failure_sigmas(jac[rows.first : rows.first + rows.m])
        np.testing.assert_allclose(kb.sig, ref, atol=1e-10 * max(1.0, ref.max()))
        assert k == pytest.approx(ref.min(), abs=1e-10)
        gap = np.sort(ref)[1] - ref.min()
        if gap > 1e-8:
            assert worst == int(np.argmin(ref))


@pytest.mark.parametrize("task", sorted(ROWS))
def test_k_above_decides_k_against_svd(task: str) -> None:
    """``K > c`` from one shifted Cholesky factor, for c below, at and above K (numpy's SVD)."""
    rng = np.random.default_rng(11)
    rows = ROWS[task]
    kb = new_k_buffers(7)
    decided = {True: 0, False: 0}
    for i in range(300):
        jac = random_realizable_jacobian(rng, scale=0.3 + i / 150)
        if i % 10 == 0:
            jac[:, 5] = jac[:, 1]  # K = 0: two equal columns
        k_ref = post_failure_sigmas(jac[rows.first : rows.first + rows.m]).min()
        for c in (0.0, 1e-6, 0.2, k_ref * 0.999, k_ref * 1.001, k_ref + 0.05, max(k_ref - 0.05, 0)):
            if abs(k_ref - c) <= 1e-9:
                continue  # within rounding of the threshold: either answer is right
            got = k_above(jac, rows, c, kb)
            assert got == (k_ref > c), (i, c, k_ref)
            decided[got] += 1
    assert min(decided.values()) > 200  # both answers were exercised


def test_rank_above_certifies_only_regular_jacobians() -> None:
    """True only where sigma_6 / sigma_1 exceeds the ratio; True for most regular ones."""
    rng = np.random.default_rng(12)
    kb = new_k_buffers(7)
    rows = ROWS["pose"]
    certified = 0
    for i in range(300):
        jac = random_realizable_jacobian(rng, scale=0.5 + i / 150)
        u, sv, vt = np.linalg.svd(jac, full_matrices=False)
        sv[-1] *= 10.0 ** -rng.uniform(0, 9)  # from regular to far below the ratio
        jac = (u * sv) @ vt
        ratio = sv.min() / sv.max()
        for tol in (1e-6, 1e-4, 1e-2):
            if rank_above(jac, rows, tol, kb):
                certified += 1
                assert ratio > tol, (i, tol, ratio)
                # and the ratio k_measure's eigenvalues give exceeds it too (the tracer's test)
                k_measure(jac, rows, kb)
                assert np.sqrt(max(kb.w[0], 0.0) / kb.w[5]) > tol
            elif ratio > 4 * tol * np.sqrt(7 * 6):  # far above: the certificate must not fail
                pytest.fail(f"regular Jacobian {i} (ratio {ratio:.3g}) not certified at {tol}")
    assert certified > 200
    assert not rank_above(random_realizable_jacobian(rng), rows, RANK_CERTIFY_MIN / 2, kb)


def test_batched_k_matches_svd() -> None:
    """The threaded batch of the engine: K, the worst joint (1-based) and every sigma."""
    engine = BatchEngine(load_robot("robot2"))
    qs = engine.arm.random_configurations(300, np.random.default_rng(2))
    for task, rows in (("pose", slice(0, 6)), ("position", slice(0, 3))):
        k, worst, sig = engine.fault_tolerance(qs, task)  # type: ignore[arg-type]
        for i in range(0, 300, 3):
            ref = post_failure_sigmas(engine.arm.jacobian(qs[i])[rows])
            np.testing.assert_allclose(sig[i], ref, atol=1e-9)
            assert k[i] == pytest.approx(ref.min(), abs=1e-9)
            if np.sort(ref)[1] - ref.min() > 1e-8:
                assert worst[i] == int(np.argmin(ref)) + 1


def test_k_of_a_singular_post_failure_jacobian_is_zero() -> None:
    """Two equal columns: losing any other joint leaves a rank-deficient ^fJ."""
    jac = random_realizable_jacobian(np.random.default_rng(3))
    jac[:, 4] = jac[:, 2]
    kb = new_k_buffers(7)
    k, worst = k_measure(jac, ROWS["pose"], kb)
    assert k == pytest.approx(0.0, abs=1e-7)
    assert worst not in (2, 4)
    assert kb.sig[2] > 1e-3 and kb.sig[4] > 1e-3


@pytest.mark.parametrize("m", [3, 6])
def test_sym_eig_matches_eigh(m: int) -> None:
    @nb.njit(cache=False)
    def eig(a, w, u):  # type: ignore[no-untyped-def]
        _sym_eig(a, w, u)

    rng = np.random.default_rng(4)
    for rank in range(1, m + 1):
        b = rng.normal(size=(m, rank))
        a = b @ b.T
        w, u = np.empty(m), np.empty((m, m))
        eig(a.copy(), w, u)
        ref = np.linalg.eigvalsh(a)
        np.testing.assert_allclose(w, ref, atol=1e-12 * ref.max())
        np.testing.assert_allclose(u.T @ u, np.eye(m), atol=1e-12)
        np.testing.assert_allclose(u @ np.diag(w) @ u.T, a, atol=1e-12 * ref.max())


def test_det_signs_match_numpy() -> None:
    rng = np.random.default_rng(5)
    work, signs = np.empty((6, 6)), np.empty(7, np.int64)
    for _ in range(200):
        jac = random_realizable_jacobian(rng)
        det_signs(jac, ROWS["pose"], work, signs)
        ref = [np.sign(np.linalg.det(np.delete(jac, f, axis=1))) for f in range(7)]
        np.testing.assert_array_equal(signs, ref)


def test_det_signs_of_a_zero_column() -> None:
    """A zero column: every ^fJ that keeps it has determinant 0."""
    jac = random_realizable_jacobian(np.random.default_rng(6))
    jac[:, 3] = 0.0
    work, signs = np.empty((6, 6)), np.empty(7, np.int64)
    det_signs(jac, ROWS["pose"], work, signs)
    expected = np.zeros(7, np.int64)
    expected[3] = np.sign(np.linalg.det(np.delete(jac, 3, axis=1)))
    np.testing.assert_array_equal(signs, expected)
    assert expected[3] != 0


def test_track_step_follows_k_along_a_path() -> None:
    """The watch against numpy at every point of a joint-space path of Robot 1.

    Until a post-failure determinant first changes sign the least K is the
    running minimum of K; from then on it is 0 and ``crossed`` is 1.
    """
    arm = load_robot("robot1")
    rng = np.random.default_rng(7)
    crossings = 0
    for _ in range(20):
        q0 = arm.random_configurations(1, rng)[0]
        q1 = q0 + 0.2 * rng.normal(size=7)  # short segments: some cross K = 0, some do not
        path = [q0 + t * (q1 - q0) for t in np.linspace(0, 1, 40)]
        jacs = [arm.jacobian(q) for q in path]
        tb = new_track_buffers(7)
        track_start(jacs[0], ROWS["pose"], tb)
        kmin, crossed = tb.k0[0], 0
        signs0 = np.sign([np.linalg.det(np.delete(jacs[0], f, axis=1)) for f in range(7)])
        ref_kmin = post_failure_sigmas(jacs[0]).min()
        assert kmin == pytest.approx(ref_kmin, abs=1e-10)
        ref_crossed = 0
        for jac in jacs[1:]:
            kmin, crossed = track_step(jac, ROWS["pose"], tb, kmin, crossed)
            signs = np.sign([np.linalg.det(np.delete(jac, f, axis=1)) for f in range(7)])
            if ref_crossed or np.any(signs != signs0):
                ref_crossed, ref_kmin = 1, 0.0
            else:
                ref_kmin = min(ref_kmin, post_failure_sigmas(jac).min())
            assert crossed == ref_crossed
            assert kmin == pytest.approx(ref_kmin, abs=1e-10)
        crossings += ref_crossed
    assert 0 < crossings < 20  # both kinds of path were seen


def test_track_step_without_signs_keeps_the_running_minimum() -> None:
    """Non-square post-failure Jacobians (position task, 7 joints): K only, ``crossed`` -1."""
    arm = load_robot("robot1")
    path = arm.random_configurations(15, np.random.default_rng(8))
    tb = new_track_buffers(7)
    jac0 = arm.jacobian(path[0])
    track_start(jac0, ROWS["position"], tb)
    kmin, crossed = tb.k0[0], -1
    ks = [post_failure_sigmas(jac0[:3]).min()]
    for q in path[1:]:
        jac = arm.jacobian(q)
        kmin, crossed = track_step(jac, ROWS["position"], tb, kmin, crossed)
        ks.append(post_failure_sigmas(jac[:3]).min())
        assert crossed == -1
        assert kmin == pytest.approx(min(ks), abs=1e-10)
