"""Artificial joint limits that maximise the failure-tolerant workspace (``ftrobot limits``).

Definitions (``docs/limits.md``): a box ``B = prod_f [a_f, b_f]`` inside the
physical limits (:mod:`ftrobot.failure.box`); the pre-failure workspace
``W(B)``, what the arm reaches with ``q`` in ``B``; ``x`` survives the lock
``(f, theta)`` when the arm with joint ``f`` locked at ``theta`` reaches ``x``
with its other joints anywhere in their physical ranges; and

.. math:: FTW(B) = \\{x \\in W(B) : x \\text{ survives } (f, \\theta)\\;
          \\forall f, \\; \\forall \\theta \\in [a_f, b_f]\\}.

With ``B`` the physical limits, ``FTW(B)`` is the guaranteed workspace of
``ftrobot failure``. Each task has its own evaluator: the 6-D task from the
traced self-motion loops, on the continuum of lock angles
(:mod:`ftrobot.failure.pose_ftw`); the 3-D task from the locked arm's IK on a
lock grid and a box-clamped position IK (:mod:`ftrobot.failure.position_ftw`).

The study (:func:`limits_study`), per task:

1. prepare the evaluator on ``N`` samples of the search seed;
2. search (:mod:`ftrobot.failure.box_search`) from several starts for the
   box that maximises ``|FTW(B)|`` on those samples;
3. measure ``W`` and ``FTW`` of the physical limits, of the best box, of every
   start's box and of the trade-off boxes on ``N`` **fresh samples** of
   another seed (the validation seed), which the search never saw: the best
   of many boxes on one sample set is biased up on that set, not on another.

Every measure is Eq. (11) (position) or Eq. (12) (pose) as a
:class:`~ftrobot.workspace.estimate.VolumeEstimate`, in % of the ``R_max``
sphere with its binomial error and Clopper-Pearson interval.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.box import JointBox, physical_box
from ftrobot.failure.box_search import (
    SearchResult,
    SideLattice,
    centred_starts,
    search,
    start_boxes,
    uniform_lattice,
)
from ftrobot.failure.grid import FailureOptions, failure_analysis
from ftrobot.failure.loop_points import DEFAULT_POINTS, LoopPoints, trace_loop_points
from ftrobot.failure.pose_ftw import PoseFTW, pose_volume
from ftrobot.failure.position_ftw import PositionFTW, position_volume
from ftrobot.failure.region import (
    Region,
    check_region,
    region_pose_ftw,
    region_position_ftw,
)
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.estimate import VolumeEstimate
from ftrobot.workspace.options import VolumeOptions

#: The tasks of ``ftrobot limits --task``.
LIMIT_TASKS = ("position", "pose")
#: Where the box's centre may lie (``--centre``).
CENTRES = ("free", "design")
#: The objectives of ``--objective``.
OBJECTIVES = ("volume", "region")
#: Lattice of the 6-D search: a side moves by multiples of this [rad].
DEFAULT_RESOLUTION = math.radians(2.0)
#: Step sizes (lattice steps) of the 6-D search, then of the 3-D search on the lock grid.
POSE_STEPS = (32, 16, 8, 4, 2, 1)
POSITION_STEPS = (4, 2, 1)
#: Scales of the trade-off curve: 0..1 shrinks the best box about its centre to a point,
#: 1..2 grows it to the physical limits (:func:`tradeoff_box`).
DEFAULT_SCALES = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0)


class Evaluator(Protocol):
    """What the search and the study ask of a task's evaluator."""

    samples: int

    def ftw_count(self, box: JointBox) -> int:
        """``|FTW(B)|``."""

    def count_box(self, box: JointBox, with_w: bool = True) -> Any:
        """``W(B)`` and ``FTW(B)`` per sample."""


