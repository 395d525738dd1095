"""K of Eq. (3) for many Jacobians at once, on lanes of SIMD, bit for bit :func:`k_measure`.

:func:`~ftrobot.kinematics.k_kernel.k_measure` finds K of one Jacobian: an LQ
of ``J``, the joints' coordinates ``Q^T``, a tridiagonal reduction of
``L^T L``, the extreme eigenvalues by Laguerre's method and one secular
equation per joint (its module docstring has the method and its error
bound). Each of those steps waits for the one before, and a core runs about
one floating-point operation per cycle. :func:`k_lanes` runs the same steps
for :data:`LANES` Jacobians side by side, in a structure of arrays whose
last, contiguous axis is the lane, so that every loop over the lanes is
vector instructions (four doubles per AVX2 instruction).

**The same bits.** Each lane performs exactly the floating-point operations of
:func:`k_measure` on its Jacobian, in the same order: both kernels are
compiled without any fast-math licence (no fused multiply-adds either), and
IEEE addition, multiplication, division and square root round the same in
a vector instruction as in a scalar one. Where :func:`k_measure` branches
(a zero reflector, a converged iteration), a lane selects between the two
results instead, keeping the value the branch would have kept. So K, the
worst joint and every ``^f sigma_m`` equal :func:`k_measure`'s to the last
bit (``tests/kinematics/test_k_lanes.py``, on random, near-singular, tied,
rank-deficient and integer Jacobians), and with them its accuracy against
the SVD.

**The iterations.** Laguerre's method and the secular iterations stop per
lane as :func:`k_measure` stops; a lane that has stopped keeps its value
while the others go on, so a block iterates as often as its slowest lane
(for 64 random Jacobians the secular iteration of a joint runs 5.4 times
for a mean of 3.4 per lane). For the 6 rows of the pose task, one joint's
secular iteration is straight-line code in registers
(:func:`_secular6_lanes`).

**K alone.** Where only K and the worst joint of the pose task are asked for,
:func:`k_lanes_least` iterates only the joints that can be the worst. After
one step of every joint (:data:`PRUNE_AFTER`), each iterate is a lower bound
of its root and the Newton step from it an upper bound (``mu S_f(mu)`` is
convex and increasing below ``w_0``), so a joint whose lower bound is above
another joint's upper bound is set aside: on Robot 1's pose task 1.04 joints
a Jacobian are left, and they finish in pairs (lane, joint) gathered side by
side, so no block waits on its slowest lane for every joint. Each set-aside
joint's ``^f sigma_m`` is at least the square root of its iterate (the
iterates never fall, in floating point too), which is checked against the K
found; a joint that fails the check is iterated to its end as well. K and the
worst joint are therefore :func:`k_lanes`'s bits, at about 0.6 of its time
(``benchmarks/bench_k.py``).

:func:`ftrobot.kinematics.dispatch.batch_k` (hence
:meth:`~ftrobot.kinematics.engine.BatchEngine.fault_tolerance`) runs on it;
``benchmarks/bench_k.py`` times it against :func:`k_measure`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.k_kernel import (
    _LAGUERRE_ITERATIONS,
    _QUADRATIC_STOP,
    _SECULAR_ITERATIONS,
    EPS,
    _laguerre_step,
)
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels

#: Jacobians side by side (measured on Robot 1's pose task, per Jacobian:
#: 8 lanes 0.97, 16 lanes 0.80, 32 and 64 lanes 0.63 times ``k_measure``'s time).
LANES = 32

# Rows of KLaneBuffers.lag: Laguerre's state per lane.
_XL, _XH, _FLOOR, _LO_DONE, _HI_DONE, _TR, _TOP = 0, 1, 2, 3, 4, 5, 6
_PL0, _PL1, _DL0, _DL1, _EL0, _EL1 = 7, 8, 9, 10, 11, 12
_PH0, _PH1, _DH0, _DH1, _EH0, _EH1 = 13, 14, 15, 16, 17, 18
_LAG_ROWS = 19


class KLaneBuffers(NamedTuple):
    """Scratch of :func:`k_lanes` (see :func:`new_k_lane_buffers`); the last axis is the lane.

    Attributes:
        v: 6 x n x L, the task rows of ``J``, then the LQ reflectors.
        bt: 6 x L, the LQ reflectors' scalars, then the tridiagonal reduction's
            (0 where :func:`k_measure` skips a zero reflector).
        low: 6 x 6 x L, the lower triangular ``L`` of ``J = [L 0] Q^T``.
        t: n x L, scratch of the reflections.
        qt: n x n x L, ``Q^T`` (column ``f``: joint ``f``'s coordinates).
        z2: n x L, ``zeta_f^2``.
        a: 6 x 6 x L, ``L^T L``, reduced to the tridiagonal ``T``.
        hv: 6 x L, the tridiagonal reduction's reflector.
        p: 6 x L, the reduction's ``p - (b u.p / 2) u``.
        w0: L, the least eigenvalue of ``J J^T`` (and scratch before it).
        wm: L, the largest (and scratch before it).
        mu: n x L, the secular iterate per joint.
        res: n x L, its result.
        done: n x L, 1 where it stopped.
        piv: n x L, the least pivot of ``T - mu I``.
        s: n x L, ``S_f(mu)``.
        ds: n x L, ``S_f'(mu)``.
        y: 6 x n x L, the solves ``(T - mu I)^{-1} c_f``.
        dinv: 6 x n x L, the inverse pivots.
        sig: n x L, ``^f sigma_m``.
        b2: n x L, ``|j_f|^2``.
        lag: 19 x L, Laguerre's state.
        ub: n x L, :func:`k_lanes_least`'s upper bound of each joint's root.
        cand: n x L, :func:`k_lanes_least`'s state of each joint: 0 finished,
            1 to iterate on, 2 set aside (its root is above the least).
        pa: 6 x 6 x L, the tridiagonal ``T`` of each pair (lane, joint) iterated together.
        pq: 6 x 1 x L, its ``c_f``.
        pmu, pres, pdone, pz2: 1 x L, its iterate, result, done and ``zeta_f^2``.
        pw0: L, its ``w_0``.
        pln, pf: L, its lane and joint.
    """

    v: np.ndarray
    bt: np.ndarray
    low: np.ndarray
    t: np.ndarray
    qt: np.ndarray
    z2: np.ndarray
    a: np.ndarray
    hv: np.ndarray
    p: np.ndarray
    w0: np.ndarray
    wm: np.ndarray
    mu: np.ndarray
    res: np.ndarray
    done: np.ndarray
    piv: np.ndarray
    s: np.ndarray
    ds: np.ndarray
    y: np.ndarray
    dinv: np.ndarray
    sig: np.ndarray
    b2: np.ndarray
    lag: np.ndarray
    ub: np.ndarray
    cand: np.ndarray
    pa: np.ndarray
    pq: np.ndarray
    pmu: np.ndarray
    pres: np.ndarray
    pdone: np.ndarray
    pz2: np.ndarray
    pw0: np.ndarray
    pln: np.ndarray
    pf: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy")
def new_k_lane_buffers(n):
    """Allocate :class:`KLaneBuffers` for n-joint Jacobians."""
    lanes = LANES
    return KLaneBuffers(
        np.empty((6, n, lanes)),
        np.empty((6, lanes)),
        np.zeros((6, 6, lanes)),
        np.empty((n, lanes)),
        np.empty((n, n, lanes)),
        np.empty((n, lanes)),
        np.empty((6, 6, lanes)),
        np.empty((6, lanes)),
        np.empty((6, lanes)),
        np.empty(lanes),
        np.empty(lanes),
        np.empty((n, lanes)),
        np.empty((n, lanes)),
        np.empty((n, lanes)),
        np.empty((n, lanes)),
        np.empty((n, lanes)),
        np.empty((n, lanes)),
        np.empty((6, n, lanes)),
        np.empty((6, n, lanes)),
        np.empty((n, lanes)),
        np.empty((n, lanes)),
        np.empty((_LAG_ROWS, lanes)),
        np.empty((n, lanes)),
        np.empty((n, lanes)),
        np.zeros((6, 6, lanes)),
        np.empty((6, 1, lanes)),
        np.empty((1, lanes)),
        np.empty((1, lanes)),
        np.empty((1, lanes)),
        np.empty((1, lanes)),
        np.empty(lanes),
        np.empty(lanes, np.int64),
        np.empty(lanes, np.int64),
    )


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _lq_lanes(m, n, lb):
    """``k_kernel._lq`` on every lane."""
    v, beta, low, t, acc = lb.v, lb.bt, lb.low, lb.t, lb.w0
    lanes = v.shape[2]  # a bound the compiler does not know: it vectorizes, not unrolls
    for i in range(m):
        for ln in range(lanes):
            acc[ln] = 0.0
        for k in range(i, n):
            for ln in range(lanes):
                acc[ln] += v[i, k, ln] * v[i, k, ln]
        for ln in range(lanes):
            nrm = math.sqrt(acc[ln])
            x0 = v[i, i, ln]
            ok = nrm != 0.0
            alpha = -math.copysign(nrm, x0)
            den = nrm * (nrm + abs(x0))
            b = 1.0 / (den if ok else 1.0)
            beta[i, ln] = b if ok else 0.0
            v[i, i, ln] = x0 - alpha if ok else x0
            low[i, i, ln] = alpha if ok else 0.0
        for r in range(i + 1, m):
            for ln in range(lanes):
                t[r, ln] = 0.0
        for k in range(i, n):
            for r in range(i + 1, m):
                for ln in range(lanes):
                    t[r, ln] += v[r, k, ln] * v[i, k, ln]
        for r in range(i + 1, m):
            for ln in range(lanes):
                t[r, ln] *= beta[i, ln]
        for k in range(i, n):
            for r in range(i + 1, m):
                for ln in range(lanes):
                    x = v[r, k, ln] - t[r, ln] * v[i, k, ln]
                    v[r, k, ln] = x if beta[i, ln] != 0.0 else v[r, k, ln]
        for r in range(i + 1, m):
            for ln in range(lanes):
                low[r, i, ln] = v[r, i, ln]
                low[i, r, ln] = 0.0


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _joint_coordinates_lanes(m, n, lb):
    """``k_kernel._joint_coordinates`` on every lane."""
    v, beta, qt, z2, t = lb.v, lb.bt, lb.qt, lb.z2, lb.t
    lanes = v.shape[2]
    for k in range(n):
        for f in range(n):
            for ln in range(lanes):
                qt[k, f, ln] = 1.0 if k == f else 0.0
    for i in range(m):
        for f in range(n):
            for ln in range(lanes):
                t[f, ln] = 0.0
        for k in range(i, n):
            for f in range(n):
                for ln in range(lanes):
                    t[f, ln] += qt[k, f, ln] * v[i, k, ln]
        for f in range(n):
            for ln in range(lanes):
                t[f, ln] *= beta[i, ln]
        for k in range(i, n):
            for f in range(n):
                for ln in range(lanes):
                    x = qt[k, f, ln] - t[f, ln] * v[i, k, ln]
                    qt[k, f, ln] = x if beta[i, ln] != 0.0 else qt[k, f, ln]
    for f in range(n):
        for ln in range(lanes):
            z2[f, ln] = 0.0
    for k in range(m, n):
        for f in range(n):
            for ln in range(lanes):
                z2[f, ln] += qt[k, f, ln] * qt[k, f, ln]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _gram_of_l_lanes(m, lb):
    """``k_kernel._gram_of_l`` on every lane."""
    low, a = lb.low, lb.a
    lanes = low.shape[2]
    for i in range(m):
        for j in range(i, m):
            for ln in range(lanes):
                s = 0.0
                for k in range(j, m):
                    s += low[k, i, ln] * low[k, j, ln]
                a[i, j, ln] = s
                a[j, i, ln] = s


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _tridiagonalize_lanes(m, n, lb):
    """``k_kernel._tridiagonalize`` (with the coordinates) on every lane."""
    a, qt, hv, t, bt, p, acc, kk = lb.a, lb.qt, lb.hv, lb.t, lb.bt, lb.p, lb.w0, lb.wm
    lanes = a.shape[2]
    for k in range(m - 2):
        for ln in range(lanes):
            kk[ln] = 0.0
        for i in range(k + 1, m):
            for ln in range(lanes):
                kk[ln] += a[i, k, ln] * a[i, k, ln]
        for ln in range(lanes):
            nrm = math.sqrt(kk[ln])
            x0 = a[k + 1, k, ln]
            ok = nrm != 0.0
            alpha = -math.copysign(nrm, x0)
            den = nrm * (nrm + abs(x0))
            b = 1.0 / (den if ok else 1.0)
            bt[k, ln] = b if ok else 0.0  # 0: k_measure skips this step on this lane
            hv[k + 1, ln] = x0 - alpha
            acc[ln] = alpha
            kk[ln] = 0.0
        for i in range(k + 2, m):
            for ln in range(lanes):
                hv[i, ln] = a[i, k, ln]
        for i in range(k + 1, m):
            for ln in range(lanes):
                s = 0.0
                for j in range(k + 1, m):
                    s += a[i, j, ln] * hv[j, ln]
                s *= bt[k, ln]
                p[i, ln] = s
                kk[ln] += s * hv[i, ln]
        for ln in range(lanes):
            kk[ln] *= 0.5 * bt[k, ln]
        for i in range(k + 1, m):
            for ln in range(lanes):
                p[i, ln] -= kk[ln] * hv[i, ln]
        for i in range(k + 1, m):
            for j in range(k + 1, i + 1):
                for ln in range(lanes):
                    s = a[i, j, ln] - hv[i, ln] * p[j, ln] - p[i, ln] * hv[j, ln]
                    ok = bt[k, ln] != 0.0
                    a[i, j, ln] = s if ok else a[i, j, ln]
                    a[j, i, ln] = s if ok else a[j, i, ln]
        for ln in range(lanes):
            ok = bt[k, ln] != 0.0
            a[k + 1, k, ln] = acc[ln] if ok else a[k + 1, k, ln]
            a[k, k + 1, ln] = acc[ln] if ok else a[k, k + 1, ln]
        for i in range(k + 2, m):
            for ln in range(lanes):
                ok = bt[k, ln] != 0.0
                a[i, k, ln] = 0.0 if ok else a[i, k, ln]
                a[k, i, ln] = 0.0 if ok else a[k, i, ln]
        for f in range(n):
            for ln in range(lanes):
                t[f, ln] = 0.0
        for i in range(k + 1, m):
            for f in range(n):
                for ln in range(lanes):
                    t[f, ln] += hv[i, ln] * qt[i, f, ln]
        for f in range(n):
            for ln in range(lanes):
                t[f, ln] *= bt[k, ln]
        for i in range(k + 1, m):
            for f in range(n):
                for ln in range(lanes):
                    x = qt[i, f, ln] - t[f, ln] * hv[i, ln]
                    qt[i, f, ln] = x if bt[k, ln] != 0.0 else qt[i, f, ln]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _extreme_eigenvalues_lanes(m, lb, upper):
    """``k_kernel._extreme_eigenvalues`` on every lane: ``lb.w0`` and, if ``upper``, ``lb.wm``.

    Without ``upper`` (a constant where it is inlined) the iteration from above
    is left out; the one from below does not depend on it, so ``w0`` is the same.
    """
    a, g = lb.a, lb.lag
    lanes = a.shape[2]
    for ln in range(lanes):
        g[_TR, ln] = 0.0
        g[_TOP, ln] = 0.0
    for i in range(m):
        for ln in range(lanes):
            g[_TR, ln] += a[i, i, ln]
            r = a[i, i, ln]
            if i > 0:
                r += abs(a[i, i - 1, ln])
            if i < m - 1:
                r += abs(a[i + 1, i, ln])
            g[_TOP, ln] = max(g[_TOP, ln], r)
    live = 0
    for ln in range(lanes):
        tr = g[_TR, ln]
        dead = not tr > 0.0
        g[_XL, ln] = 0.0 if dead else -4.0 * m * EPS * tr
        g[_XH, ln] = 0.0 if dead else g[_TOP, ln]
        g[_FLOOR, ln] = EPS * EPS * tr
        g[_LO_DONE, ln] = 1.0 if dead else 0.0
        g[_HI_DONE, ln] = 1.0 if (dead or not upper) else 0.0
        live += 0 if dead else 1
    for _it in range(_LAGUERRE_ITERATIONS):
        if live == 0:
            break
        for ln in range(lanes):
            g[_PL0, ln] = 1.0
            g[_PL1, ln] = a[0, 0, ln] - g[_XL, ln]
            g[_DL0, ln] = 0.0
            g[_DL1, ln] = -1.0
            g[_EL0, ln] = 0.0
            g[_EL1, ln] = 0.0
            if not upper:
                continue
            g[_PH0, ln] = 1.0
            g[_PH1, ln] = a[0, 0, ln] - g[_XH, ln]
            g[_DH0, ln] = 0.0
            g[_DH1, ln] = -1.0
            g[_EH0, ln] = 0.0
            g[_EH1, ln] = 0.0
        for k in range(1, m):
            for ln in range(lanes):
                b2 = a[k, k - 1, ln] * a[k, k - 1, ln]
                gl = a[k, k, ln] - g[_XL, ln]
                gh = a[k, k, ln] - g[_XH, ln]
                pl0, pl1 = g[_PL1, ln], gl * g[_PL1, ln] - b2 * g[_PL0, ln]
                dl0, dl1 = g[_DL1, ln], gl * g[_DL1, ln] - pl0 - b2 * g[_DL0, ln]
                el0, el1 = g[_EL1, ln], gl * g[_EL1, ln] - 2.0 * dl0 - b2 * g[_EL0, ln]
                g[_PL0, ln], g[_PL1, ln], g[_DL0, ln] = pl0, pl1, dl0
                g[_DL1, ln], g[_EL0, ln], g[_EL1, ln] = dl1, el0, el1
                if not upper:
                    continue
                ph0, ph1 = g[_PH1, ln], gh * g[_PH1, ln] - b2 * g[_PH0, ln]
                dh0, dh1 = g[_DH1, ln], gh * g[_DH1, ln] - ph0 - b2 * g[_DH0, ln]
                eh0, eh1 = g[_EH1, ln], gh * g[_EH1, ln] - 2.0 * dh0 - b2 * g[_EH0, ln]
                g[_PH0, ln], g[_PH1, ln], g[_DH0, ln] = ph0, ph1, dh0
                g[_DH1, ln], g[_EH0, ln], g[_EH1, ln] = dh1, eh0, eh1
        live = 0
        for ln in range(lanes):
            floor = g[_FLOOR, ln]
            xl = g[_XL, ln]
            pl1 = g[_PL1, ln]
            step = _laguerre_step(m, xl, pl1 if pl1 != 0.0 else 1.0, g[_DL1, ln], g[_EL1, ln])
            step = step if pl1 != 0.0 else 0.0
            lo_live = g[_LO_DONE, ln] == 0.0
            xl = xl - step if (lo_live and step < 0.0) else xl
            lo_done = not lo_live or not -step > 2.0 * EPS * abs(xl) + floor
            g[_XL, ln] = xl
            g[_LO_DONE, ln] = 1.0 if lo_done else 0.0
            if not upper:
                live += 0 if lo_done else 1
                continue
            xh = g[_XH, ln]
            ph1 = g[_PH1, ln]
            step = _laguerre_step(m, xh, ph1 if ph1 != 0.0 else 1.0, g[_DH1, ln], g[_EH1, ln])
            step = step if ph1 != 0.0 else 0.0
            hi_live = g[_HI_DONE, ln] == 0.0
            xh = xh - step if (hi_live and step > 0.0) else xh
            hi_done = not hi_live or not step > 2.0 * EPS * abs(xh) + floor
            g[_XH, ln] = xh
            g[_HI_DONE, ln] = 1.0 if hi_done else 0.0
            live += 0 if (lo_done and hi_done) else 1
    for ln in range(lanes):
        # for m = 1, k_measure's w[0] and w[m - 1] are one entry: the upper iterate, written last
        lb.w0[ln] = g[_XL, ln] if m > 1 else g[_XH, ln]
        lb.wm[ln] = g[_XH, ln]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _secular_start(f, lb):
    """The secular iteration of joint ``f`` set up on every lane; returns the live lanes."""
    mu, res, done, z2, b2, w0 = lb.mu, lb.res, lb.done, lb.z2, lb.b2, lb.w0
    live = 0
    for ln in range(mu.shape[1]):
        w = w0[ln]
        mu[f, ln] = max(0.0, w - b2[f, ln])
        stop = not (z2[f, ln] > 0.0 and w > 0.0)
        res[f, ln] = 0.0
        done[f, ln] = 1.0 if stop else 0.0
        live += 0 if stop else 1
    return live


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _secular_update(f, ln, x, s, ds, piv, lb):
    """One secular step of joint ``f`` on lane ``ln`` from ``S``, ``S'`` and the least pivot.

    ``k_kernel._post_failure_minima``'s step, its branches as selects; returns
    1 if the lane goes on.
    """
    return _secular_step(lb.mu, lb.res, lb.done, lb.z2, lb.w0, f, ln, x, s, ds, piv)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _secular_step(mu, res, done, z2, w0, f, ln, x, s, ds, piv):
    """:func:`_secular_update` on the state arrays ``mu``, ``res``, ``done``, ``z2`` (row ``f``)
    and ``w0`` (the lanes' or the pairs' of :func:`k_lanes_least`)."""
    live = done[f, ln] == 0.0
    pd = piv > 0.0
    zf = z2[f, ln]
    phi = zf - x * s
    w = w0[ln]
    d0 = w - x
    q = ds * d0 * d0
    p = s - ds * d0
    bq = p * w + q + zf
    disc = bq * bq - 4.0 * p * zf * w
    nxt = 2.0 * zf * w / (bq + math.sqrt(disc if disc > 0.0 else 0.0))
    conv = phi <= 8.0 * EPS * zf or not nxt < w or nxt - x <= _QUADRATIC_STOP * nxt
    fin = (min(nxt, w) if nxt > x else x) if pd else x
    finish = live and (conv or not pd)
    res[f, ln] = fin if finish else res[f, ln]
    mu[f, ln] = nxt if (live and not finish) else x
    done[f, ln] = 1.0 if finish else done[f, ln]
    return 1 if (live and not finish) else 0


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _secular_finish(f, lb):
    """``^f sigma_m`` of every lane from its iteration's result."""
    for ln in range(lb.mu.shape[1]):
        r = lb.res[f, ln] if lb.done[f, ln] != 0.0 else lb.mu[f, ln]
        lb.sig[f, ln] = math.sqrt(r) if r > 0.0 else 0.0


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _secular_lanes(m, n, lb):
    """``k_kernel._post_failure_minima`` on every lane, any m: the solves through memory."""
    a, qt, y, dinv, mu = lb.a, lb.qt, lb.y, lb.dinv, lb.mu
    s, ds, piv = lb.s, lb.ds, lb.piv
    lanes = a.shape[2]
    for f in range(n):
        live = _secular_start(f, lb)
        for _it in range(_SECULAR_ITERATIONS):
            if live == 0:
                break
            for ln in range(lanes):
                d = a[0, 0, ln] - mu[f, ln]
                piv[f, ln] = d
                dinv[0, f, ln] = 1.0 / d
                y[0, f, ln] = qt[0, f, ln]
            for i in range(1, m):
                for ln in range(lanes):
                    b = a[i, i - 1, ln]
                    lbv = b * dinv[i - 1, f, ln]
                    d = a[i, i, ln] - mu[f, ln] - lbv * b
                    piv[f, ln] = min(piv[f, ln], d)
                    dinv[i, f, ln] = 1.0 / d
                    y[i, f, ln] = qt[i, f, ln] - lbv * y[i - 1, f, ln]
            for ln in range(lanes):
                y[m - 1, f, ln] *= dinv[m - 1, f, ln]
            for i in range(m - 2, -1, -1):
                for ln in range(lanes):
                    b, di = a[i + 1, i, ln], dinv[i, f, ln]
                    y[i, f, ln] = y[i, f, ln] * di - b * di * y[i + 1, f, ln]
            for ln in range(lanes):
                s[f, ln] = 0.0
                ds[f, ln] = 0.0
            for i in range(m):
                for ln in range(lanes):
                    s[f, ln] += qt[i, f, ln] * y[i, f, ln]
                    ds[f, ln] += y[i, f, ln] * y[i, f, ln]
            live = 0
            for ln in range(lanes):
                live += _secular_update(f, ln, mu[f, ln], s[f, ln], ds[f, ln], piv[f, ln], lb)
        _secular_finish(f, lb)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _solve6(a, qt, f, ln, x):
    """``S_f(x)``, ``S_f'(x)`` and the least pivot of ``T - x I`` on lane ``ln``, m = 6.

    The LDL^T solve ``(T - x I) y = c_f`` of :func:`_secular_lanes`, unrolled, in registers.
    """
    a0, a1, a2 = a[0, 0, ln], a[1, 1, ln], a[2, 2, ln]
    a3, a4, a5 = a[3, 3, ln], a[4, 4, ln], a[5, 5, ln]
    b1, b2, b3, b4, b5 = a[1, 0, ln], a[2, 1, ln], a[3, 2, ln], a[4, 3, ln], a[5, 4, ln]
    c0, c1, c2 = qt[0, f, ln], qt[1, f, ln], qt[2, f, ln]
    c3, c4, c5 = qt[3, f, ln], qt[4, f, ln], qt[5, f, ln]
    d = a0 - x
    piv = d
    i0 = 1.0 / d
    y0 = c0
    lbv = b1 * i0
    d = a1 - x - lbv * b1
    piv = min(piv, d)
    i1 = 1.0 / d
    y1 = c1 - lbv * y0
    lbv = b2 * i1
    d = a2 - x - lbv * b2
    piv = min(piv, d)
    i2 = 1.0 / d
    y2 = c2 - lbv * y1
    lbv = b3 * i2
    d = a3 - x - lbv * b3
    piv = min(piv, d)
    i3 = 1.0 / d
    y3 = c3 - lbv * y2
    lbv = b4 * i3
    d = a4 - x - lbv * b4
    piv = min(piv, d)
    i4 = 1.0 / d
    y4 = c4 - lbv * y3
    lbv = b5 * i4
    d = a5 - x - lbv * b5
    piv = min(piv, d)
    i5 = 1.0 / d
    y5 = c5 - lbv * y4
    y5 *= i5
    y4 = y4 * i4 - b5 * i4 * y5
    y3 = y3 * i3 - b4 * i3 * y4
    y2 = y2 * i2 - b3 * i2 * y3
    y1 = y1 * i1 - b2 * i1 * y2
    y0 = y0 * i0 - b1 * i0 * y1
    s = 0.0
    s += c0 * y0
    s += c1 * y1
    s += c2 * y2
    s += c3 * y3
    s += c4 * y4
    s += c5 * y5
    ds = 0.0
    ds += y0 * y0
    ds += y1 * y1
    ds += y2 * y2
    ds += y3 * y3
    ds += y4 * y4
    ds += y5 * y5
    return s, ds, piv


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _secular6_lanes(n, lb, steps, head):
    """:func:`_secular_lanes` for m = 6: each joint's step on a lane in registers.

    At most ``steps`` steps per joint. With ``head`` (a constant where it is
    inlined; :func:`k_lanes_least`'s first :data:`PRUNE_AFTER` steps) the sigmas
    are not written, and ``lb.ub[f, ln]`` gets the Newton step of
    ``mu S_f(mu) = zeta_f^2`` from the last iterate: ``mu S_f(mu)`` is convex and
    increasing below ``w_0`` and the iterate lies at or below the root, so that
    step ends at or above it (in exact arithmetic; :func:`_least` does not rely
    on it).

    (Two joints in one loop over the lanes, for two independent chains of
    divisions, measured 1.5-2 times slower: the loop no longer vectorizes.)
    """
    a, qt, mu, z2 = lb.a, lb.qt, lb.mu, lb.z2
    lanes = a.shape[2]
    for f in range(n):
        live = _secular_start(f, lb)
        for _it in range(steps):
            if live == 0:
                break
            live = 0
            for ln in range(lanes):
                x = mu[f, ln]
                s, ds, piv = _solve6(a, qt, f, ln, x)
                if head:
                    lb.ub[f, ln] = x + (z2[f, ln] - x * s) / (s + x * ds)
                live += _secular_update(f, ln, x, s, ds, piv, lb)
        if not head:
            _secular_finish(f, lb)


#: Secular steps every joint of a lane takes in :func:`k_lanes_least` before the
#: joints whose root is above another joint's are set aside.
PRUNE_AFTER = 1


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _set_aside(n, count, lb, scale):
    """``lb.cand``: 0 for a finished joint, 2 for one whose iterate is above ``scale`` times
    the least bound, else 1."""
    for ln in range(count):
        u = np.inf
        for f in range(n):
            u = min(u, lb.res[f, ln] if lb.done[f, ln] != 0.0 else lb.ub[f, ln])
        for f in range(n):
            if lb.done[f, ln] != 0.0:
                lb.cand[f, ln] = 0.0
            elif lb.mu[f, ln] > scale * u:
                lb.cand[f, ln] = 2.0
            else:
                lb.cand[f, ln] = 1.0


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _pair_block(count, lb):
    """The rest of the secular iteration of ``count`` pairs ``(lb.pln, lb.pf)``, side by side.

    Each pair's ``T``, ``c_f`` and state are gathered into lane ``p`` of the
    pair buffers, iterated by :func:`_solve6` and :func:`_secular_step`
    (the steps of :func:`_secular6_lanes`, in the same order), and scattered
    back; the pair's ``cand`` becomes 0.
    """
    a, qt, mu, res, done, z2, w0 = lb.a, lb.qt, lb.mu, lb.res, lb.done, lb.z2, lb.w0
    pa, pq, pmu, pres, pdone, pz2, pw0 = lb.pa, lb.pq, lb.pmu, lb.pres, lb.pdone, lb.pz2, lb.pw0
    for p in range(count):
        ln, f = lb.pln[p], lb.pf[p]
        for i in range(6):
            pa[i, i, p] = a[i, i, ln]
            pq[i, 0, p] = qt[i, f, ln]
        for i in range(1, 6):
            pa[i, i - 1, p] = a[i, i - 1, ln]
        pmu[0, p] = mu[f, ln]
        pres[0, p] = res[f, ln]
        pdone[0, p] = done[f, ln]
        pz2[0, p] = z2[f, ln]
        pw0[p] = w0[ln]
    live = count
    for _it in range(_SECULAR_ITERATIONS - PRUNE_AFTER):
        if live == 0:
            break
        live = 0
        for p in range(count):
            x = pmu[0, p]
            s, ds, piv = _solve6(pa, pq, 0, p, x)
            live += _secular_step(pmu, pres, pdone, pz2, pw0, 0, p, x, s, ds, piv)
    for p in range(count):
        ln, f = lb.pln[p], lb.pf[p]
        mu[f, ln] = pmu[0, p]
        res[f, ln] = pres[0, p]
        done[f, ln] = pdone[0, p]
        lb.cand[f, ln] = 0.0


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _iterate_pairs(n, count, lb):
    """Every ``(lane, joint)`` whose ``cand`` is 1 iterated to its end, :data:`LANES` at a time."""
    block = lb.pln.shape[0]
    pairs = 0
    total = count * n
    for idx in range(total + 1):  # one call of the pair block (a smaller compile)
        if idx < total:
            ln, f = idx // n, idx % n
            if lb.cand[f, ln] == 1.0:
                lb.pln[pairs] = ln
                lb.pf[pairs] = f
                pairs += 1
        if pairs == block or (idx == total and pairs > 0):
            _pair_block(pairs, lb)
            pairs = 0


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _least(first, count, n, lb, out_k, out_worst):
    """K and the worst joint of each lane from its finished joints, the set-aside ones checked.

    A joint set aside (``cand`` 2) has iterate ``mu``; its iteration would only
    have risen from there (each step ends at or above the last, and the result
    is at or above the last iterate, in floating point too), so its
    ``^f sigma_m`` is at least ``sqrt(mu)``. Where that exceeds the least of the
    finished joints' ``^f sigma_m`` it cannot be, or tie, K: K and the first
    worst joint are :func:`k_measure`'s. Where it does not, the joint is
    iterated to its end too, and the lane is read again.
    """
    mu, res, done = lb.mu, lb.res, lb.done
    for _round in range(n + 1):
        _iterate_pairs(n, count, lb)
        again = 0
        for ln in range(count):
            best = np.inf
            worst = 0
            for f in range(n):
                if lb.cand[f, ln] != 0.0:
                    continue
                r = res[f, ln] if done[f, ln] != 0.0 else mu[f, ln]
                sf = math.sqrt(r) if r > 0.0 else 0.0
                if sf < best:
                    best = sf
                    worst = f
            for f in range(n):
                if lb.cand[f, ln] == 2.0:
                    r = mu[f, ln]
                    if not (math.sqrt(r) if r > 0.0 else 0.0) > best:
                        lb.cand[f, ln] = 1.0
                        again += 1
            out_k[first + ln] = best
            out_worst[first + ln] = worst
        if again == 0:
            return


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _block_setup(jacs, first, count, row0, m, n, lb, upper):
    """Load Jacobians ``first .. first + count - 1`` into the lanes (those after them
    repeat the last) and reduce them up to the extreme eigenvalues (the largest only
    if ``upper``).

    A function of its own, not inlined: both block functions call it, and it
    compiles once (the state it leaves is in ``lb``).
    """
    v = lb.v
    lanes = v.shape[2]
    for ln in range(lanes):
        s = first + min(ln, count - 1)
        for i in range(m):
            for k in range(n):
                v[i, k, ln] = jacs[s, row0 + i, k]
        for f in range(n):
            b2 = 0.0
            for i in range(m):
                b2 += jacs[s, row0 + i, f] * jacs[s, row0 + i, f]
            lb.b2[f, ln] = b2
    _lq_lanes(m, n, lb)
    _joint_coordinates_lanes(m, n, lb)
    _gram_of_l_lanes(m, lb)
    _tridiagonalize_lanes(m, n, lb)
    _extreme_eigenvalues_lanes(m, lb, upper)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _k_block(jacs, first, count, row0, m, n, lb, out_k, out_worst, out_sig):
    """K of Jacobians ``first .. first + count - 1`` (``count <= LANES``; the lanes after
    them repeat the last, and are not written), and every ``^f sigma_m``."""
    _block_setup(jacs, first, count, row0, m, n, lb, True)
    if m == 6:
        _secular6_lanes(n, lb, _SECULAR_ITERATIONS, False)
    else:
        _secular_lanes(m, n, lb)
    for ln in range(count):
        best = np.inf
        worst = 0
        for f in range(n):
            sf = lb.sig[f, ln]
            out_sig[first + ln, f] = sf
            if sf < best:
                best = sf
                worst = f
        out_k[first + ln] = best
        out_worst[first + ln] = worst


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _k_block_least(jacs, first, count, row0, n, lb, out_k, out_worst, scale):
    """K and the worst joint of the pose task of a block (:func:`k_lanes_least`)."""
    _block_setup(jacs, first, count, row0, 6, n, lb, False)
    _secular6_lanes(n, lb, PRUNE_AFTER, True)
    _set_aside(n, count, lb, scale)
    _least(first, count, n, lb, out_k, out_worst)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def k_lanes(jacs, lo, hi, row0, m, lb, out_k, out_worst, out_sig):
    """K of Eq. (3) of Jacobians ``lo .. hi - 1`` of the ``k x 6 x n`` stack ``jacs``.

    The task is rows ``row0 .. row0 + m - 1`` with ``m < n`` (for ``m >= n``,
    K is 0: :func:`k_measure` decides that case). Writes ``out_k[s]``,
    ``out_worst[s]`` (0-based, the first of tied joints) and ``out_sig[s]``
    (every ``^f sigma_m``), each equal to :func:`k_measure`'s to the last bit
    (module docstring). ``lb`` is a :class:`KLaneBuffers`.
    """
    n = jacs.shape[2]
    for first in range(lo, hi, LANES):
        count = min(LANES, hi - first)
        # one copy for every size: a second with the pose task's sizes as constants
        # was 1.03 times faster and doubled the kernel's compile (42 against 20 s)
        _k_block(jacs, first, count, row0, m, n, lb, out_k, out_worst, out_sig)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def k_lanes_least(jacs, lo, hi, row0, lb, out_k, out_worst, scale):
    """:func:`k_lanes` of the pose task (6 rows from ``row0``) without the sigmas: K and the
    worst joint only, the same bits.

    Each joint takes :data:`PRUNE_AFTER` secular steps; the joints whose
    iterate (a lower bound of the root) is then above another joint's upper
    bound are set aside, and only the others iterate to the end, in pairs
    (lane, joint) gathered :data:`LANES` at a time, so that a block no longer
    waits for its slowest lane on every joint. A joint set aside is then
    checked against the K found (:func:`_least`), so ``out_k`` and
    ``out_worst`` equal :func:`k_lanes`'s, hence :func:`k_measure`'s, to the
    last bit. (The position task's three-row step has no gathered form: it
    runs :func:`k_lanes`, already below 1 µs.)

    ``scale`` (1 in :func:`~ftrobot.kinematics.dispatch.batch_k`) multiplies
    the upper bound a joint's iterate is compared with: above 1 fewer joints
    are set aside, and at ``-inf`` every joint that has not finished is (which
    the check must then undo; a test does that).
    """
    n = jacs.shape[2]
    for first in range(lo, hi, LANES):
        count = min(LANES, hi - first)
        _k_block_least(jacs, first, count, row0, n, lb, out_k, out_worst, scale)


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
