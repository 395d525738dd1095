"""Compiled damped-least-squares (Levenberg-Marquardt) IK on a chain.

The same method as the reference solver :func:`ftrobot.arm.ik.solve_ik`
(see that module), on the arrays of a
:class:`~ftrobot.kinematics.chain.ChainArrays` and on buffers allocated once
per thread (:class:`IKBuffers`), so that a solve allocates nothing. Each step
solves

.. math::

    (J_w J_w^T + \\lambda I)\\,y = e, \\qquad \\Delta q = J_w^T y, \\qquad
    \\lambda = \\mu |e|^2 + \\lambda_0

with ``e = [(p* - p) / L; log3(R* R^T)]`` and ``J_w`` the Jacobian with its
position rows divided by ``L`` (position IK: the first three rows only).

As in :mod:`ftrobot.kinematics.fk`, the compiler may fuse products and sums
into fused multiply-adds (``fastmath={"contract"}``).

What a solve takes and gives travels in named tuples: the target
(:class:`IKTarget`), the options (:class:`ftrobot.arm.ik.IKParams`), what to
watch along the path (:class:`PathWatch`) and the outcome (:class:`IKOutcome`).
``tests/kinematics/test_ik_kernel.py`` checks the solutions with Pinocchio FK.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.fk import fk_jac, log3_error
from ftrobot.kinematics.k_kernel import TaskRows, TrackBuffers, is_square, track_start, track_step
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels

#: Target modes (:attr:`IKTarget.mode`): match the tip position, or the whole pose.
POSITION = 0
POSE = 1

#: Path watch modes (:attr:`PathWatch.mode`): off; K and the determinant signs
#: at the start and after every accepted step; the same with the start's taken
#: from the watch's buffers (:func:`~ftrobot.kinematics.k_kernel.track_start`).
TRACK_OFF = 0
TRACK_ON = 1
TRACK_FROM_START = 2

#: Solve statuses (:attr:`IKOutcome.status`).
CONVERGED = 0
MAX_ITERATIONS = 1
STAGNATED = 2

#: Largest damping factor before a solve counts as stagnated.
_MU_MAX = 1e12

#: The adaptive rule's step bound: it grows by :data:`_TRUST_GROWTH` after an accepted step
#: that was cut to it and did at least :data:`_GOOD_RATIO` of the decrease the
#: linear model predicted, up to :data:`_TRUST_MAX` times ``max_step``; it
#: shrinks by the same factor (down to ``max_step``) after a rejected step.
_TRUST_GROWTH = 1.5
_TRUST_MAX = 2.0
_GOOD_RATIO = 0.75


class IKTarget(NamedTuple):
    """What a solve must reach.

    Attributes:
        p: Tip position [m] (3), or ``k x 3`` for a batch.
        r: Tip rotation (3 x 3), or ``k x 3 x 3``; ignored in position mode.
        mode: :data:`POSITION` or :data:`POSE`.
    """

    p: np.ndarray
    r: np.ndarray
    mode: int


class PathWatch(NamedTuple):
    """What a solve watches along its path.

    Attributes:
        mode: :data:`TRACK_OFF`, :data:`TRACK_ON` or :data:`TRACK_FROM_START`.
        task: The rows of K (:class:`~ftrobot.kinematics.k_kernel.TaskRows`).
        buffers: Scratch (:class:`~ftrobot.kinematics.k_kernel.TrackBuffers`).
    """

    mode: int
    task: TaskRows
    buffers: TrackBuffers


class IKOutcome(NamedTuple):
    """The outcome of one compiled solve.

    Attributes:
        status: :data:`CONVERGED`, :data:`MAX_ITERATIONS` or :data:`STAGNATED`.
        iterations: Steps taken.
        position_error: Final position error [m].
        orientation_error: Final orientation error [rad] (0 in position mode).
        kmin_path: Least K along the path (NaN when not watched).
        crossed: 1 if a post-failure determinant changed sign on the path, 0 if
            not, -1 when not watched.
    """

    status: int
    iterations: int
    position_error: float
    orientation_error: float
    kmin_path: float
    crossed: int


class IKBuffers(NamedTuple):
    """Scratch arrays of one IK solve (see :func:`new_ik_buffers`), reused across solves.

    Attributes:
        p: Tip position at the current ``q`` [m].
        r: Tip rotation at the current ``q``.
        jac: 6 x n Jacobian at the current ``q``.
        p2: Tip position at the trial step.
        r2: Tip rotation at the trial step.
        jac2: Jacobian at the trial step.
        q2: Trial configuration [rad].
        e: Error at the current ``q`` (6; position IK uses the first 3).
        e2: Error at the trial step.
        y: 6, the solution of the damped system.
        dq: n, the joint step [rad].
    """

    p: np.ndarray
    r: np.ndarray
    jac: np.ndarray
    p2: np.ndarray
    r2: np.ndarray
    jac2: np.ndarray
    q2: np.ndarray
    e: np.ndarray
    e2: np.ndarray
    y: np.ndarray
    dq: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def new_ik_buffers(n):
    """Allocate :class:`IKBuffers` for an n-joint arm."""
    return IKBuffers(
        np.empty(3),
        np.empty((3, 3)),
        np.empty((6, n)),
        np.empty(3),
        np.empty((3, 3)),
        np.empty((6, n)),
        np.empty(n),
        np.zeros(6),
        np.zeros(6),
        np.zeros(6),
        np.empty(n),
    )


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def project_limits(q, chain):
    """Bring ``q`` [rad] within the chain's joint limits in place; values within them are unchanged.

    Full-turn joints wrap by multiples of 2 pi into ``[lower, lower + 2 pi)``,
    the others clamp (the same rule as :meth:`ftrobot.arm.model.ArmModel.clip_to_limits`).
    """
    lower, upper, wraps = chain.lower, chain.upper, chain.wraps
    two_pi = 2.0 * math.pi
    for i in range(q.shape[0]):
        if wraps[i]:
            if q[i] < lower[i] or q[i] > upper[i]:
                q[i] = lower[i] + (q[i] - lower[i]) % two_pi
        elif q[i] < lower[i]:
            q[i] = lower[i]
        elif q[i] > upper[i]:
            q[i] = upper[i]


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _error(mode, tp, tr, p, r, inv_len, e):
    """The error ``e`` at the tip pose ``(p, r)``; returns ``(|e|^2, |e_pos|, angle [rad])``."""
    e[0] = (tp[0] - p[0]) * inv_len
    e[1] = (tp[1] - p[1]) * inv_len
    e[2] = (tp[2] - p[2]) * inv_len
    pos2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    if mode != POSE:
        return pos2, math.sqrt(pos2), 0.0
    theta = log3_error(tr, r, e, 3)
    return pos2 + theta * theta, math.sqrt(pos2), theta


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _solve6(jac, inv_len, lam, e, y):
    """``y = (J_w J_w^T + lam I)^-1 e`` for the first 6 rows, by Cholesky in registers.

    The 6 x 6 normal matrix is summed column by column of ``J`` and
    factorised unrolled, so that nothing goes through memory. Returns False
    (``y`` left as it was) when the matrix is not positive definite.
    """
    a00 = a10 = a11 = a20 = a21 = a22 = a30 = a31 = a32 = a33 = 0.0
    a40 = a41 = a42 = a43 = a44 = a50 = a51 = a52 = a53 = a54 = a55 = 0.0
    for k in range(jac.shape[1]):
        j0, j1, j2 = jac[0, k] * inv_len, jac[1, k] * inv_len, jac[2, k] * inv_len
        j3, j4, j5 = jac[3, k], jac[4, k], jac[5, k]
        a00 += j0 * j0
        a10 += j1 * j0
        a11 += j1 * j1
        a20 += j2 * j0
        a21 += j2 * j1
        a22 += j2 * j2
        a30 += j3 * j0
        a31 += j3 * j1
        a32 += j3 * j2
        a33 += j3 * j3
        a40 += j4 * j0
        a41 += j4 * j1
        a42 += j4 * j2
        a43 += j4 * j3
        a44 += j4 * j4
        a50 += j5 * j0
        a51 += j5 * j1
        a52 += j5 * j2
        a53 += j5 * j3
        a54 += j5 * j4
        a55 += j5 * j5
    e0, e1, e2, e3, e4, e5 = e[0], e[1], e[2], e[3], e[4], e[5]
    s = a00 + lam
    if s <= 0.0:
        return False
    d0 = 1.0 / math.sqrt(s)
    l10 = (a10) * d0
    l20 = (a20) * d0
    l30 = (a30) * d0
    l40 = (a40) * d0
    l50 = (a50) * d0
    s = a11 + lam - l10 * l10
    if s <= 0.0:
        return False
    d1 = 1.0 / math.sqrt(s)
    l21 = (a21 - l20 * l10) * d1
    l31 = (a31 - l30 * l10) * d1
    l41 = (a41 - l40 * l10) * d1
    l51 = (a51 - l50 * l10) * d1
    s = a22 + lam - l20 * l20 - l21 * l21
    if s <= 0.0:
        return False
    d2 = 1.0 / math.sqrt(s)
    l32 = (a32 - l30 * l20 - l31 * l21) * d2
    l42 = (a42 - l40 * l20 - l41 * l21) * d2
    l52 = (a52 - l50 * l20 - l51 * l21) * d2
    s = a33 + lam - l30 * l30 - l31 * l31 - l32 * l32
    if s <= 0.0:
        return False
    d3 = 1.0 / math.sqrt(s)
    l43 = (a43 - l40 * l30 - l41 * l31 - l42 * l32) * d3
    l53 = (a53 - l50 * l30 - l51 * l31 - l52 * l32) * d3
    s = a44 + lam - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
    if s <= 0.0:
        return False
    d4 = 1.0 / math.sqrt(s)
    l54 = (a54 - l50 * l40 - l51 * l41 - l52 * l42 - l53 * l43) * d4
    s = a55 + lam - l50 * l50 - l51 * l51 - l52 * l52 - l53 * l53 - l54 * l54
    if s <= 0.0:
        return False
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
    y[0], y[1], y[2], y[3], y[4], y[5] = y0, y1, y2, y3, y4, y5
    return True


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _solve3(jac, inv_len, lam, e, y):
    """``y = (J_w J_w^T + lam I)^-1 e`` for the first 3 rows, by Cholesky in registers.

    The 3 x 3 normal matrix is summed column by column of ``J`` and
    factorised unrolled, so that nothing goes through memory. Returns False
    (``y`` left as it was) when the matrix is not positive definite.
    """
    a00 = a10 = a11 = a20 = a21 = a22 = 0.0
    for k in range(jac.shape[1]):
        j0, j1, j2 = jac[0, k] * inv_len, jac[1, k] * inv_len, jac[2, k] * inv_len
        a00 += j0 * j0
        a10 += j1 * j0
        a11 += j1 * j1
        a20 += j2 * j0
        a21 += j2 * j1
        a22 += j2 * j2
    e0, e1, e2 = e[0], e[1], e[2]
    s = a00 + lam
    if s <= 0.0:
        return False
    d0 = 1.0 / math.sqrt(s)
    l10 = (a10) * d0
    l20 = (a20) * d0
    s = a11 + lam - l10 * l10
    if s <= 0.0:
        return False
    d1 = 1.0 / math.sqrt(s)
    l21 = (a21 - l20 * l10) * d1
    s = a22 + lam - l20 * l20 - l21 * l21
    if s <= 0.0:
        return False
    d2 = 1.0 / math.sqrt(s)
    z0 = (e0) * d0
    z1 = (e1 - l10 * z0) * d1
    z2 = (e2 - l20 * z0 - l21 * z1) * d2
    y2 = (z2) * d2
    y1 = (z1 - l21 * y2) * d1
    y0 = (z0 - l10 * y1 - l20 * y2) * d0
    y[0], y[1], y[2] = y0, y1, y2
    return True


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _damped_solve(jac, m, inv_len, lam, e, y):
    """``y = (J_w J_w^T + lam I)^-1 e``, ``m`` = 6 (pose) or 3 (position) rows; False: singular."""
    if m == 6:
        return _solve6(jac, inv_len, lam, e, y)
    return _solve3(jac, inv_len, lam, e, y)


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _joint_step(jac, m, inv_len, y, dq):
    """``dq = J_w^T y``; returns ``max |dq_i|`` [rad]."""
    big = 0.0
    for k in range(jac.shape[1]):
        s = 0.0
        for i in range(m):
            si = inv_len if i < 3 else 1.0
            s += jac[i, k] * si * y[i]
        dq[k] = s
        if abs(s) > big:
            big = abs(s)
    return big


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
def _gain_ratio(e, y, m, scale, lam, err2, err2_new):
    """Actual over predicted decrease of ``|e|^2`` for the step ``scale J_w^T y``.

    The linear model predicts the error ``e - scale J_w J_w^T y =
    (1 - scale) e + scale lam y`` after the step (``J_w J_w^T y = e - lam y``).
    """
    left = 0.0
    for i in range(m):
        t = (1.0 - scale) * e[i] + scale * lam * y[i]
        left += t * t
    predicted = err2 - left
    return (err2 - err2_new) / predicted if predicted > 0.0 else 0.0


@nb.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, **BORROW)
def ik_solve(q, target, chain, params, buffers, watch):
    """Damped-least-squares IK from ``q`` [rad] (modified in place) to ``target``.

    Each step solves the damped system of the module docstring by a Cholesky
    factorisation (:func:`_damped_solve`, :func:`_joint_step`), cuts
    ``max |dq_i|`` to the step bound and projects onto the joint limits; the
    step is accepted if it lowers ``|e|^2``. With the classic rule
    (``params.adaptive`` 0) ``mu`` is divided by 3 after an accepted step and
    multiplied by 8 after a rejected one, and the bound is ``max_step``. With
    the adaptive rule ``mu`` follows Nielsen's rule on the gain ratio ``rho``
    (actual over predicted decrease, :func:`_gain_ratio`): after an accepted
    step it is multiplied by ``max(1/3, 1 - (2 rho - 1)^3)``, after a
    rejected one by ``nu``, which starts at 2 and doubles with every rejection
    in a row; the bound starts at ``max_step`` and adapts
    (:data:`_TRUST_GROWTH`). The solve stops on convergence, after
    ``max_iter`` steps, when the damping blows up, or after ``stall_iters``
    steps without relative progress (stagnation).

    Args:
        q (np.ndarray): Start configuration [rad], overwritten with the last
            accepted one.
        target (IKTarget): One position [m] and rotation, and the mode.
        chain (ChainArrays): The arm (:class:`~ftrobot.kinematics.chain.ChainArrays`).
        params (IKParams): The options (:class:`ftrobot.arm.ik.IKParams`).
        buffers (IKBuffers): Scratch; on return its ``p``, ``r`` and ``jac``
            hold the tip pose and Jacobian at ``q``.
        watch (PathWatch): What to watch along the path. Watched, K (Eq. (3)) is evaluated at the
            start and after every accepted step, and, for a square post-failure
            Jacobian, the post-failure determinant signs (see
            :func:`~ftrobot.kinematics.k_kernel.track_step`). With
            :data:`TRACK_FROM_START` the start's K and signs are read from the
            watch's buffers (for a start already within the limits).

    Returns:
        outcome (IKOutcome): Status, steps, final errors and what the watch saw.
    """
    # Every tuple is unpacked once: the loop reads locals, not tuple fields.
    tp, tr, mode = target
    p, r, jac, p2, r2, jac2, q2, e, e2, y, dq = buffers
    watch_mode, task, tb = watch
    max_iter, tol_pos, tol_rot, max_step, mu, lam0, stall_iters, stall_rtol, length, adaptive = (
        params
    )
    n = q.shape[0]
    inv_len = 1.0 / length
    m = 6 if mode == POSE else 3
    project_limits(q, chain)
    fk_jac(q, chain, r, p, jac)
    err2, pos_err, rot_err = _error(mode, tp, tr, p, r, inv_len, e)
    kmin, crossed = np.nan, -1  # least K on the path, determinant sign change
    if watch_mode != TRACK_OFF:
        if watch_mode == TRACK_ON:
            track_start(jac, task, tb)
        kmin = tb.k0[0]
        crossed = 0 if is_square(jac, task) else -1
    stall = 0
    status = MAX_ITERATIONS
    it = 0
    nu = 2.0
    bound = max_step
    bound_max = _TRUST_MAX * max_step
    while it < max_iter:
        if pos_err * length <= tol_pos and rot_err <= tol_rot:
            status = CONVERGED
            break
        it += 1
        lam = mu * err2 + lam0
        if not _damped_solve(jac, m, inv_len, lam, e, y):
            status = STAGNATED
            break
        big = _joint_step(jac, m, inv_len, y, dq)
        scale = bound / big if big > bound else 1.0
        for k in range(n):
            q2[k] = q[k] + scale * dq[k]
        project_limits(q2, chain)
        fk_jac(q2, chain, r2, p2, jac2)
        err2n, pos_n, rot_n = _error(mode, tp, tr, p2, r2, inv_len, e2)
        if err2n < err2:  # accepted: the trial point becomes the current one
            rho = _gain_ratio(e, y, m, scale, lam, err2, err2n) if adaptive else 1.0
            if err2 - err2n < stall_rtol * err2:
                stall += 1
            else:
                stall = 0
            for k in range(n):
                q[k] = q2[k]
            for i in range(3):
                p[i] = p2[i]
                for j in range(3):
                    r[i, j] = r2[i, j]
            for i in range(6):
                e[i] = e2[i]
                for k in range(n):
                    jac[i, k] = jac2[i, k]
            err2, pos_err, rot_err = err2n, pos_n, rot_n
            if adaptive:
                mu = max(mu * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 1e-9)
                nu = 2.0
                if rho > _GOOD_RATIO and scale < 1.0:
                    bound = min(bound * _TRUST_GROWTH, bound_max)
            else:
                mu = max(mu / 3.0, 1e-9)
            if watch_mode != TRACK_OFF and crossed != 1:
                kmin, crossed = track_step(jac, task, tb, kmin, crossed)
        else:
            if adaptive:
                mu *= nu
                nu *= 2.0
                bound = max(bound / _TRUST_GROWTH, max_step)
            else:
                mu *= 8.0
            stall += 1
            if mu > _MU_MAX:
                status = STAGNATED
                break
        if stall >= stall_iters:
            status = STAGNATED
            break
    if status != CONVERGED and pos_err * length <= tol_pos and rot_err <= tol_rot:
        status = CONVERGED
    return IKOutcome(status, it, pos_err * length, rot_err, kmin, crossed)


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
