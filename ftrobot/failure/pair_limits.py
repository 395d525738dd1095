"""Artificial limits against two failures: the two-failure workspace FTW2(B) in the 3-D task.

``ftrobot limits ROBOT --task position --failures 2``. With a box
``B = prod_f [a_f, b_f]`` of artificial pre-failure limits (:mod:`ftrobot.failure.box`),

.. math:: FTW_2(B) = \\{x \\in W(B) : x \\text{ survives } ((f, \\alpha), (g, \\beta))\\;
          \\forall f < g, \\; \\forall \\alpha \\in [a_f, b_f],
          \\; \\forall \\beta \\in [a_g, b_g]\\},

where ``x`` survives the pair of locks when the arm with joint ``f`` locked
at ``alpha`` and joint ``g`` at ``beta`` reaches ``x`` with its other
``n - 2`` joints anywhere in their physical ranges
(:func:`~ftrobot.failure.pairs.locked_pair`). The two approximations are the
one-failure 3-D method's (:mod:`ftrobot.failure.position_ftw`), with the
same errors:

* **a grid of lock angles.** The pairs of angles are those of the one-failure
  grid ``Theta_f x Theta_g`` (``--angles``, endpoints and the design angle
  included); ``x`` survives the sides of ``f`` and ``g`` when it is reached
  after every pair of grid locks inside them. Optimistic between grid angles;
  the search moves sides on the grid, so the ends of every side are asked.
  The doubly locked arm is classified by the kernel of ``ftrobot failure
  --failures 2`` (:func:`~ftrobot.failure.pairs.pair_workspaces`: same
  samples, IK, restarts and FK verification), asked only about the samples
  both single locks at the same angles reached;
* **pre-failure reach in B.** ``W(B)`` is :meth:`PositionFTW.reached`, the
  box-clamped position IK with its remembered configurations (pessimistic
  on an IK miss).

The doubly locked arm is asked only where both single locks reached, so a
pair's reach lies inside each single lock's: for a box whose every side holds
a grid angle (every box the search, the study and the trade-off measure), and
at least two joints, ``FTW2(B) ⊆ FTW1(B)`` sample by sample (tested). With
``B`` the physical limits, ``FTW2`` is the workspace ``ftrobot failure
--failures 2`` guarantees after any two failures of the same grid (tested).

The study (:func:`two_failure_limits`) is :func:`~ftrobot.failure.limits.study_task`
on the evaluator :class:`PairPositionFTW`: the search maximises ``|FTW2(B)|``
on the search samples, and every number is measured again on the fresh
samples: ``W``, ``FTW1`` and ``FTW2`` of the physical limits, of ``B*``, of
each start's box and of the trade-off boxes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel
from ftrobot.failure.box import JointBox, physical_box
from ftrobot.failure.box_search import SideLattice
from ftrobot.failure.grid import FailureOptions, failure_analysis
from ftrobot.failure.limits import (
    LimitsOptions,
    Measured,
    Prepared,
    TaskLimits,
    binding_lines,
    starts_line,
    study_task,
)
from ftrobot.failure.limits import measure_text as _m
from ftrobot.failure.pairs import PairOptions, PairWorkspace, pair_workspaces
from ftrobot.failure.position_ftw import PositionFTW
from ftrobot.workspace.analysis import Analysis
from ftrobot.workspace.estimate import VolumeEstimate


class PairPositionFTW:
    """``W(B)``, ``FTW1(B)`` and ``FTW2(B)`` in the 3-D task for boxes on the lock grid.

    The interface of :class:`PositionFTW` (``samples``, ``ftw_count``,
    ``count_box``, ``partial_score``, ``grid_of``) with ``FTW2`` as its FTW, so
    that the search and the study of :mod:`ftrobot.failure.limits` run on it.

    Args:
        single: The one-failure evaluator on the same samples and grid (W(B), FTW1(B)).
        reach: Per pair ``(f, g)`` (1-based, ``f < g``): a boolean array
            ``|Theta_f| x |Theta_g| x samples``, reached with joint ``f`` locked at its
            ``i``-th sorted grid angle and ``g`` at its ``j``-th.
    """

    def __init__(self, single: PositionFTW, reach: dict[tuple[int, int], np.ndarray]) -> None:
        self.single = single
        self.arm = single.arm
        self.samples = single.samples
        self.before = single.before
        self.pairs = sorted(reach)
        for (f, g), r in reach.items():
            want = (len(single.angles[f - 1]), len(single.angles[g - 1]), self.samples)
            if r.shape != want:
                raise ValueError(f"pair {f}-{g}: reach of shape {r.shape}, want {want}")
        # samples packed 8 a byte: the AND over a box's angle pairs is a byte-wise reduce
        self._packed = {p: np.packbits(reach[p], axis=2) for p in self.pairs}

    @classmethod
    def of_runs(cls, single: PositionFTW, runs: Sequence[PairWorkspace]) -> PairPositionFTW:
        """The evaluator of :func:`~ftrobot.failure.pairs.pair_workspaces`' results."""
        return cls(single, pair_reach(single, runs))

    def grid_of(self, joint: int) -> np.ndarray:
        """The sorted lock angles of ``joint`` (1-based) [rad]."""
        return self.single.grid_of(joint)

    def reach_of(self, pair: tuple[int, int]) -> np.ndarray:
        """``|Theta_f| x |Theta_g| x samples``: reached after the two grid locks of ``pair``."""
        packed = self._packed[pair]
        return np.unpackbits(packed, axis=2, count=self.samples).astype(bool)

    def pair_survival(self, box: JointBox, pair: tuple[int, int]) -> np.ndarray | None:
        """Per sample: reached after every pair of grid locks of ``pair`` inside the box.

        ``None`` when a side of the pair holds no grid angle (the pair asks no lock).
        """
        f, g = pair
        i = self.single.inside(box, f - 1)
        j = self.single.inside(box, g - 1)
        if not i.any() or not j.any():
            return None
        rows = self._packed[pair][np.ix_(i, j)]
        got = np.bitwise_and.reduce(rows.reshape(-1, rows.shape[2]), axis=0)
        return np.unpackbits(got, count=self.samples).astype(bool)

    def survives(self, box: JointBox) -> np.ndarray:
        """Per sample: reached before and after every pair of grid locks inside the box."""
        ok = self.before.copy()
        for pair in self.pairs:
            got = self.pair_survival(box, pair)
            if got is not None:
                ok &= got
        return ok

    def reached(self, box: JointBox, among: np.ndarray | None = None) -> np.ndarray:
        """``W(B)`` per sample (:meth:`PositionFTW.reached`)."""
        return self.single.reached(box, among)

    def count_box(self, box: JointBox, with_w: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """``W(B)`` (``with_w`` False: only where the pairs survive) and ``FTW2(B)``, per sample."""
        surv = self.survives(box)
        w = self.reached(box, None if with_w else surv)
        return w, w & surv

    def count_all(self, box: JointBox) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``W(B)``, ``FTW1(B)`` and ``FTW2(B)`` per sample."""
        w = self.reached(box)
        return w, w & self.single.survives(box), w & self.survives(box)

    def ftw_count(self, box: JointBox) -> int:
        """``|FTW2(B)|``, the optimiser's objective."""
        surv = self.survives(box)
        if not surv.any():
            return 0
        return int(np.count_nonzero(self.reached(box, surv) & surv))

    def ftw1_count(self, box: JointBox) -> int:
        """``|FTW1(B)|`` (the one-failure evaluator's)."""
        return self.single.ftw_count(box)

    def partial_score(self, box: JointBox) -> int:
        """The tie-break of a 0 count (:meth:`PositionFTW.partial_score`): per sample reached
        in ``B``, 1 plus the joints every pair of whose grid locks in ``B`` it survives."""
        from ftrobot.failure.pose_ftw import near_score

        w = self.reached(box)
        per_joint = np.ones((self.arm.n, self.samples), bool)
        for f, g in self.pairs:
            got = self.pair_survival(box, (f, g))
            if got is not None:
                per_joint[f - 1] &= got
                per_joint[g - 1] &= got
        total = 1 + per_joint.sum(axis=0)
        return near_score(np.where(w, total, 0), self.samples)


def pair_reach(
    single: PositionFTW, runs: Sequence[PairWorkspace]
) -> dict[tuple[int, int], np.ndarray]:
    """Per pair of joints, ``|Theta_f| x |Theta_g| x samples``: reached after the two locks.

    Raises:
        ValueError: A lock angle not on ``single``'s grid, or a pair missing some angle pair.
    """
    reach: dict[tuple[int, int], np.ndarray] = {}
    seen: dict[tuple[int, int], int] = {}
    for p in runs:
        f, g = p.joints
        if (f, g) not in reach:
            shape = (len(single.angles[f - 1]), len(single.angles[g - 1]), single.samples)
            reach[(f, g)] = np.zeros(shape, bool)
            seen[(f, g)] = 0
        i = _index(single.angles[f - 1], p.locks[0].angle)
        j = _index(single.angles[g - 1], p.locks[1].angle)
        reach[(f, g)][i, j] = p.reached
        seen[(f, g)] += 1
    for pair, r in reach.items():
        if seen[pair] != r.shape[0] * r.shape[1]:
            raise ValueError(f"pair {pair[0]}-{pair[1]}: not every pair of grid angles ran")
    return reach


def _index(angles: np.ndarray, angle: float) -> int:
    hit = np.flatnonzero(angles == angle)
    if hit.size != 1:
        raise ValueError(f"lock angle {angle} rad is not on the one-failure grid")
    return int(hit[0])


def single_grid_options(options: LimitsOptions) -> FailureOptions:
    """The one-failure 3-D grid of the limits study (:func:`~ftrobot.failure.limits.prepare`)."""
    return FailureOptions(tasks=("position",), angle_count=options.angle_count)


def prepare_two(
    arm: ArmModel,
    pre: Analysis,
    options: LimitsOptions,
    ik: IKOptions | None = None,
    *,
    grid_options: FailureOptions | None = None,
    on_pair: Callable[[int, int, int, int], None] | None = None,
) -> Prepared:
    """The two-failure evaluator on ``pre``'s samples (a :class:`Prepared` of the position task).

    Runs the one-failure grid (``grid_options``, default the study's) and then
    every pair of joints on it, one pair at a time (a pair's reach is packed
    and its runs dropped before the next).

    Args:
        on_pair: Called with ``(f, g, k, pairs)`` before the ``k``-th pair (1-based) runs.
    """
    t0 = time.perf_counter()
    ik_opts = ik or IKOptions()
    grid = failure_analysis(
        arm,
        pre=pre,
        failure=grid_options or single_grid_options(options),
        reach_samples=options.reach_samples,
        ik=ik_opts,
    )
    if "position" not in grid.tasks:
        raise ValueError("the one-failure grid must hold the position task")
    single = PositionFTW(arm, pre, grid, ik)
    pair_list = PairOptions(joints=tuple(sorted({lk.lock.joint for lk in grid.locks}))).pair_list(
        arm
    )
    reach: dict[tuple[int, int], np.ndarray] = {}
    for k, (f, g) in enumerate(pair_list, 1):
        if on_pair is not None:
            on_pair(f, g, k, len(pair_list))
        runs = pair_workspaces(arm, grid, [(f, g)], ik=ik_opts, reach_samples=options.reach_samples)
        reach.update(pair_reach(single, runs))
    evaluator = PairPositionFTW(single, reach)
    lattice = SideLattice(physical_box(arm), [single.grid_of(j) for j in range(1, arm.n + 1)])
    return PairPrepared("position", pre, evaluator, lattice, time.perf_counter() - t0)


@dataclass(frozen=True)
class Measured2(Measured):
    """``W``, ``FTW2`` (:attr:`ftw`, what the two-failure search maximises) and ``FTW1``.

    ``to_dict``: ``{"W": M, "FTW": FTW1, "FTW2": M}``, the one-failure key
    keeping its meaning.
    """

    one: VolumeEstimate | None = None

    def to_dict(self) -> dict[str, Any]:
        """``{"W": M, "FTW": M (one failure), "FTW2": M (two failures)}``."""
        assert self.one is not None
        return {"W": self.w.to_dict(), "FTW": self.one.to_dict(), "FTW2": self.ftw.to_dict()}


@dataclass
class PairPrepared(Prepared):
    """The two-failure evaluator on one sample set: :meth:`measure` gives ``W``, FTW2, FTW1."""

    def measure(self, box: JointBox) -> Measured2:
        """``W(B)``, ``FTW2(B)`` and ``FTW1(B)`` of ``box`` on this sample set."""
        w, one, two = self.evaluator.count_all(box)
        return Measured2(self.volume("W", w), self.volume("FTW2", two), self.volume("FTW1", one))


@dataclass(frozen=True)
class TwoFailureLimits(TaskLimits):
    """The position task's study against two failures (``ftrobot limits --failures 2``).

    :class:`TaskLimits` with ``FTW`` the two-failure FTW2 throughout (search,
    starts, agreement, binding sides), plus each start's ``FTW1`` and the
    search samples' ``|FTW1|``.

    Attributes:
        start_one: ``FTW1`` of each start's box (fresh samples).
        search_counts_one: ``|FTW1|`` on the search's samples: physical, optimised.
        pairs: Joint pairs ``(f, g)`` locked.
        angle_pairs: Pairs of grid locks classified per sample set.
    """

    start_one: tuple[VolumeEstimate, ...] = ()
    search_counts_one: tuple[int, int] = (0, 0)
    pairs: tuple[tuple[int, int], ...] = ()
    angle_pairs: int = 0

    def to_json(self) -> dict[str, Any]:
        """The task object ``T``: every existing key keeps its one-failure meaning, plus
        ``FTW2`` beside each ``FTW``, ``search_ftw2_count``, ``failures`` and ``two_failures``.

        ``starts_agree`` and ``binding`` are on FTW2 (what the search maximised).
        """
        out = super().to_json()
        for entry, (_, two), one in zip(out["starts"], self.starts, self.start_one, strict=True):
            entry["FTW"] = one.to_dict()
            entry["FTW2"] = two.to_dict()
        out["search_ftw2_count"] = out["search_ftw_count"]
        out["search_ftw_count"] = {
            "physical": self.search_counts_one[0],
            "optimised": self.search_counts_one[1],
        }
        out["failures"] = 2
        out["two_failures"] = {
            "objective": "FTW2",
            "pairs": [list(p) for p in self.pairs],
            "angle_pairs": self.angle_pairs,
        }
        return out

    def lines(self) -> list[str]:
        """The task's part of the printed report."""
        p, o = self.physical, self.optimised
        assert isinstance(p, Measured2) and isinstance(o, Measured2)
        assert p.one is not None and o.one is not None
        gain = (
            f"{o.ftw.percent / p.ftw.percent:.2f} x the physical FTW2"
            if p.ftw.count > 0
            else "the physical limits keep none"
        )
        out = [
            f"position task, two failures ({len(self.pairs)} pairs of joints, "
            f"{self.angle_pairs:,} pairs of grid locks; volumes in % of the R_max sphere "
            "± s.e. [95%], fresh samples):",
            f"  B* [deg] (maximises FTW2): {self.box.line()}",
            f"  physical limits: W {_m(p.w)}, FTW2 {_m(p.ftw)}, FTW1 {_m(p.one)}",
            f"  optimised B*:    W {_m(o.w)}, FTW2 {_m(o.ftw)}  ({gain}), FTW1 {_m(o.one)}",
            starts_line("FTW2", self.starts, self.agree),
            "  binding sides (FTW2 change on the search samples, one step out / in):",
            *binding_lines(self.binding),
        ]
        out.append("  trade-off (scale: W, FTW1, FTW2):")
        for s, _, m in self.tradeoff:
            assert isinstance(m, Measured2) and m.one is not None
            out.append(f"    {s:4.2f}: {_m(m.w)}, {_m(m.one)}, {_m(m.ftw)}")
        return out


def two_failure_limits(
    arm: ArmModel,
    pre_search: Analysis,
    pre_fresh: Analysis,
    options: LimitsOptions,
    ik: IKOptions | None = None,
    stage: Callable[[str], None] | None = None,
) -> TwoFailureLimits:
    """The two-failure study of the position task (module docstring)."""

    def say(text: str) -> None:
        if stage is not None:
            stage(text)

    sets = []
    for name, pre in (("search", pre_search), ("fresh", pre_fresh)):
        say(f"position, two failures: the one-failure grid of the {name} samples, then its pairs")

        def on_pair(f: int, g: int, k: int, total: int, name: str = name) -> None:
            say(f"position, two failures ({name} samples): pair {f}-{g} ({k} of {total})")

        sets.append(prepare_two(arm, pre, options, ik, on_pair=on_pair))
    search_set, fresh = sets
    say(f"position, two failures: search from {options.starts} starts, then the fresh samples")
    base = study_task(arm, search_set, fresh, options)
    start_one = []
    for r, _ in base.starts:
        m = fresh.measure(r.box)
        assert isinstance(m, Measured2) and m.one is not None
        start_one.append(m.one)
    ev = search_set.evaluator
    phys = physical_box(arm)
    grid = [len(ev.grid_of(j)) for j in range(1, arm.n + 1)]
    return TwoFailureLimits(
        **{f.name: getattr(base, f.name) for f in fields(base)},
        start_one=tuple(start_one),
        search_counts_one=(int(ev.ftw1_count(phys)), int(ev.ftw1_count(base.box))),
        pairs=tuple(ev.pairs),
        angle_pairs=sum(grid[f - 1] * grid[g - 1] for f, g in ev.pairs),
    )


__all__ = [
    "Measured2",
    "PairPositionFTW",
    "PairPrepared",
    "TwoFailureLimits",
    "pair_reach",
    "prepare_two",
    "single_grid_options",
    "two_failure_limits",
]
