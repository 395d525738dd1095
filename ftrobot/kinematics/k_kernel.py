"""Compiled K (Eq. (3)) of a Jacobian and the watch of K along an IK path.

K is the least, over the failed joint ``f``, of ``^f sigma_m``, the smallest
singular value of the Jacobian without column ``f``. With
``^f J ^f J^T = J J^T - j_f j_f^T`` it takes one symmetric eigen-decomposition
of ``J J^T`` (:func:`_sym_eig`) and one rank-one secular equation per failed
joint (:func:`_lowest_after_rank_one`) instead of n singular value
decompositions.

For a square post-failure Jacobian (``m = n - 1`` task rows) the signs of the
``n`` determinants ``det(^f J)`` flip exactly where some ``^f sigma_m`` passes
through zero: :func:`det_signs`, used by :func:`track_start` and
:func:`track_step` to follow the least K along an IK path.
Where only ``K > c`` matters, :func:`k_above` decides it from one Cholesky
factorisation of ``J J^T - c^2 I`` and n triangular solves, and
:func:`rank_above` certifies that ``J`` is far from losing rank without its
eigenvalues (the self-motion tracer's threshold mode).
``tests/kinematics/test_k_kernel.py`` checks K against numpy's SVD of every
``^f J``, :func:`k_above` against that K and the signs against
``numpy.linalg.det``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.kernel_cache import stamp_kernels


class TaskRows(NamedTuple):
    """The m rows of the task in a ``[v; w]`` Jacobian: ``first .. first + m - 1``."""

    first: int
    m: int


class KBuffers(NamedTuple):
    """Scratch arrays of one K evaluation (see :func:`new_k_buffers`).

    Attributes:
        a: 6 x 6, ``J J^T`` (overwritten by the eigen-solver).
        w: 6 eigenvalues of ``J J^T``, ascending.
        u: 6 x 6 eigenvectors (columns).
        bt: 6, a Jacobian column in the eigenvector basis.
        sig: n, ``^f sigma_m`` per failed joint ``f`` (0-based) after :func:`k_measure`.
    """

    a: np.ndarray
    w: np.ndarray
    u: np.ndarray
    bt: np.ndarray
    sig: np.ndarray


class TrackBuffers(NamedTuple):
    """Scratch arrays of the watch of K along an IK path (see :func:`new_track_buffers`).

    Attributes:
        k: Scratch of every K evaluation on the path.
        work: m x m (at most 6 x 6) copy of a post-failure Jacobian for its determinant.
        signs: n signs of the post-failure determinants at the current point.
        signs0: n signs at the start of the path.
        k0: ``[K]`` at the start of the path.
    """

    k: KBuffers
    work: np.ndarray
    signs: np.ndarray
    signs0: np.ndarray
    k0: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy")
def new_k_buffers(n):
    """Allocate :class:`KBuffers` for an n-joint arm."""
    return KBuffers(np.empty((6, 6)), np.empty(6), np.empty((6, 6)), np.empty(6), np.empty(n))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def new_track_buffers(n):
    """Allocate :class:`TrackBuffers` for an n-joint arm."""
    return TrackBuffers(
        new_k_buffers(n),
        np.empty((6, 6)),
        np.empty(n, np.int64),
        np.empty(n, np.int64),
        np.empty(1),
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _sym_eig(a, w, u):
    """Cyclic Jacobi: eigenvalues ``w`` (ascending) and eigenvectors ``u`` (columns) of ``a``.

    ``a`` is overwritten. Small (m <= 6) symmetric matrices only.
    """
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
    # sort ascending (insertion sort, swapping eigenvector columns)
    for i in range(1, m):
        j = i
        while j > 0 and w[j - 1] > w[j]:
            w[j - 1], w[j] = w[j], w[j - 1]
            for k in range(m):
                u[k, j - 1], u[k, j] = u[k, j], u[k, j - 1]
            j -= 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _lowest_after_rank_one(w, bt, bnorm2):
    """Least eigenvalue of ``diag(w) - bt bt^T`` (``w`` ascending): the secular equation.

    The root ``mu < w[0]`` of ``1 = psi(mu) = sum_k bt_k^2 / (w_k - mu)`` is found
    with the rational model ``psi ~ p + q / (w[0] - mu)`` matched to ``psi`` and
    ``psi'`` at the current point (Bunch, Nielsen and Sorensen), which converges
    monotonically from the left; bisection on ``[w[0] - |b|^2, w[0]]`` guards it.
    """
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


@nb.njit(cache=True, nogil=True, error_model="numpy")
def k_measure(jac, task, kb):
    """K of Eq. (3) for the ``task`` rows (:class:`TaskRows`) of ``jac``.

    .. math::

        \\mathcal{K} = \\min_f {}^f\\sigma_m, \\qquad
        {}^fJ\\,{}^fJ^T = J J^T - j_f j_f^T

    ``kb`` is a :class:`KBuffers`; ``kb.sig[f]`` gets ``^f sigma_m``.
    Returns ``(K, worst joint (0-based))``.
    """
    row0, m = task.first, task.m
    n = jac.shape[1]
    a, w, u, bt, sig = kb
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(n):
                s += jac[row0 + i, k] * jac[row0 + j, k]
            a[i, j] = s
            a[j, i] = s
    _sym_eig(a[:m, :m], w[:m], u[:m, :m])
    best = np.inf
    worst = 0
    for f in range(n):
        b2 = 0.0
        for i in range(m):
            s = 0.0
            for k in range(m):
                s += u[k, i] * jac[row0 + k, f]
            bt[i] = s
            b2 += jac[row0 + i, f] * jac[row0 + i, f]
        lam = _lowest_after_rank_one(w[:m], bt[:m], b2)
        val = math.sqrt(lam) if lam > 0.0 else 0.0
        sig[f] = val
        if val < best:
            best = val
            worst = f
    return best, worst


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _shifted_cholesky(jac, task, shift, a):
    """Lower Cholesky factor of ``J J^T - shift I`` (``task`` rows) into ``a``; False if not PD."""
    row0, m = task.first, task.m
    n = jac.shape[1]
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += jac[row0 + i, k] * jac[row0 + j, k]
            a[i, j] = s
        a[i, i] -= shift
    return cholesky_in_place(a, m)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def cholesky_in_place(a, m):
    """Lower Cholesky factor of ``a[:m, :m]`` (its lower triangle is read) in place.

    Returns False, leaving ``a`` partly overwritten, if it is not positive definite.
    """
    for j in range(m):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        a[j, j] = d
        for i in range(j + 1, m):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / d
    return True


@nb.njit(cache=True, nogil=True, error_model="numpy")
def k_above(jac, task, c, kb):
    """Whether K of Eq. (3) exceeds ``c >= 0``, without computing K.

    ``^f sigma_m > c`` for every failed joint ``f`` exactly when
    ``^f J ^f J^T - c^2 I = (J J^T - c^2 I) - j_f j_f^T`` is positive definite,
    that is (the matrix determinant lemma, or a Schur complement) when
    ``A = J J^T - c^2 I`` is positive definite and ``j_f^T A^{-1} j_f < 1``:
    one Cholesky factorisation ``A = L L^T`` and, per joint, one triangular
    solve ``L y = j_f`` with ``|y|^2 < 1``. About a tenth of :func:`k_measure`'s
    cost. In floating point it agrees with ``k_measure(...)[0] > c`` except
    when K lies within rounding of ``c``. ``kb`` is a :class:`KBuffers`
    (``kb.a`` and ``kb.bt`` are overwritten).
    """
    row0, m = task.first, task.m
    n = jac.shape[1]
    a, y = kb.a, kb.bt
    if not _shifted_cholesky(jac, task, c * c, a):
        return False
    for f in range(n):
        s2 = 0.0
        for i in range(m):
            s = jac[row0 + i, f]
            for k in range(i):
                s -= a[i, k] * y[k]
            y[i] = s / a[i, i]
            s2 += y[i] * y[i]
        if not s2 < 1.0:
            return False
    return True


#: Below this ``ratio``, :func:`rank_above` certifies nothing (its margin would
#: be within the rounding error of the factorisation).
RANK_CERTIFY_MIN = 1e-7


@nb.njit(cache=True, nogil=True, error_model="numpy")
def rank_above(jac, task, ratio, kb):
    """A cheap certificate that ``sigma_m / sigma_1`` of the ``task`` rows exceeds ``ratio``.

    True when ``J J^T - 4 ratio^2 tr(J J^T) I`` has a Cholesky factor, so
    ``lambda_min(J J^T) > 4 ratio^2 tr(J J^T) >= 4 ratio^2 lambda_max`` up to the
    factorisation's backward error (``~1e-14 tr``): then the ratio of the
    eigenvalues :func:`k_measure` computes (``sqrt(w[0] / w[m-1])``) exceeds
    ``ratio`` too, with a margin of about 2 over both rounding errors. False
    means "not certified" (compute the eigenvalues), never "below"; always
    False for ``ratio < RANK_CERTIFY_MIN``. ``kb.a`` is overwritten.
    """
    if ratio < RANK_CERTIFY_MIN:
        return False
    row0, m = task.first, task.m
    n = jac.shape[1]
    tr = 0.0
    for i in range(m):
        for k in range(n):
            tr += jac[row0 + i, k] * jac[row0 + i, k]
    if not tr > 0.0:
        return False
    return _shifted_cholesky(jac, task, 4.0 * ratio * ratio * tr, kb.a)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _determinant(work, m):
    """Determinant of ``work[:m, :m]`` by Gaussian elimination, partial pivoting (overwrites it)."""
    det = 1.0
    for col in range(m):
        piv = col
        best = abs(work[col, col])
        for r in range(col + 1, m):
            if abs(work[r, col]) > best:
                best = abs(work[r, col])
                piv = r
        if best == 0.0:
            return 0.0
        if piv != col:
            for k in range(m):
                work[col, k], work[piv, k] = work[piv, k], work[col, k]
            det = -det
        det *= work[col, col]
        for r in range(col + 1, m):
            factor = work[r, col] / work[col, col]
            for k in range(col + 1, m):
                work[r, k] -= factor * work[col, k]
    return det


@nb.njit(cache=True, nogil=True, error_model="numpy")
def det_signs(jac, task, work, signs):
    """Signs (+1, -1, 0) of the n determinants of the m x m post-failure Jacobians (n = m + 1).

    ``signs[f]`` is the sign of ``det(^f J)``, the ``task`` rows of ``jac``
    without column ``f``; it changes exactly where ``^f sigma_m`` passes
    through zero. ``work`` is m x m scratch.
    """
    for f in range(jac.shape[1]):
        signs[f] = det_sign(jac, task, work, f)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def det_sign(jac, task, work, f):
    """Sign (+1, -1, 0) of ``det(^f J)``: one entry of :func:`det_signs`, computed alike."""
    row0, m = task.first, task.m
    n = jac.shape[1]
    c = 0
    for k in range(n):
        if k == f:
            continue
        for i in range(m):
            work[i, c] = jac[row0 + i, k]
        c += 1
    det = _determinant(work, m)
    return 1 if det > 0 else (-1 if det < 0 else 0)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def is_square(jac, task):
    """True when the post-failure Jacobians of the ``task`` rows are square (m = n - 1)."""
    return task.m == jac.shape[1] - 1


@nb.njit(cache=True, nogil=True, error_model="numpy")
def track_start(jac, task, tb):
    """K and the post-failure determinant signs at the start of a path, into ``tb``.

    ``tb.k0[0]`` gets K of ``jac`` and, for a square post-failure Jacobian,
    ``tb.signs0`` the signs; many paths from the same start (the design point)
    can then share them. ``tb`` is a :class:`TrackBuffers`.
    """
    tb.k0[0], _w = k_measure(jac, task, tb.k)
    if is_square(jac, task):
        det_signs(jac, task, tb.work, tb.signs0)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def track_step(jac, task, tb, kmin, crossed):
    """Update the least K along a path, ``kmin``, after a step that reached ``jac``.

    ``crossed`` is 1 once a post-failure determinant has changed sign since the
    start (``tb.signs0``), 0 if none has, -1 if the signs are not watched (a
    non-square post-failure Jacobian). Once one has flipped, K vanished on the
    straight joint-space segment just taken, so the least K along the path is 0
    and K is no longer evaluated. Returns the new ``(kmin, crossed)``.
    """
    if crossed == 1:
        return kmin, crossed
    if crossed == 0:
        det_signs(jac, task, tb.work, tb.signs)
        for f in range(jac.shape[1]):
            if tb.signs[f] != tb.signs0[f]:
                crossed = 1
    if crossed == 1:
        return 0.0, crossed
    kq, _w = k_measure(jac, task, tb.k)
    if kq < kmin:
        kmin = kq
    return kmin, crossed


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
