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
        a: 6 x 6 damped normal matrix, then its Cholesky factor.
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
    a: np.ndarray
    y: np.ndarray
    dq: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy")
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
        np.empty((6, 6)),
        np.empty(6),
        np.empty(n),
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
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


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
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


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _damped_normal_matrix(jac, m, inv_len, lam, a):
    """``a[:m, :m] = J_w J_w^T + lam I``, the position rows of ``jac`` divided by the length."""
    n = jac.shape[1]
    for i in range(m):
        si = inv_len if i < 3 else 1.0
        for j in range(i, m):
            sj = inv_len if j < 3 else 1.0
            s = 0.0
            for k in range(n):
                s += jac[i, k] * jac[j, k]
            s *= si * sj
            if i == j:
                s += lam
            a[i, j] = s
            a[j, i] = s


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _cholesky_solve(a, m, e, y):
    """``y = A^-1 e`` for the symmetric ``A = a[:m, :m]`` by Cholesky, ``A = L L^T``.

    ``L`` overwrites the lower triangle of ``a``. Returns False (and leaves
    ``y``) when ``A`` is not positive definite.
    """
    ok = True
    for j in range(m):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if s <= 0.0:
            ok = False
            break
        d = math.sqrt(s)
        a[j, j] = d
        for i in range(j + 1, m):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / d
    if ok:
        for i in range(m):
            s = e[i]
            for k in range(i):
                s -= a[i, k] * y[k]
            y[i] = s / a[i, i]
        for i in range(m - 1, -1, -1):
            s = y[i]
            for k in range(i + 1, m):
                s -= a[k, i] * y[k]
            y[i] = s / a[i, i]
    return ok


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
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


@nb.njit(cache=True, nogil=True, error_model="numpy")
def ik_solve(q, target, chain, params, buffers, watch):
    """Damped-least-squares IK from ``q`` [rad] (modified in place) to ``target``.

    Each step solves the damped system of the module docstring by Cholesky
    (:func:`_damped_normal_matrix`, :func:`_cholesky_solve`, :func:`_joint_step`),
    clamps ``max |dq_i|`` to ``max_step`` and projects onto the joint limits;
    the step is accepted if it lowers ``|e|^2`` (then ``mu`` is divided by 3,
    else multiplied by 8). The solve stops on convergence, after ``max_iter``
    steps, when the damping blows up, or after ``stall_iters`` steps without
    relative progress (stagnation).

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
    p, r, jac, p2, r2, jac2, q2, e, e2, a, y, dq = buffers
    watch_mode, task, tb = watch
    max_iter, tol_pos, tol_rot, max_step, mu, lam0, stall_iters, stall_rtol, length = params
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
    while it < max_iter:
        if pos_err * length <= tol_pos and rot_err <= tol_rot:
            status = CONVERGED
            break
        it += 1
        _damped_normal_matrix(jac, m, inv_len, mu * err2 + lam0, a)
        if not _cholesky_solve(a, m, e, y):
            status = STAGNATED
            break
        big = _joint_step(jac, m, inv_len, y, dq)
        scale = max_step / big if big > max_step else 1.0
        for k in range(n):
            q2[k] = q[k] + scale * dq[k]
        project_limits(q2, chain)
        fk_jac(q2, chain, r2, p2, jac2)
        err2n, pos_n, rot_n = _error(mode, tp, tr, p2, r2, inv_len, e2)
        if err2n < err2:  # accepted: the trial point becomes the current one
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
            mu = max(mu / 3.0, 1e-9)
            if watch_mode != TRACK_OFF and crossed != 1:
                kmin, crossed = track_step(jac, task, tb, kmin, crossed)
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
