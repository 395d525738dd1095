"""The compiled kernels over many rows at once, on all cores (numba threads).

Rows are split into tasks of :data:`TASK` consecutive rows
(:func:`task_count`); task ``t`` holds rows :func:`task_bounds` ``(t, count)``
and the threads share the tasks out. Each task runs in a plain compiled
function (``_*_task``) that allocates its own scratch: buffers are never
allocated directly in a ``prange`` body, where numba may hoist an allocation
out of the loop and share it between threads. Every row depends on its own
inputs only, so the results do not depend on the number of threads.

The values a ``prange`` loop uses may be arrays, scalars and flat named
tuples of them that are arguments of the parallel function: numba hands a
tuple to the loop body field by field, one level deep, so a tuple inside a
tuple does not cross (see :func:`ftrobot.workspace.classify.volume_samples`).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.kinematics.fk import fk_jac, fk_position
from ftrobot.kinematics.ik_kernel import (
    TRACK_OFF,
    IKTarget,
    PathWatch,
    ik_solve,
    new_ik_buffers,
)
from ftrobot.kinematics.ik_lanes import LANES, ik_lanes
from ftrobot.kinematics.k_kernel import TaskRows, k_measure, new_k_buffers, new_track_buffers
from ftrobot.kinematics.k_lanes import k_lanes, k_lanes_least, new_k_lane_buffers
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels
from ftrobot.kinematics.threads import run_strided

#: Rows per parallel task.
TASK = 64
#: Rows per parallel task of :func:`batch_ik_lanes` (its lanes refill from them; small
#: enough that a few hundred rows still make a task per thread).
LANE_TASK = 4 * LANES


class FKBatch(NamedTuple):
    """Outputs of :func:`batch_fk_jac`.

    Attributes:
        r: ``k x 3 x 3`` tip rotations.
        p: ``k x 3`` tip positions [m].
        jac: ``k x 6 x n`` Jacobians.
    """

    r: np.ndarray
    p: np.ndarray
    jac: np.ndarray


class KBatch(NamedTuple):
    """Outputs of :func:`batch_k`.

    Attributes:
        k: K of each Jacobian.
        worst: The worst joint (0-based) of each.
        sig: ``k x n``, ``^f sigma_m`` per failed joint ``f`` (not written by
            ``batch_k(..., sigmas=False)`` for the pose task).
    """

    k: np.ndarray
    worst: np.ndarray
    sig: np.ndarray


class IKBatch(NamedTuple):
    """Outputs of :func:`batch_ik`, one row per target.

    Attributes:
        q: ``k x n`` final configurations [rad].
        status: Statuses (:data:`ftrobot.kinematics.ik_kernel.CONVERGED`, ...).
        iterations: Steps taken.
        position_error: Final position errors [m].
        orientation_error: Final orientation errors [rad].
    """

    q: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def task_count(count):
    """Number of tasks covering ``count`` rows."""
    return (count + TASK - 1) // TASK


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def task_bounds(t, count):
    """Rows ``[lo, hi)`` of task ``t`` out of ``count`` rows."""
    return t * TASK, min(count, (t + 1) * TASK)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _fk_jac_task(t, qs, chain, out):
    lo, hi = task_bounds(t, qs.shape[0])
    for s in range(lo, hi):
        fk_jac(qs[s], chain, out.r[s], out.p[s], out.jac[s])


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def batch_fk_jac(qs, chain, out):
    """Tip pose and Jacobian (:func:`~ftrobot.kinematics.fk.fk_jac`) of every row of ``qs``.

    The results go into ``out``, an :class:`FKBatch`.
    """
    for t in nb.prange(task_count(qs.shape[0])):
        _fk_jac_task(t, qs, chain, out)


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _fk_position_task(t, qs, chain, out_p):
    lo, hi = task_bounds(t, qs.shape[0])
    for s in range(lo, hi):
        fk_position(qs[s], chain, out_p[s])


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def batch_fk_position(qs, chain, out_p):
    """Tip positions ``k x 3`` [m] of every row of ``qs``."""
    for t in nb.prange(task_count(qs.shape[0])):
        _fk_position_task(t, qs, chain, out_p)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _k_stride(first, stride, jacs, task, out, sigmas):
    """Tasks ``first, first + stride, ...`` of :func:`batch_k` (:data:`TASK` rows each)."""
    n = jacs.shape[2]
    lb = new_k_lane_buffers(n)  # one set of buffers for all of this thread's tasks
    kb = new_k_buffers(n)
    for t in range(first, task_count(jacs.shape[0]), stride):
        lo, hi = task_bounds(t, jacs.shape[0])
        if n > task.m and task.m == 6 and not sigmas:  # K alone: the same bits, faster
            k_lanes_least(jacs, lo, hi, task.first, lb, out.k, out.worst, 1.0)
            continue
        if n > task.m:  # on lanes of SIMD: k_measure's bits (ftrobot.kinematics.k_lanes)
            k_lanes(jacs, lo, hi, task.first, task.m, lb, out.k, out.worst, out.sig)
            continue
        for s in range(lo, hi):
            out.k[s], out.worst[s] = k_measure(jacs[s], task, kb)
            out.sig[s, :] = kb.sig


def batch_k(jacs, task, out, sigmas=True):
    """K of Eq. (3) of every ``k x 6 x n`` Jacobian for the ``task`` rows, into a :class:`KBatch`.

    ``task`` is a :class:`~ftrobot.kinematics.k_kernel.TaskRows`. Tasks of
    :data:`TASK` rows run on numba's thread count
    (:func:`~ftrobot.kinematics.threads.run_strided`), each on
    :func:`~ftrobot.kinematics.k_lanes.k_lanes` (``k_measure``'s bits, faster),
    or on ``k_measure`` when ``n <= m``. With ``sigmas=False`` the pose task's
    K and worst joint are computed alone, by
    :func:`~ftrobot.kinematics.k_lanes.k_lanes_least` (the same bits, faster:
    it iterates only the joints that can be the worst), and ``out.sig`` is
    not written. Not a ``prange``: the lanes' kernel, linked into a parallel loop
    and its task function, is optimized again in each (52 s of compile against
    33 s from one stride function).
    """
    run_strided(_k_stride, task_count(jacs.shape[0]), jacs, task, out, sigmas)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _ik_task(t, starts, targets, chain, params, out):
    lo, hi = task_bounds(t, starts.shape[0])
    n = chain.axes.shape[0]
    buffers = new_ik_buffers(n)
    watch = PathWatch(TRACK_OFF, TaskRows(0, 6), new_track_buffers(n))
    for s in range(lo, hi):
        q = out.q[s]
        for k in range(n):
            q[k] = starts[s, k]
        res = ik_solve(
            q, IKTarget(targets.p[s], targets.r[s], targets.mode), chain, params, buffers, watch
        )
        out.status[s] = res.status
        out.iterations[s] = res.iterations
        out.position_error[s] = res.position_error
        out.orientation_error[s] = res.orientation_error


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def batch_ik(starts, targets, chain, params, out):
    """IK of every target, row ``s`` from ``starts[s]`` [rad], into an :class:`IKBatch`.

    ``targets`` is an :class:`~ftrobot.kinematics.ik_kernel.IKTarget` of
    ``k x 3`` positions and ``k x 3 x 3`` rotations, ``params`` an
    :class:`ftrobot.arm.ik.IKParams`.
    """
    for t in nb.prange(task_count(starts.shape[0])):
        _ik_task(t, starts, targets, chain, params, out)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _ik_lanes_stride(first, stride, starts, targets, chain, params, out):
    """Tasks ``first, first + stride, ...`` of :func:`batch_ik_lanes` (:data:`LANE_TASK` rows)."""
    count = starts.shape[0]
    for t in range(first, (count + LANE_TASK - 1) // LANE_TASK, stride):
        lo, hi = t * LANE_TASK, min(count, (t + 1) * LANE_TASK)
        ik_lanes(lo, hi, starts, targets, chain, params, out)


def batch_ik_lanes(starts, targets, chain, params, out):
    """:func:`batch_ik` on lanes of SIMD (:func:`~ftrobot.kinematics.ik_lanes.ik_lanes`).

    Tasks of :data:`LANE_TASK` rows on numba's thread count
    (:func:`~ftrobot.kinematics.threads.run_strided`, not a ``prange``: a
    cheaper compile); each row's solve depends on its own inputs only, so the
    results do not depend on the tasks or the threads.
    """
    tasks = (starts.shape[0] + LANE_TASK - 1) // LANE_TASK
    run_strided(_ik_lanes_stride, tasks, starts, targets, chain, params, out)


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
