"""The global measures of one design: the full set, and the cheap set of the screen.

**Full measures** (``ftrobot sweep --measures full``) are those of
``ftrobot analyze`` and ``ftrobot failure`` of the design's URDF with the same
samples, seed, restarts, reach samples and lock grid: :func:`full_measures`
calls :func:`~ftrobot.workspace.analysis.analyze` and then
:func:`~ftrobot.failure.grid.failure_analysis` on the same samples, and
keeps

* ``V_r``, ``V_6d`` and ``V_FT(K>t)`` per threshold (Eq. (11)-(13)), as
  ``ftrobot analyze --json`` has them;
* ``V_FT_best(K>t)``: the fault-tolerant volume with the best K on each pose's
  self-motion loop, measured with ``self_motion`` (``ftrobot analyze
  --self-motion``, with ``V_FT_loop(K>t)``), else held as ``None``;
* ``failure``: per task the least retained fraction over every joint and lock
  angle of the grid (with the lock where it is least), the worst joint, the
  guaranteed workspace, and every lock's retained counts (for the screen's
  bounds, :mod:`ftrobot.sweep.screen`).

**Screen measures** (:func:`screen_measures`) are the volumes at the full
stage's samples and the retained fractions of a subset of the lock grid
(:func:`screen_angles`: each joint's design angle and a few grid angles evenly
spread) at fewer samples; with ``self_motion``, ``V_FT_best(K>t)`` and
``V_FT_loop(K>t)`` are also at the screen's samples (their loops are traced
for those samples only: at the full samples the stage costs about a third
of the whole post-failure grid, and V_FT_best, tens of percent of the sphere, needs
no more to be bounded). Their estimands are the full measures' (same R_max,
restarts, IK and sample stream, the screen's samples being the first of the
full stage's), except the least retained fraction: the least over a subset of
the grid is at least the least over the whole grid, which is the direction
the screen's upper bounds need.

**With the loop method** (``failure_method="loops"``, which needs
``self_motion``) the post-failure workspaces are those of ``ftrobot failure
--method loops --task pose``: the 6-D task of every lock of the grid read off
the pre-failure run's self-motion loops
(:func:`~ftrobot.failure.loops.loop_failure`), with each joint's
least retained fraction over its whole range of lock angles
(``continuum_6d``), and no position task (its self-motion has no loops; the
IK method gives it). The screen then counts **every** lock of the grid from
the loops of its own samples, so its least retained fraction has the full
stage's estimand exactly, and runs no locked arm at all.
"""

from __future__ import annotations

import contextlib
import functools
import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ftrobot.arm.model import ArmModel
    from ftrobot.failure.grid import FailureAnalysis, FailureOptions
    from ftrobot.sweep.loop_cache import DesignLoops
    from ftrobot.sweep.run import SweepParams
    from ftrobot.workspace.analysis import Analysis

#: Failure tasks and the key of each in the measures.
TASK_KEYS = {"position": "r", "pose": "6d"}


def best_name(label: str) -> str:
    """Name of the self-motion-best fault-tolerant volume at a threshold: ``V_FT_best(K>0.2)``."""
    return f"V_FT_best({label})"


def _volume_options(
    params: SweepParams, seed: int, samples: int, screen: bool, self_motion: bool = False
) -> Any:
    from ftrobot.workspace.options import VolumeOptions

    assert params.restarts is not None
    # The path is not watched (as `ftrobot analyze` by default); the screen's locks also
    # skip the wrist test (a proof of unreachability: the same numbers, cheaper at few
    # samples).
    return VolumeOptions(
        samples=samples,
        seed=seed,
        restarts=params.restarts,
        k_min=params.k_min,
        track_path=False,
        wrist_test=not screen,
        self_motion=self_motion,
    )


def volume_measures(pre: Analysis) -> dict[str, Any]:
    """The volumes of an analysis in ``ftrobot analyze --json``'s form, plus the best-K places."""
    out: dict[str, Any] = {name: est.to_dict() for name, est in pre.report.measures.items()}
    for label in pre.thresholds.labels:
        out.setdefault(best_name(label), None)
    return out


