"""The compiled K and post-failure determinant signs against numpy, and K against the old kernel.

K is checked against numpy's SVD of every ``^f J`` to the bound the kernel's
docstring proves, ``|error| <= C eps (sigma_1 + kappa^2 K)``, on random,
near-singular, tied and rank-deficient Jacobians, and against the kernel it
replaced (one eigen-decomposition of ``J J^T``, kept here as a reference),
whose error grows like ``eps sigma_1^2 / K``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import pytest

from ftrobot import load_robot
from ftrobot.jacobian.matrix import canonical_jacobian
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.k_kernel import (
    RANK_CERTIFY_MIN,
    TaskRows,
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
POSE = ROWS["pose"]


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
        low = max(k_ref - 0.05, 0.0)  # a float, as every caller passes c
        for c in (0.0, 1e-6, 0.2, k_ref * 0.999, k_ref * 1.001, k_ref + 0.05, low):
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


def test_tangent_signs_are_the_determinants_signs() -> None:
    """The tracer's signs from a null vector and one determinant equal all n determinants'.

    Random Jacobians with either sign of their unit null vector, one with a
    column nearly dependent on another (a small ``det(^f J)``), one with a zero
    column (every ``^f J`` that keeps it has determinant 0, its null vector is
    that joint's axis).
    """
    from ftrobot.kinematics.trace_kernel import tangent_signs

    rng = np.random.default_rng(7)
    kb = new_track_buffers(7)
    work, ref = np.empty((6, 6)), np.empty(7, np.int64)
    jacs = [random_realizable_jacobian(rng) for _ in range(300)]
    near = random_realizable_jacobian(rng)
    near[:, 5] = near[:, 1] + 1e-9 * rng.normal(size=6)
    zero = random_realizable_jacobian(rng)
    zero[:, 3] = 0.0
    axis = np.zeros(7)
    axis[3] = 1.0  # the zero column's null vector, exactly (the SVD's has round-off elsewhere)
    for jac in [*jacs, near, zero]:
        t = axis if jac is zero else np.ascontiguousarray(np.linalg.svd(jac)[2][-1])
        det_signs(jac, ROWS["pose"], work, ref)
        for sign in (1.0, -1.0):
            tangent_signs(jac, sign * t, kb)
            np.testing.assert_array_equal(kb.signs, ref)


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


# --- accuracy of K: the bound, near-singular, tied and rank-deficient Jacobians ---

EPS = np.finfo(float).eps
#: The constant of the tested bound |sigma - svd| <= C eps (sigma_1 + kappa^2 sigma).
BOUND_C = 64.0


def error_bound(jac: np.ndarray, sig: np.ndarray) -> np.ndarray:
    """``C eps (sigma_1 + kappa^2 ^f sigma_m)`` per joint, the bound of ``k_kernel``'s docstring."""
    sv = np.linalg.svd(jac, compute_uv=False)
    kappa2 = (sv[0] / sv[-1]) ** 2 if sv[-1] > 0 else np.inf
    return (
        BOUND_C * EPS * (sv[0] + np.minimum(kappa2 * sig, sv[0] * sv[0] / np.maximum(sig, 1e-300)))
    )


def near_dependent(rng: np.random.Generator, delta: float) -> np.ndarray:
    """Column 5 = column 1 plus ``delta`` times a random unit vector: K about ``delta / 10``."""
    jac = random_realizable_jacobian(rng)
    d = rng.normal(size=6)
    jac[:, 5] = jac[:, 1] + delta * d / np.linalg.norm(d)
    return jac


@nb.njit(cache=False)
def _old_sym_eig(a, w, u):  # type: ignore[no-untyped-def]
    """The replaced kernel's cyclic Jacobi on J J^T (reference only)."""
    m = a.shape[0]
    for i in range(m):
        for j in range(m):
            u[i, j] = 1.0 if i == j else 0.0
    scale = 0.0
    for i in range(m):
        for j in range(m):
            scale += a[i, j] * a[i, j]
    for _sweep in range(30):
        rotated = False
        for p in range(m - 1):
            for r in range(p + 1, m):
                apr = a[p, r]
                if abs(apr) <= 1e-15 * math.sqrt(scale):
                    continue
                rotated = True
                theta = (a[r, r] - a[p, p]) / (2.0 * apr)
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):
                    akp, akr = a[k, p], a[k, r]
                    a[k, p] = c * akp - s * akr
                    a[k, r] = s * akp + c * akr
                for k in range(m):
                    apk, ark = a[p, k], a[r, k]
                    a[p, k] = c * apk - s * ark
                    a[r, k] = s * apk + c * ark
                for k in range(m):
                    ukp, ukr = u[k, p], u[k, r]
                    u[k, p] = c * ukp - s * ukr
                    u[k, r] = s * ukp + c * ukr
        if not rotated:
            break
    for i in range(m):
        w[i] = a[i, i]
    for i in range(1, m):
        j = i
        while j > 0 and w[j - 1] > w[j]:
            w[j - 1], w[j] = w[j], w[j - 1]
            for k in range(m):
                u[k, j - 1], u[k, j] = u[k, j], u[k, j - 1]
            j -= 1


