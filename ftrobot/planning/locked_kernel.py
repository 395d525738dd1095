"""Compiled path following: an arm, or the arm with one joint locked, along waypoints.

:func:`follow` moves a configuration from waypoint ``k0`` through the later
waypoints of a task. At each waypoint it solves for the next configuration
by Newton corrections from the last one plus the last step (a secant
predictor; minimum-norm steps
``dq = J_w^T (J_w J_w^T)^{-1} e`` on the joints that move, position rows
over the length scale ``L``, each step's largest joint change cut to the step
bound ``delta``), and accepts it when

* the tool is on the waypoint to the tolerances (position [m], angle [rad]),
* joints that do not turn fully are within their limits, full-turn joints
  wrap into ``[lower, lower + 2 pi)``,
* no joint moved more than ``delta`` from the last waypoint (differences of
  full-turn joints taken modulo ``2 pi``).

With joint ``f`` locked (``f >= 0``) in the 6-D task the locked arm is
square (6 x 6): near a regular configuration it has one solution close to the
last, so the continuation follows one IK branch of the locked arm. At a
singular point of the locked arm that branch folds back: the joint rates
needed grow without bound, so the step bound stops the continuation, or the
corrector meets a Gram matrix whose smallest Cholesky pivot (squared) is
below ``P_SING`` of its largest diagonal entry (reason ``SINGULAR``). In the
3-D task, and for the arm without a lock, the minimum-norm step chooses one
of many solutions, so a continuation that stops proves nothing about the
others (a sufficient test of survival only).

The kernels are cached on disk (numba's cache, keyword ``_DISK``) and stamped
with :func:`~ftrobot.kinematics.kernel_cache.stamp_kernels`, so an edit of
the kinematics kernels they inline (``fk_jac``, ``log3_error``) recompiles
them. The cache keyword is not spelled out in this file on purpose: the
digest every cached ftrobot kernel shares is taken over the files that spell
it, and no other kernel inlines these ones, so an edit here need not make
every other kernel recompile.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.fk import fk_jac, log3_error
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels
from ftrobot.kinematics.threads import run_strided

#: numba keywords of every kernel here: cached on disk (see the module docstring).
_DISK: dict[str, Any] = {"cache": True}

#: Statuses of :func:`follow`, index into :data:`REASONS`.
COMPLETED = 0
STEP_BOUND = 1
JOINT_LIMIT = 2
SINGULAR = 3
NOT_CONVERGED = 4
REASONS = ("completed", "step_bound", "joint_limit", "singular", "not_converged")

# Entries of the parameter vector (:func:`params`).
P_STEP = 0
P_TOL_POS = 1
P_TOL_ROT = 2
P_MAX_NEWTON = 3
P_SING = 4
P_INV_LEN = 5
N_PARAMS = 6

TWO_PI = 2.0 * math.pi


def params(
    step: float,
    length_scale: float,
    tol_pos: float = 1e-12,
    tol_rot: float = 1e-12,
    max_newton: int = 12,
    singular: float = 1e-10,
) -> np.ndarray:
    """The parameter vector of :func:`follow`.

    Args:
        step: Step bound ``delta`` on every joint between waypoints [rad].
        length_scale: Length ``L`` dividing position errors [m].
        tol_pos: Position tolerance as a fraction of ``L``.
        tol_rot: Orientation tolerance [rad].
        max_newton: Most Newton corrections per waypoint.
        singular: Ratio of the smallest squared Cholesky pivot of ``J_w J_w^T``
            to its largest diagonal entry below which the corrector calls the
            arm singular (about ``(sigma_min / sigma_max)^2``).
    """
    p = np.empty(N_PARAMS)
    p[P_STEP] = step
    p[P_TOL_POS] = tol_pos * length_scale
    p[P_TOL_ROT] = tol_rot
    p[P_MAX_NEWTON] = max_newton
    p[P_SING] = singular
    p[P_INV_LEN] = 1.0 / length_scale
    return p


class FollowBuffers(NamedTuple):
    """Scratch arrays of :func:`follow` (:func:`new_buffers`)."""

    r: np.ndarray
    p: np.ndarray
    jac: np.ndarray
    e: np.ndarray
    a: np.ndarray
    y: np.ndarray
    dq: np.ndarray
    prev: np.ndarray
    velocity: np.ndarray
    frozen: np.ndarray


@nb.njit(nogil=True, error_model="numpy", **_DISK)
def new_buffers(n):
    """:class:`FollowBuffers` for an arm of ``n`` joints."""
    return FollowBuffers(
        np.empty((3, 3)),
        np.empty(3),
        np.empty((6, n)),
        np.empty(6),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(n),
        np.empty(n),
        np.zeros(n),
        np.zeros(n, dtype=np.bool_),
    )


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK, **BORROW)
def _error(m, tp, tr, bufs, inv_len):
    """The weighted error into ``bufs.e``; returns ``(position error [m], angle [rad])``."""
    e, p = bufs.e, bufs.p
    for i in range(3):
        e[i] = (tp[i] - p[i]) * inv_len
    pos = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) / inv_len
    if m == 3:
        return pos, 0.0
    angle = log3_error(tr, bufs.r, e, 3)
    return pos, angle


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK, **BORROW)
def _min_norm_step(m, inv_len, bufs):
    """``dq = J_w^T (J_w J_w^T)^{-1} e`` over the joints not ``bufs.frozen``; the pivot ratio.

    A ratio of 0 means the Cholesky factorisation broke down (singular).
    """
    jac, a, y, dq, e, frozen = bufs.jac, bufs.a, bufs.y, bufs.dq, bufs.e, bufs.frozen
    n = jac.shape[1]
    for r in range(m):
        wr = inv_len if r < 3 else 1.0
        for c in range(r + 1):
            wc = inv_len if c < 3 else 1.0
            s = 0.0
            for i in range(n):
                if not frozen[i]:
                    s += jac[r, i] * jac[c, i]
            a[r, c] = s * wr * wc
    big = 0.0
    for r in range(m):
        big = max(big, a[r, r])
    if not big > 0.0:
        return 0.0
    least = np.inf
    for j in range(m):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        if not s > 0.0:
            return 0.0
        least = min(least, s)
        d = math.sqrt(s)
        a[j, j] = d
        for i in range(j + 1, m):
            t = a[i, j]
            for k in range(j):
                t -= a[i, k] * a[j, k]
            a[i, j] = t / d
    for i in range(m):  # L z = e
        t = e[i]
        for k in range(i):
            t -= a[i, k] * y[k]
        y[i] = t / a[i, i]
    for i in range(m - 1, -1, -1):  # L^T y = z
        t = y[i]
        for k in range(i + 1, m):
            t -= a[k, i] * y[k]
        y[i] = t / a[i, i]
    for i in range(n):
        s = 0.0
        if not frozen[i]:
            for r in range(m):
                s += jac[r, i] * y[r] * (inv_len if r < 3 else 1.0)
        dq[i] = s
    return least / big


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK, **BORROW)
def correct(q, f, m, tp, tr, chain, prm, bufs):
    """Newton corrections of ``q`` (in place) onto the waypoint ``(tp, tr)``.

    Returns ``COMPLETED`` (on the waypoint to the tolerances), ``SINGULAR``,
    ``STEP_BOUND`` (not converged after a step was cut to the bound: the
    waypoint is farther than the bound lets the joints move) or
    ``NOT_CONVERGED``. Joint ``f`` (``-1``: none) does not move. When the
    moving joints are redundant for the task (the arm without a lock, or a
    locked arm in the 3-D task) a joint at its limit that a step would push
    further is held there for that step (an active set) and each corrected
    configuration is clamped into the limits, as a controller does; a square
    system (a locked arm in 6-D) is not clamped: its one solution outside the
    limits is reported by :func:`settle`.
    """
    inv_len = prm[P_INV_LEN]
    bound = prm[P_STEP]
    ratio = 1.0
    capped = False
    n = q.shape[0]
    redundant = n - (1 if f >= 0 else 0) > m
    for _ in range(int(prm[P_MAX_NEWTON]) + 1):
        fk_jac(q, chain, bufs.r, bufs.p, bufs.jac)
        pos, angle = _error(m, tp, tr, bufs, inv_len)
        if pos <= prm[P_TOL_POS] and angle <= prm[P_TOL_ROT]:
            return COMPLETED
        for i in range(n):
            bufs.frozen[i] = i == f
        free = n - (1 if f >= 0 else 0)
        ratio = _min_norm_step(m, inv_len, bufs)
        while redundant and free > m and ratio >= prm[P_SING]:
            # a joint at a limit that the step pushes further stops moving
            pushed = -1
            for i in range(n):
                if bufs.frozen[i] or chain.wraps[i]:
                    continue
                low = q[i] <= chain.lower[i] and bufs.dq[i] < 0.0
                high = q[i] >= chain.upper[i] and bufs.dq[i] > 0.0
                if low or high:
                    pushed = i
                    break
            if pushed < 0:
                break
            bufs.frozen[pushed] = True
            free -= 1
            ratio = _min_norm_step(m, inv_len, bufs)
        if ratio < prm[P_SING]:
            return SINGULAR
        big = 0.0
        for i in range(n):
            big = max(big, abs(bufs.dq[i]))
        scale = 1.0
        if big > bound:
            scale = bound / big
            capped = True
        for i in range(n):
            q[i] += scale * bufs.dq[i]
        if redundant:  # keep within the limits (an active set: see above)
            lower, upper, wraps = chain.lower, chain.upper, chain.wraps
            for i in range(n):
                if not wraps[i]:
                    q[i] = min(max(q[i], lower[i]), upper[i])
    return STEP_BOUND if capped else NOT_CONVERGED


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK, **BORROW)
def settle(q, prev, chain, bound):
    """Wrap full-turn joints, check limits and the step from ``prev``; a status."""
    lower, upper, wraps = chain.lower, chain.upper, chain.wraps
    status = COMPLETED
    for i in range(q.shape[0]):
        if wraps[i]:
            if q[i] < lower[i] or q[i] >= lower[i] + TWO_PI:
                q[i] = lower[i] + (q[i] - lower[i]) % TWO_PI
            d = (q[i] - prev[i] + math.pi) % TWO_PI - math.pi
        else:
            if q[i] < lower[i] - 1e-12 or q[i] > upper[i] + 1e-12:
                return JOINT_LIMIT
            d = q[i] - prev[i]
        if abs(d) > bound:
            status = STEP_BOUND
    return status


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK, **BORROW)
def follow(q, f, k0, tps, trs, m, chain, prm, bufs, path):
    """Follow waypoints ``k0 + 1 ..`` from ``q`` at waypoint ``k0`` (``q`` updated in place).

    Args:
        q: Configuration at waypoint ``k0`` [rad]; on return, the last one reached.
        f: The locked joint, 0-based (``-1``: no joint locked).
        k0: The waypoint ``q`` is at.
        tps: ``(N + 1) x 3`` waypoint positions [m].
        trs: ``(N + 1) x 3 x 3`` waypoint rotations (ignored when ``m == 3``).
        m: Task rows: 6 (pose) or 3 (position).
        chain: The arm's :class:`~ftrobot.kinematics.chain.ChainArrays`.
        prm: :func:`params`.
        bufs: :func:`new_buffers`.
        path: ``(N + 1) x n``; row ``j`` is set to the configuration at each
            waypoint ``j`` reached (a ``0 x n`` array: not recorded).

    Returns:
        ``(status, stopped_at)``: ``COMPLETED`` and ``-1``, or the reason and
        the first waypoint not reached.
    """
    n = q.shape[0]
    record = path.shape[0] > 0
    if record:
        for i in range(n):
            path[k0, i] = q[i]
    v = bufs.velocity
    for i in range(n):
        v[i] = 0.0
    for j in range(k0 + 1, tps.shape[0]):
        for i in range(n):
            bufs.prev[i] = q[i]
            q[i] += v[i]  # secant predictor: the last step again
        status = correct(q, f, m, tps[j], trs[j], chain, prm, bufs)
        if status == COMPLETED:
            status = settle(q, bufs.prev, chain, prm[P_STEP])
        if status != COMPLETED:
            for i in range(n):
                q[i] = bufs.prev[i]
            return status, j
        for i in range(n):
            d = q[i] - bufs.prev[i]
            if chain.wraps[i]:
                d = (d + math.pi) % TWO_PI - math.pi
            v[i] = d
        if record:
            for i in range(n):
                path[j, i] = q[i]
    return COMPLETED, -1


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK)
def _survival_task(t, qs, wps, tps, trs, m, chain, prm, status, stopped):
    n = qs.shape[1]
    c = t // n
    f = t % n
    bufs = new_buffers(n)
    q = qs[c].copy()
    s, j = follow(q, f, wps[c], tps, trs, m, chain, prm, bufs, np.empty((0, n)))
    status[c, f] = s
    stopped[c, f] = j


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK)
def _survival_stride(first, stride, qs, wps, tps, trs, m, chain, prm, status, stopped):
    for t in range(first, qs.shape[0] * qs.shape[1], stride):
        _survival_task(t, qs, wps, tps, trs, m, chain, prm, status, stopped)


def survival(
    qs: np.ndarray,
    wps: np.ndarray,
    tps: np.ndarray,
    trs: np.ndarray,
    m: int,
    chain: Any,
    prm: np.ndarray,
    status: np.ndarray,
    stopped: np.ndarray,
) -> None:
    """For every row ``c`` of ``qs`` (at waypoint ``wps[c]``) and joint ``f``: lock and follow.

    ``status[c, f]`` and ``stopped[c, f]`` get :func:`follow`'s result with
    joint ``f`` locked at ``qs[c, f]``. The ``rows x n`` tasks run on numba's
    thread count (:func:`ftrobot.kinematics.threads.run_strided`).
    """
    args = (qs, wps, tps, trs, m, chain, prm, status, stopped)
    run_strided(_survival_stride, qs.shape[0] * qs.shape[1], *args)


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK)
def _project_task(t, qs, k, tps, trs, m, chain, prm, out, status):
    n = qs.shape[1]
    bufs = new_buffers(n)
    for i in range(n):
        out[t, i] = qs[t, i]
    s = correct(out[t], -1, m, tps[k], trs[k], chain, prm, bufs)
    if s == COMPLETED:
        s = settle(out[t], qs[t], chain, np.inf)
    status[t] = s


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK)
def _project_stride(first, stride, qs, k, tps, trs, m, chain, prm, out, status):
    for t in range(first, qs.shape[0], stride):
        _project_task(t, qs, k, tps, trs, m, chain, prm, out, status)


def project(
    qs: np.ndarray,
    k: int,
    tps: np.ndarray,
    trs: np.ndarray,
    m: int,
    chain: Any,
    prm: np.ndarray,
    out: np.ndarray,
    status: np.ndarray,
) -> None:
    """Newton-correct every row of ``qs`` onto waypoint ``k`` (no joint locked) into ``out``.

    The rows run on numba's thread count (:func:`ftrobot.kinematics.threads.run_strided`).
    """
    run_strided(_project_stride, qs.shape[0], qs, k, tps, trs, m, chain, prm, out, status)


@nb.njit(nogil=True, error_model="numpy", fastmath={"contract"}, **_DISK)
def project_serial(qs, k, tps, trs, m, chain, prm, out, status):
    """:func:`project` on one thread (a few rows: no thread start-up)."""
    for t in range(qs.shape[0]):
        _project_task(t, qs, k, tps, trs, m, chain, prm, out, status)


# Tie the on-disk caches to the kinematics kernels inlined here.
stamp_kernels(globals())