@dataclass(frozen=True)
class LimitsOptions:
    """Options of :func:`limits_study`.

    Attributes:
        tasks: ``"position"`` and/or ``"pose"``.
        samples: Samples ``N`` per sample set (search and validation alike).
        seed: Seed of the search's samples.
        validation_seed: Seed of the fresh samples (``None``: ``seed + 1``).
        restarts: Extra IK attempts per sample (as ``analyze --restarts``).
        starts: Starts of the search.
        angle_count: Lock angles per joint of the 3-D grid (:func:`.grid.lock_angles`).
        resolution: Lattice of the 6-D search [rad].
        points: Configurations kept per traced loop (:mod:`ftrobot.failure.loop_points`).
        reach_samples: Random joint vectors for R_max.
        scales: Scales of the trade-off curve.
        max_evaluations: Most distinct boxes one start evaluates.
        centre: ``"free"`` (each side moves on its own) or ``"design"`` (every
            box centred at the design point; the search moves both sides of a
            joint together).
        objective: ``"volume"`` (the FTW volume on the search's samples) or
            ``"region"`` (the share of :attr:`region`'s points in FTW(B),
            :mod:`ftrobot.failure.region`).
        region: The region of the ``"region"`` objective.
        failures: 1, or 2: the position task's search maximises the two-failure
            FTW2(B) (:mod:`ftrobot.failure.pair_limits`; position task only, volume objective).
    """

    tasks: tuple[str, ...] = LIMIT_TASKS
    samples: int = 20_000
    seed: int = 0
    validation_seed: int | None = None
    restarts: int = 10
    starts: int = 4
    angle_count: int = 12
    resolution: float = DEFAULT_RESOLUTION
    points: int = DEFAULT_POINTS
    reach_samples: int = 1_000_000
    scales: tuple[float, ...] = DEFAULT_SCALES
    max_evaluations: int = 5000
    centre: str = "free"
    objective: str = "volume"
    region: Region | None = None
    failures: int = 1

    def __post_init__(self) -> None:
        if self.failures not in (1, 2):
            raise InvalidOptionError(f"--failures is 1 or 2, got {self.failures}")
        if self.failures == 2 and tuple(self.tasks) != ("position",):
            raise InvalidOptionError(
                "--failures 2 is the 3-D task only (two locked joints leave a 7-joint arm 5 "
                "joints for the 6 pose coordinates, a set of poses of measure zero): use "
                "--task position"
            )
        if self.failures == 2 and self.objective != "volume":
            raise InvalidOptionError(
                "--failures 2 maximises the FTW2 volume; --objective region is for one failure"
            )
        if self.objective not in OBJECTIVES:
            raise InvalidOptionError(f"--objective is 'volume' or 'region', got {self.objective!r}")
        if (self.objective == "region") != (self.region is not None):
            raise InvalidOptionError("--objective region needs --region FILE, and only it")
        if self.centre not in CENTRES:
            raise InvalidOptionError(f"--centre is 'design' or 'free', got {self.centre!r}")
        if not self.tasks or any(t not in LIMIT_TASKS for t in self.tasks):
            raise InvalidOptionError(
                f"limit tasks are 'position' and/or 'pose', got {list(self.tasks)}"
            )
        if self.samples < 1 or self.starts < 1 or self.restarts < 0:
            raise InvalidOptionError("samples and starts must be >= 1, restarts >= 0")
        if not 2 <= self.angle_count <= 360:
            raise InvalidOptionError(
                f"lock angles per joint must be between 2 and 360, got {self.angle_count}"
            )
        if not (math.isfinite(self.resolution) and 0 < self.resolution <= math.pi / 2):
            raise InvalidOptionError("the search resolution must be in (0, 90] deg")
        if self.validation_seed is not None and self.validation_seed == self.seed:
            raise InvalidOptionError(
                "the validation seed must differ from the search seed (fresh samples)"
            )

    @property
    def fresh_seed(self) -> int:
        """The validation seed."""
        return self.seed + 1 if self.validation_seed is None else self.validation_seed