@nb.njit(cache=False)
def _old_lowest_after_rank_one(w, bt, bnorm2):  # type: ignore[no-untyped-def]
    """The replaced kernel's secular equation ``1 = sum bt_k^2 / (w_k - mu)`` (reference only)."""
    m = w.shape[0]
    lam1 = w[0]
    lo = lam1 - bnorm2
    hi = lam1
    if bnorm2 <= 0.0:
        return lam1
    tol = 1e-15 * (abs(lam1) + bnorm2)
    mu = lo
    for _it in range(100):
        psi = 0.0
        dpsi = 0.0
        for k in range(m):
            d = w[k] - mu
            if d <= 0.0:
                psi = np.inf
                break
            t = bt[k] * bt[k] / d
            psi += t
            dpsi += t / d
        f = 1.0 - psi
        if f == 0.0:
            return mu
        if f > 0.0:
            lo = mu
        else:
            hi = mu
        if hi - lo <= tol:
            break
        nxt = np.nan
        if np.isfinite(psi):
            d1 = lam1 - mu
            q = dpsi * d1 * d1
            p = psi - dpsi * d1
            if p < 1.0:
                nxt = lam1 - q / (1.0 - p)
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        if abs(nxt - mu) <= tol:
            return nxt
        mu = nxt
    return 0.5 * (lo + hi)


@nb.njit(cache=False)
def old_post_failure_sigmas(jac):  # type: ignore[no-untyped-def]
    """``^f sigma_m`` by the replaced kernel: eigen-decomposition of J J^T, then downdates."""
    m, n = jac.shape
    a = np.ascontiguousarray(jac @ jac.T)
    w, u, bt, sig = np.empty(m), np.empty((m, m)), np.empty(m), np.empty(n)
    _old_sym_eig(a, w, u)
    for f in range(n):
        b2 = 0.0
        for i in range(m):
            bt[i] = 0.0
            for k in range(m):
                bt[i] += u[k, i] * jac[k, f]
            b2 += jac[i, f] * jac[i, f]
        lam = _old_lowest_after_rank_one(w, bt, b2)
        sig[f] = math.sqrt(lam) if lam > 0.0 else 0.0
    return sig


def k_sigmas(jac: np.ndarray, rows: TaskRows = POSE) -> tuple[float, int, np.ndarray]:
    """K, the worst joint and a copy of every ``^f sigma_m`` from the compiled kernel."""
    kb = new_k_buffers(jac.shape[1])
    k, worst = k_measure(jac, rows, kb)
    return k, worst, kb.sig.copy()


@pytest.mark.parametrize(("task", "seed"), [("pose", 21), ("position", 22), ("orientation", 23)])
def test_k_within_the_proved_bound_of_svd(task: str, seed: int) -> None:
    """Random Jacobians: every ^f sigma_m within the bound, and 1e-12 relative where that is
    above the SVD's own rounding (K > 1e-3 sigma_1); the old kernel was not."""
    rng = np.random.default_rng(seed)
    rows = ROWS[task]
    worst_rel, old_worse = 0.0, 0
    for i in range(300):
        jac = random_realizable_jacobian(rng, scale=0.3 + i / 100)
        sub = jac[rows.first : rows.first + rows.m]
        k, _worst, sig = k_sigmas(jac, rows)
        ref = post_failure_sigmas(sub)
        err = np.abs(sig - ref)
        assert np.all(err <= error_bound(sub, ref)), (i, err, error_bound(sub, ref))
        s1 = np.linalg.norm(sub, 2)
        big = ref > 1e-3 * s1
        worst_rel = max(worst_rel, float((err[big] / ref[big]).max(initial=0.0)))
        assert k == sig.min() and abs(k - ref.min()) <= error_bound(sub, ref).max()
        old_worse += int(
            np.abs(old_post_failure_sigmas(np.ascontiguousarray(sub)) - ref).max() > err.max()
        )
    assert worst_rel <= 1e-12
    if task == "pose":  # small K/sigma_1 is common in the pose task (K/sigma_1 ~ 1e-5)
        assert old_worse > 150


