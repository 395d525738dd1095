"""``ftrobot limits`` in resumable units, here or on a Dask cluster (``--store``, ``--resume``).

The study of :mod:`ftrobot.failure.limits` is cut into units, each a pure
function of the options and of the units before it, so that its numbers do
not depend on where, in which order or in how many processes the units run,
nor on an interruption:

1. the pre-failure runs of the search seed and of the validation seed
   (:func:`~ftrobot.workspace.analysis.analyze`: an analyze run store each,
   ``pre-search/`` and ``pre-fresh/``, one chunk a file);
2. per task and sample set, the evaluator's preparation: the lock grid of the
   3-D task (:func:`~ftrobot.failure.grid.failure_analysis`: a failure store
   each, ``grid-search/`` and ``grid-fresh/``, one folder a lock) or the kept
   loop configurations of the 6-D task (``units/<task>-loops-<set>.npz``);
3. each start of the search (``units/<task>-start-<k>.npz``);
4. ``W`` and ``FTW`` of each box measured on the fresh samples: the physical
   limits, each start's box and each box of the trade-off curve
   (``units/<task>-measure-<label>.npz``), and the sides that bind
   (``units/<task>-binding.npz``).

A unit is written atomically as soon as it is done (by this process, also
when it ran on a Dask worker), with the SHA-256 of the options
(:class:`~ftrobot.workspace.run_store.RunStore`'s ``units/manifest.json``);
``--resume`` reads back every unit of the same options and computes only the
rest. Each unit starts from its evaluator as prepared: the 3-D evaluator's
remembered configurations (:data:`ftrobot.failure.position_ftw.MEMORY`) are
those of the unit's own boxes, never those of another start or box, so a unit
gives the same numbers wherever it runs.

A store of another command (an analyze or failure store), a folder of other
files, or a limits store of other options is refused before any work, and
left as it is (:func:`~ftrobot.workspace.run_store.check_holds_only`, the
manifest's parameters).
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError, StoreError
from ftrobot.failure.box import JointBox, physical_box
from ftrobot.failure.box_search import (
    SearchResult,
    centred_starts,
    pattern_search,
    start_boxes,
)
from ftrobot.failure.limits import (
    LIMIT_TASKS,
    POSE_STEPS,
    POSITION_STEPS,
    LimitsOptions,
    LimitsStudy,
    Measured,
    Prepared,
    TaskLimits,
    _before,
    binding_sides,
    check_tasks_fit,
    fresh_masks,
    pre_analysis,
    prepare,
    tradeoff_box,
)
from ftrobot.failure.loop_points import LoopPoints, trace_loop_points
from ftrobot.files import make_folder
from ftrobot.workspace.analysis import Analysis, run_params
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.run_store import RunStore, check_holds_only, params_sha256
from ftrobot.workspace.volumes import share_on_cluster

#: Version of the units' layout and meaning (a store of another version is refused).
UNITS_VERSION = 1
#: The store's folder of units (a :class:`RunStore`: its manifest and ``<unit>.npz`` files).
UNITS = "units"
#: The two sample sets: the search's and the fresh one of the validation seed.
SETS = ("search", "fresh")
#: What a limits store's folder holds besides :data:`UNITS`.
PRE_FOLDERS = {s: f"pre-{s}" for s in SETS}
GRID_FOLDERS = {s: f"grid-{s}" for s in SETS}
#: Largest volume chunk on a cluster: the chunks are cut so that every worker has some.
CHUNK = 16384


def is_limits_store_entry(path: Path) -> bool:
    """Whether ``path`` (an entry of a folder) belongs in a limits store (module docstring)."""
    name = path.name
    if name.startswith(".") and name.endswith(".tmp"):
        return True
    return path.is_dir() and name in (UNITS, *PRE_FOLDERS.values(), *GRID_FOLDERS.values())


def limits_params(
    arm: ArmModel, options: LimitsOptions, ik: IKOptions | None = None
) -> dict[str, Any]:
    """Every parameter a limits store's numbers depend on (its manifest's ``params``)."""
    base = run_params(
        arm,
        VolumeOptions(samples=options.samples, seed=options.seed, restarts=options.restarts),
        ik or IKOptions(),
        options.reach_samples,
    )
    region = options.region
    return {
        "command": "limits",
        "units_version": UNITS_VERSION,
        **base,
        "samples": options.samples,
        "validation_seed": options.fresh_seed,
        "tasks": list(options.tasks),
        "starts": options.starts,
        "angle_count": options.angle_count,
        "resolution_rad": options.resolution,
        "loop_points": options.points,
        "scales": list(options.scales),
        "max_evaluations": options.max_evaluations,
        "centre": options.centre,
        "objective": options.objective,
        "failures": options.failures,
        "region": None
        if region is None
        else {
            "points": region.size,
            "sha256": params_sha256(
                {
                    "positions": region.positions.tolist(),
                    "rotations": None if region.rotations is None else region.rotations.tolist(),
                }
            ),
        },
    }


class LimitsStore:
    """The folder of a resumable ``ftrobot limits`` run (module docstring).

    Args:
        folder: The store's folder (made by :meth:`open`; its parent must exist).
        params: :func:`limits_params` of the run.
    """

    def __init__(self, folder: str | Path, params: dict[str, Any]) -> None:
        self.folder = Path(folder)
        self.params = params
        self.units = RunStore(self.folder / UNITS, params)

    def check(self) -> None:
        """Refuse another command's store, other files, or a limits store of other options.

        Raises:
            StoreError: What is refused, in one line; nothing is changed.
        """
        if self.folder.exists() and not self.folder.is_dir():
            raise StoreError(f"store {self.folder} is a file, not a folder; use another --store")
        check_holds_only(self.folder, is_limits_store_entry, "a limits store")
        try:
            self.units.read_manifest()
        except StoreError as e:
            text = str(e).replace(f"store {self.units.folder} ", f"the limits store {self.folder} ")
            raise StoreError(text) from e

    def open(self) -> None:
        """Make the folder and write the manifest unless it is there (after :meth:`check`)."""
        make_folder(self.folder)
        if self.units.read_manifest() is None:
            self.units.write_manifest({"command": "limits"})

    def pre(self, which: str) -> Path:
        """The analyze run store of a sample set's pre-failure run."""
        return self.folder / PRE_FOLDERS[which]

    def grid(self, which: str) -> Path:
        """The failure store of a sample set's lock grid."""
        return self.folder / GRID_FOLDERS[which]

    def load(self, name: str) -> dict[str, np.ndarray] | None:
        """A saved unit's arrays, checked against the manifest's SHA-256 (``None``: not saved)."""
        return self.units.load_arrays(name)

    def save(self, name: str, arrays: dict[str, np.ndarray]) -> None:
        """Save a unit atomically."""
        self.units.save_arrays(name, arrays)