def pre_analysis(
    arm: ArmModel,
    options: LimitsOptions,
    seed: int,
    ik: IKOptions | None = None,
    *,
    store: Path | None = None,
    resume: bool = False,
    chunk: int | None = None,
) -> Analysis:
    """The pre-failure run of one sample set (both tasks' flags; 6-D task K).

    ``store``: its analyze run store (``resume``: reuse its chunks); ``chunk``:
    samples per chunk (no number depends on it).
    """
    opts = VolumeOptions(
        samples=options.samples,
        seed=seed,
        restarts=options.restarts,
        task="pose" if arm.n >= 7 else "position",
    )
    if chunk is not None:
        opts = replace(opts, chunk=chunk)
    return analyze(
        arm, opts, reach_samples=options.reach_samples, ik=ik, store=store, resume=resume
    )


@dataclass
class Prepared:
    """A task's evaluator on one sample set, with the lattice the search moves on.

    Attributes:
        task: ``"position"`` or ``"pose"``.
        pre: The pre-failure run.
        evaluator: :class:`PoseFTW` or :class:`PositionFTW`.
        lattice: The sides' lattice.
        seconds: Wall time of the preparation [s].
    """

    task: str
    pre: Analysis
    evaluator: Any
    lattice: SideLattice
    seconds: float

    def volume(self, name: str, mask: np.ndarray) -> VolumeEstimate:
        """Eq. (11) or (12) of ``mask`` on this sample set."""
        fn = pose_volume if self.task == "pose" else position_volume
        return fn(name, mask, self.pre.r_max, self.pre.options.radius_factor)

    def measure(self, box: JointBox) -> Measured:
        """``W(B)`` and ``FTW(B)`` of ``box`` on this sample set."""
        got = self.evaluator.count_box(box)
        w, ftw = (got.w, got.ftw) if self.task == "pose" else got
        return Measured(self.volume("W", w), self.volume("FTW", ftw))


def prepare(
    arm: ArmModel,
    task: str,
    pre: Analysis,
    options: LimitsOptions,
    ik: IKOptions | None = None,
    *,
    points: LoopPoints | None = None,
    grid_store: Path | None = None,
    resume: bool = False,
) -> Prepared:
    """The evaluator of ``task`` on ``pre``'s samples.

    ``points``: the 6-D task's loop configurations, if already traced;
    ``grid_store``: the 3-D task's lock grid's failure store (``resume``: reuse it).

    Raises:
        InvalidOptionError: The 6-D task of an arm without 7 joints.
    """
    t0 = time.perf_counter()
    phys = physical_box(arm)
    if task == "pose":
        if arm.n != 7:
            raise InvalidOptionError(
                f"the 6-D task traces self-motion loops: it needs 7 joints, {arm.name} has {arm.n}"
            )
        if points is None:
            engine = BatchEngine(arm, ik)
            points = trace_loop_points(engine, pre.r_max, pre.options, pre.results, options.points)
        evaluator: Any = PoseFTW(arm, points)
        lattice = uniform_lattice(phys, options.resolution)
    else:
        grid = failure_analysis(
            arm,
            pre=pre,
            failure=FailureOptions(tasks=("position",), angle_count=options.angle_count),
            reach_samples=options.reach_samples,
            ik=ik,
            store=grid_store,
            resume=resume,
        )
        evaluator = PositionFTW(arm, pre, grid, ik)
        lattice = SideLattice(phys, [evaluator.grid_of(j) for j in range(1, arm.n + 1)])
    return Prepared(task, pre, evaluator, lattice, time.perf_counter() - t0)


@dataclass(frozen=True)
class Measured:
    """``W(B)`` and ``FTW(B)`` of one box on one sample set (% of the R_max sphere)."""

    w: VolumeEstimate
    ftw: VolumeEstimate

    def to_dict(self) -> dict[str, Any]:
        """``{"W": M, "FTW": M}``, each a measure object as in ``analyze --json``."""
        return {"W": self.w.to_dict(), "FTW": self.ftw.to_dict()}