def lock_counts(failure: FailureAnalysis) -> list[list[float | None]]:
    """Per lock ``[joint, angle_rad, count_r, of_r, count_6d, of_6d]`` (retained fractions).

    A task the analysis did not measure has ``None`` counts.
    """
    rows: list[list[float | None]] = []
    for lk in failure.locks:
        row: list[float | None] = [lk.lock.joint, lk.lock.angle]
        for task in ("position", "pose"):
            p = lk.retained.get(task)
            row += [p.count, p.of] if p is not None else [None, None]
        rows.append(row)
    return rows


def failure_summary(failure: FailureAnalysis) -> dict[str, Any]:
    """The post-failure keys of ``ftrobot compare --json``, the least locks and per-lock counts.

    :func:`ftrobot.studies.profile.failure_summary` (worst joints, least retained
    fractions, guaranteed workspace), plus ``least_retained_r_lock`` and
    ``least_retained_6d_lock`` (``joint``, ``angle_rad``: where the fraction is
    least, the first such lock) and ``retained``: every lock's
    ``[joint, angle_rad, count_r, of_r, count_6d, of_6d]``.
    """
    from ftrobot.studies.profile import failure_summary as compare_summary

    out = compare_summary(failure)
    for task, key in TASK_KEYS.items():
        if task not in failure.tasks:
            continue
        least = min(failure.locks, key=lambda lk: lk.retained[task].fraction)
        out[f"least_retained_{key}_lock"] = {
            "joint": least.lock.joint,
            "angle_rad": least.lock.angle,
        }
    out["retained"] = lock_counts(failure)
    return out


def full_measures(
    arm: ArmModel, seed: int, params: SweepParams, loops: DesignLoops | None = None
) -> tuple[Any, dict[str, Any]]:
    """``(reach, measures)`` of one design: ``analyze`` then ``failure_analysis``.

    The self-motion loops are traced in the tracer's threshold mode
    (``analyze(..., exact_loop_k=False)``): the row stores only the measures,
    which are the same in both modes, not the K quantiles.

    Args:
        arm: The design's arm (loaded from its URDF).
        seed: The design's seed (:func:`~ftrobot.sweep.run.design_seed`).
        params: Sweep parameters (samples, restarts, thresholds, reach samples, grid).
        loops: The design's entry in the sweep's loop cache
            (:mod:`ftrobot.sweep.loop_cache`): its screen's volume run and its
            latest screen-like stage's loops are reused, and removed once the
            measures are taken.
    """
    from ftrobot.failure.grid import FailureOptions, failure_analysis
    from ftrobot.workspace.analysis import analyze

    assert params.samples is not None and params.failure_angles is not None
    t0, c0 = time.perf_counter(), time.process_time()
    options = _volume_options(params, seed, params.samples, False, bool(params.self_motion))
    head = _head(loops, options, arm)
    pre = analyze(
        arm,
        options,
        reach_samples=params.reach_samples,
        exact_loop_k=False,
        loops_head=head,
        volume_run=_volume_run(loops, options, params.reach_samples),
    )
    if loops is not None:
        loops.discard()
    grid = FailureOptions(angle_count=params.failure_angles)
    out = volume_measures(pre)
    if params.loops:
        out["failure"] = loop_summary(arm, pre, grid)
    else:
        failure = failure_analysis(arm, failure=grid, pre=pre, reach_samples=params.reach_samples)
        out["failure"] = failure_summary(failure)
    out["cost"] = _cost(t0, c0)
    return pre.reach, out


def loop_summary(arm: ArmModel, pre: Analysis, grid: FailureOptions) -> dict[str, Any]:
    """:func:`failure_summary` of the loop method's 6-D task, plus ``method`` and ``continuum_6d``.

    ``continuum_6d``: per joint, the least retained 6-D fraction over its whole
    range of lock angles and the angle (biased low: the least of many estimates).
    """
    from ftrobot.failure.loops import CONTINUUM_CAVEAT, loop_failure

    loops = loop_failure(arm, pre, grid)
    out = failure_summary(loops.result)
    out["method"] = "loops"
    out["continuum_6d"] = [c.to_dict() for c in loops.continuum]
    out["continuum_caveat"] = CONTINUUM_CAVEAT
    return out


