"""Monte Carlo workspace volumes: V_r (Eq. (11)), V_6d (Eq. (12)), V_FT (Eq. (13)).

``N`` samples are drawn in the ball of radius ``R = 1.1 R_max`` times the
half 3-sphere of quaternions (:mod:`ftrobot.workspace.sampling`), chunk by
chunk; the compiled kernel :func:`ftrobot.workspace.classify.volume_samples`
classifies each into :class:`~ftrobot.workspace.results.SampleResults`, and
:func:`ftrobot.workspace.estimate.estimate_volumes` turns the counts into
volumes. Options are in :mod:`ftrobot.workspace.options`.

The chunks run in this process, or as tasks on a Dask cluster
(``executor``, or the one :func:`chunks_on` sets): each task gets a picklable
:class:`ChunkJob` (the chain arrays, not the URDF) and classifies one chunk with
:func:`classify_chunk`; the client keeps the results (and the store, through
``on_chunk``). Sample ``i`` does not depend on the chunking, so both give the
same numbers bit for bit.
"""

from __future__ import annotations

import contextlib
import contextvars
import uuid
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

import numpy as np

from ftrobot.exceptions import InvalidOptionError, SchedulerError
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.workspace.classify import ASK_ALL, Cuts, Plan, Samples, volume_samples
from ftrobot.workspace.options import WRIST_MARGIN, VolumeOptions
from ftrobot.workspace.reach import WristReach, wrist_reach
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.sampling import workspace_samples


def wrist_cuts(wrist: WristReach | None) -> tuple[float, float]:
    """The two distances of the wrist test [m], with :data:`WRIST_MARGIN` (``inf``: no test)."""
    if wrist is None:
        return np.inf, np.inf
    return wrist.last * (1.0 + WRIST_MARGIN), wrist.second_last * (1.0 + WRIST_MARGIN)


class ChunkJob(NamedTuple):
    """Everything a chunk's classification needs, picklable (one per run of the kernel).

    Attributes:
        seed: Base seed of the sample streams.
        radius: Radius of the sampling ball [m].
        lower: Lower joint limits [rad] (restart configurations).
        upper: Upper joint limits [rad].
        restarts: Extra IK attempts per sample.
        plan: How the kernel runs the IK attempts (chain arrays, options, task).
        cuts: Distances beyond which a sample is decided without IK [m].
    """

    seed: int
    radius: float
    lower: np.ndarray
    upper: np.ndarray
    restarts: int
    plan: Plan
    cuts: Cuts


def chunk_job(
    engine: BatchEngine, r_max: float, options: VolumeOptions, wrist: WristReach | None = None
) -> ChunkJob:
    """The :class:`ChunkJob` of a run; ``wrist`` enables the wrist test (as in classify_samples)."""
    c = engine.chain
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
    radius = options.radius_factor * r_max
    return ChunkJob(options.seed, radius, c.lower, c.upper, options.restarts, plan, cuts)


def classify_chunk(
    job: ChunkJob, start: int, stop: int, asks: np.ndarray | None = None
) -> SampleResults:
    """Run the kernel on samples ``start <= i < stop`` of ``job`` (what a Dask task runs).

    Raises:
        InvalidOptionError: ``asks`` does not hold ``stop - start`` entries.
    """
    if asks is None:
        asks = np.full(stop - start, ASK_ALL, dtype=np.int8)
    asks = np.ascontiguousarray(asks, dtype=np.int8)
    if asks.shape != (stop - start,):
        raise InvalidOptionError(f"asks must hold {stop - start} entries, got {asks.shape}")
    block = workspace_samples(job.seed, start, stop, job.radius, job.lower, job.upper, job.restarts)
    out = SampleResults.empty(stop - start)
    samples = Samples(block.positions, block.rotations, block.restarts, asks)
    volume_samples(samples, job.cuts, job.plan, out.arrays)
    return out


def classify_samples(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    start: int,
    stop: int,
    wrist: WristReach | None = None,
    asks: np.ndarray | None = None,
) -> SampleResults:
    """Run the kernel on samples ``start <= i < stop`` (same result for any split).

    ``wrist`` (from :func:`ftrobot.workspace.reach.wrist_reach`) enables the
    wrist test; ``asks`` (``stop - start`` bits of
    :data:`~ftrobot.workspace.classify.ASK_POSITION` and ``ASK_POSE``; default:
    both for every sample) says what to find out about each sample.
    """
    return classify_chunk(chunk_job(engine, r_max, options, wrist), start, stop, asks)


#: The Dask client chunks run on when no ``executor`` is passed (:func:`chunks_on`).
_EXECUTOR: contextvars.ContextVar[Any | None] = contextvars.ContextVar(
    "ftrobot_chunk_executor", default=None
)


@contextlib.contextmanager
def chunks_on(client: Any | None) -> Iterator[None]:
    """Run every volume chunk in the ``with`` block on a Dask ``client`` (``None``: here).

    This reaches the chunk loops of :func:`~ftrobot.workspace.analysis.analyze` and
    :func:`~ftrobot.failure.grid.failure_analysis` without a new argument
    through every caller.
    """
    token = _EXECUTOR.set(client)
    try:
        yield
    finally:
        _EXECUTOR.reset(token)