def tradeoff_box(best: JointBox, physical: JointBox, scale: float) -> JointBox:
    """The trade-off box at ``scale``: ``0..1`` the best box shrunk to its centre, ``1..2`` grown.

    Growing moves a limited joint's sides linearly to its physical limits and
    widens a full-turn joint's arc about its centre to the whole circle, so
    every box of the curve holds the one before it.
    """
    if scale <= 1.0:
        return best.scaled(max(scale, 0.0))
    t = min(scale - 1.0, 1.0)
    c = best.centre
    half = 0.5 * best.width
    grown_half = half + t * (math.pi - half)
    lo = np.where(best.wraps, c - grown_half, best.lower + t * (physical.lower - best.lower))
    hi = np.where(best.wraps, c + grown_half, best.upper + t * (physical.upper - best.upper))
    if t >= 1.0:
        return physical
    return best.with_sides(lo, hi).normalised()


#: The membership classes of a fresh sample in a box's workspaces (:meth:`FreshMasks.classes`).
MEMBERSHIP = ("outside W", "W only", "FTW")


@dataclass(frozen=True)
class FreshMasks:
    """Per fresh sample: where it is and whether it lies in ``W`` and ``FTW`` of two boxes.

    The masks are those the study counted (the same evaluator calls), so
    their sums are the counts of :attr:`TaskLimits.physical` and
    :attr:`TaskLimits.optimised`.

    Attributes:
        positions: Target positions [m] (``N x 3``; of a pose sample, its position).
        radius: Radius of the sampled sphere [m].
        r_max: Maximum reach [m].
        w_physical: ``W`` of the physical limits.
        ftw_physical: ``FTW`` of the physical limits.
        w_optimised: ``W(B*)``.
        ftw_optimised: ``FTW(B*)``.
    """

    positions: np.ndarray
    radius: float
    r_max: float
    w_physical: np.ndarray
    ftw_physical: np.ndarray
    w_optimised: np.ndarray
    ftw_optimised: np.ndarray

    def classes(self, box: str) -> np.ndarray:
        """Per sample, its index in :data:`MEMBERSHIP` for ``box`` (``"physical"`` or
        ``"optimised"``): 0 outside ``W``, 1 in ``W`` only, 2 in ``FTW``."""
        if box not in ("physical", "optimised"):
            raise ValueError(f"box is 'physical' or 'optimised', got {box!r}")
        w = np.asarray(getattr(self, f"w_{box}"), bool)
        ftw = np.asarray(getattr(self, f"ftw_{box}"), bool)
        return np.where(ftw, 2, np.where(w, 1, 0))


def fresh_masks(prep: Prepared, masks: np.ndarray) -> FreshMasks:
    """:class:`FreshMasks` of ``prep``'s samples from the ``4 x N`` masks ``W``, ``FTW`` of
    the physical limits, then of ``B*``."""
    from ftrobot.workspace.sampling import workspace_positions

    opts = prep.pre.options
    radius = opts.radius_factor * prep.pre.r_max
    positions = workspace_positions(opts.seed, 0, opts.samples, radius)
    w_p, ftw_p, w_o, ftw_o = (np.asarray(m, bool) for m in masks)
    return FreshMasks(positions, radius, prep.pre.r_max, w_p, ftw_p, w_o, ftw_o)


