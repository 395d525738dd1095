"""The configurations of every traced self-motion loop, kept for box tests.

The self-motion stage (:mod:`ftrobot.workspace.self_motion_volumes`) keeps, per
traced loop of a 6-D-reached sample, only each joint's interval. That is all
a lock needs, but not what an artificial-limit box ``B`` needs: a pose ``x``
is reachable with ``q`` in ``B`` when *one configuration* of its loops lies in
``B``, and a loop whose every joint's interval meets its side of ``B`` may
still pass outside ``B`` at every point. So this stage traces the same loops
again (the same solutions, the same tracer options and the same rule for two
solutions on one loop, :func:`~ftrobot.workspace.self_motion_volumes.on_loop`)
and keeps, per loop, its joint intervals (bit for bit the stage's, tested)
and ``points`` configurations spread evenly over its recorded points.

A recorded point of the tracer is within ``3 h / 2`` of the next one along the
loop (``h`` the tracer's largest step, 0.1 rad by default); keeping every
``k``-th of ``c`` recorded points (``k = ceil(c / points)``) leaves gaps of at
most ``3 k h / 2``. A box test on the kept points is therefore pessimistic:
a loop that enters ``B`` only between two kept points is missed
(:mod:`ftrobot.failure.limits` measures by how much, against every point).

The tracer runs in its threshold mode with one threshold and K known to be
above it, so it computes K at no point (the path does not depend on K,
:mod:`ftrobot.kinematics.trace_kernel`), without peak refinement.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.dispatch import task_bounds, task_count
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.kinematics.k_kernel import new_track_buffers
from ftrobot.kinematics.kernel_cache import BORROW, stamp_kernels
from ftrobot.kinematics.self_motion import TraceOptions
from ftrobot.kinematics.threads import run_strided
from ftrobot.workspace.classify import ASK_ALL, POSE_ANY, Plan, Samples
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.sampling import workspace_samples
from ftrobot.workspace.self_motion_volumes import (
    VOLUME_TRACE,
    _Found,
    _solutions_of,
    joint_intervals,
    on_loop,
)

#: numba's on-disk cache for this module's kernels. Passed as a name so that
#: this file is not one of the sources the kernel stamp hashes
#: (:mod:`ftrobot.kinematics.kernel_cache` looks for the literal option): an edit
#: here recompiles only these kernels, not every engineer's; their own stamp
#: (:func:`stamp_kernels` at the end) still ties them to the kernels they call.
_CACHE = True

#: Configurations kept per loop by default.
DEFAULT_POINTS = 256
#: Samples per block of the compiled stage (its scratch is ``block x loops x points x n``).
BLOCK = 1024


@dataclass(frozen=True)
class LoopPoints:
    """The traced loops of a run's 6-D-reached samples, one row per loop.

    Attributes:
        samples: Samples of the run (``N``).
        sample: ``loops``: the sample each loop belongs to (increasing).
        q: ``loops x points x n`` configurations on the loop [rad] (float32; full-turn
            joints in ``[lower, lower + 2 pi)``, the others within their limits); a loop
            with fewer recorded points repeats its last one.
        count: ``loops``: configurations kept (``<= points``).
        recorded: ``loops``: the tracer's recorded points of the loop.
        lo: ``loops x n``: each joint's least value on the loop [rad], as
            :attr:`~ftrobot.workspace.self_motion_volumes.LoopArrays.lo`.
        hi: ``loops x n``: each joint's largest value on the loop [rad].
        stop: ``loops``: the trace's stop code.
        seconds: Wall time of the stage [s].
    """

    samples: int
    sample: np.ndarray
    q: np.ndarray
    count: np.ndarray
    recorded: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    stop: np.ndarray
    seconds: float

    @property
    def loops(self) -> int:
        """The number of traced loops."""
        return int(self.sample.shape[0])

    def traced(self) -> np.ndarray:
        """Per sample of the run: at least one loop traced (it was reached in 6-D)."""
        out = np.zeros(self.samples, bool)
        out[self.sample] = True
        return out

    def intervals(self, loops: int) -> tuple[np.ndarray, np.ndarray]:
        """``lo``, ``hi`` as ``samples x loops x n`` arrays (NaN: no loop), like ``LoopArrays``."""
        n = self.lo.shape[1]
        lo = np.full((self.samples, loops, n), np.nan)
        hi = np.full((self.samples, loops, n), np.nan)
        slot = _slots(self.sample)
        lo[self.sample, slot] = self.lo
        hi[self.sample, slot] = self.hi
        return lo, hi


def _slots(sample: np.ndarray) -> np.ndarray:
    """Per loop, its index among its sample's loops (``sample`` is sorted)."""
    if sample.size == 0:
        return np.zeros(0, np.int64)
    first = np.r_[0, np.flatnonzero(np.diff(sample)) + 1]
    starts = np.repeat(first, np.diff(np.r_[first, sample.size]))
    return np.arange(sample.size) - starts