def current_executor() -> Any | None:
    """The Dask client set by :func:`chunks_on`, or ``None`` (chunks run in this process)."""
    return _EXECUTOR.get()


def _held(value: Any) -> Any:
    """The task :func:`share_on_cluster` runs: its argument, as the task's result."""
    return value


def share_on_cluster(client: Any, value: Any, name: str) -> Any:
    """``value`` on a Dask cluster as the result of a task, for many tasks to depend on.

    Not ``client.scatter(value, broadcast=True)``: scattered data cannot be
    recomputed. The scheduler's active memory manager drops the replicas that
    no waiting task needs, so near the end of a run one worker may hold the
    only copy; if that worker dies the data is forgotten and every task that
    needs it is cancelled ("already forgotten"). A task's result is computed
    again from its spec (``value`` pickled in it) on another worker.

    Args:
        client: A ``distributed.Client``.
        value: Any picklable object.
        name: The task's key, unique on the scheduler (a run id in it).

    Returns:
        The task's future; release it when the dependent tasks are done.
    """
    return client.submit(_held, value, pure=False, key=name)


def run_volumes(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    done: dict[int, SampleResults] | None = None,
    on_chunk: Callable[[int, SampleResults], None] | None = None,
    wrist: WristReach | None = None,
    asks: np.ndarray | None = None,
    executor: Any | None = None,
) -> SampleResults:
    """Classify all samples chunk by chunk, skipping chunks already in ``done``.

    Args:
        engine: The batched engine of the arm.
        r_max: Maximum reach [m].
        options: Run options.
        done: Chunk start -> results already computed (resume).
        on_chunk: Called with ``(start, results)`` after each new chunk (saving,
            progress), in this process; on a cluster in the order chunks finish.
        wrist: Reach of the wrist points for the wrist test (computed here when
            ``options.wrist_test`` is set and it is not given).
        asks: What to find out about each of the ``options.samples`` samples
            (:func:`classify_samples`; default: position and pose of all).
        executor: A ``distributed.Client`` to run the chunks on as tasks
            (default: the one set by :func:`chunks_on`, else this process).

    Raises:
        SchedulerError: A chunk's task failed on the cluster (the chunks that
            arrived before were passed to ``on_chunk``, so a resumed run keeps them).
    """
    have = done or {}
    if options.wrist_test and wrist is None:
        wrist = wrist_reach(engine, seed=options.seed)
    elif not options.wrist_test:
        wrist = None
    if asks is not None and len(asks) != options.samples:
        raise InvalidOptionError(f"asks must hold {options.samples} entries, got {len(asks)}")
    job = chunk_job(engine, r_max, options, wrist)
    parts: dict[int, SampleResults] = {}
    todo: list[tuple[int, int]] = []
    for start in range(0, options.samples, options.chunk):
        stop = min(start + options.chunk, options.samples)
        if start in have and len(have[start]) == stop - start:
            parts[start] = have[start]
        else:
            todo.append((start, stop))
    client = executor if executor is not None else current_executor()
    if client is None:
        for start, stop in todo:
            chunk = classify_chunk(job, start, stop, None if asks is None else asks[start:stop])
            if on_chunk is not None:
                on_chunk(start, chunk)
            parts[start] = chunk
    else:
        parts.update(_run_on_cluster(client, job, todo, asks, on_chunk))
    return SampleResults.concatenate([parts[s] for s in sorted(parts)])


def _run_on_cluster(
    client: Any,
    job: ChunkJob,
    todo: list[tuple[int, int]],
    asks: np.ndarray | None,
    on_chunk: Callable[[int, SampleResults], None] | None,
) -> dict[int, SampleResults]:
    """The chunks ``todo`` as Dask tasks; results handed to ``on_chunk`` as they arrive."""
    from distributed import as_completed

    if not todo:
        return {}
    run = uuid.uuid4().hex[:12]
    shared = share_on_cluster(client, job, f"ftrobot-job-{run}")
    futures = {
        client.submit(
            classify_chunk,
            shared,
            start,
            stop,
            None if asks is None else asks[start:stop],
            pure=False,
            key=f"ftrobot-chunk-{start}-{run}",
        ): start
        for start, stop in todo
    }
    parts: dict[int, SampleResults] = {}
    try:
        for fut in as_completed(futures):
            start = futures[fut]
            try:
                chunk = fut.result()
            except Exception as e:  # a task failed too often, the scheduler was lost, ...
                first = f"{type(e).__name__}: {e}".splitlines()[0]
                raise SchedulerError(
                    f"chunk at sample {start} failed on the Dask cluster ({first}); the chunks "
                    "already saved are kept: rerun with --resume"
                ) from e
            if on_chunk is not None:
                on_chunk(start, chunk)
            parts[start] = chunk
    finally:
        for fut in futures:
            fut.release()
        shared.release()
    return parts