@dataclass(frozen=True)
class TaskLimits:
    """The study of one task.

    Attributes:
        task: ``"position"`` or ``"pose"``.
        box: The best box ``B*`` of the search.
        physical: ``W`` and ``FTW`` of the physical limits (validation samples).
        optimised: ``W`` and ``FTW`` of ``B*`` (validation samples).
        search_counts: ``|FTW|`` on the search's samples: physical, optimised.
        starts: Each start's result and its box's ``FTW`` on the validation samples.
        tradeoff: ``(scale, box, W and FTW)`` on the validation samples.
        binding: Per side of ``B*``: the change of ``|FTW|`` on the search's samples
            when it moves one lattice step out and in, and what binds it.
        agree: Every start's ``FTW`` is within two standard errors of the best one's.
        seconds: Wall time per stage [s].
        region: The region objective's points (``None``: the volume objective).
        masks: Per fresh sample, its membership of ``W`` and ``FTW`` of the physical
            limits and of ``B*`` (``None``: not kept, as by two failures or a store
            resumed from before they were); not in the JSON.
    """

    task: str
    box: JointBox
    physical: Measured
    optimised: Measured
    search_counts: tuple[int, int]
    starts: tuple[tuple[SearchResult, VolumeEstimate], ...]
    tradeoff: tuple[tuple[float, JointBox, Measured], ...]
    binding: tuple[dict[str, Any], ...]
    agree: bool
    seconds: dict[str, float] = field(default_factory=dict)
    region: dict[str, Any] | None = None
    masks: FreshMasks | None = field(default=None, repr=False, compare=False)

    def to_json(self) -> dict[str, Any]:
        """The task object ``T`` of the JSON (``docs/limits.md``)."""
        return {
            "box": self.box.sides(),
            "physical": self.physical.to_dict(),
            "optimised": self.optimised.to_dict(),
            "search_ftw_count": {
                "physical": self.search_counts[0],
                "optimised": self.search_counts[1],
            },
            "starts": [
                {
                    "FTW": ftw.to_dict(),
                    "box": r.box.sides(),
                    "start_box": r.start.sides(),
                    "search_objective": r.count,
                    "evaluations": r.evaluations,
                }
                for r, ftw in self.starts
            ],
            "starts_agree": self.agree,
            "tradeoff": [
                {"scale": s, "box": b.sides(), **m.to_dict()} for s, b, m in self.tradeoff
            ],
            "binding": list(self.binding),
            "region": self.region,
            "seconds": dict(self.seconds),
        }

    def lines(self) -> list[str]:
        """The task's part of the printed report."""
        p, o = self.physical, self.optimised
        out = [
            f"{self.task} task (volumes in % of the R_max sphere ± s.e. [95%], fresh samples):",
            f"  B* [deg]: {self.box.line()}",
            f"  physical limits: W {_m(p.w)}, FTW {_m(p.ftw)}",
            f"  optimised B*:    W {_m(o.w)}, FTW {_m(o.ftw)}  ({gain_text(p.ftw, o.ftw)})",
            starts_line("FTW", self.starts, self.agree),
            "  binding sides (FTW change on the search samples, one step out / in):",
            *binding_lines(self.binding),
        ]
        if self.region is not None:
            r = self.region
            out.append(
                f"  region {r['file']}: {r['optimised']} of {r['points']} points in FTW(B*) "
                f"({'all' if r['complete'] else 'not all'}), {r['physical']} with the physical "
                f"limits, {r['reached']} reachable before any failure"
            )
        out.append("  trade-off (scale: W, FTW):")
        for s, _, m in self.tradeoff:
            out.append(f"    {s:4.2f}: {_m(m.w)}, {_m(m.ftw)}")
        return out


def gain_text(physical: VolumeEstimate, optimised: VolumeEstimate, name: str = "FTW") -> str:
    """``optimised`` against ``physical`` in the report: their ratio, or which keeps none."""
    if physical.count > 0:
        return f"{optimised.percent / physical.percent:.2f} x the physical {name}"
    if optimised.count > 0:
        return f"the physical limits keep no {name}"
    return f"neither keeps any {name}"


def measure_text(e: VolumeEstimate) -> str:
    """``percent ± s.e. [95% interval]`` of a measure, as the report prints it."""
    lo, hi = e.ci95_percent()
    return f"{e.percent:.2f} ± {e.percent_stderr:.2f} [{lo:.2f}, {hi:.2f}]"