def checked_store(
    folder: str | Path | None,
    arm: ArmModel,
    options: LimitsOptions,
    resume: bool = False,
    ik: IKOptions | None = None,
) -> LimitsStore | None:
    """The ``--store`` of a run, checked before any work (``None``: no store).

    Raises:
        InvalidOptionError: ``--resume`` without a store.
        StoreError: Another command's store, other files, or a limits store of
            other options (:meth:`LimitsStore.check`).
        OutputPathError: The folder cannot be made (its parent is missing).
    """
    from ftrobot.files import check_output_folder

    if folder is None:
        if resume:
            raise InvalidOptionError("--resume needs --store DIR, the store to resume")
        return None
    store = LimitsStore(folder, limits_params(arm, options, ik))
    store.check()
    check_output_folder(folder)  # the folder may be made, its parent must exist
    return store


def _text(data: Any) -> np.ndarray:
    return np.array(json.dumps(data, sort_keys=True))


def _json(array: np.ndarray) -> Any:
    return json.loads(str(array))


@dataclass(frozen=True)
class Job:
    """One unit: ``fn(shared, *args)``, saved as ``encode(result)``, read with ``decode``."""

    name: str
    fn: Callable[..., Any]
    shared: Any
    args: tuple[Any, ...]
    encode: Callable[[Any], dict[str, np.ndarray]]
    decode: Callable[[dict[str, np.ndarray]], Any]