@nb.njit(cache=_CACHE, nogil=True, error_model="numpy", **BORROW)
def _keep_points(pts, recorded, lower, wraps, out_q, out_count):
    """Copy ``out_q.shape[0]`` of the first ``recorded`` rows of ``pts.q``, evenly spread."""
    m = out_q.shape[0]
    n = out_q.shape[1]
    two_pi = 2.0 * math.pi
    stride = (recorded + m - 1) // m
    if stride < 1:
        stride = 1
    kept = 0
    r = 0
    while r < recorded and kept < m:
        for i in range(n):
            v = pts.q[r, i]
            if wraps[i]:
                v = lower[i] + (v - lower[i]) - two_pi * math.floor((v - lower[i]) / two_pi)
            out_q[kept, i] = v
        kept += 1
        r += stride
    for k in range(kept, m):
        for i in range(n):
            out_q[k, i] = out_q[kept - 1, i]
    out_count[0] = kept


@nb.njit(cache=_CACHE, nogil=True, error_model="numpy")
def _point_task(t, samples, plan, flags, params, lo, hi, q, count, recorded, stop):
    """The samples of task ``t``: solutions, loops, intervals and kept points."""
    first, last = task_bounds(t, flags.shape[0])
    n = plan.chain.axes.shape[0]
    attempts = samples.restarts.shape[1] + 1
    found = _Found(np.empty((attempts, n)), np.empty(attempts, np.int64))
    capacity = int(params[tk.P_MAX_STEPS]) + 1
    pts = tk.TracePoints(
        np.empty((capacity, n)),
        np.empty(capacity),
        np.empty(capacity),
        np.empty(capacity, np.int64),
        np.empty((capacity, n), np.int64),
    )
    tb = tk.new_trace_buffers(n)
    kb = new_track_buffers(n)
    summary = np.empty(tk.SUMMARY_SIZE)
    wraps = plan.chain.wraps
    lower = plan.chain.lower
    bound = params[tk.P_STEP]
    one = np.empty(1, np.int64)
    for s in range(first, last):
        if not flags[s] & POSE_ANY:
            continue
        solutions = _solutions_of(s, samples, plan, found)
        for j in range(solutions):
            found.loop[j] = -1
        loops = 0
        for j in range(solutions):
            if found.loop[j] >= 0:
                continue
            points = tk.trace_loop(found.q[j], plan.chain, params, tb, kb, pts, summary)
            found.loop[j] = loops
            joint_intervals(tb, plan.chain, lo[s, loops], hi[s, loops])
            stop[s, loops] = int(summary[tk.S_STOP])
            kept = min(points, capacity)
            recorded[s, loops] = kept
            _keep_points(pts, kept, lower, wraps, q[s, loops], one)
            count[s, loops] = one[0]
            for other in range(j + 1, solutions):
                if found.loop[other] < 0 and on_loop(found.q[other], pts, kept, bound, wraps):
                    found.loop[other] = loops
            loops += 1


@nb.njit(cache=_CACHE, nogil=True, error_model="numpy")
def _point_stride(first, stride, samples, plan, flags, params, lo, hi, q, count, recorded, stop):
    """Tasks ``first, first + stride, ...`` of :func:`point_samples`."""
    for t in range(first, task_count(flags.shape[0]), stride):
        _point_task(t, samples, plan, flags, params, lo, hi, q, count, recorded, stop)


def point_samples(
    samples: Samples,
    chain: Any,
    q_design: np.ndarray,
    design_ik: Any,
    restart_ik: Any,
    task: Any,
    flags: np.ndarray,
    params: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    q: np.ndarray,
    count: np.ndarray,
    recorded: np.ndarray,
    stop: np.ndarray,
) -> None:
    """Trace the loops of every 6-D-reached sample of a block, on all cores (module docstring).

    The tasks run on numba's thread count
    (:func:`ftrobot.kinematics.threads.run_strided`).
    """
    plan = Plan(chain, q_design, design_ik, restart_ik, task, 0)
    args = (samples, plan, flags, params, lo, hi, q, count, recorded, stop)
    run_strided(_point_stride, task_count(flags.shape[0]), *args)