def screen_angles(grid: Sequence[float], design_index: int, count: int) -> tuple[float, ...]:
    """The screen's lock angles of one joint: a subset of its full grid.

    The design angle ``grid[design_index]`` and ``count`` of the other grid
    angles, evenly spread over them (all of them if there are no more than
    ``count``), in increasing order. Every angle returned is an element of
    ``grid``, so the least retained fraction over them is at least the least
    over ``grid``.

    Args:
        grid: The joint's full lock grid [rad], increasing
            (:func:`ftrobot.failure.grid.lock_angles`).
        design_index: Position of the design angle in ``grid``.
        count: Grid angles to keep besides the design angle (>= 0).
    """
    others = [a for i, a in enumerate(grid) if i != design_index]
    if count >= len(others):
        keep = others
    else:
        keep = [others[(k * len(others)) // count] for k in range(count)] if count else []
    return tuple(sorted({*keep, grid[design_index]}))


def screen_measures(
    arm: ArmModel, seed: int, params: SweepParams, loops: DesignLoops | None = None
) -> tuple[Any, dict[str, Any]]:
    """``(reach, screen measures)``: the full stage's volumes, a subset of the locks at few samples.

    The volumes are cheap next to the post-failure workspaces (one arm against
    one per lock), so the screen measures them at the full stage's samples,
    whose bounds a rare measure such as V_FT(K>0.2) needs; only the locks of
    :func:`screen_angles` run at ``params.screen_samples`` (over an analysis at
    those samples, the first of the same stream), and so, with
    ``params.self_motion``, do ``V_FT_best(K>t)`` and ``V_FT_loop(K>t)``.

    Args:
        arm: The design's arm.
        seed: The design's seed (the same as the full stage's).
        params: Sweep parameters (``screen_samples`` set, and ``screen_angles``
            unless the loop method counts every lock).
        loops: The design's entry in the sweep's loop cache
            (:mod:`ftrobot.sweep.loop_cache`): the volume run at
            ``params.samples`` is taken from it if an earlier stage left it,
            else kept there; with ``params.self_motion`` the loops of an
            earlier stage's samples are reused, and this stage's kept for the
            next.
    """
    from ftrobot.failure.grid import FailureOptions, failure_analysis, lock_angles
    from ftrobot.workspace.analysis import analyze

    assert params.samples is not None and params.failure_angles is not None
    assert params.screen_samples is not None
    t0, c0 = time.perf_counter(), time.process_time()
    self_motion = bool(params.self_motion)
    volume_options = _volume_options(params, seed, params.samples, screen=False)
    earlier = _volume_run(loops, volume_options, params.reach_samples)
    volumes = analyze(arm, volume_options, reach_samples=params.reach_samples, volume_run=earlier)
    if loops is not None and earlier is None:
        loops.keep_volume_run(volumes.volume_run)
    options = _volume_options(params, seed, params.screen_samples, True, self_motion)
    pre = analyze(arm, options, reach_samples=params.reach_samples, exact_loop_k=False,
                  loops_head=_head(loops, options, arm), reach=volumes.reach)  # fmt: skip
    if loops is not None and pre.self_motion is not None:
        loops.keep(pre.self_motion.loops)
    retained: list[list[float | None]] = []
    if params.loops:  # every lock of the grid, from the loops of the screen's samples
        from ftrobot.failure.loops import loop_failure

        grid = FailureOptions(angle_count=params.failure_angles)
        retained = lock_counts(loop_failure(arm, pre, grid).result)
    else:
        assert params.screen_angles is not None
        for joint in range(1, arm.n + 1):
            angles_of, design = lock_angles(arm, joint, params.failure_angles)
            angles = screen_angles(angles_of, design, params.screen_angles)
            failure = failure_analysis(
                arm,
                failure=FailureOptions(joints=(joint,), angles=angles),
                pre=pre,
                reach_samples=params.reach_samples,
            )
            retained += lock_counts(failure)
    out = volume_measures(volumes)
    if self_motion:  # the self-motion measures at the screen's samples (see the module docstring)
        for name, est in pre.report.measures.items():
            if name.startswith(("V_FT_best(", "V_FT_loop(")):
                out[name] = est.to_dict()
    out["failure"] = {
        "samples": params.screen_samples,
        "angles_per_joint": params.screen_angles,
        "retained": retained,
    }
    if params.loops:
        out["failure"]["method"] = "loops"
    out["cost"] = _cost(t0, c0)
    return volumes.reach, out


def _volume_run(loops: DesignLoops | None, options: Any, reach_samples: int) -> Any:
    """The cached volume run of a design at ``options``'s samples, if it fits them.

    It fits when its reach is of ``reach_samples`` at the options' seed and its
    wrist reach is there exactly when the options test the wrist; the cache's
    key (:func:`~ftrobot.sweep.loop_cache.sweep_key`) vouches for the rest.
    """
    if loops is None:
        return None
    run = loops.volume_run(options.samples)
    if run is None or (run.reach.samples, run.reach.seed) != (reach_samples, options.seed):
        return None
    if (run.wrist is not None) != options.wrist_test:
        return None
    return run


def _head(loops: DesignLoops | None, options: Any, arm: ArmModel) -> Any:
    """The cached loops of a design's first samples for a run with ``options``, if any."""
    if loops is None or not options.self_motion:
        return None
    return loops.head(options.samples, options.restarts + 1, arm.n)


def rounding_only(a: Any, b: Any) -> tuple[bool, float]:
    """``(every integer and key equal, largest relative difference of the other numbers)``.

    Two blocks (rows without their cost, :func:`without_cost`) of one design
    measured on two platforms can differ in the last bits of their floats;
    their counts and sample totals must not. ``reproduce/remeasure_check.py``
    and ``benchmarks/bench_ranking_cost.py`` call such a pair rounding when
    the first item is true and the second at most ``1e-9``.
    """
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return False, math.inf
        parts = [rounding_only(a[k], b[k]) for k in a]
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return False, math.inf
        parts = [rounding_only(x, y) for x, y in zip(a, b, strict=True)]
    elif isinstance(a, float) and isinstance(b, (int, float)) and not isinstance(b, bool):
        if (math.isnan(a) and math.isnan(b)) or a == b:
            return True, 0.0
        return True, abs(a - b) / max(abs(a), abs(b))
    else:
        return a == b, 0.0
    return all(ok for ok, _ in parts), max((d for _, d in parts), default=0.0)


def without_cost(value: Any) -> Any:
    """A row or block without its ``cost`` and ``seconds`` keys, at every depth.

    What stays is what the measurement gives: two runs of the same design at
    the same parameters agree on it bit for bit, however long each took.
    """
    if isinstance(value, dict):
        return {k: without_cost(v) for k, v in value.items() if k not in ("cost", "seconds")}
    if isinstance(value, list):
        return [without_cost(v) for v in value]
    return value


def _cost(t0: float, c0: float) -> dict[str, Any]:
    return {
        "seconds": time.perf_counter() - t0,
        "cpu_seconds": time.process_time() - c0,
        "platform": platform_fingerprint(),
    }


@functools.cache
def platform_fingerprint() -> str:
    """The CPU, the BLAS kernels and the numeric libraries a row's numbers came from.

    A design's numbers are the same bit for bit on one machine and software
    stack, but not across CPUs: OpenBLAS picks its kernels by CPU (its
    ``architecture``, e.g. ``Haswell`` on AVX2 machines and ``SkylakeX`` on
    AVX-512 ones), and they round the synthesis's dot products differently.
    Every stage's ``cost`` records this string, so a reproduction check knows
    which rows to expect bit for bit here. Kept in ``cost``, it is not a
    measure (:func:`without_cost` drops it).
    """
    import platform

    import numba
    import numpy
    import scipy
    from threadpoolctl import threadpool_info

    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    blas = sorted(
        {
            f"{i.get('internal_api')} {i.get('version')} {i.get('architecture')}"
            for i in threadpool_info()
            if i.get("user_api") == "blas"
        }
    )
    libs = f"numpy {numpy.__version__}, scipy {scipy.__version__}, numba {numba.__version__}"
    return f"{cpu}; {platform.machine()}; BLAS {', '.join(blas) or 'unknown'}; {libs}"