class Runner:
    """Runs units here or on a Dask client, saving each in the store as it is done.

    Every result goes through its encoding (``decode(encode(result))``), so a
    unit computed now and one read back from the store are the same numbers.

    Args:
        store: Where units are saved (``None``: memory only).
        resume: Read back the units already saved.
        client: A ``distributed.Client`` (``None``: this process).
        stage: Called with a line per stage.
    """

    def __init__(
        self,
        store: LimitsStore | None = None,
        resume: bool = False,
        client: Any | None = None,
        stage: Callable[[str], None] | None = None,
    ) -> None:
        self.store = store
        self.resume = resume
        self.client = client
        self.stage = stage or (lambda text: None)
        self.reused = 0
        self.computed = 0

    def run(self, jobs: Sequence[Job]) -> dict[str, Any]:
        """Every job's result by name (the saved ones read back with ``resume``)."""
        out: dict[str, Any] = {}
        todo = []
        for job in jobs:
            store = self.store if self.resume else None
            saved = store.load(job.name) if store is not None else None
            if store is not None and saved is not None:
                try:
                    out[job.name] = job.decode(saved)
                except (KeyError, ValueError, TypeError) as e:
                    raise StoreError(
                        f"resume file {store.units.arrays_path(job.name)} is not the unit it "
                        f"names ({e}); delete that file to recompute it"
                    ) from e
                self.reused += 1
            else:
                todo.append(job)

        def done(job: Job, result: Any) -> None:
            arrays = job.encode(result)
            if self.store is not None:
                self.store.save(job.name, arrays)
            out[job.name] = job.decode(arrays)
            self.computed += 1

        if self.client is None or len(todo) == 0:
            for job in todo:
                done(job, job.fn(job.shared, *job.args))
        else:
            self._on_cluster(todo, done)
        return out

    def _on_cluster(self, todo: list[Job], done: Callable[[Job, Any], None]) -> None:
        from distributed import as_completed

        from ftrobot.exceptions import SchedulerError

        client: Any = self.client
        run = uuid.uuid4().hex[:12]
        shared_futures: dict[int, Any] = {}
        for job in todo:
            if id(job.shared) not in shared_futures:
                name = f"ftrobot-limits-shared-{len(shared_futures)}-{run}"
                shared_futures[id(job.shared)] = share_on_cluster(client, job.shared, name)
        futures = {
            client.submit(
                job.fn,
                shared_futures[id(job.shared)],
                *job.args,
                pure=False,
                key=f"ftrobot-limits-{job.name}-{run}",
            ): job
            for job in todo
        }
        try:
            for fut in as_completed(futures):
                job = futures[fut]
                try:
                    result = fut.result()
                except Exception as e:  # a task failed too often, the scheduler was lost, ...
                    first = f"{type(e).__name__}: {e}".splitlines()[0]
                    raise SchedulerError(
                        f"the unit {job.name} failed on the Dask cluster ({first}); the units "
                        "already saved are kept: rerun with --resume"
                    ) from e
                done(job, result)
        finally:
            for fut in futures:
                fut.release()
            for shared in shared_futures.values():
                shared.release()


def fresh(evaluator: Any) -> Any:
    """A copy of an evaluator without the configurations its earlier boxes found.

    The 3-D evaluator remembers the box IK's configurations
    (:class:`~ftrobot.failure.position_ftw.PositionFTW`); a unit starts from
    none, so its numbers are the same wherever and after whatever it runs.
    The 6-D evaluator keeps no state (the copy is shallow: no array is copied).
    """
    if evaluator is None:
        return None
    out = copy.copy(evaluator)
    if hasattr(out, "found"):
        out.found = None
    return out