def point_arrays(
    size: int, loops: int, points: int, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The output arrays of :func:`point_samples` for ``size`` samples of ``loops`` loops each.

    ``(lo, hi, q, count, recorded, stop)``: the joint intervals (NaN), ``points``
    kept configurations of ``n`` joints per loop, their counts and every loop's
    stop reason, ``NOT_TRACED`` until traced.
    """
    return (
        np.full((size, loops, n), np.nan),
        np.full((size, loops, n), np.nan),
        np.zeros((size, loops, points, n), np.float32),
        np.zeros((size, loops), np.int64),
        np.zeros((size, loops), np.int64),
        np.full((size, loops), tk.NOT_TRACED, np.int64),
    )


def point_params(trace: TraceOptions, length_scale: float) -> np.ndarray:
    """The tracer's parameters: threshold mode with one threshold already passed, no refinement."""
    params = np.concatenate([trace.params(length_scale), [0.0]])
    params[tk.P_K_COUNT] = 1
    params[tk.P_WATCH_MIN] = 0.0
    params[tk.P_K_KNOWN] = np.inf
    params[tk.P_REFINE] = 0.0
    return params


def trace_loop_points(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    results: SampleResults,
    points: int = DEFAULT_POINTS,
    trace: TraceOptions = VOLUME_TRACE,
) -> LoopPoints:
    """Trace the loops of a 6-D run's reached samples and keep ``points`` configurations each.

    Args:
        engine: The batched engine the run used (a 7-joint arm).
        r_max: Maximum reach of the run [m].
        options: The run's options (the samples are drawn again from its seed).
        results: The run's per-sample results (its flags say which samples to trace).
        points: Configurations kept per loop (at least 2).
        trace: Tracer options (the self-motion stage's by default).
    """
    if points < 2:
        raise ValueError(f"keep at least 2 points a loop, got {points}")
    t0 = time.perf_counter()
    c = engine.chain
    n = engine.n
    radius = options.radius_factor * r_max
    design_ik = engine.options.params(engine.length_scale)
    restart_ik = options.restart_ik.params(engine.length_scale)
    q_design = np.asarray(engine.arm.design_q, float)
    params = point_params(trace, engine.length_scale)
    loops_max = options.restarts + 1
    parts: dict[str, list[np.ndarray]] = {
        k: [] for k in ("sample", "q", "count", "recorded", "lo", "hi", "stop")
    }
    for start in range(0, len(results), BLOCK):
        end = min(start + BLOCK, len(results))
        size = end - start
        block = workspace_samples(
            options.seed, start, end, radius, c.lower, c.upper, options.restarts
        )
        samples = Samples(
            block.positions, block.rotations, block.restarts, np.full(size, ASK_ALL, np.int8)
        )
        lo, hi, q, count, recorded, stop = point_arrays(size, loops_max, points, n)
        point_samples(
            samples,
            c.arrays,
            q_design,
            design_ik,
            restart_ik,
            task_rows_of("pose"),
            np.ascontiguousarray(results.flags[start:end]),
            params,
            lo,
            hi,
            q,
            count,
            recorded,
            stop,
        )
        rows, slots = np.nonzero(stop != tk.NOT_TRACED)
        parts["sample"].append(rows + start)
        parts["q"].append(q[rows, slots])
        parts["count"].append(count[rows, slots])
        parts["recorded"].append(recorded[rows, slots])
        parts["lo"].append(lo[rows, slots])
        parts["hi"].append(hi[rows, slots])
        parts["stop"].append(stop[rows, slots])
    joined = {k: np.concatenate(v) if v else np.zeros(0) for k, v in parts.items()}
    if not parts["q"]:
        joined["q"] = np.zeros((0, points, n), np.float32)
        joined["lo"] = np.zeros((0, n))
        joined["hi"] = np.zeros((0, n))
    return LoopPoints(
        len(results),
        joined["sample"].astype(np.int64),
        joined["q"],
        joined["count"].astype(np.int64),
        joined["recorded"].astype(np.int64),
        joined["lo"],
        joined["hi"],
        joined["stop"].astype(np.int64),
        time.perf_counter() - t0,
    )


__all__ = [
    "DEFAULT_POINTS",
    "LoopPoints",
    "point_arrays",
    "point_params",
    "point_samples",
    "trace_loop_points",
]

# Tie the on-disk caches to every kernel source (ftrobot.kinematics.kernel_cache).
stamp_kernels(globals())
