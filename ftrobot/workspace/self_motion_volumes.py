"""Global self-motion measures: V_FT_best and V_FT_loop (self-motion issue, part 4).

The paper's V_FT (Eq. (13)) counts K at the one configuration its IK lands
on. A 7-joint arm at a 6-D pose can move along its self-motion loop without
moving the tool, and K changes along it. For every sample the classification
(:mod:`ftrobot.workspace.classify`) reached in 6-D, this stage traces the loop
through each distinct solution the IK attempts found
(:func:`ftrobot.kinematics.trace_kernel.trace_loop`) and counts

* ``V_FT_best(K>t)``: some configuration on a traced loop has K > t (what a
  K-maximising redundancy resolution can have);
* ``V_FT_loop(K>t)``: every configuration on the loop of the design-point
  solution has K > t (fault tolerant whatever the controller does). A trace
  that did not close or end at joint limits at both ends (a singular point, a
  budget run out) does not count: the loop is not known whole, and at a
  singular point K = 0.

Per sample, ``V_FT_loop <= V_FT <= V_FT_best`` for the same threshold: the
loop passes through the configuration whose K V_FT counts. The largest and
least K of a loop are the tracer's refined extremes, not only the recorded
points' (peak refinement, :mod:`ftrobot.kinematics.trace_kernel`): K's peaks
are kinks between the points, and in both of the tracer's modes a peak above
a threshold between two points below it is counted.

Which configurations are traced: the compiled stage reruns, for each sample
flagged ``POSE_ANY``, the classification's own attempts (position IK, then
pose IK from the design point, the position solution and the restarts, with
the same options and the same random restarts). Up to the first that
converges it repeats the classification exactly, and checks that the attempt
that converged is the design point exactly when the sample is flagged
``POSE_DESIGN`` and that the IK steps equal the stored ones
(:class:`~ftrobot.exceptions.FtrobotError` otherwise): the first traced
configuration is the one whose K the volumes counted, bit for bit. With
``all_solutions`` (the default) it then runs the remaining pose attempts too
and traces the loop through each converged solution that does not lie on a
loop already traced at that pose (:func:`on_loop`), so that ``V_FT_best``
counts a pose if any of its traced loops has K > t. ``V_FT_loop`` stays the
loop of the design-point solution.

Each traced loop also leaves, per joint, the interval of values the joint
takes on it (:attr:`LoopArrays.lo`, :attr:`LoopArrays.hi`, :func:`joint_intervals`):
with joint ``f`` locked at ``theta`` the arm still reaches the pose when
``theta`` lies in one of them (:mod:`ftrobot.failure.loops`).

When a solution "lies on" a traced loop: its distance to some recorded point
of that loop, with full-turn joints compared modulo 2 pi, is at most the
tracer's largest step ``h`` (``TraceOptions.step``). Consecutive recorded
points are at most ``3 h / 2`` apart along the loop (a corrected point lies
within ``h / 2`` of its predictor, whose step is at most ``h``; the arc is
longer than the chord by at most 2% for a tangent turn up to 1 rad), so
every point of a traced stretch is within ``0.77 h`` of a recorded point, and
a converged solution on it (on the pose to the IK tolerance) passes the test.
A false "on the loop" (another loop passing within ``h``) only leaves a loop
untraced, which can remove a pose from ``V_FT_best``, never add one; a false
"off the loop" (a solution on the untraced part of a loop that stopped at a
budget) traces part of the same loop again, which adds a configuration of
that pose's own self-motion, so ``V_FT_best`` stays what a controller can
reach, and only the loop count grows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from ftrobot.exceptions import FtrobotError, InvalidOptionError
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.dispatch import task_bounds, task_count
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.kinematics.ik_kernel import (
    CONVERGED,
    POSE,
    POSITION,
    TRACK_OFF,
    IKTarget,
    PathWatch,
    ik_solve,
    new_ik_buffers,
)
from ftrobot.kinematics.k_kernel import new_track_buffers
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels
from ftrobot.kinematics.self_motion import TraceOptions
from ftrobot.kinematics.threads import run_strided
from ftrobot.workspace.classify import (
    ASK_ALL,
    POSE_ANY,
    POSE_DESIGN,
    Plan,
    Samples,
    _attempts,
    _set_start,
    _Work,
)
from ftrobot.workspace.convergence import ConvergencePoint, points_at, sample_counts
from ftrobot.workspace.estimate import Thresholds, VolumeEstimate
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.sampling import workspace_samples

#: :attr:`LoopArrays.check` of a sample whose rerun matched the classification.
CHECK_OK = 0
#: The rerun's converged attempt or its IK steps differ from the classification's.
CHECK_MISMATCH = 1


class LoopArrays(NamedTuple):
    """The compiled stage's per-sample outputs (NaN / -1 where not traced).

    The loop fields describe the loop through the first converged solution
    (the design-point one when the sample is flagged ``POSE_DESIGN``, else the
    first restart's: the configuration whose K the classification counted).

    Attributes:
        stop: Stop code of that trace (:data:`~ftrobot.kinematics.trace_kernel.STOP_REASONS`).
        design: 1 if the first solution is the design-point one, 0 if a restart's.
        k_start: K (Eq. (3)) at the first solution.
        k_max: Largest K on its loop (refined between the recorded points).
        k_min: Least K on its loop (0 once a post-failure determinant changed
            sign; else refined between the recorded points).
        length: Arc length of its loop [rad].
        size: Size of its loop ``sum(joint ranges) / (n 2 pi)``.
        steps: Accepted tracer steps over every loop traced at the pose.
        check: :data:`CHECK_OK` or :data:`CHECK_MISMATCH`.
        k_best: Largest K over every loop traced at the pose.
        loops: Loops traced at the pose (distinct solutions' loops).
        solutions: Converged pose-IK attempts (0 where not traced).
        lo: ``samples x (restarts + 1) x n``: per traced loop (in the order
            traced, :attr:`loops` of them), the least value of each joint on
            it [rad] (:func:`joint_intervals`; NaN for loops not traced).
        hi: The same shape: the largest value of each joint on it [rad].
        loop_stop: ``samples x (restarts + 1)``: each traced loop's stop code
            (``NOT_TRACED`` beyond :attr:`loops`).
    """

    stop: np.ndarray
    design: np.ndarray
    k_start: np.ndarray
    k_max: np.ndarray
    k_min: np.ndarray
    length: np.ndarray
    size: np.ndarray
    steps: np.ndarray
    check: np.ndarray
    k_best: np.ndarray
    loops: np.ndarray
    solutions: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    loop_stop: np.ndarray


def empty_loop_arrays(count: int, loops: int = 1, n: int = 7) -> LoopArrays:
    """Outputs for ``count`` samples, all "not traced" (room for ``loops`` loops of n joints)."""
    return LoopArrays(
        np.full(count, tk.NOT_TRACED, np.int64),
        np.full(count, -1, np.int64),
        np.full(count, np.nan),
        np.full(count, np.nan),
        np.full(count, np.nan),
        np.full(count, np.nan),
        np.full(count, np.nan),
        np.zeros(count, np.int64),
        np.zeros(count, np.int64),
        np.full(count, np.nan),
        np.zeros(count, np.int64),
        np.zeros(count, np.int64),
        np.full((count, loops, n), np.nan),
        np.full((count, loops, n), np.nan),
        np.full((count, loops), tk.NOT_TRACED, np.int64),
    )


def loop_arrays_from(
    arrays: Mapping[str, np.ndarray], count: int, loops: int, n: int
) -> LoopArrays:
    """:class:`LoopArrays` from saved arrays (``LoopArrays._asdict()``), each one checked.

    Every field must be there with the kind of number and the shape of
    :func:`empty_loop_arrays` (``count`` samples, room for ``loops`` loops of
    ``n`` joints), stop codes in :data:`~ftrobot.kinematics.trace_kernel.STOP_REASONS`
    or ``NOT_TRACED``, checks :data:`CHECK_OK` or :data:`CHECK_MISMATCH` and
    K values NaN or in ``0..MAX_K_THRESHOLD``.

    Raises:
        ValueError: Saying which array is wrong.
    """
    from ftrobot.validate import MAX_K_THRESHOLD

    out = []
    for name, like in zip(LoopArrays._fields, empty_loop_arrays(count, loops, n), strict=True):
        if name not in arrays:
            raise ValueError(f"no array {name}")
        a = np.asarray(arrays[name])
        if a.shape != like.shape or a.dtype.kind != like.dtype.kind:
            raise ValueError(
                f"{name} is a {a.dtype} array of shape {a.shape}, not {like.dtype} {like.shape}"
            )
        out.append(a.astype(like.dtype, copy=False))
    got = LoopArrays(*out)
    for name in ("stop", "loop_stop"):
        codes = getattr(got, name)
        if np.any((codes < tk.NOT_TRACED) | (codes >= len(tk.STOP_REASONS))):
            last = len(tk.STOP_REASONS) - 1
            raise ValueError(f"{name} holds codes outside {tk.NOT_TRACED}..{last}")
    if np.any((got.check != CHECK_OK) & (got.check != CHECK_MISMATCH)):
        raise ValueError("check holds values other than 0 and 1")
    for name in ("k_start", "k_max", "k_min", "k_best"):
        k = getattr(got, name)
        known = k[~np.isnan(k)]
        if np.any(~np.isfinite(known) | (known < 0) | (known > MAX_K_THRESHOLD)):
            raise ValueError(f"{name} values outside 0..{MAX_K_THRESHOLD:g}")
    return got


class _Found(NamedTuple):
    """A task's buffers for the solutions of one pose: ``q`` (one row per attempt), loop index."""

    q: np.ndarray
    loop: np.ndarray


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def on_loop(q, pts, count, bound, wraps):
    """True when ``q`` is within ``bound`` [rad] of one of the first ``count`` points of ``pts``.

    Full-turn joints (``wraps``) are compared modulo 2 pi. The module
    docstring says why ``bound`` = the tracer's largest step decides "lies on
    the traced loop".
    """
    two_pi = 2.0 * math.pi
    b2 = bound * bound
    n = q.shape[0]
    for r in range(count):
        d2 = 0.0
        for i in range(n):
            d = q[i] - pts.q[r, i]
            if wraps[i]:
                d -= two_pi * math.floor(d / two_pi + 0.5)
            d2 += d * d
            if d2 > b2:
                break
        if d2 <= b2:
            return True
    return False


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def joint_intervals(tb, chain, lo, hi):
    """Each joint's interval of values on the loop just traced into ``lo``, ``hi`` [rad].

    From the tracer's ``tb.lo``, ``tb.hi`` (unwrapped, widened by the cubic
    Hermite extremes between steps) and ``tb.limit``: a full-turn joint whose
    range is a full turn (``tb.ranges`` = 2 pi) gets ``[-inf, inf]``, the whole
    circle; any other full-turn joint keeps its unwrapped interval (compare
    modulo 2 pi); a limited joint's interval is clipped to its limits and its
    end moved to the limit a ``JOINT_LIMIT`` stop reached.
    """
    two_pi = 2.0 * math.pi
    for f in range(lo.shape[0]):
        if chain.wraps[f]:
            if tb.ranges[f] >= two_pi:
                lo[f] = -np.inf
                hi[f] = np.inf
            else:
                lo[f] = tb.lo[f]
                hi[f] = tb.hi[f]
            continue
        lo[f] = max(tb.lo[f], chain.lower[f])
        hi[f] = min(tb.hi[f], chain.upper[f])
        if tb.limit[f] & tk.AT_LOWER:
            lo[f] = chain.lower[f]
        if tb.limit[f] & tk.AT_UPPER:
            hi[f] = chain.upper[f]


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _more_solutions(s, first, samples, plan, work, found):
    """Run the pose attempts after ``first`` and store each converged ``q`` in ``found``.

    The same starts and options as :func:`ftrobot.workspace.classify._attempts`
    (restart options, the position solution then the restarts). Row 0 of
    ``found.q`` already holds the first solution. Returns the solution count.
    """
    target = IKTarget(samples.positions[s], samples.rotations[s], POSE)
    restarts = samples.restarts[s]
    count = 1
    for attempt in range(first + 1, restarts.shape[0] + 1):
        _set_start(work.q, attempt, restarts, plan.q_design, work.q_pos, POSE)
        res = ik_solve(work.q, target, plan.chain, plan.restart_ik, work.ik, work.watch_off)
        if res.status == CONVERGED:
            for i in range(work.q.shape[0]):
                found.q[count, i] = work.q[i]
            count += 1
    return count


@nb.njit(cache=True, nogil=True, error_model="numpy", **BORROW)
def _loop_sample(s, samples, plan, flags, iterations, params, every, work, found, tr, out):
    """Rerun sample ``s``'s attempts, trace the loops through its distinct solutions, into ``out``.

    ``every``: also run the attempts after the first converged one
    (``all_solutions``); ``tr`` holds the tracer's buffers, points and summary.
    ``params`` is the task's own copy: in the tracer's threshold mode each
    loop gets ``P_WATCH_MIN`` (the first solution's loop when it is the
    design-point one, the only loop ``V_FT_loop`` reads) and ``P_K_KNOWN``
    (the largest K of the pose's earlier loops) written into it.
    """
    f = flags[s]
    if not f & POSE_ANY:
        return
    attempt, iters, _k, _c = _attempts(s, POSITION, samples, plan, work)
    for i in range(work.q.shape[0]):
        work.q_pos[i] = work.q[i]
    pose_attempt, steps, _k, _c = _attempts(s, POSE, samples, plan, work)
    iters += steps
    design = (f & POSE_DESIGN) != 0
    if attempt < 0 or pose_attempt < 0 or (pose_attempt == 0) != design or iters != iterations[s]:
        out.check[s] = CHECK_MISMATCH
        return
    n = work.q.shape[0]
    for i in range(n):
        found.q[0, i] = work.q[i]
    count = _more_solutions(s, pose_attempt, samples, plan, work, found) if every else 1
    tb, kb, pts, summary = tr
    wraps = plan.chain.wraps
    bound = params[tk.P_STEP]
    for j in range(count):
        found.loop[j] = -1
    loops = 0
    total_steps = 0
    k_best = -np.inf
    for j in range(count):
        if found.loop[j] >= 0:
            continue
        if params[tk.P_K_COUNT] > 0:  # threshold mode: what this loop must follow
            params[tk.P_WATCH_MIN] = 1.0 if j == 0 and design else 0.0
            params[tk.P_K_KNOWN] = k_best
        points = tk.trace_loop(found.q[j], plan.chain, params, tb, kb, pts, summary)
        found.loop[j] = loops
        joint_intervals(tb, plan.chain, out.lo[s, loops], out.hi[s, loops])
        out.loop_stop[s, loops] = int(summary[tk.S_STOP])
        total_steps += int(summary[tk.S_STEPS])
        k_best = max(k_best, summary[tk.S_K_MAX])
        if j == 0:
            out.stop[s] = int(summary[tk.S_STOP])
            out.design[s] = 1 if design else 0
            out.k_start[s] = summary[tk.S_K_START]
            out.k_max[s] = summary[tk.S_K_MAX]
            out.k_min[s] = summary[tk.S_K_MIN]
            out.length[s] = summary[tk.S_LENGTH]
            out.size[s] = summary[tk.S_SIZE]
        recorded = min(points, pts.q.shape[0])
        for other in range(j + 1, count):
            if found.loop[other] < 0 and on_loop(found.q[other], pts, recorded, bound, wraps):
                found.loop[other] = loops
        loops += 1
    out.steps[s] = total_steps
    out.k_best[s] = k_best
    out.loops[s] = loops
    out.solutions[s] = count


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _loop_task(t, samples, plan, flags, iterations, params, every, out):
    """The samples of task ``t``, with one set of buffers (nothing allocated per sample)."""
    lo, hi = task_bounds(t, flags.shape[0])
    n = plan.chain.axes.shape[0]
    track = new_track_buffers(n)
    off = PathWatch(TRACK_OFF, plan.task, track)
    work = _Work(new_ik_buffers(n), track, np.empty(n), np.empty(n), off, off)
    attempts = samples.restarts.shape[1] + 1
    found = _Found(np.empty((attempts, n)), np.empty(attempts, np.int64))
    # the points of one loop, recorded for on_loop when other solutions may follow
    capacity = int(params[tk.P_MAX_STEPS]) + 1 if every and attempts > 1 else 0
    pts = tk.TracePoints(
        np.empty((capacity, n)),
        np.empty(capacity),
        np.empty(capacity),
        np.empty(capacity, np.int64),
        np.empty((capacity, n), np.int64),
    )
    tr = (tk.new_trace_buffers(n), new_track_buffers(n), pts, np.empty(tk.SUMMARY_SIZE))
    own = params.copy()  # per task: the threshold mode writes per-loop entries
    for s in range(lo, hi):
        _loop_sample(s, samples, plan, flags, iterations, own, every, work, found, tr, out)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _loop_stride(first, stride, samples, plan, flags, iterations, params, every, out):
    """Tasks ``first, first + stride, ...`` of :func:`loop_samples`."""
    for t in range(first, task_count(flags.shape[0]), stride):
        _loop_task(t, samples, plan, flags, iterations, params, every, out)


def loop_samples(
    samples: Any,
    chain: Any,
    q_design: np.ndarray,
    design_ik: Any,
    restart_ik: Any,
    task: Any,
    flags: np.ndarray,
    iterations: np.ndarray,
    params: np.ndarray,
    every: bool,
    out: Any,
) -> None:
    """Trace the loops of every 6-D-reached sample of a block (module docstring), on all cores.

    The tasks run on numba's thread count
    (:func:`ftrobot.kinematics.threads.run_strided`).

    Args:
        samples (Samples): The block's samples, as the classification drew them.
        chain (ChainArrays): The arm.
        q_design (np.ndarray): The design point [rad].
        design_ik (IKParams): IK options of the design-point attempts.
        restart_ik (IKParams): IK options of the other attempts.
        task (TaskRows): The rows of K (the 6-D task).
        flags (np.ndarray): The classification's flags of the block.
        iterations (np.ndarray): The classification's IK steps of the block.
        params (np.ndarray): Tracer parameters (:meth:`TraceOptions.params`).
        every (bool): Also trace the loops of the solutions after the first.
        out (LoopArrays): Outputs of the block's length, written.
    """
    plan = Plan(chain, q_design, design_ik, restart_ik, task, 0)
    args = (samples, plan, flags, iterations, params, every, out)
    run_strided(_loop_stride, task_count(flags.shape[0]), *args)


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _solutions_of(s, samples, plan, found):
    """The converged pose-IK solutions of sample ``s`` into ``found.q``; returns their count."""
    n = plan.chain.axes.shape[0]
    track = new_track_buffers(n)
    off = PathWatch(TRACK_OFF, plan.task, track)
    work = _Work(new_ik_buffers(n), track, np.empty(n), np.empty(n), off, off)
    attempt, _i, _k, _c = _attempts(s, POSITION, samples, plan, work)
    if attempt < 0:
        return 0
    for i in range(n):
        work.q_pos[i] = work.q[i]
    first, _i, _k, _c = _attempts(s, POSE, samples, plan, work)
    if first < 0:
        return 0
    for i in range(n):
        found.q[0, i] = work.q[i]
    return _more_solutions(s, first, samples, plan, work, found)


#: Tracer options of the volume stage: the tracer's defaults, without recorded points.
VOLUME_TRACE = TraceOptions()


def trace_sample_loops(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    results: SampleResults,
    trace: TraceOptions = VOLUME_TRACE,
    *,
    all_solutions: bool = True,
    k_bands: Sequence[float] | None = None,
    head: LoopArrays | None = None,
) -> LoopArrays:
    """Trace the loops of the 6-D-reached samples of a volume run chunk by chunk.

    Args:
        engine: The batched engine the run used.
        r_max: Maximum reach of the run [m].
        options: The run's options (``task`` must be ``"pose"``).
        results: The run's per-sample results.
        trace: Tracer options.
        all_solutions: Also run the pose attempts after the first converged
            one and trace the loop of each solution not on a traced loop
            (module docstring); False: only the first solution's loop.
        k_bands: ``None``: K at every accepted point, so ``k_max``,
            ``k_min`` and ``k_best`` are the loops' extremes. Thresholds
            (absolute, > 0 or = 0): the tracer's threshold mode
            (:mod:`ftrobot.kinematics.trace_kernel`), about twice as fast:
            ``k_best`` and ``k_min`` (of design-point loops; NaN for the
            others) are K at a point of the loop in the same band between
            consecutive thresholds as the extreme, enough for
            :func:`loop_masks` at those thresholds; ``k_max`` likewise
            (of the loop, or of the pose once an earlier loop reached the top band).
        head: The loops of the run's first ``len(head.stop)`` samples, as a run
            with the same arm, seed, options, ``trace``, ``all_solutions`` and
            ``k_bands`` at fewer samples traced them (the samples of a run are
            the first of any longer run's, and a sample's loops depend on
            nothing else): they are taken as they are and only the later
            samples traced, for the same arrays as tracing all. A head that
            does not fit this run (:func:`head_fits`) is not used.

    Raises:
        InvalidOptionError: The task is not the 6-D one or the arm has not 7 joints.
        FtrobotError: A rerun IK did not repeat the classification's.
    """
    if options.task != "pose" or engine.n != 7:
        raise InvalidOptionError(
            "self-motion measures need the 6-D task (--task pose) and an arm with 7 joints "
            f"(one degree of redundancy); got task {options.task!r} and {engine.n} joints"
        )
    c = engine.chain
    radius = options.radius_factor * r_max
    design_ik = engine.options.params(engine.length_scale)
    restart_ik = options.restart_ik.params(engine.length_scale)
    q_design = np.asarray(engine.arm.design_q, float)
    params = trace.params(engine.length_scale)
    if k_bands is not None:
        bands = np.unique(np.asarray(k_bands, dtype=float))
        if bands.size == 0 or not np.all(bands >= 0.0):
            raise InvalidOptionError(f"k_bands must be K thresholds >= 0, got {list(k_bands)}")
        params = np.concatenate([params, bands])
        params[tk.P_K_COUNT] = bands.size
    out = empty_loop_arrays(len(results), options.restarts + 1, engine.n)
    first = 0
    if head is not None and head_fits(head, results, options.restarts + 1, engine.n):
        first = len(head.stop)
        for whole, piece in zip(out, head, strict=True):
            whole[:first] = piece
    for start in range(first, len(results), options.chunk):
        stop = min(start + options.chunk, len(results))
        block = workspace_samples(
            options.seed, start, stop, radius, c.lower, c.upper, options.restarts
        )
        asks = np.full(stop - start, ASK_ALL, np.int8)
        samples = Samples(block.positions, block.rotations, block.restarts, asks)
        part = empty_loop_arrays(stop - start, options.restarts + 1, engine.n)
        loop_samples(
            samples,
            c.arrays,
            q_design,
            design_ik,
            restart_ik,
            task_rows_of("pose"),
            np.ascontiguousarray(results.flags[start:stop]),
            np.ascontiguousarray(results.iterations[start:stop]),
            params,
            all_solutions,
            part,
        )
        for whole, piece in zip(out, part, strict=True):
            whole[start:stop] = piece
    bad = np.flatnonzero(out.check != CHECK_OK)
    traced = out.stop != tk.NOT_TRACED
    if bad.size or not np.array_equal(out.k_start[traced], results.k_any[traced]):
        raise FtrobotError(
            f"the self-motion stage's rerun IK differs from the classification's at "
            f"{bad.size or int(np.sum(out.k_start[traced] != results.k_any[traced]))} samples; "
            "the options or the robot changed between the two runs"
        )
    return out


def head_fits(head: LoopArrays, results: SampleResults, loops: int, n: int) -> bool:
    """Whether ``head`` can stand for the loops of the first samples of a run with ``results``.

    The arrays pass :func:`loop_arrays_from` for ``len(head.stop) <=
    len(results)`` samples (room for ``loops`` loops of ``n`` joints);
    exactly the samples the run reached in 6-D are traced, each with a
    passed check, the design flag of its classification and K at
    its first solution equal to the classification's ``k_any``. A head of
    another arm, seed or options fails the last test at its first traced
    sample (K to the last bit).
    """
    count = len(head.stop)
    if count > len(results):
        return False
    try:
        loop_arrays_from(head._asdict(), count, loops, n)
    except ValueError:
        return False
    traced = head.stop != tk.NOT_TRACED
    flags = results.flags[:count]
    design = ((flags & POSE_DESIGN) != 0).astype(np.int64)
    return bool(
        np.array_equal(traced, (flags & POSE_ANY) != 0)
        and np.all(head.check[traced] == CHECK_OK)
        and np.array_equal(head.design[traced], design[traced])
        and np.array_equal(head.k_start[traced], results.k_any[:count][traced])
    )


def pose_solutions(
    engine: BatchEngine, r_max: float, options: VolumeOptions, sample: int
) -> np.ndarray:
    """The converged pose-IK solutions of one sample of a run, in attempt order [rad].

    The configurations whose loops the stage considers (``count x n``; empty
    when the pose was not reached): the first is the one the classification
    counted, then each later attempt that converged.
    """
    c = engine.chain
    block = workspace_samples(
        options.seed,
        sample,
        sample + 1,
        options.radius_factor * r_max,
        c.lower,
        c.upper,
        options.restarts,
    )
    samples = Samples(
        block.positions, block.rotations, block.restarts, np.full(1, ASK_ALL, np.int8)
    )
    plan = Plan(
        c.arrays,
        np.asarray(engine.arm.design_q, float),
        engine.options.params(engine.length_scale),
        options.restart_ik.params(engine.length_scale),
        task_rows_of("pose"),
        0,
    )
    found = _Found(
        np.empty((options.restarts + 1, engine.n)), np.empty(options.restarts + 1, np.int64)
    )
    count = _solutions_of(0, samples, plan, found)
    return found.q[:count].copy()


#: Quantiles reported of the largest K per pose and of the loop size.
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


@dataclass(frozen=True)
class SelfMotionVolumes:
    """The self-motion measures of a run (:func:`self_motion_volumes`).

    Attributes:
        loops: Per-sample outputs of the compiled stage.
        measures: ``V_FT_best(...)`` and ``V_FT_loop(...)`` per threshold.
        seconds: Wall time of the stage [s].
        exact_k: K was computed at every point of every loop, so the K
            fields of :attr:`loops` are the loops' extremes; False: the
            tracer's threshold mode (``k_bands`` of :func:`trace_sample_loops`),
            whose K fields only fall in the right band, so :meth:`distribution`
            leaves out their quantiles.
    """

    loops: LoopArrays
    measures: dict[str, VolumeEstimate]
    seconds: float
    exact_k: bool = True

    def stop_counts(self) -> dict[str, int]:
        """Traced loops per stop reason."""
        stops = self.loops.stop[self.loops.stop != tk.NOT_TRACED]
        return {r: int(np.sum(stops == i)) for i, r in enumerate(tk.STOP_REASONS)}

    def loops_per_pose(self) -> dict[str, int]:
        """How many poses had 1, 2, ... distinct loops traced (keys are the loop counts)."""
        counts = self.loops.loops[self.loops.stop != tk.NOT_TRACED]
        values, times = np.unique(counts, return_counts=True)
        return {str(int(v)): int(c) for v, c in zip(values, times, strict=True)}

    def solutions_per_pose(self) -> dict[str, int]:
        """How many poses had 1, 2, ... converged pose-IK attempts (keys are the counts)."""
        counts = self.loops.solutions[self.loops.stop != tk.NOT_TRACED]
        values, times = np.unique(counts, return_counts=True)
        return {str(int(v)): int(c) for v, c in zip(values, times, strict=True)}

    def distribution(self) -> dict[str, Any]:
        """Quantiles and means over the traced samples.

        ``k_best``: the largest K per pose over every traced loop; ``k_max``,
        ``size`` and ``length_rad``: of the first solution's loop. Without
        :attr:`exact_k`, ``k_best`` and ``k_max`` are ``None``; with no pose
        traced every entry is ``None`` (JSON holds no NaN).
        """
        traced = self.loops.stop != tk.NOT_TRACED
        out: dict[str, Any] = {"traced": int(np.sum(traced)), "quantiles": list(QUANTILES)}
        for key, values in (
            ("k_best", self.loops.k_best[traced]),
            ("k_max", self.loops.k_max[traced]),
            ("size", self.loops.size[traced]),
            ("length_rad", self.loops.length[traced]),
        ):
            if key.startswith("k_") and not self.exact_k:
                out[key] = None
            elif values.size:
                out[key] = {
                    "mean": float(values.mean()),
                    "quantiles": [float(x) for x in np.quantile(values, QUANTILES)],
                }
            else:
                out[key] = None
        return out

    def to_json(self) -> dict[str, Any]:
        """Stop reasons, loops and solutions per pose, distribution, steps and seconds.

        The estimates go in ``measures``. ``stop_reasons`` counts the first
        solution's loops; ``loops`` is the total traced over every pose.
        """
        return {
            "stop_reasons": self.stop_counts(),
            "loops": int(self.loops.loops.sum()),
            "loops_per_pose": self.loops_per_pose(),
            "solutions_per_pose": self.solutions_per_pose(),
            "distribution": self.distribution(),
            "steps": int(self.loops.steps[self.loops.steps > 0].sum()),
            "seconds": self.seconds,
        }

    def summary_line(self) -> str:
        """One line for the table: poses and loops traced, how they ended, medians."""
        d = self.distribution()
        stops = ", ".join(f"{r} {c}" for r, c in self.stop_counts().items() if c)
        per_pose = ", ".join(f"{k}: {c}" for k, c in self.loops_per_pose().items())
        k_best = (
            f"largest K per pose median {d['k_best']['quantiles'][2]:.4f}, "
            if d["k_best"] is not None
            else ""
        )
        size = f"{d['size']['quantiles'][2]:.4f}" if d["size"] is not None else "-"
        return (
            f"self-motion: {d['traced']} poses, {int(self.loops.loops.sum())} loops traced "
            f"(first solution's: {stops}; loops per pose {per_pose}); {k_best}loop size median "
            f"{size}; {self.seconds:.1f} s"
        )


def loop_masks(
    loops: LoopArrays, threshold: float, k_floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Samples counted in ``V_FT_best`` and ``V_FT_loop`` at ``threshold`` (K > max(t, k_floor)).

    ``V_FT_best``: the largest K over every loop traced at the pose; ``V_FT_loop``:
    the least K on the design-point solution's loop, known whole.
    """
    t = max(threshold, k_floor)
    best = (loops.stop != tk.NOT_TRACED) & (loops.k_best > t)
    whole = (loops.stop == tk.CLOSED) | (loops.stop == tk.JOINT_LIMIT)
    loop = (loops.design == 1) & whole & (loops.k_min > t)
    return best, loop


def self_motion_estimates(
    loops: LoopArrays,
    r_max: float,
    options: VolumeOptions,
    thresholds: Thresholds,
    upto: int | None = None,
) -> dict[str, VolumeEstimate]:
    """``V_FT_best(...)`` then ``V_FT_loop(...)`` per threshold, as Eq. (13) (m^3 rad^3).

    Over the first ``upto`` samples if given; the same ``N``, ``V_max`` and
    binomial errors as :func:`ftrobot.workspace.estimate.estimate_volumes`.
    """
    n = loops.stop.shape[0] if upto is None else upto
    head = LoopArrays(*(a[:n] for a in loops))
    v6 = 4.0 / 3.0 * math.pi * (options.radius_factor * r_max) ** 3 * math.pi**2
    scale = 100.0 * options.radius_factor**3
    best_est: dict[str, VolumeEstimate] = {}
    loop_est: dict[str, VolumeEstimate] = {}
    for value, label in zip(thresholds.values, thresholds.labels, strict=True):
        best, loop = loop_masks(head, value, options.k_floor)
        for table, kind, mask in ((best_est, "best", best), (loop_est, "loop", loop)):
            name = f"V_FT_{kind}({label})"
            table[name] = VolumeEstimate(
                name, int(np.count_nonzero(mask)), n, v6, "m^3 rad^3", scale
            )
    return {**best_est, **loop_est}


def self_motion_volumes(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    results: SampleResults,
    thresholds: Thresholds,
    trace: TraceOptions = VOLUME_TRACE,
    *,
    all_solutions: bool = True,
    exact_k: bool = True,
    head: LoopArrays | None = None,
) -> SelfMotionVolumes:
    """Trace the loops of a run (:func:`trace_sample_loops`) and estimate the measures.

    ``exact_k=False``: the tracer's threshold mode at the thresholds of the
    measures (``max(t, k_floor)``, as :func:`loop_masks` compares): the same
    measures at about half the cost, without the K quantiles of
    :meth:`SelfMotionVolumes.distribution`. ``head``: the loops of the first
    samples, from a shorter run in the same mode (:func:`trace_sample_loops`).
    """
    t0 = time.perf_counter()
    bands = None if exact_k else band_thresholds(thresholds, options.k_floor)
    loops = trace_sample_loops(
        engine,
        r_max,
        options,
        results,
        trace,
        all_solutions=all_solutions,
        k_bands=bands,
        head=head,
    )
    seconds = time.perf_counter() - t0
    measures = self_motion_estimates(loops, r_max, options, thresholds)
    return SelfMotionVolumes(loops, measures, seconds, exact_k)


def band_thresholds(thresholds: Thresholds, k_floor: float) -> list[float]:
    """The K thresholds :func:`loop_masks` compares with: ``max(t, k_floor)`` per threshold."""
    return sorted({max(value, k_floor) for value in thresholds.values})


def self_motion_convergence(
    loops: LoopArrays,
    r_max: float,
    options: VolumeOptions,
    thresholds: Thresholds,
    counts: list[int] | None = None,
) -> list[ConvergencePoint]:
    """The self-motion measures with their 95% intervals at growing sample counts (Fig. 2)."""
    out = []
    for n in counts or sample_counts(loops.stop.shape[0]):
        out += points_at(n, self_motion_estimates(loops, r_max, options, thresholds, n))
    return out


__all__ = [
    "LoopArrays",
    "SelfMotionVolumes",
    "band_thresholds",
    "head_fits",
    "joint_intervals",
    "loop_arrays_from",
    "loop_masks",
    "on_loop",
    "pose_solutions",
    "self_motion_convergence",
    "self_motion_estimates",
    "self_motion_volumes",
    "trace_sample_loops",
]

# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