def memory_of(evaluator: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The configurations a 3-D evaluator's boxes found, and its next slots (``None``: none)."""
    found = getattr(evaluator, "found", None)
    if found is None:
        return None
    return found.copy(), evaluator._slot.copy()


def with_memory(evaluator: Any, memory: tuple[np.ndarray, np.ndarray] | None) -> Any:
    """:func:`fresh` ``evaluator`` holding ``memory`` (:func:`memory_of`) as its own."""
    out = fresh(evaluator)
    if out is not None and memory is not None:
        out.found, out._slot = memory[0].copy(), memory[1].copy()
    return out


# --- the units -------------------------------------------------------------------------


def _loops(pre: Analysis, arm: ArmModel, points: int, ik: IKOptions | None) -> LoopPoints:
    from ftrobot.kinematics.engine import BatchEngine

    return trace_loop_points(BatchEngine(arm, ik), pre.r_max, pre.options, pre.results, points)


def _encode_loops(p: LoopPoints) -> dict[str, np.ndarray]:
    return {
        "samples": np.int64(p.samples),
        "sample": p.sample,
        "q": p.q,
        "count": p.count,
        "recorded": p.recorded,
        "lo": p.lo,
        "hi": p.hi,
        "stop": p.stop,
        "seconds": np.float64(p.seconds),
    }


def _decode_loops(a: dict[str, np.ndarray]) -> LoopPoints:
    n = a["lo"].shape[1] if a["lo"].ndim == 2 else 0
    if a["q"].ndim != 3 or a["q"].shape[2] != n or a["q"].dtype != np.float32:
        raise ValueError("its configurations are not a loops x points x joints float32 array")
    return LoopPoints(
        int(a["samples"]),
        a["sample"].astype(np.int64),
        a["q"],
        a["count"].astype(np.int64),
        a["recorded"].astype(np.int64),
        a["lo"].astype(float),
        a["hi"].astype(float),
        a["stop"].astype(np.int64),
        float(a["seconds"]),
    )


@dataclass(frozen=True)
class Start:
    """One start of the search: its result, the objective value it ranked by, and the
    configurations its 3-D evaluator found (:func:`memory_of`; the sides that bind and the
    region's counts go on from the best start's)."""

    result: SearchResult
    value: int
    memory: tuple[np.ndarray, np.ndarray] | None = None


def _search_start(
    shared: tuple[Prepared, Any],
    state: Any,
    steps: Sequence[int],
    max_evaluations: int,
    symmetric: bool,
) -> Start:
    """The compass search from one start (:func:`ftrobot.failure.box_search.pattern_search`).

    The objective is ``|FTW(B)|`` (or the region's points in FTW(B)), ties of
    a 0 count broken by how near the nearest point is to ``FTW(B)``.
    """
    prep, region_ftw = shared
    lat = prep.lattice
    region = fresh(region_ftw)
    target = region if region is not None else fresh(prep.evaluator)
    n = lat.n
    big = (n + 2) * (int(target.samples) + 1) + 1

    def value(box: JointBox) -> int:
        count = int(target.ftw_count(box))
        if region is not None:
            return count * big + int(region.partial_score(box))
        return count * big if count else int(target.partial_score(box))

    end, best, evaluations = pattern_search(value, lat, state, steps, max_evaluations, symmetric)
    box = lat.box(end)
    # the count it maximised (the tie-break is not part of it)
    result = SearchResult(lat.box(state), box, int(target.ftw_count(box)), evaluations)
    return Start(result, int(best), memory_of(target))


def _encode_start(s: Start) -> dict[str, np.ndarray]:
    r = s.result
    return {
        "start_lower": r.start.lower,
        "start_upper": r.start.upper,
        "lower": r.box.lower,
        "upper": r.box.upper,
        "count": np.int64(r.count),
        "evaluations": np.int64(r.evaluations),
        "value": np.array(str(s.value)),
        **({} if s.memory is None else {"memory_found": s.memory[0], "memory_slot": s.memory[1]}),
    }


def _start_decoder(physical: JointBox, start: JointBox) -> Callable[[dict[str, np.ndarray]], Start]:
    def decode(a: dict[str, np.ndarray]) -> Start:
        sb = physical.with_sides(a["start_lower"], a["start_upper"])
        if not (np.array_equal(sb.lower, start.lower) and np.array_equal(sb.upper, start.upper)):
            raise ValueError("it starts from another box")
        box = physical.with_sides(a["lower"], a["upper"])
        result = SearchResult(sb, box, int(a["count"]), int(a["evaluations"]))
        memory = None
        if "memory_found" in a:
            found, slot = a["memory_found"], a["memory_slot"]
            if found.ndim != 3 or slot.shape != found.shape[:1] or slot.dtype.kind not in "iu":
                raise ValueError("its remembered configurations are malformed")
            memory = (found.astype(float), slot.astype(np.int64))
        return Start(result, int(str(a["value"])), memory)

    return decode


def _measure(
    prep: Prepared, boxes: Sequence[JointBox], keep: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """``|W(B)|`` and ``|FTW(B)|`` of each box (``boxes x 2``), in order, on one evaluator,
    and the per-sample masks ``W``, ``FTW`` of the first ``keep`` boxes (``2 keep x N``).

    The order is fixed (the physical limits, each start's box best first, the
    trade-off boxes), so the 3-D evaluator's remembered configurations, and
    with them the counts, are the same wherever the unit runs.
    """
    ev = fresh(prep.evaluator)
    out = np.zeros((len(boxes), 2), np.int64)
    masks = np.zeros((2 * min(keep, len(boxes)), prep.pre.options.samples), bool)
    for k, box in enumerate(boxes):
        got = ev.count_box(box)
        w, ftw = (got.w, got.ftw) if prep.task == "pose" else got
        out[k] = (np.count_nonzero(w), np.count_nonzero(ftw))
        if k < keep:
            masks[2 * k], masks[2 * k + 1] = w, ftw
    return out, masks


def _boxes_arrays(boxes: Sequence[JointBox]) -> dict[str, np.ndarray]:
    return {
        "lower": np.array([b.lower for b in boxes]),
        "upper": np.array([b.upper for b in boxes]),
    }


def _check_boxes(a: dict[str, np.ndarray], boxes: Sequence[JointBox]) -> None:
    want = _boxes_arrays(boxes)
    if not all(np.array_equal(a[k], want[k]) for k in want):
        raise ValueError("it was measured on other boxes")


def _measure_codec(
    boxes: Sequence[JointBox],
) -> tuple[Callable[[Any], dict[str, np.ndarray]], Callable[[dict[str, np.ndarray]], Any]]:
    def encode(got: tuple[np.ndarray, np.ndarray]) -> dict[str, np.ndarray]:
        counts, masks = got
        return {
            **_boxes_arrays(boxes),
            "counts": np.asarray(counts, np.int64),
            "masks": np.asarray(masks, bool),
        }

    def decode(a: dict[str, np.ndarray]) -> tuple[list[tuple[int, int]], np.ndarray | None]:
        _check_boxes(a, boxes)
        counts = a["counts"]
        if counts.shape != (len(boxes), 2) or counts.dtype.kind not in "iu":
            raise ValueError("its counts are not two per box")
        masks = a.get("masks")  # absent in a unit saved before the masks were kept
        if masks is not None:
            rows = masks.shape[0] if masks.ndim == 2 else -1
            if masks.dtype != bool or rows % 2 or not 0 <= rows <= 2 * len(boxes):
                raise ValueError("its masks are not two rows per box")
            sums = masks.sum(axis=1).reshape(-1, 2)
            if not np.array_equal(sums, counts[: len(sums)]):
                raise ValueError("its masks do not hold its counts")
        return [(int(w), int(f)) for w, f in counts], masks

    return encode, decode


def _binding(
    prep: Prepared, best: JointBox, memory: tuple[np.ndarray, np.ndarray] | None
) -> tuple[tuple[dict[str, Any], ...], tuple[int, int]]:
    """The sides that bind ``best`` and ``|FTW|`` of the physical limits and of ``best``.

    On the search's samples, the evaluator holding what the best start's found (``memory``).
    """
    ev = with_memory(prep.evaluator, memory)
    local = replace(prep, evaluator=ev)
    count = int(ev.ftw_count(best))
    binding = binding_sides(local, prep.lattice.nearest(best), count)
    return binding, (int(ev.ftw_count(prep.lattice.physical)), count)


def _binding_codec(
    best: JointBox,
) -> tuple[Callable[[Any], dict[str, np.ndarray]], Callable[[dict[str, np.ndarray]], Any]]:
    def encode(got: tuple[tuple[dict[str, Any], ...], tuple[int, int]]) -> dict[str, np.ndarray]:
        return {
            **_boxes_arrays([best]),
            "binding": _text(list(got[0])),
            "counts": np.array(got[1], np.int64),
        }

    def decode(a: dict[str, np.ndarray]) -> tuple[tuple[dict[str, Any], ...], tuple[int, int]]:
        _check_boxes(a, [best])
        phys, opt = (int(x) for x in a["counts"])
        return tuple(_json(a["binding"])), (phys, opt)

    return encode, decode


def _measured(prep: Prepared, counts: tuple[int, int]) -> Measured:
    n = prep.pre.options.samples
    w, ftw = counts
    return Measured(prep.volume("W", np.arange(n) < w), prep.volume("FTW", np.arange(n) < ftw))


def _identity(x: Any) -> Any:
    return x


# --- the study ------------------------------------------------------------------------


def cluster_chunk(client: Any | None, samples: int) -> int:
    """Samples per volume chunk: :data:`CHUNK`, cut on a cluster so that each worker has two.

    The chunking does not change a number (sample ``i`` does not depend on it).
    """
    if client is None:
        return CHUNK
    workers = max(sum(client.nthreads().values()), 1)
    return max(1, min(CHUNK, math.ceil(samples / (2 * workers))))


def task_study(
    runner: Runner,
    arm: ArmModel,
    search_set: Prepared,
    fresh_set: Prepared,
    options: LimitsOptions,
    region: Any = None,
) -> TaskLimits:
    """Search on ``search_set``, measure on ``fresh_set``, unit by unit (module docstring)."""
    task = search_set.task
    t0 = time.perf_counter()
    lat = search_set.lattice
    phys = physical_box(arm)
    symmetric = options.centre == "design"
    if symmetric:
        states = centred_starts(lat, arm.design_q, options.starts, options.seed)
    else:
        states = [lat.full(), *start_boxes(lat, arm.design_q, options.starts - 1, options.seed)]
    states = states[: options.starts]
    steps = POSE_STEPS if task == "pose" else POSITION_STEPS
    shared = (search_set, region)
    runner.stage(f"{task}: search from {len(states)} starts")
    got = runner.run(
        [
            Job(
                f"{task}-start-{k}",
                _search_start,
                shared,
                (state, steps, options.max_evaluations, symmetric),
                _encode_start,
                _start_decoder(phys, lat.box(state)),
            )
            for k, state in enumerate(states)
        ]
    )
    starts = [got[f"{task}-start-{k}"] for k in range(len(states))]
    # best first (ties: the wider box first), as box_search.search ranks
    order = sorted(
        range(len(starts)),
        key=lambda k: (-starts[k].value, -float(np.sum(starts[k].result.box.width))),
    )
    results = [starts[k].result for k in order]
    best = results[0]
    t1 = time.perf_counter()

    boxes: dict[str, JointBox] = {"physical": phys}
    for k in order:
        boxes[f"start-{k}"] = starts[k].result.box
    scales = []
    for s in options.scales:
        box = tradeoff_box(best.box, phys, s)
        if fresh_set.task == "position":
            box = fresh_set.lattice.box(fresh_set.lattice.outward(box))
        label = f"scale-{float(s):g}"
        boxes[label] = box
        scales.append((float(s), label))
    runner.stage(f"{task}: {len(boxes)} boxes on the fresh samples, the binding sides")
    memory = starts[order[0]].memory
    listed = list(boxes.values())
    got = runner.run(
        [
            Job(f"{task}-measure", _measure, fresh_set, (listed,), *_measure_codec(listed)),
            Job(
                f"{task}-binding",
                _binding,
                search_set,
                (best.box, memory if region is None else None),
                *_binding_codec(best.box),
            ),
        ]
    )
    listed_counts, masks = got[f"{task}-measure"]
    counts = dict(zip(boxes, listed_counts, strict=True))
    measured = {label: _measured(fresh_set, counts[label]) for label in boxes}
    binding, search_counts = got[f"{task}-binding"]
    physical = measured["physical"]
    optimised = measured[f"start-{order[0]}"]
    per_start = tuple((starts[k].result, measured[f"start-{k}"].ftw) for k in order)
    b = optimised.ftw
    agree = all(
        abs(f.percent - b.percent) <= 2.0 * math.hypot(f.percent_stderr, b.percent_stderr)
        for _, f in per_start
    )
    tradeoff = tuple((s, boxes[label], measured[label]) for s, label in scales)
    t2 = time.perf_counter()
    region_out = None
    if region is not None and options.region is not None:
        r = with_memory(region, memory)  # as the best start left it
        optimised_points = int(r.ftw_count(best.box))
        region_out = {
            "file": str(options.region.path),
            "points": options.region.size,
            "reached": int(np.count_nonzero(_before(fresh(region)))),
            "physical": int(r.ftw_count(phys)),
            "optimised": optimised_points,
            "complete": bool(optimised_points == options.region.size),
        }
    return TaskLimits(
        task,
        best.box,
        physical,
        optimised,
        search_counts,
        per_start,
        tradeoff,
        binding,
        agree,
        {
            "prepare_search": search_set.seconds,
            "prepare_fresh": fresh_set.seconds,
            "search": t1 - t0,
            "measure": t2 - t1,
        },
        region_out,
        fresh_masks(fresh_set, masks) if masks is not None and len(masks) == 4 else None,
    )


def run_study(
    arm: ArmModel,
    options: LimitsOptions,
    *,
    ik: IKOptions | None = None,
    on_stage: Callable[[str], None] | None = None,
    store: LimitsStore | None = None,
    resume: bool = False,
    client: Any | None = None,
) -> LimitsStudy:
    """The artificial-limit study in units (module docstring); :func:`.limits.limits_study`.

    Args:
        arm: The arm.
        options: The study's options.
        ik: IK options of the batched engine.
        on_stage: Called with a line per stage.
        store: Where the units are saved (checked with :meth:`LimitsStore.check`
            by the caller; opened here).
        resume: Read back the units already in ``store``.
        client: A ``distributed.Client`` to run the units and the volume chunks on.

    Raises:
        InvalidOptionError: The 6-D task of an arm without 7 joints, a region
            outside the R_max sphere.
        StoreError: A saved unit is corrupt or of other options.
    """
    from ftrobot.failure.region import check_region, region_pose_ftw, region_position_ftw
    from ftrobot.workspace.volumes import chunks_on

    check_tasks_fit(arm, options.tasks)
    t0 = time.perf_counter()

    def stage(text: str) -> None:
        if on_stage is not None:
            on_stage(text)

    runner = Runner(store, resume, client, stage)
    if store is not None:
        store.open()
    chunk = cluster_chunk(client, options.samples)
    with chunks_on(client) if client is not None else contextlib.nullcontext():
        stage(f"pre-failure runs (seeds {options.seed} and {options.fresh_seed})")
        pre = {}
        for which, seed in zip(SETS, (options.seed, options.fresh_seed), strict=True):
            pre[which] = pre_analysis(
                arm,
                options,
                seed,
                ik,
                store=store.pre(which) if store is not None else None,
                resume=resume,
                chunk=chunk,
            )
            if which == "search" and options.region is not None:
                for task in options.tasks:  # before any other work
                    check_region(options.region, pre[which].r_max, task)
        out: dict[str, TaskLimits | None] = {t: None for t in LIMIT_TASKS}
        for task in LIMIT_TASKS:
            if task not in options.tasks:
                continue
            stage(f"{task}: preparing both sample sets")
            prepared: dict[str, Prepared] = {}
            if task == "pose":
                t1 = time.perf_counter()
                loops = runner.run(
                    [
                        Job(
                            f"pose-loops-{which}",
                            _loops,
                            pre[which],
                            (arm, options.points, ik),
                            _encode_loops,
                            _decode_loops,
                        )
                        for which in SETS
                    ]
                )
                took = (time.perf_counter() - t1) / 2
                for which in SETS:
                    p = prepare(
                        arm, task, pre[which], options, ik, points=loops[f"pose-loops-{which}"]
                    )
                    prepared[which] = replace(p, seconds=p.seconds + took)
            else:
                for which in SETS:
                    prepared[which] = prepare(
                        arm,
                        task,
                        pre[which],
                        options,
                        ik,
                        grid_store=store.grid(which) if store is not None else None,
                        resume=resume,
                    )
            region: Any = None
            if options.region is not None:
                stage(f"{task}: the region's {options.region.size} points")
                if task == "pose":
                    region = region_pose_ftw(
                        arm, options.region, options.restarts, options.seed, options.points, ik
                    )
                else:
                    region = region_position_ftw(
                        arm, options.region, options.restarts, options.seed, options.angle_count, ik
                    )
            out[task] = task_study(
                runner, arm, prepared["search"], prepared["fresh"], options, region
            )
    if store is not None:
        stage(
            f"{runner.reused} units read back from {store.folder}, {runner.computed} computed"
            if resume
            else f"{runner.computed} units saved in {store.folder}"
        )
    return LimitsStudy(arm.name, options, out, time.perf_counter() - t0)


__all__ = [
    "CHUNK",
    "GRID_FOLDERS",
    "PRE_FOLDERS",
    "UNITS",
    "UNITS_VERSION",
    "Job",
    "LimitsStore",
    "Runner",
    "checked_store",
    "cluster_chunk",
    "fresh",
    "is_limits_store_entry",
    "limits_params",
    "memory_of",
    "run_study",
    "task_study",
    "with_memory",
]
