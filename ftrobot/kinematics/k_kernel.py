"""Compiled K (Eq. (3)) of a Jacobian and the watch of K along an IK path.

K is the least, over the failed joint ``f``, of ``^f sigma_m``, the smallest
singular value of the Jacobian without column ``f``. :func:`k_measure` finds
all n of them from one orthogonal reduction of ``J`` and n scalar equations,
without the eigenvalues of ``J J^T``, whose rounding (``eps sigma_1^2``)
becomes an error of ``eps sigma_1^2 / K`` in a small K:

1. Householder LQ, ``J = [L 0] Q^T`` (:func:`_lq`). Column ``f`` of ``Q^T``
   is ``q_f`` (m entries, ``j_f = L q_f``) over a part in the null space of
   ``J`` whose squared norm ``zeta_f^2`` (``= 1 - |q_f|^2``) is summed from
   its entries, not subtracted (:func:`_joint_coordinates`).
2. By the matrix determinant lemma ``mu`` is an eigenvalue of
   ``^fJ ^fJ^T = J J^T - j_f j_f^T`` below those of ``J J^T`` exactly when
   ``1 = j_f^T (J J^T - mu I)^{-1} j_f = |q_f|^2 + mu S_f(mu)``, that is

   .. math::

       \\zeta_f^2 = \\mu\\, S_f(\\mu), \\qquad
       S_f(\\mu) = q_f^T (L^T L - \\mu I)^{-1} q_f ,

   so ``^f sigma_m^2`` is its root in ``[max(0, w_0 - |j_f|^2), w_0]``
   (``w_0 = sigma_m(J)^2``; ``w_0`` itself when there is none), a balance of
   positive terms instead of the cancelling ``1 - psi(mu)``.
3. ``L^T L`` is reduced to a tridiagonal ``T = H^T L^T L H`` (Householder,
   :func:`_tridiagonalize`) and the same reflectors give ``c_f = H^T q_f``:
   ``S_f(mu) = c_f^T (T - mu I)^{-1} c_f`` and ``S_f' = |y|^2`` from one
   tridiagonal solve ``(T - mu I) y = c_f``.
4. ``w_0`` and ``w_{m-1} = sigma_1(J)^2``: Laguerre's method on
   ``det(T - x I)`` from below and from above the spectrum
   (:func:`_extreme_eigenvalues`).
5. Each root (:func:`_post_failure_minima`): ``S_f`` is modelled by
   ``p + q / (w_0 - mu)``, matched to ``S_f`` and ``S_f'`` at the current
   ``mu`` (Bunch, Nielsen and Sorensen), and ``zeta_f^2 = mu (p + q / (w_0 -
   mu))`` is solved exactly (a quadratic). ``S_f`` minus the model is concave
   on ``[mu, w_0)`` with a double zero at ``mu`` (the weights of ``S_f`` are
   positive), so the model lies above ``S_f``, each step ends at or below the
   root, and the iterates rise monotonically, quadratically at the end. The n
   joints iterate side by side, so their solves overlap.

Accuracy. The LQ is backward stable: ``L``, ``q_f`` and ``zeta_f`` are exact
for some ``J + E``, ``|E| <= c eps sigma_1``, which moves ``^f sigma_m`` by at
most ``|E|`` (Weyl). ``L^T L`` and ``T`` carry an absolute error
``F ~ c eps sigma_1^2``; it moves ``S_f(mu)`` by ``|F| S_f'(mu)`` and the root
by ``|F| min(1, mu / (w_0 - mu))``, and the rounding of ``zeta_f^2 - mu S_f``
is relative to ``zeta_f^2``. Hence, with ``kappa = sigma_1 / sigma_m`` of the
whole ``J``,

.. math::

    |\\Delta\\, {}^f\\sigma_m| \\le C\\, \\varepsilon\\, \\bigl(\\sigma_1 +
    \\min(\\kappa^2\\, {}^f\\sigma_m,\\ \\sigma_1^2 / {}^f\\sigma_m)\\bigr),

the SVD's own ``eps sigma_1`` where ``J`` stays well conditioned and one
``^f J`` is nearly singular (a column nearly dependent on others: the usual
small K), and never worse than the ``eps sigma_1^2 / ^f sigma_m`` of the
eigenvalues of ``J J^T``. No method does better than ``eps sigma_1``
absolute (numpy's SVD neither), so K agrees with the SVD to ``1e-12``
relative exactly when ``K`` exceeds about ``1e-3 sigma_1``.
``tests/kinematics/test_k_kernel.py`` checks the bound with ``C = 64`` against
numpy's SVD of every ``^f J`` (random, near-singular with K ~ 1e-6 and 1e-10,
tied, rank-deficient Jacobians) and against the replaced eigen-decomposition
of ``J J^T``; ``benchmarks/bench_k.py`` times both.

For a square post-failure Jacobian (``m = n - 1`` task rows) the signs of the
``n`` determinants ``det(^f J)`` flip exactly where some ``^f sigma_m`` passes
through zero: :func:`det_signs`, used by :func:`track_start` and
:func:`track_step` to follow the least K along an IK path.
Where only ``K > c`` matters, :func:`k_above` decides it from one Cholesky
factorisation of ``J J^T - c^2 I`` and n triangular solves, and
:func:`rank_above` certifies that ``J`` is far from losing rank without its
eigenvalues (the self-motion tracer's threshold mode).
``tests/kinematics/test_k_kernel.py`` also checks :func:`k_above` against the
SVD's K and the signs against ``numpy.linalg.det``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels


class TaskRows(NamedTuple):
    """The m rows of the task in a ``[v; w]`` Jacobian: ``first .. first + m - 1``."""

    first: int
    m: int


class KBuffers(NamedTuple):
    """Scratch arrays of one K evaluation (see :func:`new_k_buffers`).

    Attributes:
        a: 6 x 6, ``L^T L`` reduced to the tridiagonal ``T`` (its diagonal and
            subdiagonal are read); the Cholesky factor of :func:`k_above`.
        w: 6, ``w[0]`` the least and ``w[m - 1]`` the largest eigenvalue of
            ``J J^T`` after :func:`k_measure` (the others are not computed: NaN).
        u: 6 x 6, the lower triangular ``L`` of ``J = [L 0] Q^T``.
        bt: 6, the LQ reflectors' scalars; :func:`k_above`'s triangular solve.
        sig: n, ``^f sigma_m`` per failed joint ``f`` (0-based) after :func:`k_measure`.
        v: 6 x n, the task rows of ``J``, then the LQ reflectors (row ``i`` from column ``i``).
        qt: n x n, ``Q^T``: column ``f`` holds joint ``f``'s coordinates ``q_f``
            (rows ``0 .. m-1``, then ``H^T q_f``) and its null-space part (rows ``m ..``).
        z2: n, ``zeta_f^2``, the squared norm of the null-space part of column ``f``.
        y: 6 x n, the solves ``(T - mu_f I)^{-1} H^T q_f``, one column per joint.
        dinv: 6 x n, the inverse pivots of ``T - mu_f I``, one column per joint.
        sec: 6 x n, the secular iteration per joint: ``mu``, ``S``, ``S'``, the
            least pivot, the result, done.
    """

    a: np.ndarray
    w: np.ndarray
    u: np.ndarray
    bt: np.ndarray
    sig: np.ndarray
    v: np.ndarray
    qt: np.ndarray
    z2: np.ndarray
    y: np.ndarray
    dinv: np.ndarray
    sec: np.ndarray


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


#: Machine epsilon of float64.
EPS = 2.220446049250313e-16
#: Iteration caps (never reached in the tests: Laguerre converges cubically, the
#: secular iteration quadratically).
_LAGUERRE_ITERATIONS = 60
_SECULAR_ITERATIONS = 60
#: A secular step below this fraction of the root is the last one: the error
#: after it is about ``C step^2`` with ``C`` below 0.1 here (quadratic convergence).
_QUADRATIC_STOP = 1e-8


@nb.njit(cache=True, nogil=True, error_model="numpy")
def new_k_buffers(n):
    """Allocate :class:`KBuffers` for an n-joint arm."""
    return KBuffers(
        np.empty((6, 6)),
        np.empty(6),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(n),
        np.empty((6, n)),
        np.empty((n, n)),
        np.empty(n),
        np.empty((6, n)),
        np.empty((6, n)),
        np.empty((6, n)),
    )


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


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _lq(jac, row0, m, n, kb):
    """Householder LQ of the ``task`` rows (m <= n): ``J P_0 ... P_{m-1} = [L 0]``.

    ``P_i = I - beta_i u_i u_i^T`` acts on columns ``i ..``; ``u_i`` is kept in
    ``kb.v[i, i:]``, ``beta_i`` in ``kb.bt[i]`` and ``L`` in ``kb.u``.
    """
    v, beta, low, t = kb.v, kb.bt, kb.u, kb.w
    for i in range(m):
        for k in range(n):
            v[i, k] = jac[row0 + i, k]
    for i in range(m):
        s = 0.0
        for k in range(i, n):
            s += v[i, k] * v[i, k]
        nrm = math.sqrt(s)
        x0 = v[i, i]
        if nrm == 0.0:
            beta[i] = 0.0
            low[i, i] = 0.0
        else:
            alpha = -math.copysign(nrm, x0)
            b = 1.0 / (nrm * (nrm + abs(x0)))
            beta[i] = b
            v[i, i] = x0 - alpha
            low[i, i] = alpha
            for r in range(i + 1, m):
                t[r] = 0.0
            for k in range(i, n):
                uk = v[i, k]
                for r in range(i + 1, m):
                    t[r] += v[r, k] * uk
            for r in range(i + 1, m):
                t[r] *= b
            for k in range(i, n):
                uk = v[i, k]
                for r in range(i + 1, m):
                    v[r, k] -= t[r] * uk
        for r in range(i + 1, m):
            low[r, i] = v[r, i]
            low[i, r] = 0.0


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _joint_coordinates(m, n, kb):
    """``kb.qt = Q^T`` from the LQ reflectors and ``kb.z2[f] = |Q^T e_f|^2`` below row m.

    ``j_f = L q_f`` with ``q_f = qt[:m, f]``; the rows ``m ..`` of ``Q^T`` span
    the null space of ``J``, and ``zeta_f^2 = |qt[m:, f]|^2 = 1 - |q_f|^2``
    without the cancellation of the difference.
    """
    v, beta, qt, z2 = kb.v, kb.bt, kb.qt, kb.z2
    t = kb.sec[0]
    for k in range(n):
        for f in range(n):
            qt[k, f] = 1.0 if k == f else 0.0
    for i in range(m):
        b = beta[i]
        if b == 0.0:
            continue
        for f in range(n):
            t[f] = 0.0
        for k in range(i, n):
            vk = v[i, k]
            for f in range(n):
                t[f] += qt[k, f] * vk
        for f in range(n):
            t[f] *= b
        for k in range(i, n):
            vk = v[i, k]
            for f in range(n):
                qt[k, f] -= t[f] * vk
    for f in range(n):
        z2[f] = 0.0
    for k in range(m, n):
        for f in range(n):
            z2[f] += qt[k, f] * qt[k, f]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _gram_of_l(m, kb):
    """``kb.a = L^T L`` (``L`` in ``kb.u``, lower triangular): the eigenvalues of ``J J^T``."""
    low, a = kb.u, kb.a
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(j, m):
                s += low[k, i] * low[k, j]
            a[i, j] = s
            a[j, i] = s


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _gram_of_rows(jac, row0, m, n, kb):
    """``kb.a = J J^T`` of the ``task`` rows."""
    a = kb.a
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(n):
                s += jac[row0 + i, k] * jac[row0 + j, k]
            a[i, j] = s
            a[j, i] = s


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _tridiagonalize(m, n, kb, coordinates):
    """``kb.a := H^T a H``, tridiagonal (Householder); ``q_f := H^T q_f`` if ``coordinates``.

    The tridiagonal is read from ``a``'s diagonal and subdiagonal; ``q_f`` are
    the first m rows of ``kb.qt``.
    """
    a, qt, hv = kb.a, kb.qt, kb.bt
    t = kb.sec[0]
    for k in range(m - 2):
        s = 0.0
        for i in range(k + 1, m):
            s += a[i, k] * a[i, k]
        nrm = math.sqrt(s)
        if nrm == 0.0:
            continue
        x0 = a[k + 1, k]
        alpha = -math.copysign(nrm, x0)
        b = 1.0 / (nrm * (nrm + abs(x0)))
        hv[k + 1] = x0 - alpha
        for i in range(k + 2, m):
            hv[i] = a[i, k]
        # p = b A22 u into a[k+1:, k]; w = p - (b u.p / 2) u; A22 -= u w^T + w u^T
        kk = 0.0
        for i in range(k + 1, m):
            s = 0.0
            for j in range(k + 1, m):
                s += a[i, j] * hv[j]
            s *= b
            a[i, k] = s
            kk += s * hv[i]
        kk *= 0.5 * b
        for i in range(k + 1, m):
            a[i, k] -= kk * hv[i]
        for i in range(k + 1, m):
            for j in range(k + 1, i + 1):
                s = a[i, j] - hv[i] * a[j, k] - a[i, k] * hv[j]
                a[i, j] = s
                a[j, i] = s
        a[k + 1, k] = alpha
        a[k, k + 1] = alpha
        for i in range(k + 2, m):
            a[i, k] = 0.0
            a[k, i] = 0.0
        if not coordinates:
            continue
        for f in range(n):
            t[f] = 0.0
        for i in range(k + 1, m):
            hi = hv[i]
            for f in range(n):
                t[f] += hi * qt[i, f]
        for f in range(n):
            t[f] *= b
        for i in range(k + 1, m):
            hi = hv[i]
            for f in range(n):
                qt[i, f] -= t[f] * hi


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _laguerre_step(m, x, p, dp, ddp):
    """Laguerre's step towards the eigenvalue of ``T`` next to ``x`` (``p = det(T - x I)``)."""
    g = dp / p
    h = g * g - ddp / p
    r = (m - 1) * (m * h - g * g)
    sq = math.sqrt(r) if r > 0.0 else 0.0
    den = g - sq if g < 0.0 else g + sq
    return m / den


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _extreme_eigenvalues(m, kb):
    """The least and the largest eigenvalue of the tridiagonal ``T``: ``kb.w[0]``, ``kb.w[m-1]``.

    Laguerre's method on ``det(T - x I)`` (its value and two derivatives by the
    three-term recurrence) from below the spectrum and from above it (Gershgorin):
    on a polynomial with real roots it converges monotonically to the nearest
    root, cubically for a simple one.
    """
    a, w = kb.a, kb.w
    tr = 0.0
    top = 0.0
    for i in range(m):
        tr += a[i, i]
        r = a[i, i]
        if i > 0:
            r += abs(a[i, i - 1])
        if i < m - 1:
            r += abs(a[i + 1, i])
        top = max(top, r)
    xl = -4.0 * m * EPS * tr
    xh = top
    floor = EPS * EPS * tr
    lo_done = not tr > 0.0
    hi_done = lo_done
    if lo_done:
        xl = 0.0
        xh = 0.0
    for _it in range(_LAGUERRE_ITERATIONS):
        if lo_done and hi_done:
            break
        pl0, pl1, dl0, dl1, el0, el1 = 1.0, a[0, 0] - xl, 0.0, -1.0, 0.0, 0.0
        ph0, ph1, dh0, dh1, eh0, eh1 = 1.0, a[0, 0] - xh, 0.0, -1.0, 0.0, 0.0
        for k in range(1, m):
            b2 = a[k, k - 1] * a[k, k - 1]
            gl = a[k, k] - xl
            gh = a[k, k] - xh
            pl0, pl1 = pl1, gl * pl1 - b2 * pl0
            dl0, dl1 = dl1, gl * dl1 - pl0 - b2 * dl0
            el0, el1 = el1, gl * el1 - 2.0 * dl0 - b2 * el0
            ph0, ph1 = ph1, gh * ph1 - b2 * ph0
            dh0, dh1 = dh1, gh * dh1 - ph0 - b2 * dh0
            eh0, eh1 = eh1, gh * eh1 - 2.0 * dh0 - b2 * eh0
        if not lo_done:
            step = _laguerre_step(m, xl, pl1, dl1, el1) if pl1 != 0.0 else 0.0
            if step < 0.0:
                xl -= step
            # a rise below rounding, or none (past the root by rounding): converged
            lo_done = not -step > 2.0 * EPS * abs(xl) + floor
        if not hi_done:
            step = _laguerre_step(m, xh, ph1, dh1, eh1) if ph1 != 0.0 else 0.0
            if step > 0.0:
                xh -= step
            hi_done = not step > 2.0 * EPS * abs(xh) + floor
    for i in range(m):
        w[i] = np.nan
    w[0] = xl
    w[m - 1] = xh


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _post_failure_minima(jac, row0, m, n, kb):
    """``kb.sig[f] = ^f sigma_m`` for every joint: the secular equations, all joints at once.

    For each ``f`` the root ``mu`` in ``[max(0, w_0 - |j_f|^2), w_0]`` of
    ``zeta_f^2 = mu S_f(mu)``, ``S_f(mu) = c_f^T (T - mu I)^{-1} c_f``, by the
    rational step of Bunch, Nielsen and Sorensen (pole at ``w_0``), which rises
    monotonically to the root. The joints are iterated side by side (the inner
    loops run over ``f``) so that their tridiagonal solves overlap.
    """
    a, qt, z2, y, dinv, sig = kb.a, kb.qt, kb.z2, kb.y, kb.dinv, kb.sig
    mu, s, ds, piv, res, done = kb.sec[0], kb.sec[1], kb.sec[2], kb.sec[3], kb.sec[4], kb.sec[5]
    w0 = kb.w[0]
    left = n
    for f in range(n):
        b2 = 0.0
        for i in range(m):
            b2 += jac[row0 + i, f] * jac[row0 + i, f]
        mu[f] = max(0.0, w0 - b2)
        done[f] = 0.0
        if not (z2[f] > 0.0 and w0 > 0.0):
            res[f] = 0.0
            done[f] = 1.0
            left -= 1
    for _it in range(_SECULAR_ITERATIONS):
        if left == 0:
            break
        # LDL^T of T - mu I and the solve (T - mu I) y = c, for every joint
        a00 = a[0, 0]
        for f in range(n):
            d = a00 - mu[f]
            piv[f] = d
            dinv[0, f] = 1.0 / d
            y[0, f] = qt[0, f]
        for i in range(1, m):
            b = a[i, i - 1]
            aii = a[i, i]
            for f in range(n):
                lb = b * dinv[i - 1, f]
                d = aii - mu[f] - lb * b
                piv[f] = min(piv[f], d)
                dinv[i, f] = 1.0 / d
                y[i, f] = qt[i, f] - lb * y[i - 1, f]
        for f in range(n):
            y[m - 1, f] *= dinv[m - 1, f]
        for i in range(m - 2, -1, -1):
            b = a[i + 1, i]
            for f in range(n):
                y[i, f] = y[i, f] * dinv[i, f] - b * dinv[i, f] * y[i + 1, f]
        for f in range(n):
            s[f] = 0.0
            ds[f] = 0.0
        for i in range(m):
            for f in range(n):
                s[f] += qt[i, f] * y[i, f]
                ds[f] += y[i, f] * y[i, f]
        for f in range(n):
            if done[f] != 0.0:
                continue
            x = mu[f]
            if not piv[f] > 0.0:
                # T - mu I not positive definite: mu reached w_0 within rounding
                res[f] = x
                done[f] = 1.0
                left -= 1
                continue
            zf = z2[f]
            phi = zf - x * s[f]
            # S ~ p + q / (w_0 - mu) from S and S' at x; z2 / mu = p + q / (w_0 - mu)
            d0 = w0 - x
            q = ds[f] * d0 * d0
            p = s[f] - ds[f] * d0
            bq = p * w0 + q + zf
            disc = bq * bq - 4.0 * p * zf * w0
            nxt = 2.0 * zf * w0 / (bq + math.sqrt(disc if disc > 0.0 else 0.0))
            if phi <= 8.0 * EPS * zf or not nxt < w0 or nxt - x <= _QUADRATIC_STOP * nxt:
                # converged: within rounding, or a step so small that the next
                # (quadratically convergent) one would be below rounding
                res[f] = min(nxt, w0) if nxt > x else x
                done[f] = 1.0
                left -= 1
            else:
                mu[f] = nxt
    for f in range(n):
        r = res[f] if done[f] != 0.0 else mu[f]
        sig[f] = math.sqrt(r) if r > 0.0 else 0.0


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _k_of_rows(jac, row0, m, n, kb):
    """:func:`k_measure` on rows ``row0 .. row0 + m - 1`` of ``jac`` (``n`` columns)."""
    sig = kb.sig
    if n <= m:
        # ^f J has fewer columns than rows: its m-th singular value is 0
        _gram_of_rows(jac, row0, m, n, kb)
        _tridiagonalize(m, n, kb, False)
        _extreme_eigenvalues(m, kb)
        for f in range(n):
            sig[f] = 0.0
        return 0.0, 0
    _lq(jac, row0, m, n, kb)
    _joint_coordinates(m, n, kb)
    _gram_of_l(m, kb)
    _tridiagonalize(m, n, kb, True)
    _extreme_eigenvalues(m, kb)
    _post_failure_minima(jac, row0, m, n, kb)
    best = np.inf
    worst = 0
    for f in range(n):
        if sig[f] < best:
            best = sig[f]
            worst = f
    return best, worst


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def k_measure(jac, task, kb):
    """K of Eq. (3) for the ``task`` rows (:class:`TaskRows`) of ``jac``.

    .. math::

        \\mathcal{K} = \\min_f {}^f\\sigma_m, \\qquad
        {}^f\\sigma_m^2 = \\lambda_{\\min}(J J^T - j_f j_f^T)

    ``kb`` is a :class:`KBuffers`; ``kb.sig[f]`` gets ``^f sigma_m`` and
    ``kb.w[0]``, ``kb.w[m - 1]`` the least and largest eigenvalue of ``J J^T``.
    Returns ``(K, worst joint (0-based))``; the first of tied joints.
    """
    row0, m = task.first, task.m
    n = jac.shape[1]
    # the same code with the sizes of a 7-joint arm's pose task as constants,
    # so that the compiler unrolls its loops: the tracer's and the 6-D volume's
    # K. Each such copy costs about 25 s of a cold compile (LLVM on the
    # unrolled code), which is why the position task (1.3 us against 1.9 us
    # generic, and only the 3-D volume's K) has none.
    if n == 7 and m == 6:
        return _k_of_rows(jac, row0, 6, 7, kb)
    return _k_of_rows(jac, row0, m, n, kb)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _shifted_cholesky(jac, task, shift, a):
    """Lower Cholesky factor of ``J J^T - shift I`` (``task`` rows) into ``a``; False if not PD."""
    row0, m = task.first, task.m
    n = jac.shape[1]
    if m == 6 and n == 7:  # the pose task of a 7-joint arm: the same sums, sizes known
        for i in range(6):
            for j in range(i + 1):
                s = 0.0
                for k in range(7):
                    s += jac[row0 + i, k] * jac[row0 + j, k]
                a[i, j] = s
            a[i, i] -= shift
        return cholesky6(a)
    for i in range(m):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += jac[row0 + i, k] * jac[row0 + j, k]
            a[i, j] = s
        a[i, i] -= shift
    return cholesky_in_place(a, m)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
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


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def cholesky6(a):
    """:func:`cholesky_in_place` ``(a, 6)``: the same operations in the same order, so the
    same bits, with the size known to the compiler (it unrolls the loops)."""
    for j in range(6):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        a[j, j] = d
        for i in range(j + 1, 6):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / d
    return True


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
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


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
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


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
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


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _determinant6(work):
    """:func:`_determinant` ``(work, 6)``, the same operations, with the size known."""
    det = 1.0
    for col in range(6):
        piv = col
        best = abs(work[col, col])
        for r in range(col + 1, 6):
            if abs(work[r, col]) > best:
                best = abs(work[r, col])
                piv = r
        if best == 0.0:
            return 0.0
        if piv != col:
            for k in range(6):
                work[col, k], work[piv, k] = work[piv, k], work[col, k]
            det = -det
        det *= work[col, col]
        for r in range(col + 1, 6):
            factor = work[r, col] / work[col, col]
            for k in range(col + 1, 6):
                work[r, k] -= factor * work[col, k]
    return det


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def det_signs(jac, task, work, signs):
    """Signs (+1, -1, 0) of the n determinants of the m x m post-failure Jacobians (n = m + 1).

    ``signs[f]`` is the sign of ``det(^f J)``, the ``task`` rows of ``jac``
    without column ``f``; it changes exactly where ``^f sigma_m`` passes
    through zero. ``work`` is m x m scratch.
    """
    for f in range(jac.shape[1]):
        signs[f] = det_sign(jac, task, work, f)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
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
    det = _determinant6(work) if m == 6 else _determinant(work, m)
    return 1 if det > 0 else (-1 if det < 0 else 0)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def is_square(jac, task):
    """True when the post-failure Jacobians of the ``task`` rows are square (m = n - 1)."""
    return task.m == jac.shape[1] - 1


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def track_start(jac, task, tb):
    """K and the post-failure determinant signs at the start of a path, into ``tb``.

    ``tb.k0[0]`` gets K of ``jac`` and, for a square post-failure Jacobian,
    ``tb.signs0`` the signs; many paths from the same start (the design point)
    can then share them. ``tb`` is a :class:`TrackBuffers`.
    """
    tb.k0[0], _w = k_measure(jac, task, tb.k)
    if is_square(jac, task):
        det_signs(jac, task, tb.work, tb.signs0)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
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
