"""Global self-motion measures: V_FT_best and V_FT_loop (self-motion issue, part 4).

The paper's V_FT (Eq. (13)) counts K at the one configuration its IK lands
on. A 7-joint arm at a 6-D pose can move along its self-motion loop without
moving the tool, and K changes along it. For every sample the classification
(:mod:`ftrobot.workspace.classify`) reached in 6-D, this stage traces the loop
through the configuration that classification found
(:func:`ftrobot.kinematics.trace_kernel.trace_loop`) and counts

* ``V_FT_best(K>t)``: some configuration on the traced loop has K > t (what a
  K-maximising redundancy resolution can have);
* ``V_FT_loop(K>t)``: every configuration on the loop of the design-point
  solution has K > t (fault tolerant whatever the controller does). A trace
  that did not close or end at joint limits at both ends (a singular point, a
  budget run out) does not count: the loop is not known whole, and at a
  singular point K = 0.

Per sample, ``V_FT_loop <= V_FT <= V_FT_best`` for the same threshold: the
loop passes through the configuration whose K V_FT counts.

Which configurations are traced: the compiled stage reruns, for each sample
flagged ``POSE_ANY``, the classification's own attempts (position IK, then
pose IK from the design point, the position solution and the restarts, with
the same options and the same random restarts), stopping at the first that
converges, exactly as the classification did. It checks that the attempt
that converged is the design point exactly when the sample is flagged
``POSE_DESIGN`` and that the IK steps equal the stored ones
(:class:`~ftrobot.exceptions.FtrobotError` otherwise): the traced
configuration is the one whose K the volumes counted, bit for bit. The
classification stops at its first converged attempt, so each sample has one
solution; finding more (running the remaining restarts) would cost a full
pose IK each and is left out.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba as nb
import numpy as np

from ftrobot.exceptions import FtrobotError, InvalidOptionError
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.dispatch import task_bounds, task_count
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.kinematics.ik_kernel import POSE, POSITION, TRACK_OFF, PathWatch, new_ik_buffers
from ftrobot.kinematics.k_kernel import new_track_buffers
from ftrobot.kinematics.self_motion import TraceOptions
from ftrobot.workspace.classify import (
    ASK_ALL,
    POSE_ANY,
    POSE_DESIGN,
    Plan,
    Samples,
    _attempts,
    _Work,
)
from ftrobot.workspace.convergence import ConvergencePoint, sample_counts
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

    Attributes:
        stop: Stop code of the trace (:data:`~ftrobot.kinematics.trace_kernel.STOP_REASONS`).
        design: 1 if the traced solution is the design-point one, 0 if a restart's.
        k_start: K (Eq. (3)) at the traced solution.
        k_max: Largest K on the loop.
        k_min: Least K on the loop (0 once a post-failure determinant changed sign).
        length: Arc length of the loop [rad].
        size: Loop size ``sum(joint ranges) / (n 2 pi)``.
        steps: Accepted tracer steps.
        check: :data:`CHECK_OK` or :data:`CHECK_MISMATCH`.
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


def empty_loop_arrays(count: int) -> LoopArrays:
    """Outputs for ``count`` samples, all "not traced"."""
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
    )


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _loop_sample(s, samples, plan, flags, iterations, params, work, tb, kb, pts, summary, out):
    """Rerun sample ``s``'s attempts, trace the loop through the solution, into ``out``."""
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
    tk.trace_loop(work.q, plan.chain, params, tb, kb, pts, summary)
    out.stop[s] = int(summary[tk.S_STOP])
    out.design[s] = 1 if design else 0
    out.k_start[s] = summary[tk.S_K_START]
    out.k_max[s] = summary[tk.S_K_MAX]
    out.k_min[s] = summary[tk.S_K_MIN]
    out.length[s] = summary[tk.S_LENGTH]
    out.size[s] = summary[tk.S_SIZE]
    out.steps[s] = int(summary[tk.S_STEPS])


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _loop_task(t, samples, plan, flags, iterations, params, out):
    """The samples of task ``t``, with one set of buffers (nothing allocated per sample)."""
    lo, hi = task_bounds(t, flags.shape[0])
    n = plan.chain.axes.shape[0]
    track = new_track_buffers(n)
    off = PathWatch(TRACK_OFF, plan.task, track)
    work = _Work(new_ik_buffers(n), track, np.empty(n), np.empty(n), off, off)
    tb = tk.new_trace_buffers(n)
    kb = new_track_buffers(n)
    pts = tk.TracePoints(
        np.empty((0, n)),
        np.empty(0),
        np.empty(0),
        np.empty(0, np.int64),
        np.empty((0, n), np.int64),
    )
    summary = np.empty(tk.SUMMARY_SIZE)
    for s in range(lo, hi):
        _loop_sample(s, samples, plan, flags, iterations, params, work, tb, kb, pts, summary, out)


