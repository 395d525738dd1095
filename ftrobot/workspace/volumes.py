"""Monte Carlo workspace volumes: V_r (Eq. (11)), V_6d (Eq. (12)), V_FT (Eq. (13)).

``N`` samples are drawn in the ball of radius ``R = 1.1 R_max`` times the
half 3-sphere of quaternions (:mod:`ftrobot.workspace.sampling`), chunk by
chunk; the compiled kernel :func:`ftrobot.workspace.classify.volume_samples`
classifies each into :class:`~ftrobot.workspace.results.SampleResults`, and
:func:`ftrobot.workspace.estimate.estimate_volumes` turns the counts into
volumes. Options are in :mod:`ftrobot.workspace.options`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.workspace.classify import Cuts, Plan, Samples, volume_samples
from ftrobot.workspace.options import WRIST_MARGIN, VolumeOptions
from ftrobot.workspace.reach import WristReach, wrist_reach
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.sampling import workspace_samples


def wrist_cuts(wrist: WristReach | None) -> tuple[float, float]:
    """The two distances of the wrist test [m], with :data:`WRIST_MARGIN` (``inf``: no test)."""
    if wrist is None:
        return np.inf, np.inf
    return wrist.last * (1.0 + WRIST_MARGIN), wrist.second_last * (1.0 + WRIST_MARGIN)


def classify_samples(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    start: int,
    stop: int,
    wrist: WristReach | None = None,
) -> SampleResults:
    """Run the kernel on samples ``start <= i < stop`` (same result for any split).

    ``wrist`` (from :func:`ftrobot.workspace.reach.wrist_reach`) enables the wrist test.
    """
    c = engine.chain
    radius = options.radius_factor * r_max
    block = workspace_samples(options.seed, start, stop, radius, c.lower, c.upper, options.restarts)
    out = SampleResults.empty(stop - start)
    plan = Plan(
        chain=c.arrays,
        q_design=np.asarray(engine.arm.design_q, float),
        design_ik=engine.options.params(engine.length_scale),
        restart_ik=options.restart_ik.params(engine.length_scale),
        task=task_rows_of(options.task),
        track=1 if options.track_path else 0,
    )
    # Targets beyond R_max (plus a relative margin for round-off) cannot be reached.
    cuts = Cuts(r_max * (1.0 + 1e-9), *wrist_cuts(wrist))
    volume_samples(
        Samples(block.positions, block.rotations, block.restarts), cuts, plan, out.arrays
    )
    return out


def run_volumes(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    done: dict[int, SampleResults] | None = None,
    on_chunk: Callable[[int, SampleResults], None] | None = None,
    wrist: WristReach | None = None,
) -> SampleResults:
    """Classify all samples chunk by chunk, skipping chunks already in ``done``.

    Args:
        engine: The batched engine of the arm.
        r_max: Maximum reach [m].
        options: Run options.
        done: Chunk start -> results already computed (resume).
        on_chunk: Called with ``(start, results)`` after each new chunk (saving, progress).
        wrist: Reach of the wrist points for the wrist test (computed here when
            ``options.wrist_test`` is set and it is not given).
    """
    parts: list[SampleResults] = []
    have = done or {}
    if options.wrist_test and wrist is None:
        wrist = wrist_reach(engine, seed=options.seed)
    elif not options.wrist_test:
        wrist = None
    for start in range(0, options.samples, options.chunk):
        stop = min(start + options.chunk, options.samples)
        if start in have and len(have[start]) == stop - start:
            parts.append(have[start])
            continue
        chunk = classify_samples(engine, r_max, options, start, stop, wrist)
        if on_chunk is not None:
            on_chunk(start, chunk)
        parts.append(chunk)
    return SampleResults.concatenate(parts)
