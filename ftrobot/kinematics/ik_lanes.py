"""The damped-least-squares IK of many targets at once, on lanes of SIMD.

:func:`~ftrobot.kinematics.ik_kernel.ik_solve` solves one target at a time,
and each product of a step waits for the one before: a core does about one
floating-point operation per cycle. Here :data:`LANES` solves run side by
side in a structure of arrays (the lane is the last, contiguous axis of
every array). Each iteration takes one step of every lane's own solve (the
rule, damping, step bound and stopping tests of :func:`ik_solve`, per lane):

1. the normal matrix ``J_w J_w^T + lambda I``, its Cholesky factor and the
   solve, the joint step ``J_w^T y`` and its bound: loops whose innermost
   index is the lane, so that the compiler makes them vector instructions
   (four doubles per AVX2 instruction, with fused multiply-adds), a lane
   whose factor fails is flagged instead of leaving the loop;
2. the forward kinematics and Jacobians of all the trial configurations
   together (:func:`~ftrobot.kinematics.fk_lanes.fk_jac_lanes`);
3. each lane's error (``log3``, branchy: one lane at a time), the acceptance
   test and the damping update, and the accepted points copied in with
   vector selects.

A lane whose solve ends (converged, stagnated, out of steps) takes the next
target at once, so the lanes stay full until the targets run out ("masked
as they converge", the mask refilled).

Each lane performs the operations of :func:`ik_solve` on its target in the
same order; they differ only where the compiler fuses a multiply and an add
in one kernel and not in the other (``fastmath={"contract"}``), a few units
of rounding. A solve whose step is accepted or a test passed by a margin of
rounding can then end differently; ``tests/kinematics/test_ik_lanes.py``
checks that the statuses agree on all but a few of thousands of targets and
every success with Pinocchio. No path watch (K along the path):
:func:`ik_solve` does that.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.fk import log3_error
from ftrobot.kinematics.fk_lanes import fk_jac_lanes
from ftrobot.kinematics.ik_kernel import (
    _GOOD_RATIO,
    _MU_MAX,
    _TRUST_GROWTH,
    _TRUST_MAX,
    CONVERGED,
    MAX_ITERATIONS,
    POSE,
    STAGNATED,
    project_limits,
)
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels

#: Solves side by side (measured, Robot 1 pose IK per solve: 16 lanes 1.4, 32 lanes 1.1, 128
#: lanes 1.01 times the time of 64).
LANES = 64

# Lane states.
_EMPTY = 0
_FRESH = 1  # a new target: its start is the trial configuration
_STEPPING = 2


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def _normal6_lanes(jac, inv_len, acc, width):
    """Per lane the 6 x 6 normal matrix ``J_w J_w^T`` (lower triangle, row by row) into ``acc``.

    Summed column by column of ``J`` in the order of ``ik_kernel._solve6``;
    entry ``i`` of lane ``l`` is ``acc[i * LANES + l]``.
    """
    for i in range(21 * LANES):
        acc[i] = 0.0
    for k in range(jac.shape[1]):
        x0, x1, x2, x3, x4, x5 = jac[0, k], jac[1, k], jac[2, k], jac[3, k], jac[4, k], jac[5, k]
        for lane in range(width):
            j0, j1, j2 = x0[lane] * inv_len, x1[lane] * inv_len, x2[lane] * inv_len
            j3, j4, j5 = x3[lane], x4[lane], x5[lane]
            acc[0 * LANES + lane] += j0 * j0
            acc[1 * LANES + lane] += j1 * j0
            acc[2 * LANES + lane] += j1 * j1
            acc[3 * LANES + lane] += j2 * j0
            acc[4 * LANES + lane] += j2 * j1
            acc[5 * LANES + lane] += j2 * j2
            acc[6 * LANES + lane] += j3 * j0
            acc[7 * LANES + lane] += j3 * j1
            acc[8 * LANES + lane] += j3 * j2
            acc[9 * LANES + lane] += j3 * j3
            acc[10 * LANES + lane] += j4 * j0
            acc[11 * LANES + lane] += j4 * j1
            acc[12 * LANES + lane] += j4 * j2
            acc[13 * LANES + lane] += j4 * j3
            acc[14 * LANES + lane] += j4 * j4
            acc[15 * LANES + lane] += j5 * j0
            acc[16 * LANES + lane] += j5 * j1
            acc[17 * LANES + lane] += j5 * j2
            acc[18 * LANES + lane] += j5 * j3
            acc[19 * LANES + lane] += j5 * j4
            acc[20 * LANES + lane] += j5 * j5


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def _normal3_lanes(jac, inv_len, acc, width):
    """Per lane the 3 x 3 normal matrix ``J_w J_w^T`` (lower triangle, row by row) into ``acc``.

    Summed column by column of ``J`` in the order of ``ik_kernel._solve3``;
    entry ``i`` of lane ``l`` is ``acc[i * LANES + l]``.
    """
    for i in range(6 * LANES):
        acc[i] = 0.0
    for k in range(jac.shape[1]):
        x0, x1, x2 = jac[0, k], jac[1, k], jac[2, k]
        for lane in range(width):
            j0, j1, j2 = x0[lane] * inv_len, x1[lane] * inv_len, x2[lane] * inv_len
            acc[0 * LANES + lane] += j0 * j0
            acc[1 * LANES + lane] += j1 * j0
            acc[2 * LANES + lane] += j1 * j1
            acc[3 * LANES + lane] += j2 * j0
            acc[4 * LANES + lane] += j2 * j1
            acc[5 * LANES + lane] += j2 * j2


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def _solve6_lanes(acc, lams, e, y, ok, width):
    """``ik_kernel._solve6`` on every lane, from the normal matrices ``acc``.

    The same statements, in one loop over the lanes (straight-line code: the
    compiler makes it vector instructions); ``ok[l]`` is 0 where the matrix
    is not positive definite (then ``y[i * LANES + l]`` is not used).
    """
    for lane in range(width):
        (
            a00,
            a10,
            a11,
            a20,
            a21,
            a22,
            a30,
            a31,
            a32,
            a33,
            a40,
            a41,
            a42,
            a43,
            a44,
            a50,
            a51,
            a52,
            a53,
            a54,
            a55,
        ) = (
            acc[0 * LANES + lane],
            acc[1 * LANES + lane],
            acc[2 * LANES + lane],
            acc[3 * LANES + lane],
            acc[4 * LANES + lane],
            acc[5 * LANES + lane],
            acc[6 * LANES + lane],
            acc[7 * LANES + lane],
            acc[8 * LANES + lane],
            acc[9 * LANES + lane],
            acc[10 * LANES + lane],
            acc[11 * LANES + lane],
            acc[12 * LANES + lane],
            acc[13 * LANES + lane],
            acc[14 * LANES + lane],
            acc[15 * LANES + lane],
            acc[16 * LANES + lane],
            acc[17 * LANES + lane],
            acc[18 * LANES + lane],
            acc[19 * LANES + lane],
            acc[20 * LANES + lane],
        )
        lam = lams[lane]
        good = 1.0
        e0, e1, e2, e3, e4, e5 = (
            e[0 * LANES + lane],
            e[1 * LANES + lane],
            e[2 * LANES + lane],
            e[3 * LANES + lane],
            e[4 * LANES + lane],
            e[5 * LANES + lane],
        )
        s = a00 + lam
        good = 0.0 if s <= 0.0 else good
        d0 = 1.0 / math.sqrt(s)
        l10 = (a10) * d0
        l20 = (a20) * d0
        l30 = (a30) * d0
        l40 = (a40) * d0
        l50 = (a50) * d0
        s = a11 + lam - l10 * l10
        good = 0.0 if s <= 0.0 else good
        d1 = 1.0 / math.sqrt(s)
        l21 = (a21 - l20 * l10) * d1
        l31 = (a31 - l30 * l10) * d1
        l41 = (a41 - l40 * l10) * d1
        l51 = (a51 - l50 * l10) * d1
        s = a22 + lam - l20 * l20 - l21 * l21
        good = 0.0 if s <= 0.0 else good
        d2 = 1.0 / math.sqrt(s)
        l32 = (a32 - l30 * l20 - l31 * l21) * d2
        l42 = (a42 - l40 * l20 - l41 * l21) * d2
        l52 = (a52 - l50 * l20 - l51 * l21) * d2
        s = a33 + lam - l30 * l30 - l31 * l31 - l32 * l32
        good = 0.0 if s <= 0.0 else good
        d3 = 1.0 / math.sqrt(s)
        l43 = (a43 - l40 * l30 - l41 * l31 - l42 * l32) * d3
        l53 = (a53 - l50 * l30 - l51 * l31 - l52 * l32) * d3
        s = a44 + lam - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
        good = 0.0 if s <= 0.0 else good
        d4 = 1.0 / math.sqrt(s)
        l54 = (a54 - l50 * l40 - l51 * l41 - l52 * l42 - l53 * l43) * d4
        s = a55 + lam - l50 * l50 - l51 * l51 - l52 * l52 - l53 * l53 - l54 * l54
        good = 0.0 if s <= 0.0 else good
        d5 = 1.0 / math.sqrt(s)
        z0 = (e0) * d0
        z1 = (e1 - l10 * z0) * d1
        z2 = (e2 - l20 * z0 - l21 * z1) * d2
        z3 = (e3 - l30 * z0 - l31 * z1 - l32 * z2) * d3
        z4 = (e4 - l40 * z0 - l41 * z1 - l42 * z2 - l43 * z3) * d4
        z5 = (e5 - l50 * z0 - l51 * z1 - l52 * z2 - l53 * z3 - l54 * z4) * d5
        y5 = (z5) * d5
        y4 = (z4 - l54 * y5) * d4
        y3 = (z3 - l43 * y4 - l53 * y5) * d3
        y2 = (z2 - l32 * y3 - l42 * y4 - l52 * y5) * d2
        y1 = (z1 - l21 * y2 - l31 * y3 - l41 * y4 - l51 * y5) * d1
        y0 = (z0 - l10 * y1 - l20 * y2 - l30 * y3 - l40 * y4 - l50 * y5) * d0
        y[0 * LANES + lane] = y0
        y[1 * LANES + lane] = y1
        y[2 * LANES + lane] = y2
        y[3 * LANES + lane] = y3
        y[4 * LANES + lane] = y4
        y[5 * LANES + lane] = y5
        ok[lane] = good


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def _solve3_lanes(acc, lams, e, y, ok, width):
    """``ik_kernel._solve3`` on every lane, from the normal matrices ``acc``.

    The same statements, in one loop over the lanes (straight-line code: the
    compiler makes it vector instructions); ``ok[l]`` is 0 where the matrix
    is not positive definite (then ``y[i * LANES + l]`` is not used).
    """
    for lane in range(width):
        a00, a10, a11, a20, a21, a22 = (
            acc[0 * LANES + lane],
            acc[1 * LANES + lane],
            acc[2 * LANES + lane],
            acc[3 * LANES + lane],
            acc[4 * LANES + lane],
            acc[5 * LANES + lane],
        )
        lam = lams[lane]
        good = 1.0
        e0, e1, e2 = e[0 * LANES + lane], e[1 * LANES + lane], e[2 * LANES + lane]
        s = a00 + lam
        good = 0.0 if s <= 0.0 else good
        d0 = 1.0 / math.sqrt(s)
        l10 = (a10) * d0
        l20 = (a20) * d0
        s = a11 + lam - l10 * l10
        good = 0.0 if s <= 0.0 else good
        d1 = 1.0 / math.sqrt(s)
        l21 = (a21 - l20 * l10) * d1
        s = a22 + lam - l20 * l20 - l21 * l21
        good = 0.0 if s <= 0.0 else good
        d2 = 1.0 / math.sqrt(s)
        z0 = (e0) * d0
        z1 = (e1 - l10 * z0) * d1
        z2 = (e2 - l20 * z0 - l21 * z1) * d2
        y2 = (z2) * d2
        y1 = (z1 - l21 * y2) * d1
        y0 = (z0 - l10 * y1 - l20 * y2) * d0
        y[0 * LANES + lane] = y0
        y[1 * LANES + lane] = y1
        y[2 * LANES + lane] = y2
        ok[lane] = good


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def _joint_steps(jac, m, inv_len, y, dq, big, width):
    """Per lane ``dq = J_w^T y`` and ``big = max |dq_i|`` (``ik_kernel._joint_step``)."""
    n = jac.shape[1]
    lanes = width
    for lane in range(lanes):
        big[lane] = 0.0
    for k in range(n):
        dk = dq[k]
        for lane in range(lanes):
            dk[lane] = 0.0
        for i in range(m):
            si = inv_len if i < 3 else 1.0
            ji, yi = jac[i, k], y[i * LANES : (i + 1) * LANES]
            for lane in range(lanes):
                dk[lane] += ji[lane] * si * yi[lane]
        for lane in range(lanes):
            big[lane] = max(big[lane], abs(dk[lane]))


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _errors(mode, tp, tr, fp, fr, inv_len, e2, err2, pos, rot, w, width):
    """Per lane the error ``e2`` of the trial pose ``(fr, fp)`` and ``|e|^2``, ``|e_pos|``, angle.

    :func:`~ftrobot.kinematics.ik_kernel._error` and
    :func:`~ftrobot.kinematics.fk.log3_error` over all lanes, in their
    order of operations; the arc tangent one lane at a time (no vector
    ``atan2``), a rotation within 1e-4 rad of pi by ``log3_error`` itself.
    ``tp``, ``tr`` are the lanes' targets (``3 x L``, ``9 x L`` row-major),
    ``w`` scratch of ``5 x L``.
    """
    lanes = width
    for lane in range(lanes):
        e0 = (tp[0, lane] - fp[0, lane]) * inv_len
        e1 = (tp[1, lane] - fp[1, lane]) * inv_len
        e3 = (tp[2, lane] - fp[2, lane]) * inv_len
        e2[0 * LANES + lane], e2[1 * LANES + lane], e2[2 * LANES + lane] = e0, e1, e3
        pos2 = e0 * e0 + e1 * e1 + e3 * e3
        err2[lane] = pos2
        pos[lane] = math.sqrt(pos2)
        rot[lane] = 0.0
    if mode != POSE:
        return
    ax, ay, az, cos_t, sin2 = w[0], w[1], w[2], w[3], w[4]
    for lane in range(lanes):
        m00 = tr[0, lane] * fr[0, lane] + tr[1, lane] * fr[1, lane] + tr[2, lane] * fr[2, lane]
        m01 = tr[0, lane] * fr[3, lane] + tr[1, lane] * fr[4, lane] + tr[2, lane] * fr[5, lane]
        m02 = tr[0, lane] * fr[6, lane] + tr[1, lane] * fr[7, lane] + tr[2, lane] * fr[8, lane]
        m10 = tr[3, lane] * fr[0, lane] + tr[4, lane] * fr[1, lane] + tr[5, lane] * fr[2, lane]
        m11 = tr[3, lane] * fr[3, lane] + tr[4, lane] * fr[4, lane] + tr[5, lane] * fr[5, lane]
        m12 = tr[3, lane] * fr[6, lane] + tr[4, lane] * fr[7, lane] + tr[5, lane] * fr[8, lane]
        m20 = tr[6, lane] * fr[0, lane] + tr[7, lane] * fr[1, lane] + tr[8, lane] * fr[2, lane]
        m21 = tr[6, lane] * fr[3, lane] + tr[7, lane] * fr[4, lane] + tr[8, lane] * fr[5, lane]
        m22 = tr[6, lane] * fr[6, lane] + tr[7, lane] * fr[7, lane] + tr[8, lane] * fr[8, lane]
        x, y, z = m21 - m12, m02 - m20, m10 - m01
        ax[lane], ay[lane], az[lane] = x, y, z
        cos_t[lane] = 0.5 * (m00 + m11 + m22 - 1.0)
        sin2[lane] = 0.5 * math.sqrt(x * x + y * y + z * z)
    for lane in range(lanes):
        rot[lane] = math.atan2(sin2[lane], cos_t[lane])
    near_pi = False
    for lane in range(lanes):
        theta = rot[lane]
        f = 0.5 + theta * theta / 12.0 if theta < 1e-6 else 0.5 * theta / sin2[lane]
        e2[3 * LANES + lane], e2[4 * LANES + lane], e2[5 * LANES + lane] = (
            f * ax[lane],
            f * ay[lane],
            f * az[lane],
        )
        err2[lane] += theta * theta
        near_pi |= not theta < math.pi - 1e-4
    if near_pi:
        _errors_near_pi(tr, fr, e2, rot, width)


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _errors_near_pi(tr, fr, e2, rot, width):
    """:func:`_errors`' lanes whose rotation error is within 1e-4 rad of pi: ``log3_error``."""
    rt = np.empty((3, 3))
    r = np.empty((3, 3))
    v = np.empty(3)
    for lane in range(width):
        if rot[lane] < math.pi - 1e-4:
            continue
        for i in range(3):
            for j in range(3):
                rt[i, j] = tr[3 * i + j, lane]
                r[i, j] = fr[3 * i + j, lane]
        log3_error(rt, r, v, 0)
        e2[3 * LANES + lane], e2[4 * LANES + lane], e2[5 * LANES + lane] = v[0], v[1], v[2]