_m = measure_text  # short, for the report lines


def starts_line(name: str, starts: Sequence[tuple[Any, VolumeEstimate]], agree: bool) -> str:
    """The report's line of every start's ``name`` on the fresh samples, and whether they agree."""
    each = ", ".join(f"{f.percent:.2f} ± {f.percent_stderr:.2f}" for _, f in starts)
    return f"  starts ({name}, fresh samples): {each}" + (
        " (agree within 2 s.e.)" if agree else " (do not agree)"
    )


def binding_lines(binding: Sequence[Mapping[str, Any]]) -> list[str]:
    """The report's line per side of the box: the count change one step out and one in."""
    return [
        f"    joint {b['joint']} {b['side']}: {b['out']:+d} / {b['in']:+d} ({b['binds']})"
        for b in binding
    ]


def binding_sides(prep: Prepared, state: Any, count: int) -> tuple[dict[str, Any], ...]:
    """Per side of the best box: ``|FTW|`` change one lattice step out and one step in.

    A side whose outward move loses samples is held by the locks (its range
    would lock at an angle some poses cannot survive); one whose inward move
    loses samples is held by the pre-failure reach (poses whose loops leave
    the box there).
    """
    out = []
    lat = prep.lattice
    for f in range(lat.n):
        for side, name, sign in ((0, "lower", -1), (1, "upper", 1)):
            deltas = []
            for d in (sign, -sign):
                cand = lat.move(state, f, side, d)
                v = prep.evaluator.ftw_count(lat.box(cand)) if cand is not None else count
                deltas.append(v - count)
            binds = {
                (True, True): "locks and reach",
                (True, False): "locks",
                (False, True): "reach",
                (False, False): "neither",
            }[(deltas[0] < 0, deltas[1] < 0)]
            out.append(
                {"joint": f + 1, "side": name, "out": deltas[0], "in": deltas[1], "binds": binds}
            )
    return tuple(out)


def study_task(
    arm: ArmModel,
    search_set: Prepared,
    fresh: Prepared,
    options: LimitsOptions,
    region: Any = None,
) -> TaskLimits:
    """Search on ``search_set``, measure on ``fresh`` (module docstring).

    ``region``: the task's evaluator of the region's points
    (:mod:`ftrobot.failure.region`); the search then maximises the region's
    points in FTW(B) instead of the volume.
    """
    t0 = time.perf_counter()
    lat = search_set.lattice
    steps = POSE_STEPS if search_set.task == "pose" else POSITION_STEPS

    # A count is flat where it is 0 (until every condition holds at some point,
    # as over most boxes for a region, or for an arm whose physical limits keep no
    # FTW): there, ties break on how near the nearest point is to FTW(B) (its
    # conditions met, then how many points meet as many; below one point in FTW).
    target = region if region is not None else search_set.evaluator
    big = (arm.n + 2) * (int(target.samples) + 1) + 1

    def value(box: JointBox) -> int:
        count = int(target.ftw_count(box))
        if region is not None:
            return count * big + int(region.partial_score(box))
        return count * big if count else int(target.partial_score(box))

    symmetric = options.centre == "design"
    if symmetric:
        starts = centred_starts(lat, arm.design_q, options.starts, options.seed)
    else:
        starts = [lat.full(), *start_boxes(lat, arm.design_q, options.starts - 1, options.seed)]
    results = search(
        value, lat, starts[: options.starts], steps, options.max_evaluations, symmetric
    )
    # each start's count on what it maximised (the tie-break is not part of it)
    results = [replace(r, count=int(target.ftw_count(r.box))) for r in results]
    best = results[0]
    t1 = time.perf_counter()
    phys = physical_box(arm)
    physical = fresh.measure(phys)
    optimised = fresh.measure(best.box)
    per_start = []
    for r in results:
        m = optimised if r is best else fresh.measure(r.box)
        per_start.append((r, m.ftw))
    b = optimised.ftw
    agree = all(
        abs(f.percent - b.percent) <= 2.0 * math.hypot(f.percent_stderr, b.percent_stderr)
        for _, f in per_start
    )
    tradeoff = []
    for s in options.scales:
        box = tradeoff_box(best.box, phys, s)
        if fresh.task == "position":
            box = fresh.lattice.box(fresh.lattice.outward(box))
        tradeoff.append((float(s), box, fresh.measure(box)))
    t2 = time.perf_counter()
    state = lat.nearest(best.box)
    binding = binding_sides(search_set, state, search_set.evaluator.ftw_count(best.box))
    region_out = None
    if region is not None and options.region is not None:
        region_out = {
            "file": str(options.region.path),
            "points": options.region.size,
            "reached": int(np.count_nonzero(_before(region))),
            "physical": int(region.ftw_count(phys)),
            "optimised": int(region.ftw_count(best.box)),
            "complete": bool(region.ftw_count(best.box) == options.region.size),
        }
    return TaskLimits(
        search_set.task,
        best.box,
        physical,
        optimised,
        (
            int(search_set.evaluator.ftw_count(phys)),
            int(search_set.evaluator.ftw_count(best.box)),
        ),
        tuple(per_start),
        tuple(tradeoff),
        binding,
        agree,
        {
            "prepare_search": search_set.seconds,
            "prepare_fresh": fresh.seconds,
            "search": t1 - t0,
            "measure": t2 - t1,
        },
        region_out,
    )