@pytest.mark.parametrize("delta", [1e-5, 1e-9])
def test_k_of_near_singular_jacobians(delta: float) -> None:
    """A column nearly dependent on another: K ~ 1e-6, 1e-10, to ~eps sigma_1 (old: ~1e-8)."""
    rng = np.random.default_rng(24)
    old_errors = []
    for _ in range(50):
        jac = near_dependent(rng, delta)
        k, worst, sig = k_sigmas(jac)
        ref = post_failure_sigmas(jac)
        s1 = np.linalg.norm(jac, 2)
        assert 1e-3 * delta < ref.min() < delta  # the construction does make K small
        np.testing.assert_array_less(np.abs(sig - ref), BOUND_C * EPS * s1)
        assert abs(k - ref.min()) <= BOUND_C * EPS * s1
        assert worst not in (1, 5)  # losing either copy leaves a regular ^fJ
        old_errors.append(np.abs(old_post_failure_sigmas(jac) - ref).max() / (EPS * s1))
    # through J J^T the error is ~ eps sigma_1^2 / K: far outside the bound for K ~ 1e-10
    if delta == 1e-9:
        assert np.median(old_errors) > 100 * BOUND_C


@pytest.mark.parametrize(("m", "n"), [(6, 7), (3, 7), (6, 8), (3, 5)])
def test_k_of_canonical_jacobians_ties_exactly(m: int, n: int) -> None:
    """Eq. (5) and its tight frames: every ^f sigma_m is sqrt((n - m) / n), all tied."""
    jac = canonical_jacobian(m, n)
    expected = math.sqrt((n - m) / n)
    rng = np.random.default_rng(25)
    for rotated in (False, True):
        if rotated:  # a rotated task frame and a scale: the ties stay ties
            q, _r = np.linalg.qr(rng.normal(size=(m, m)))
            jac = 2.5 * q @ jac
            expected *= 2.5
        k, worst, sig = k_sigmas(jac, TaskRows(0, m))
        np.testing.assert_allclose(sig, expected, rtol=1e-14)
        assert k == pytest.approx(expected, rel=1e-14)
        assert sig.max() - sig.min() <= 16 * EPS * expected  # tied to rounding
        assert worst == int(np.argmin(sig))


def test_k_ties_of_two_equal_columns() -> None:
    """Equal columns 2 and 4: ^2 sigma = ^4 sigma (the same matrix), every other one is 0."""
    rng = np.random.default_rng(26)
    for _ in range(50):
        jac = random_realizable_jacobian(rng)
        jac[:, 4] = jac[:, 2]
        k, worst, sig = k_sigmas(jac)
        s1 = np.linalg.norm(jac, 2)
        assert sig[2] == pytest.approx(sig[4], rel=1e-13)
        assert sig[2] == pytest.approx(post_failure_sigmas(jac)[2], rel=1e-12)
        others = np.delete(sig, [2, 4])
        assert np.all(others <= BOUND_C * EPS * s1)  # K = 0 up to the bound
        assert k <= BOUND_C * EPS * s1 and worst not in (2, 4)


def test_k_is_zero_for_a_rank_deficient_jacobian() -> None:
    """J of rank 5 (6 x 7) or rank 2 (3 x 7): every ^fJ is rank-deficient, K = 0 to the bound."""
    rng = np.random.default_rng(27)
    for m in (6, 3):
        for _ in range(20):
            jac = random_realizable_jacobian(rng)[:m]
            u, sv, vt = np.linalg.svd(jac, full_matrices=False)
            sv[-1] = 0.0
            jac = (u * sv) @ vt
            k, _worst, sig = k_sigmas(jac, TaskRows(0, m))
            assert np.all(sig <= BOUND_C * EPS * sv[0]), sig
            assert k <= BOUND_C * EPS * sv[0]