class Lanes(NamedTuple):
    """The arrays of :data:`LANES` solves side by side; lane ``l`` in column ``l``.

    :func:`ik_lanes` allocates them (so that the compiler knows that none
    overlaps another) and hands them to its helpers in one tuple. Flat arrays
    hold entry ``i`` of lane ``l`` at ``i * LANES + l``: a constant
    stride, so that the compiler can tell the rows apart and vectorise.

    Attributes:
        q: n x L, each lane's current configuration [rad].
        q2: n x L, the trial configurations.
        jac: 6 x n x L, the Jacobians at ``q``.
        jac2: 6 x n x L, at ``q2``.
        fr: 9 x L, the tip rotations at ``q2`` (row-major).
        fp: 3 x L, the tip positions at ``q2`` [m].
        e: flat 6, the errors at ``q``.
        e2: flat 6, at ``q2``.
        y: flat 6, the damped solves.
        acc: flat 21, the normal matrices, then their Cholesky factors.
        dq: n x L, the joint steps [rad].
        tp: 3 x L, the targets' positions [m].
        tr: 9 x L, the targets' rotations (row-major).
        w: 5 x L, scratch of :func:`_errors`.
        qv: n, one lane's configuration (scratch).
        err2: L, ``|e|^2`` at ``q``.
        pos: L, ``|e_pos|`` at ``q``.
        rot: L, the angle of the rotation error at ``q`` [rad].
        err2_t: L, ``|e|^2`` at ``q2``.
        pos_t: L, ``|e_pos|`` at ``q2``.
        rot_t: L, the angle at ``q2`` [rad].
        mu: L, the damping factor.
        nu: L, its growth after a rejection (adaptive rule).
        bound: L, the step bound [rad].
        scale: L, the step's cut to the bound.
        lam: L, ``lambda`` of the step.
        big: L, ``max |dq_i|`` of the step [rad].
        ok: L, 1 where the step's factorisation succeeded.
        take: L, 1 where the lane steps (step 1), then where its trial is accepted.
        it: L, steps taken.
        stall: L, steps without progress.
        row: L, the lane's target (row of the batch).
        state: L, empty, fresh or stepping.
    """

    q: np.ndarray
    q2: np.ndarray
    jac: np.ndarray
    jac2: np.ndarray
    fr: np.ndarray
    fp: np.ndarray
    e: np.ndarray
    e2: np.ndarray
    y: np.ndarray
    acc: np.ndarray
    dq: np.ndarray
    tp: np.ndarray
    tr: np.ndarray
    w: np.ndarray
    qv: np.ndarray
    err2: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    err2_t: np.ndarray
    pos_t: np.ndarray
    rot_t: np.ndarray
    mu: np.ndarray
    nu: np.ndarray
    bound: np.ndarray
    scale: np.ndarray
    lam: np.ndarray
    big: np.ndarray
    ok: np.ndarray
    take: np.ndarray
    it: np.ndarray
    stall: np.ndarray
    row: np.ndarray
    state: np.ndarray


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _take(lane, s, starts, targets, chain, params, ls):
    """Put target ``s`` into ``lane``: its pose, and its start (in the limits) as the next trial."""
    for i in range(3):
        ls.tp[i, lane] = targets.p[s, i]
        for j in range(3):
            ls.tr[3 * i + j, lane] = targets.r[s, i, j]
    qv = ls.qv
    for k in range(qv.shape[0]):
        qv[k] = starts[s, k]
    project_limits(qv, chain)
    for k in range(qv.shape[0]):
        ls.q2[k, lane] = qv[k]
    ls.mu[lane] = params.mu0
    ls.nu[lane] = 2.0
    ls.bound[lane] = params.max_step
    ls.it[lane] = 0
    ls.stall[lane] = 0
    ls.row[lane] = s
    ls.state[lane] = _FRESH


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _end(lane, status, nxt, hi, starts, targets, chain, params, ls, out):
    """End ``lane``'s solve with ``status`` into ``out``; give it target ``nxt`` if ``nxt < hi``.

    The outcome is :func:`~ftrobot.kinematics.ik_kernel.ik_solve`'s: a solve
    that stopped otherwise but is within the tolerances counts as converged.
    Returns 1 if the lane took a target, 0 if it is now empty.
    """
    s = ls.row[lane]
    length = params.length_scale
    pos, rot = ls.pos[lane], ls.rot[lane]
    if status != CONVERGED and pos * length <= params.tol_pos and rot <= params.tol_rot:
        status = CONVERGED
    for k in range(ls.q.shape[0]):
        out.q[s, k] = ls.q[k, lane]
    out.status[s] = status
    out.iterations[s] = ls.it[lane]
    out.position_error[s] = pos * length
    out.orientation_error[s] = rot
    if nxt < hi:
        _take(lane, nxt, starts, targets, chain, params, ls)
        return 1
    ls.state[lane] = _EMPTY
    for k in range(ls.q2.shape[0]):
        ls.q2[k, lane] = 0.0  # a finite trial for the lanes' FK
    return 0


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _move(src, dst, ls):
    """Move lane ``src``'s solve into lane ``dst`` (between iterations); ``src`` is then empty."""
    for k in range(ls.q.shape[0]):
        ls.q[k, dst] = ls.q[k, src]
        ls.q2[k, dst] = ls.q2[k, src]
        for i in range(6):
            ls.jac[i, k, dst] = ls.jac[i, k, src]
    for i in range(6):
        ls.e[i * LANES + dst] = ls.e[i * LANES + src]
    for i in range(3):
        ls.tp[i, dst] = ls.tp[i, src]
    for i in range(9):
        ls.tr[i, dst] = ls.tr[i, src]
    ls.err2[dst], ls.pos[dst], ls.rot[dst] = ls.err2[src], ls.pos[src], ls.rot[src]
    ls.mu[dst], ls.nu[dst], ls.bound[dst] = ls.mu[src], ls.nu[src], ls.bound[src]
    ls.it[dst], ls.stall[dst], ls.row[dst] = ls.it[src], ls.stall[src], ls.row[src]
    ls.state[dst] = ls.state[src]
    ls.state[src] = _EMPTY


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _compact(width, ls):
    """Move the busy lanes of ``0 .. width - 1`` to the front; returns how many there are.

    Once the targets run out, lanes empty one by one while the slowest solves
    go on; without this every iteration would still compute all
    :data:`LANES` of them.
    """
    lane = 0
    while lane < width:
        if ls.state[lane] != _EMPTY:
            lane += 1
            continue
        width -= 1
        if lane < width:
            _move(width, lane, ls)
    return width


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def ik_lanes(lo, hi, starts, targets, chain, params, out):
    """IK of rows ``lo .. hi - 1`` of ``targets`` from ``starts``, into the ``IKBatch`` ``out``.

    ``targets`` is an :class:`~ftrobot.kinematics.ik_kernel.IKTarget` of
    ``k x 3`` positions and ``k x 3 x 3`` rotations, ``params`` an
    :class:`ftrobot.arm.ik.IKParams`; row ``s`` of ``out`` gets what
    :func:`~ftrobot.kinematics.ik_kernel.ik_solve` gives from ``starts[s]``
    (the module docstring says how close).
    """
    mode = targets.mode
    max_iter, tol_pos, tol_rot, max_step, _mu0, lam0, stall_iters, stall_rtol, length, adaptive = (
        params
    )
    n = chain.axes.shape[0]
    inv_len = 1.0 / length
    m = 6 if mode == POSE else 3
    bound_max = _TRUST_MAX * max_step
    # every array is allocated here, so that the compiler knows that none overlaps another
    lanes = LANES
    q, q2, dq, qv = np.zeros((n, lanes)), np.zeros((n, lanes)), np.zeros((n, lanes)), np.zeros(n)
    jac, jac2 = np.zeros((6, n, lanes)), np.zeros((6, n, lanes))
    fr, fp, tp, tr = (
        np.zeros((9, lanes)),
        np.zeros((3, lanes)),
        np.zeros((3, lanes)),
        np.zeros((9, lanes)),
    )
    e, e2, y = np.zeros(6 * lanes), np.zeros(6 * lanes), np.zeros(6 * lanes)
    acc, w = np.zeros(21 * lanes), np.zeros((5, lanes))
    err2, pos_err, rot_err = np.zeros(lanes), np.zeros(lanes), np.zeros(lanes)
    err2t, pos_t, rot_t = np.zeros(lanes), np.zeros(lanes), np.zeros(lanes)
    mu, nu, bound, scale = np.zeros(lanes), np.zeros(lanes), np.zeros(lanes), np.zeros(lanes)
    lam, big, ok, take = np.zeros(lanes), np.zeros(lanes), np.zeros(lanes), np.zeros(lanes)
    it, stall = np.zeros(lanes, np.int64), np.zeros(lanes, np.int64)
    row, state = np.zeros(lanes, np.int64), np.zeros(lanes, np.int64)
    ls = Lanes(
        q, q2, jac, jac2, fr, fp, e, e2, y, acc, dq, tp, tr, w, qv,
        err2, pos_err, rot_err, err2t, pos_t, rot_t, mu, nu, bound, scale, lam, big, ok, take,
        it, stall, row, state,
    )  # fmt: skip
    nxt = lo
    busy = 0
    width = LANES  # lanes 0 .. width - 1 are in use (the others empty: see _compact)
    for lane in range(width):
        if nxt < hi:
            _take(lane, nxt, starts, targets, chain, params, ls)
            nxt += 1
            busy += 1
    while busy > 0:
        # 1. each stepping lane stops, or takes a damped step to a trial configuration
        for lane in range(width):
            take[lane] = 0.0
            if state[lane] != _STEPPING:
                continue
            status = -1
            if pos_err[lane] * length <= tol_pos and rot_err[lane] <= tol_rot:
                status = CONVERGED
            elif it[lane] >= max_iter:
                status = MAX_ITERATIONS
            if status >= 0:
                busy += _end(lane, status, nxt, hi, starts, targets, chain, params, ls, out) - 1
                nxt = min(nxt + 1, hi)
                continue
            it[lane] += 1
            lam[lane] = mu[lane] * err2[lane] + lam0
            take[lane] = 1.0
        if m == 6:
            _normal6_lanes(jac, inv_len, acc, width)
            _solve6_lanes(acc, lam, e, y, ok, width)
        else:
            _normal3_lanes(jac, inv_len, acc, width)
            _solve3_lanes(acc, lam, e, y, ok, width)
        _joint_steps(jac, m, inv_len, y, dq, big, width)
        for k in range(n):
            qk, q2k, dqk = q[k], q2[k], dq[k]
            for lane in range(width):
                sc = bound[lane] / big[lane] if big[lane] > bound[lane] else 1.0
                scale[lane] = sc
                q2k[lane] = qk[lane] + sc * dqk[lane] if take[lane] != 0.0 else q2k[lane]
        for lane in range(width):
            if take[lane] == 0.0:
                continue
            if ok[lane] == 0.0:
                busy += _end(lane, STAGNATED, nxt, hi, starts, targets, chain, params, ls, out) - 1
                nxt = min(nxt + 1, hi)
                continue
            for k in range(n):
                qv[k] = q2[k, lane]
            project_limits(qv, chain)
            for k in range(n):
                q2[k, lane] = qv[k]
        if busy == 0:
            break
        # 2. every trial's pose, Jacobian and error
        fk_jac_lanes(q2, chain, fr, fp, jac2, width)
        _errors(mode, tp, tr, fp, fr, inv_len, e2, err2t, pos_t, rot_t, w, width)
        # 3. a trial that lowers |e|^2 is accepted (a new target's start always)
        for lane in range(width):
            take[lane] = 0.0
            if state[lane] == _EMPTY:
                continue
            err2n = err2t[lane]
            if state[lane] == _FRESH:
                take[lane] = 1.0
            elif err2n < err2[lane]:
                take[lane] = 1.0
                rho = 1.0
                if adaptive:  # the gain ratio (ik_kernel._gain_ratio)
                    left = 0.0
                    for i in range(m):
                        t = (1.0 - scale[lane]) * e[i * LANES + lane] + scale[lane] * lam[lane] * y[
                            i * LANES + lane
                        ]
                        left += t * t
                    predicted = err2[lane] - left
                    rho = (err2[lane] - err2n) / predicted if predicted > 0.0 else 0.0
                if err2[lane] - err2n < stall_rtol * err2[lane]:
                    stall[lane] += 1
                else:
                    stall[lane] = 0
                if adaptive:
                    mu[lane] = max(mu[lane] * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 1e-9)
                    nu[lane] = 2.0
                    if rho > _GOOD_RATIO and scale[lane] < 1.0:
                        bound[lane] = min(bound[lane] * _TRUST_GROWTH, bound_max)
                else:
                    mu[lane] = max(mu[lane] / 3.0, 1e-9)
            else:
                if adaptive:
                    mu[lane] *= nu[lane]
                    nu[lane] *= 2.0
                    bound[lane] = max(bound[lane] / _TRUST_GROWTH, max_step)
                else:
                    mu[lane] *= 8.0
                stall[lane] += 1
            if take[lane] != 0.0:
                err2[lane], pos_err[lane], rot_err[lane] = err2n, pos_t[lane], rot_t[lane]
        for i in range(6):
            for k in range(n):
                jk, j2k = jac[i, k], jac2[i, k]
                for lane in range(width):
                    jk[lane] = j2k[lane] if take[lane] != 0.0 else jk[lane]
        for i in range(m):
            ei, e2i = e[i * LANES : (i + 1) * LANES], e2[i * LANES : (i + 1) * LANES]
            for lane in range(width):
                ei[lane] = e2i[lane] if take[lane] != 0.0 else ei[lane]
        for k in range(n):
            qk, q2k = q[k], q2[k]
            for lane in range(width):
                qk[lane] = q2k[lane] if take[lane] != 0.0 else qk[lane]
        for lane in range(width):
            if state[lane] == _FRESH:
                state[lane] = _STEPPING
            elif state[lane] == _STEPPING and (
                (take[lane] == 0.0 and mu[lane] > _MU_MAX) or stall[lane] >= stall_iters
            ):
                busy += _end(lane, STAGNATED, nxt, hi, starts, targets, chain, params, ls, out) - 1
                nxt = min(nxt + 1, hi)
        if busy < width:  # the targets ran out: the loops run over the busy lanes only
            width = _compact(width, ls)


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
