"""The compiled per-sample kernel of the workspace volume estimate (Section III-D).

For each sample (a target position and orientation) it decides, with the
damped-least-squares IK of :func:`ftrobot.kinematics.ik_kernel.ik_solve`:

* whether the position is reachable (position IK from the design point,
  then from ``R`` random restarts),
* whether the pose is reachable (pose IK from the design point, then from
  the position-IK solution and ``R - 1`` random restarts),
* K (Eq. (3)) at the configuration that pose IK reached from the design
  point, at the first configuration any attempt reached, the least K along
  the design-point IK path, and whether that path crossed a K = 0 surface.

Before any pose IK, :func:`wrist_unreachable` checks two necessary conditions
of pose reachability (the wrist test); a sample that fails them is not
reachable in 6-D and no pose IK is run for it.

The design-point attempts use :attr:`Plan.design_ik`; the restarts use
:attr:`Plan.restart_ik` (by default longer steps and a quicker stagnation
test, see :data:`ftrobot.workspace.options.RESTART_IK`). The restarts decide
only V_r and V_6d, never which configuration the design-point IK reaches, so
V_FT (in its default reading) does not depend on them.

The kernel's inputs and outputs travel in named tuples: the samples
(:class:`Samples`), the distances that decide a sample without IK
(:class:`Cuts`), how the attempts run (:class:`Plan`) and the per-sample
outputs (:class:`SampleArrays`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from ftrobot.arm.ik import IKParams
from ftrobot.kinematics.chain import ChainArrays
from ftrobot.kinematics.dispatch import task_bounds, task_count
from ftrobot.kinematics.fk import fk_jac
from ftrobot.kinematics.ik_kernel import (
    CONVERGED,
    POSE,
    POSITION,
    TRACK_FROM_START,
    TRACK_OFF,
    IKBuffers,
    IKTarget,
    PathWatch,
    ik_solve,
    new_ik_buffers,
    project_limits,
)
from ftrobot.kinematics.k_kernel import (
    TaskRows,
    TrackBuffers,
    k_measure,
    new_track_buffers,
    track_start,
)
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels
from ftrobot.kinematics.threads import run_strided

#: Bit flags of :attr:`SampleArrays.flags`.
INSIDE = 1
POS_DESIGN = 2
POS_ANY = 4
POSE_DESIGN = 8
POSE_ANY = 16
WRIST_CUT = 32  # pose proven unreachable by the wrist test; no pose IK was run

#: What the kernel is asked about a sample (:attr:`Samples.asks`): its position, its pose.
ASK_POSITION = 1
ASK_POSE = 2
ASK_ALL = ASK_POSITION | ASK_POSE


class Samples(NamedTuple):
    """A block of workspace samples as the kernel takes it.

    Attributes:
        positions: ``k x 3`` target positions [m].
        rotations: ``k x 3 x 3`` target rotations.
        restarts: ``k x R x n`` random restart configurations [rad].
        asks: ``k`` bits of :data:`ASK_POSITION` and :data:`ASK_POSE`: a sample
            without :data:`ASK_POSITION` gets flags 0 and no IK; one without
            :data:`ASK_POSE` gets no pose IK (the post-failure workspaces ask the
            locked arm only what the unlocked arm reached).
    """

    positions: np.ndarray
    rotations: np.ndarray
    restarts: np.ndarray
    asks: np.ndarray


class Cuts(NamedTuple):
    """Distances from the base [m] beyond which a sample is decided without IK.

    Attributes:
        reach: Targets farther than this are outside R_max (flags 0).
        wrist_last: Reach of the last joint's origin (:func:`wrist_unreachable`; ``inf``: no test).
        wrist_second: Reach of the second-last joint's origin (``inf``: no second test).
    """

    reach: float
    wrist_last: float
    wrist_second: float


class Plan(NamedTuple):
    """How the kernel runs the IK attempts of every sample.

    Attributes:
        chain: The arm (:class:`~ftrobot.kinematics.chain.ChainArrays`).
        q_design: The design point [rad], the first start of every sample.
        design_ik: IK options of the design-point attempts.
        restart_ik: IK options of every other attempt.
        task: The rows of K (:class:`~ftrobot.kinematics.k_kernel.TaskRows`).
        track: Watch K along the design-point pose IK path (1) or not (0).
    """

    chain: ChainArrays
    q_design: np.ndarray
    design_ik: IKParams
    restart_ik: IKParams
    task: TaskRows
    track: int


class SampleArrays(NamedTuple):
    """The kernel's per-sample outputs, one entry per sample.

    :class:`ftrobot.workspace.results.SampleResults` holds the same arrays
    for the Python side and documents them.
    """

    flags: np.ndarray
    k_design: np.ndarray
    k_any: np.ndarray
    kmin_path: np.ndarray
    crossed: np.ndarray
    iterations: np.ndarray


class _Work(NamedTuple):
    """Scratch of one task: IK and K buffers, the current and the position-IK ``q``, the watches.

    ``watch_design`` watches the design-point pose IK (when the plan tracks the
    path), ``watch_off`` every other attempt.
    """

    ik: IKBuffers
    track: TrackBuffers
    q: np.ndarray
    q_pos: np.ndarray
    watch_off: PathWatch
    watch_design: PathWatch


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def wrist_unreachable(tp, tr, chain, cuts):
    """True when no configuration reaches the tip pose ``(tp, tr)``: the wrist test.

    The origin ``O_n`` of the last joint lies on that joint's axis, so it does
    not move with the last joint: a pose puts it at ``O_n = p - Q t_tip`` with
    ``Q = R rot_tip^T``. Beyond ``cuts.wrist_last`` (the reach of ``O_n``) the
    pose is unreachable. The origin of joint n - 1 then lies on a circle about
    the last axis ``Q k`` through ``O_n`` (the last joint's angle is free); if
    even its point nearest the base is beyond ``cuts.wrist_second`` (the reach
    of that origin), the pose is unreachable too. Both are necessary
    conditions, so a pose reachable by IK always passes
    (``tests/workspace/test_classify.py`` checks that the flags are the same
    with the test on and off).
    """
    rot, trans, axes = chain.rot, chain.trans, chain.axes
    n = axes.shape[0]
    rt, tt = rot[n], trans[n]
    k = axes[n - 1]
    # O_n = p - Q t_tip and the last axis a = Q k, with Q = R rot_tip^T (scalars:
    # this runs once per sample)
    o0, o1, o2 = tp[0], tp[1], tp[2]
    a0 = a1 = a2 = 0.0
    for j in range(3):
        q0j = tr[0, 0] * rt[j, 0] + tr[0, 1] * rt[j, 1] + tr[0, 2] * rt[j, 2]
        q1j = tr[1, 0] * rt[j, 0] + tr[1, 1] * rt[j, 1] + tr[1, 2] * rt[j, 2]
        q2j = tr[2, 0] * rt[j, 0] + tr[2, 1] * rt[j, 1] + tr[2, 2] * rt[j, 2]
        o0 -= q0j * tt[j]
        o1 -= q1j * tt[j]
        o2 -= q2j * tt[j]
        a0 += q0j * k[j]
        a1 += q1j * k[j]
        a2 += q2j * k[j]
    cut_last, cut_second = cuts.wrist_last, cuts.wrist_second
    if o0 * o0 + o1 * o1 + o2 * o2 > cut_last * cut_last:
        return True
    if not math.isfinite(cut_second) or n < 3:
        return False
    # joint n - 1's origin: O_n - Q Rot(k, -q_n) v, v = rot_n^T t_n (last joint placement)
    rp, tn = rot[n - 1], trans[n - 1]
    v0 = rp[0, 0] * tn[0] + rp[1, 0] * tn[1] + rp[2, 0] * tn[2]
    v1 = rp[0, 1] * tn[0] + rp[1, 1] * tn[1] + rp[2, 1] * tn[2]
    v2 = rp[0, 2] * tn[0] + rp[1, 2] * tn[1] + rp[2, 2] * tn[2]
    vk = v0 * k[0] + v1 * k[1] + v2 * k[2]
    rho2 = max(v0 * v0 + v1 * v1 + v2 * v2 - vk * vk, 0.0)
    # a circle of radius rho about the axis a through C = O_n - vk a
    cx, cy, cz = o0 - vk * a0, o1 - vk * a1, o2 - vk * a2
    c_sq = cx * cx + cy * cy + cz * cz
    ca = cx * a0 + cy * a1 + cz * a2
    d2_min = c_sq + rho2 - 2.0 * math.sqrt(rho2 * max(c_sq - ca * ca, 0.0))
    return d2_min > cut_second * cut_second


@nb.njit(inline="always", cache=True, nogil=True, error_model="numpy")
def _set_start(q, attempt, restarts, q_design, q_pos, mode):
    """Copy an attempt's start into ``q``: design point, position solution (pose), restarts."""
    if attempt == 0:
        start = q_design
    elif mode != POSE:
        start = restarts[attempt - 1]
    elif attempt == 1:
        start = q_pos
    else:
        start = restarts[attempt - 2]
    for k in range(q.shape[0]):
        q[k] = start[k]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _attempts(s, mode, samples, plan, work):
    """IK attempts of sample ``s`` in ``mode`` until one converges.

    The design-point attempt (the only one whose path is watched, for a pose)
    runs with :attr:`Plan.design_ik`, the others with :attr:`Plan.restart_ik`.
    Returns ``(attempt that converged or -1, IK steps of all attempts, least K
    along its path, crossed)``; the last two as in
    :class:`~ftrobot.kinematics.ik_kernel.IKOutcome`.
    """
    target = IKTarget(samples.positions[s], samples.rotations[s], mode)
    restarts = samples.restarts[s]
    steps = 0
    for attempt in range(restarts.shape[0] + 1):
        _set_start(work.q, attempt, restarts, plan.q_design, work.q_pos, mode)
        watch = work.watch_design if mode == POSE and attempt == 0 else work.watch_off
        params = plan.design_ik if attempt == 0 else plan.restart_ik
        res = ik_solve(work.q, target, plan.chain, params, work.ik, watch)
        steps += res.iterations
        if res.status == CONVERGED:
            return attempt, steps, res.kmin_path, res.crossed
    return -1, steps, np.nan, -1


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _classify(s, samples, cuts, plan, work, out):
    """Flags, K and IK steps of sample ``s`` into ``out`` (:class:`SampleArrays`)."""
    out.k_design[s] = np.nan
    out.k_any[s] = np.nan
    out.kmin_path[s] = np.nan
    out.crossed[s] = -1
    out.iterations[s] = 0
    tp = samples.positions[s]
    asks = samples.asks[s]
    if (
        not asks & ASK_POSITION
        or math.sqrt(tp[0] * tp[0] + tp[1] * tp[1] + tp[2] * tp[2]) > cuts.reach
    ):
        out.flags[s] = 0
        return
    flags = INSIDE
    # 3-D reachability: design point, then random restarts.
    attempt, iters, _kmin, _crossed = _attempts(s, POSITION, samples, plan, work)
    if attempt >= 0:
        flags |= POS_ANY | (POS_DESIGN if attempt == 0 else 0)
        for k in range(work.q.shape[0]):
            work.q_pos[k] = work.q[k]
        if not asks & ASK_POSE:
            pass
        elif wrist_unreachable(tp, samples.rotations[s], plan.chain, cuts):
            flags |= WRIST_CUT
        else:
            # 6-D reachability: design point (path watched), then the
            # position solution, then random restarts.
            attempt, steps, kmin, crossed = _attempts(s, POSE, samples, plan, work)
            iters += steps
            if attempt >= 0:
                kq, _w = k_measure(work.ik.jac, plan.task, work.track.k)
                flags |= POSE_ANY
                out.k_any[s] = kq
                if attempt == 0:
                    flags |= POSE_DESIGN
                    out.k_design[s] = kq
                    out.kmin_path[s] = kmin
                    out.crossed[s] = crossed
    out.flags[s] = flags
    out.iterations[s] = iters


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _volume_task(t, samples, cuts, plan, out):
    """Classify the samples of task ``t``, with one set of buffers."""
    lo, hi = task_bounds(t, samples.positions.shape[0])
    n = plan.chain.axes.shape[0]
    track = new_track_buffers(n)
    design_watch = TRACK_FROM_START if plan.track else TRACK_OFF
    work = _Work(
        new_ik_buffers(n),
        track,
        np.empty(n),
        np.empty(n),
        PathWatch(TRACK_OFF, plan.task, track),
        PathWatch(design_watch, plan.task, track),
    )
    if plan.track:
        work.q[:] = plan.q_design
        project_limits(work.q, plan.chain)
        fk_jac(work.q, plan.chain, work.ik.r, work.ik.p, work.ik.jac)
        track_start(work.ik.jac, plan.task, work.track)
    for s in range(lo, hi):
        _classify(s, samples, cuts, plan, work, out)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _volume_stride(first, stride, samples, cuts, plan, out):
    """Tasks ``first, first + stride, ...`` of :func:`volume_samples`."""
    for t in range(first, task_count(samples.positions.shape[0]), stride):
        _volume_task(t, samples, cuts, plan, out)


def volume_samples(samples: Samples, cuts: Cuts, plan: Plan, out: SampleArrays) -> None:
    """Classify every sample of ``samples`` (see the module docstring) into ``out``, on all cores.

    The tasks run on numba's thread count
    (:func:`ftrobot.kinematics.threads.run_strided`).

    Args:
        samples: A block of samples.
        cuts: The distances that decide a sample without IK [m].
        plan: How the IK attempts run.
        out: Per-sample outputs of the block's length, written.
    """
    tasks = task_count(samples.positions.shape[0])
    run_strided(_volume_stride, tasks, samples, cuts, plan, out)


# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