def test_k_with_a_zero_column() -> None:
    """A zero column: losing it leaves sigma_m(J); losing any other leaves rank 5, K = 0."""
    jac = random_realizable_jacobian(np.random.default_rng(28))
    jac[:, 3] = 0.0
    k, worst, sig = k_sigmas(jac)
    ref = post_failure_sigmas(jac)
    assert sig[3] == pytest.approx(ref[3], rel=1e-13)
    assert sig[3] == pytest.approx(np.linalg.svd(jac, compute_uv=False)[-1], rel=1e-13)
    assert np.all(np.delete(sig, 3) <= BOUND_C * EPS * np.linalg.norm(jac, 2))
    assert worst != 3 and k == np.delete(sig, 3).min()


@pytest.mark.parametrize(("m", "n"), [(6, 6), (6, 4), (3, 3)])
def test_k_without_redundancy_is_zero(m: int, n: int) -> None:
    """n <= m: every ^fJ has fewer columns than rows, so its m-th singular value is 0."""
    rng = np.random.default_rng(29)
    jac = rng.normal(size=(m, n))
    k, worst, sig = k_sigmas(jac, TaskRows(0, m))
    assert k == 0.0 and worst == 0 and np.all(sig == 0.0)


@pytest.mark.parametrize(("m", "n"), [(6, 8), (6, 10), (3, 4), (3, 9), (2, 5), (1, 3)])
def test_k_of_other_sizes_matches_svd(m: int, n: int) -> None:
    """The sizes the kernel does not specialise (any m <= 6 and n > m) against the SVD."""
    rng = np.random.default_rng(30 + 10 * m + n)
    kb = new_k_buffers(n)
    for _ in range(100):
        jac = rng.normal(size=(m, n)) * rng.uniform(0.1, 3.0, size=n)
        k, _worst = k_measure(jac, TaskRows(0, m), kb)
        ref = post_failure_sigmas(jac)
        assert np.all(np.abs(kb.sig - ref) <= error_bound(jac, ref))
        assert k == kb.sig.min()


@pytest.mark.parametrize("task", sorted(ROWS))
def test_extreme_eigenvalues_of_jjt(task: str) -> None:
    """``kb.w[0]``, ``kb.w[m-1]``: the least and largest eigenvalue of J J^T (the tracer's rank)."""
    rng = np.random.default_rng(31)
    rows = ROWS[task]
    kb = new_k_buffers(7)
    for i in range(200):
        jac = random_realizable_jacobian(rng, scale=0.3 + i / 100)
        if i % 4 == 0:  # from regular to nearly singular
            u, sv, vt = np.linalg.svd(jac, full_matrices=False)
            sv[-1] *= 10.0 ** -rng.uniform(0, 8)
            jac = (u * sv) @ vt
        sub = jac[rows.first : rows.first + rows.m]
        k_measure(jac, rows, kb)
        ev = np.linalg.eigvalsh(sub @ sub.T)
        assert kb.w[0] == pytest.approx(ev[0], abs=16 * EPS * ev[-1])
        assert kb.w[rows.m - 1] == pytest.approx(ev[-1], rel=16 * EPS)


def test_k_scales_with_the_jacobian_and_ignores_column_order() -> None:
    """K(s J) = s K(J) and a permutation of the columns permutes the ^f sigma_m."""
    rng = np.random.default_rng(32)
    for _ in range(50):
        jac = random_realizable_jacobian(rng)
        _k, _w, sig = k_sigmas(jac)
        scale = 10.0 ** rng.uniform(-3, 3)
        _k2, _w2, sig2 = k_sigmas(scale * jac)
        np.testing.assert_allclose(sig2, scale * sig, rtol=1e-12, atol=BOUND_C * EPS * scale)
        perm = rng.permutation(7)
        _k3, _w3, sig3 = k_sigmas(np.ascontiguousarray(jac[:, perm]))  # C, as the toolkit passes
        np.testing.assert_allclose(sig3, sig[perm], rtol=1e-12, atol=BOUND_C * EPS)


def test_k_does_not_depend_on_the_buffers_history() -> None:
    """One KBuffers reused over many Jacobians, in two orders: the same bits as fresh buffers."""
    rng = np.random.default_rng(33)
    jacs = [random_realizable_jacobian(rng, scale=0.3 + i / 20) for i in range(40)]
    jacs[7][:, 4] = jacs[7][:, 2]  # K = 0 and a rank-deficient ^fJ among them
    for rows in ROWS.values():
        fresh = [k_sigmas(jac, rows)[2] for jac in jacs]
        kb = new_k_buffers(7)
        for i in [*range(40), *reversed(range(40))]:
            k_measure(jacs[i], rows, kb)
            np.testing.assert_array_equal(kb.sig, fresh[i])