def _before(evaluator: Any) -> np.ndarray:
    """The region's points reached before any failure (the physical limits' W)."""
    if isinstance(evaluator, PoseFTW):
        return evaluator.count_box(physical_box(evaluator.arm)).w
    return np.asarray(evaluator.before, bool)


@dataclass(frozen=True)
class LimitsStudy:
    """Result of :func:`limits_study`: the stable JSON of ``ftrobot limits --json``."""

    robot: str
    options: LimitsOptions
    tasks: dict[str, TaskLimits | None]
    seconds: float

    def to_json(self) -> dict[str, Any]:
        """``{"robot", "samples", "seed", "validation_seed", "tasks", ...}`` (docs/limits.md)."""
        return {
            "robot": self.robot,
            "samples": self.options.samples,
            "seed": self.options.seed,
            "validation_seed": self.options.fresh_seed,
            "restarts": self.options.restarts,
            "search_starts": self.options.starts,
            "angle_count": self.options.angle_count,
            "resolution_rad": self.options.resolution,
            "loop_points": self.options.points,
            "tasks": {t: (r.to_json() if r is not None else None) for t, r in self.tasks.items()},
            "seconds": self.seconds,
        }

    def table(self) -> str:
        """The printed report."""
        o = self.options
        lines = [
            f"Artificial joint limits of {self.robot}: search on {o.samples:,} samples (seed "
            f"{o.seed}), measured on {o.samples:,} fresh samples (seed {o.fresh_seed}); "
            f"{o.starts} starts, {o.restarts} IK restarts"
        ]
        for r in self.tasks.values():
            if r is not None:
                lines += r.lines()
        return "\n".join(lines)


def check_tasks_fit(arm: ArmModel, tasks: Sequence[str]) -> None:
    """Refuse the 6-D task for an arm that is not 7-jointed (its loops are curves only then).

    Raises:
        InvalidOptionError: ``"pose"`` is among ``tasks`` and ``arm`` has not 7 joints.
    """
    if "pose" in tasks and arm.n != 7:
        raise InvalidOptionError(
            f"the 6-D task traces self-motion loops: it needs 7 joints, {arm.name} has {arm.n}; "
            "use --task position"
        )