@nb.njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def loop_samples(
    samples, chain, q_design, design_ik, restart_ik, task, flags, iterations, params, out
):
    """Trace the loop of every 6-D-reached sample of a block (module docstring), on all cores.

    The plan crosses into the parallel loop as its fields (as in
    :func:`ftrobot.workspace.classify.volume_samples`).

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
        out (LoopArrays): Outputs of the block's length, written.
    """
    for t in nb.prange(task_count(flags.shape[0])):
        plan = Plan(chain, q_design, design_ik, restart_ik, task, 0)
        _loop_task(t, samples, plan, flags, iterations, params, out)


#: Tracer options of the volume stage: the tracer's defaults, without recorded points.
VOLUME_TRACE = TraceOptions()


def trace_sample_loops(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    results: SampleResults,
    trace: TraceOptions = VOLUME_TRACE,
) -> LoopArrays:
    """Trace the loops of the 6-D-reached samples of a volume run chunk by chunk.

    Args:
        engine: The batched engine the run used.
        r_max: Maximum reach of the run [m].
        options: The run's options (``task`` must be ``"pose"``).
        results: The run's per-sample results.
        trace: Tracer options.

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
    out = empty_loop_arrays(len(results))
    for start in range(0, len(results), options.chunk):
        stop = min(start + options.chunk, len(results))
        block = workspace_samples(
            options.seed, start, stop, radius, c.lower, c.upper, options.restarts
        )
        asks = np.full(stop - start, ASK_ALL, np.int8)
        samples = Samples(block.positions, block.rotations, block.restarts, asks)
        part = empty_loop_arrays(stop - start)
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


#: Quantiles reported of the largest K per pose and of the loop size.
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


@dataclass(frozen=True)
class SelfMotionVolumes:
    """The self-motion measures of a run (:func:`self_motion_volumes`).

    Attributes:
        loops: Per-sample outputs of the compiled stage.
        measures: ``V_FT_best(...)`` and ``V_FT_loop(...)`` per threshold.
        seconds: Wall time of the stage [s].
    """

    loops: LoopArrays
    measures: dict[str, VolumeEstimate]
    seconds: float

    def stop_counts(self) -> dict[str, int]:
        """Traced loops per stop reason."""
        stops = self.loops.stop[self.loops.stop != tk.NOT_TRACED]
        return {r: int(np.sum(stops == i)) for i, r in enumerate(tk.STOP_REASONS)}

    def distribution(self) -> dict[str, Any]:
        """Quantiles and means of the largest K per pose and of the loop size (traced samples)."""
        traced = self.loops.stop != tk.NOT_TRACED
        out: dict[str, Any] = {"traced": int(np.sum(traced)), "quantiles": list(QUANTILES)}
        for key, values in (
            ("k_max", self.loops.k_max[traced]),
            ("size", self.loops.size[traced]),
            ("length_rad", self.loops.length[traced]),
        ):
            if values.size:
                out[key] = {
                    "mean": float(values.mean()),
                    "quantiles": [float(x) for x in np.quantile(values, QUANTILES)],
                }
            else:
                out[key] = {"mean": math.nan, "quantiles": [math.nan] * len(QUANTILES)}
        return out

    def to_json(self) -> dict[str, Any]:
        """Stop reasons, distribution, steps and seconds (the estimates go in ``measures``)."""
        return {
            "stop_reasons": self.stop_counts(),
            "distribution": self.distribution(),
            "steps": int(self.loops.steps[self.loops.steps > 0].sum()),
            "seconds": self.seconds,
        }

    def summary_line(self) -> str:
        """One line for the table: loops traced, how they ended, median largest K and size."""
        d = self.distribution()
        stops = ", ".join(f"{r} {c}" for r, c in self.stop_counts().items() if c)
        return (
            f"self-motion: {d['traced']} loops traced ({stops}); largest K per pose median "
            f"{d['k_max']['quantiles'][2]:.4f}, loop size median {d['size']['quantiles'][2]:.4f}; "
            f"{self.seconds:.1f} s"
        )


def loop_masks(
    loops: LoopArrays, threshold: float, k_floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Samples counted in ``V_FT_best`` and ``V_FT_loop`` at ``threshold`` (K > max(t, k_floor))."""
    t = max(threshold, k_floor)
    best = (loops.stop != tk.NOT_TRACED) & (loops.k_max > t)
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
) -> SelfMotionVolumes:
    """Trace the loops of a run (:func:`trace_sample_loops`) and estimate the measures."""
    t0 = time.perf_counter()
    loops = trace_sample_loops(engine, r_max, options, results, trace)
    seconds = time.perf_counter() - t0
    measures = self_motion_estimates(loops, r_max, options, thresholds)
    return SelfMotionVolumes(loops, measures, seconds)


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
        for name, est in self_motion_estimates(loops, r_max, options, thresholds, n).items():
            lo, hi = est.ci95_value()
            out.append(ConvergencePoint(name, n, est.value, lo, hi, est.percent, est.unit))
    return out


__all__ = [
    "LoopArrays",
    "SelfMotionVolumes",
    "loop_masks",
    "self_motion_convergence",
    "self_motion_estimates",
    "self_motion_volumes",
    "trace_sample_loops",
]