def limits_study(
    arm: ArmModel,
    options: LimitsOptions | None = None,
    *,
    ik: IKOptions | None = None,
    on_stage: Callable[[str], None] | None = None,
    store: Any = None,
    resume: bool = False,
    client: Any = None,
) -> LimitsStudy:
    """The artificial-limit study of ``arm`` in each task of ``options`` (module docstring).

    One failure runs in units (:func:`ftrobot.failure.limits_store.run_study`:
    each search start and each measured box from its evaluator as prepared, so
    the numbers do not depend on the order or place the units run in), saved in
    ``store`` (a :class:`~ftrobot.failure.limits_store.LimitsStore`; ``resume``:
    read back), on a Dask ``client`` if given.

    Raises:
        InvalidOptionError: Bad options, or the 6-D task of an arm without 7 joints.
    """
    from ftrobot.failure.limits_store import run_study

    opts = options or LimitsOptions()
    if opts.failures == 1:
        return run_study(
            arm, opts, ik=ik, on_stage=on_stage, store=store, resume=resume, client=client
        )
    check_tasks_fit(arm, opts.tasks)
    t0 = time.perf_counter()

    def stage(text: str) -> None:
        if on_stage is not None:
            on_stage(text)

    stage(f"pre-failure runs (seeds {opts.seed} and {opts.fresh_seed})")
    if store is not None:
        store.open()
    pre_search = pre_analysis(
        arm, opts, opts.seed, ik, store=store.pre("search") if store else None, resume=resume
    )
    if opts.region is not None:
        for task in opts.tasks:  # before any other work
            check_region(opts.region, pre_search.r_max, task)
    pre_fresh = pre_analysis(
        arm, opts, opts.fresh_seed, ik, store=store.pre("fresh") if store else None, resume=resume
    )
    out: dict[str, TaskLimits | None] = {t: None for t in LIMIT_TASKS}
    for task in LIMIT_TASKS:
        if task not in opts.tasks:
            continue
        if task == "position" and opts.failures == 2:
            from ftrobot.failure.pair_limits import two_failure_limits

            out[task] = two_failure_limits(arm, pre_search, pre_fresh, opts, ik, stage)
            continue
        stage(f"{task}: preparing both sample sets")
        s = prepare(arm, task, pre_search, opts, ik)
        f = prepare(arm, task, pre_fresh, opts, ik)
        region: Any = None
        if opts.region is not None:
            stage(f"{task}: the region's {opts.region.size} points")
            if task == "pose":
                region = region_pose_ftw(
                    arm, opts.region, opts.restarts, opts.seed, opts.points, ik
                )
            else:
                region = region_position_ftw(
                    arm, opts.region, opts.restarts, opts.seed, opts.angle_count, ik
                )
        stage(f"{task}: search from {opts.starts} starts, then the fresh samples")
        out[task] = study_task(arm, s, f, opts, region)
    return LimitsStudy(arm.name, opts, out, time.perf_counter() - t0)


def scales_of(text: Sequence[float]) -> tuple[float, ...]:
    """Checked trade-off scales (each in ``[0, 2]``).

    Raises:
        InvalidOptionError: A scale outside ``[0, 2]``.
    """
    out = tuple(float(s) for s in text)
    if not out or any(not (0.0 <= s <= 2.0) for s in out):
        raise InvalidOptionError(f"trade-off scales must lie in [0, 2], got {list(out)}")
    return out


__all__ = [
    "CENTRES",
    "DEFAULT_RESOLUTION",
    "LIMIT_TASKS",
    "MEMBERSHIP",
    "OBJECTIVES",
    "FreshMasks",
    "LimitsOptions",
    "LimitsStudy",
    "Measured",
    "Prepared",
    "TaskLimits",
    "binding_sides",
    "fresh_masks",
    "gain_text",
    "limits_study",
    "pre_analysis",
    "prepare",
    "scales_of",
    "study_task",
    "tradeoff_box",
]
