"""Two failures: what the arm still reaches with joints f and g both locked.

For every pair of joints ``f < g`` and every pair of lock angles ``(a, b)``
of their grids (:func:`~ftrobot.failure.grid.lock_angles_with_design`, 7 a
joint by default, the design angle among them) the arm becomes
:func:`locked_pair` ``(arm, (f, a), (g, b))``, a serial chain of ``n - 2``
joints, and the same Monte Carlo samples as the one-failure run
(:func:`~ftrobot.failure.grid.failure_analysis`, same seed: sample ``i`` is the
same target) are classified for it by the same compiled kernel, IK, restarts,
wrist test and FK verification, in the 3-D positioning task. With ``A`` the
samples reached before any failure and ``A^{(f,a),(g,b)}`` those reached with
both joints locked, the **retained fraction** is the binomial proportion

.. math:: \\rho^{(f,a),(g,b)} = \\frac{|A^{(f,a),(g,b)} \\cap A|}{|A|},

and the **workspace guaranteed after any two failures of the grid** is
``\\bigcap A^{(f,a),(g,b)}`` over every pair and angle pair.

The 6-D task is left out: with two joints locked a 7-joint arm has 5 joints
for the 6 coordinates of a pose, so it reaches a set of poses of measure zero
(:data:`SIX_D_NOTE`).

A configuration of the doubly locked arm is a configuration of each of the two
singly locked arms (joint ``f`` at ``a``; joint ``g`` at ``b``), so a target
either of them cannot reach the doubly locked arm cannot reach either. With
:attr:`PairOptions.prefilter` (the default) the doubly locked arm is asked only
about the samples both single locks at the same angles reached, which the
one-failure run on the same grid gives; without it, about every sample reached
before the failure (for checking: the test that two locks reach no more than
each of their single locks runs so).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel, JointLock
from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.grid import (
    TASK_FLAG,
    FailureAnalysis,
    FailureOptions,
    LockedWorkspace,
    Proportion,
    _finite,
    _volume,
    failure_analysis,
)
from ftrobot.files import make_folder
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import Analysis, run_params, stored_volumes
from ftrobot.workspace.classify import ASK_POSITION
from ftrobot.workspace.estimate import VolumeEstimate
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import WristReach
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.run_store import RunStore, params_digest

#: Lock angles per joint of the two-failure grid by default, the design angle among them.
DEFAULT_PAIR_ANGLE_COUNT = 7
#: The failure counts ``ftrobot failure --failures`` takes.
FAILURE_COUNTS = (1, 2)
#: Why the two-failure run has no 6-D figures (printed once by the command).
SIX_D_NOTE = (
    "6-D task: two locked joints leave {left} joints for the 6 pose coordinates, so the "
    "poses still reached have measure zero; V_6d is reported for single failures only"
)


def locked_pair(arm: ArmModel, first: tuple[int, float], second: tuple[int, float]) -> ArmModel:
    """The arm left after joints ``f`` and ``g`` fail, locked at angles ``a`` and ``b`` [rad].

    One Pinocchio ``buildReducedModel`` with both joints, as
    :meth:`ArmModel.locked <ftrobot.arm.model.ArmModel.locked>` does with one:
    each locked joint's rotation is folded into the placement of the next
    joint (or of the tip frame), so the result is a serial revolute chain of
    ``n - 2`` joints that keep their limits, and its FK at ``q`` equals the FK
    of ``arm`` at :func:`pair_full_configuration` ``(q)``. Its design point is
    ``arm``'s without the two joints. The returned arm's ``failure`` is the
    lock of the lower joint (an :class:`ArmModel` holds one; ``unlocked`` is
    ``arm``), so it cannot be locked again.

    Args:
        arm: The arm before any failure.
        first: ``(f, a)``: joint (1-based) and angle.
        second: ``(g, b)``, ``g != f``.

    Raises:
        InvalidOptionError: A joint out of range, the same joint twice, an angle
            not finite or outside its joint's limits, or ``arm`` already has a failure.
    """
    (f, a), (g, b) = first, second
    locks = []
    for joint, angle in ((f, a), (g, b)):
        lock = arm.locked(joint, angle).failure  # checks joint, angle and limits
        assert lock is not None
        locks.append(lock)
    if locks[0].joint == locks[1].joint:
        raise InvalidOptionError(
            f"two failures lock two different joints; joint {locks[0].joint} is given twice"
        )
    locks.sort(key=lambda lk: lk.joint)
    reference = arm.design_q.copy()
    for lk in locks:
        reference[lk.joint - 1] = lk.angle
    model = pin.buildReducedModel(arm.model, [lk.joint for lk in locks], reference)
    out = ArmModel(
        model=model,
        tip=arm.tip,
        name=f"{arm.name}-lock{locks[0].joint}-lock{locks[1].joint}",
        urdf_path=arm.urdf_path,
        design_q=np.delete(arm.design_q, [lk.joint - 1 for lk in locks]),
        locked_joints=arm.locked_joints,
        package_dirs=arm.package_dirs,
        base=arm.base,
        base_placement=arm.base_placement,
        model_xml=arm.model_xml,
        notes=arm.notes,
        failure=locks[0],
        unlocked=arm,
    )
    return out


def pair_full_configuration(q: Any, first: JointLock, second: JointLock) -> np.ndarray:
    """``q`` of a :func:`locked_pair` arm (``n - 2`` joints) with both locked angles put back.

    ``first.joint < second.joint``; the result is a configuration of the arm before the failures.
    """
    arr = np.asarray(q, dtype=float)
    full = np.insert(arr, first.joint - 1, first.angle)
    return np.insert(full, second.joint - 1, second.angle)


@dataclass(frozen=True)
class PairOptions:
    """What ``ftrobot failure --failures 2`` locks.

    Attributes:
        joints: Joints whose pairs are locked, 1-based (``None``: every joint).
        pairs: Explicit pairs ``(f, g)`` instead (``None``: every pair of ``joints``).
        angle_count: Lock angles per joint, the design angle among them.
        angles: The same explicit lock angles for every joint [rad] (``None``: the grid).
        single_tasks: Tasks of the one-failure run on the same grid (the pairs: position).
        prefilter: Ask the doubly locked arm only about samples both single locks reached.
    """

    joints: tuple[int, ...] | None = None
    pairs: tuple[tuple[int, int], ...] | None = None
    angle_count: int = DEFAULT_PAIR_ANGLE_COUNT
    angles: tuple[float, ...] | None = None
    single_tasks: tuple[Any, ...] = ("position",)
    prefilter: bool = True

    def __post_init__(self) -> None:
        if "position" not in self.single_tasks:
            raise InvalidOptionError(
                "two failures are measured in the 3-D positioning task; include 'position'"
            )
        if self.pairs is not None:
            if not self.pairs:
                raise InvalidOptionError("give at least one pair of joints")
            seen: set[tuple[int, int]] = set()
            for f, g in self.pairs:
                if f == g:
                    raise InvalidOptionError(
                        f"the pair {f}-{g} locks joint {f} twice; a pair is two different joints"
                    )
                key = (min(f, g), max(f, g))
                if key in seen:
                    raise InvalidOptionError(f"the pair {key[0]}-{key[1]} is given twice")
                seen.add(key)

    def pair_list(self, arm: ArmModel) -> list[tuple[int, int]]:
        """The pairs ``(f, g)``, ``f < g``, in order.

        Raises:
            InvalidOptionError: A joint out of range, or fewer than two joints.
        """
        if self.pairs is not None:
            out = [(min(f, g), max(f, g)) for f, g in self.pairs]
            for f, g in out:
                arm.check_joint(f)
                arm.check_joint(g)
            return sorted(out)
        joints = self.joints if self.joints is not None else tuple(range(1, arm.n + 1))
        joints = tuple(sorted(arm.check_joint(j) for j in joints))
        if len(joints) < 2:
            raise InvalidOptionError(
                f"two failures need at least two joints to lock, got {list(joints)}"
            )
        return [(f, g) for i, f in enumerate(joints) for g in joints[i + 1 :]]

    def single(self, arm: ArmModel) -> FailureOptions:
        """The one-failure run on the same grid: every joint of the pairs, same angles."""
        joints = sorted({j for pair in self.pair_list(arm) for j in pair})
        return FailureOptions(
            joints=tuple(joints),
            angle_count=self.angle_count,
            angles=self.angles,
            tasks=self.single_tasks,
            count_design=True,
        )


@dataclass(frozen=True)
class PairWorkspace:
    """The workspace left after two locked-joint failures, in the 3-D task.

    Attributes:
        locks: The two failures, joint order.
        is_design_angle: Each joint is locked at its design-point angle.
        reached: Per-sample flags: reached by the doubly locked arm.
        measure: Post-failure V_r.
        retained: Retained fraction among the samples reached before any failure.
        iterations: Per sample, the IK steps the doubly locked arm spent on it.
        seconds: Wall time [s] of this pair of locks.
    """

    locks: tuple[JointLock, JointLock]
    is_design_angle: tuple[bool, bool]
    reached: np.ndarray
    measure: VolumeEstimate
    retained: Proportion
    iterations: np.ndarray
    seconds: float

    @property
    def joints(self) -> tuple[int, int]:
        """``(f, g)``, 1-based."""
        return (self.locks[0].joint, self.locks[1].joint)

    def to_json(self) -> dict[str, Any]:
        """One entry of the JSON's ``pairs`` list."""
        return {
            "joints": list(self.joints),
            "joint_names": [lk.name for lk in self.locks],
            "angles_rad": [lk.angle for lk in self.locks],
            "is_design_angle": list(self.is_design_angle),
            "V_r": self.measure.to_dict(),
            "retained_r": self.retained.to_dict(),
        }


@dataclass(frozen=True)
class TwoFailureAnalysis:
    """Result of :func:`two_failure_analysis`.

    Attributes:
        single: The one-failure run on the same grid and samples.
        options: What was locked.
        pairs: One :class:`PairWorkspace` per pair and angle pair: pairs in order,
            then the first joint's angles, then the second's.
        seconds: Wall time of the two-failure part [s].
    """

    single: FailureAnalysis
    options: PairOptions
    pairs: tuple[PairWorkspace, ...]
    seconds: float

    @property
    def pre(self) -> Analysis:
        """The analysis before any failure."""
        return self.single.pre

    @property
    def joint_pairs(self) -> list[tuple[int, int]]:
        """The pairs of joints, in order."""
        return list(dict.fromkeys(p.joints for p in self.pairs))

    def single_lock(self, lock: JointLock) -> LockedWorkspace:
        """The one-failure result of ``lock`` (same joint and angle)."""
        for lk in self.single.locks:
            if lk.lock.joint == lock.joint and lk.lock.angle == lock.angle:
                return lk
        raise KeyError(lock)

    def of_pair(self, pair: tuple[int, int]) -> list[PairWorkspace]:
        """Every angle pair of the joints ``pair``."""
        return [p for p in self.pairs if p.joints == pair]

    def guaranteed_two(self) -> tuple[VolumeEstimate, Proportion]:
        """The samples reached after every pair of failures: volume, share of the pre-failure."""
        pre = self.single.pre_reached("position")
        mask = pre.copy()
        for p in self.pairs:
            mask &= p.reached
        return (
            _volume("V_r", mask, self.pre, "position"),
            Proportion(int(mask.sum()), int(pre.sum())),
        )

    def per_pair(self) -> list[dict[str, Any]]:
        """Per pair: least, mean and largest retained fraction over its angle pairs; the worst."""
        out = []
        for pair in self.joint_pairs:
            rows = self.of_pair(pair)
            fr = np.array([p.retained.fraction for p in rows])
            some = bool(np.isfinite(fr).any())
            worst = rows[int(np.nanargmin(fr)) if some else 0]
            out.append(
                {
                    "joints": list(pair),
                    "joint_names": [lk.name for lk in rows[0].locks],
                    "retained_r_min": _finite(float(np.nanmin(fr))) if some else None,
                    "retained_r_mean": _finite(float(np.nanmean(fr))) if some else None,
                    "retained_r_max": _finite(float(np.nanmax(fr))) if some else None,
                    "worst_angles_r_rad": [lk.angle for lk in worst.locks],
                    "worst_retained_r": worst.retained.to_dict(),
                }
            )
        return out

    def worst_pair(self) -> tuple[int, int]:
        """The pair whose least retained fraction is smallest (ties: the smallest mean)."""

        def badness(row: dict[str, Any]) -> tuple[float, float]:
            low, mean = row["retained_r_min"], row["retained_r_mean"]
            return (math.inf if low is None else low, math.inf if mean is None else mean)

        f, g = min(self.per_pair(), key=badness)["joints"]
        return (int(f), int(g))

    def least_retained(self) -> PairWorkspace:
        """The pair of locks with the smallest retained fraction."""
        return min(self.pairs, key=lambda p: p.retained.fraction)

    def to_json(self, workspace_limit: int = 2000) -> dict[str, Any]:
        """The one-failure JSON plus ``failures``, ``pairs``, ``per_pair``, ``guaranteed_two``.

        ``worst_pair`` names the worst pair, ``pair_tasks`` the task of the pairs
        (``["position"]``), ``six_d_note`` why, ``pair_seconds`` their wall time.
        """
        out = self.single.to_json(workspace_limit)
        vol, frac = self.guaranteed_two()
        out.update(
            {
                "failures": 2,
                "pair_tasks": ["position"],
                "six_d_note": self.six_d_note(),
                "pairs": [p.to_json() for p in self.pairs],
                "per_pair": self.per_pair(),
                "worst_pair": list(self.worst_pair()),
                "guaranteed_two": {
                    "V_r": vol.to_dict(),
                    "retained_r": frac.to_dict(),
                    "V_6d": None,
                    "retained_6d": None,
                },
                "pair_seconds": self.seconds,
            }
        )
        return out

    def six_d_note(self) -> str:
        """The one line on the 6-D task."""
        return SIX_D_NOTE.format(left=self.pre_n - 2)

    def table(self) -> str:
        """The one-failure table on the same grid, then per pair and overall."""
        lines = [self.single.table(), "", self.pair_table()]
        return "\n".join(lines)

    def pair_table(self) -> str:
        """Per pair: least / mean / largest retained fraction, the worst angle pair; overall."""
        pre = self.pre
        count = int(self.single.pre_reached("position").sum())
        lines = [
            f"Two failures of {pre.robot} in the 3-D task ({pre.options.samples:,} samples, "
            f"{count:,} positions reached before any failure; retained = share of them still "
            "reached with both joints locked, 95% interval)",
            self.six_d_note(),
            f"{'pair':>5} {'angle pairs':>11} {'least':>7} {'[95%]':>15} {'mean':>6} "
            f"{'largest':>7}  worst at [deg]",
        ]
        for row, pair in zip(self.per_pair(), self.joint_pairs, strict=True):
            worst = row["worst_retained_r"]
            lo, hi = worst["ci95"]
            a, b = (math.degrees(x) for x in row["worst_angles_r_rad"])
            low, mean, high = (row[f"retained_r_{s}"] for s in ("min", "mean", "max"))
            lines.append(
                f"{pair[0]:>2}-{pair[1]:<2} {len(self.of_pair(pair)):>11} {_num(low):>7} "
                f"[{_num(lo)},{_num(hi)}] {_num(mean):>6} {_num(high):>7}  "
                f"({a:.1f}, {b:.1f})"
            )
        lines.append(self.matrix())
        vol, frac = self.guaranteed_two()
        worst = self.least_retained()
        lo, hi = worst.retained.ci95()
        f, g = self.worst_pair()
        lines.append(
            f"V_r: worst pair {f}-{g} (least retained {worst.retained.fraction:.3f} "
            f"[{lo:.3f},{hi:.3f}]); guaranteed after any two failures of the grid: "
            f"{vol.percent:.2f} ± {vol.percent_stderr:.2f} % of the R_max sphere, "
            f"{frac.fraction:.3f} of the pre-failure workspace"
        )
        return "\n".join(lines)

    def matrix(self) -> str:
        """The least retained fraction per pair as an ``n x n`` table (upper triangle)."""
        n = self.pre_n
        least = least_matrix(self)
        head = "least retained per pair " + " ".join(f"{g:>6}" for g in range(1, n + 1))
        lines = [head]
        pad = " " * len("least retained per pair")
        for f in range(1, n + 1):
            cells = []
            for g in range(1, n + 1):
                v = least[f - 1, g - 1]
                cells.append(f"{'':>6}" if g <= f or not math.isfinite(v) else f"{v:>6.3f}")
            lines.append(f"{pad[:-2]}{f:>2} " + " ".join(cells))
        return "\n".join(lines)

    @property
    def pre_n(self) -> int:
        """Joints of the arm before any failure."""
        if self.single.wraps:
            return len(self.single.wraps)
        return max(max(p) for p in self.joint_pairs)


def _num(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.3f}"


def least_matrix(result: TwoFailureAnalysis) -> np.ndarray:
    """``n x n``: the least retained fraction of pair ``(f, g)`` at ``[f-1, g-1]`` and
    ``[g-1, f-1]``; NaN on the diagonal and for pairs not run."""
    n = result.pre_n
    out = np.full((n, n), math.nan)
    for row in result.per_pair():
        f, g = row["joints"]
        v = row["retained_r_min"]
        out[f - 1, g - 1] = out[g - 1, f - 1] = math.nan if v is None else v
    return out


def pair_folder(store: Path, first: JointLock, second: JointLock) -> Path:
    """The store folder of one pair of locks' chunks."""
    return store / (
        f"pair{first.joint}_{first.angle:+.9f}rad_{second.joint}_{second.angle:+.9f}rad"
    )


def _pair_results(
    arm: ArmModel,
    locks: tuple[JointLock, JointLock],
    pre: Analysis,
    options: VolumeOptions,
    ik: IKOptions,
    reach_samples: int,
    store: Path | None,
    resume: bool,
    asks: np.ndarray,
    progress: Callable[[int], None] | None,
) -> SampleResults:
    first, second = locks
    locked = locked_pair(arm, (first.joint, first.angle), (second.joint, second.angle))
    engine = BatchEngine(locked, ik)
    params = {
        **run_params(locked, options, ik, reach_samples),
        "locks": [
            {"joint": first.joint, "angle_rad": first.angle},
            {"joint": second.joint, "angle_rad": second.angle},
        ],
        "r_max": pre.r_max,
        "asks": params_digest({"asks": asks.tolist()}),
    }
    run_store = RunStore(pair_folder(store, first, second), params) if store is not None else None
    manifest = run_store.read_manifest() if run_store is not None else None
    # Only positions are asked, and the wrist test cuts pose IK only: no wrist reach needed.
    wrist = WristReach(math.inf, math.inf) if options.wrist_test else None
    return stored_volumes(
        engine,
        pre.r_max,
        options,
        run_store,
        manifest=manifest,
        manifest_extra={},
        resume=resume,
        progress=progress,
        wrist=wrist,
        asks=asks,
    )


def two_failure_analysis(
    arm: ArmModel,
    options: VolumeOptions | None = None,
    pairs: PairOptions | None = None,
    *,
    reach_samples: int = 1_000_000,
    ik: IKOptions | None = None,
    store: str | Path | None = None,
    resume: bool = False,
    progress: Callable[[int], None] | None = None,
    on_lock: Callable[[JointLock], None] | None = None,
    on_pair: Callable[[JointLock, JointLock], None] | None = None,
    single: FailureAnalysis | None = None,
) -> TwoFailureAnalysis:
    """The workspaces of ``arm`` after every two failures of ``pairs``' grid, 3-D task.

    Runs the one-failure analysis on the same grid first (``pre/`` and the
    ``lock*`` folders of ``store``), then every pair of locks (``pair*`` folders).

    Args:
        arm: The arm before any failure.
        options: Volume options (samples, seed, restarts, chunk), as ``analyze``'s.
        pairs: Pairs, lock angles and the one-failure tasks.
        reach_samples: Random joint vectors for R_max and the wrist reaches.
        ik: IK options of the batched engine.
        store: Folder for the chunks; ``None``: memory only.
        resume: Reuse the chunks already in ``store``.
        progress: Called with the number of samples finished by each chunk.
        on_lock: Called with each single failure before its samples are classified.
        on_pair: Called with each pair of failures before its samples are classified.
        single: The one-failure run on the same grid, if already run.

    Raises:
        InvalidOptionError: Bad joints, pairs, angles or tasks.
    """
    pair_opts = pairs or PairOptions()
    ik_opts = ik or IKOptions()
    pair_list = pair_opts.pair_list(arm)
    single_opts = pair_opts.single(arm)
    grid = [lock for lock, _ in single_opts.grid(arm)]  # bad angles fail here, before any work
    folder = Path(store) if store is not None else None
    if single is None:
        single = failure_analysis(
            arm,
            options,
            single_opts,
            reach_samples=reach_samples,
            ik=ik_opts,
            store=folder,
            resume=resume,
            progress=progress,
            on_lock=on_lock,
        )
    elif [lk.lock for lk in single.locks] != grid or "position" not in single.tasks:
        raise InvalidOptionError(
            "the one-failure run given is not on the grid of these pairs, or has no position task"
        )
    t0 = time.perf_counter()
    out = pair_workspaces(
        arm,
        single,
        pair_list,
        ik=ik_opts,
        reach_samples=reach_samples,
        prefilter=pair_opts.prefilter,
        store=folder,
        resume=resume,
        progress=progress,
        on_pair=on_pair,
    )
    return TwoFailureAnalysis(single, pair_opts, out, time.perf_counter() - t0)


def pair_workspaces(
    arm: ArmModel,
    single: FailureAnalysis,
    pair_list: list[tuple[int, int]],
    *,
    ik: IKOptions,
    reach_samples: int = 1_000_000,
    prefilter: bool = True,
    store: Path | None = None,
    resume: bool = False,
    progress: Callable[[int], None] | None = None,
    on_pair: Callable[[JointLock, JointLock], None] | None = None,
) -> tuple[PairWorkspace, ...]:
    """Every pair of locks of ``single``'s grid for the joint pairs ``pair_list``, 3-D task.

    The per-pair part of :func:`two_failure_analysis`, on whatever grid the
    one-failure run ``single`` (position task) locked: pairs in order, then
    the first joint's angles, then the second's. ``prefilter``: ask the doubly
    locked arm only about samples both single locks reached (module docstring).
    """
    folder = store
    if folder is not None:
        make_folder(folder)
    pre = single.pre
    post_opts = replace(pre.options, track_path=False)
    before = single.pre_reached("position")
    by_joint: dict[int, list[LockedWorkspace]] = {}
    for lk in single.locks:
        by_joint.setdefault(lk.lock.joint, []).append(lk)
    out = []
    for f, g in pair_list:
        for one in by_joint[f]:
            for two in by_joint[g]:
                locks = (one.lock, two.lock)
                if on_pair is not None:
                    on_pair(*locks)
                t1 = time.perf_counter()
                ask = before.copy()
                if prefilter:
                    ask &= one.reached["position"] & two.reached["position"]
                asks = np.where(ask, ASK_POSITION, 0).astype(np.int8)
                res = _pair_results(
                    arm,
                    locks,
                    pre,
                    post_opts,
                    ik,
                    reach_samples,
                    folder,
                    resume,
                    asks,
                    progress,
                )
                reached = ((res.flags & TASK_FLAG["position"]) != 0) & ask
                out.append(
                    PairWorkspace(
                        locks,
                        (one.is_design_angle, two.is_design_angle),
                        reached,
                        _volume("V_r", reached, pre, "position"),
                        Proportion(int(np.count_nonzero(reached)), int(before.sum())),
                        res.iterations,
                        time.perf_counter() - t1,
                    )
                )
    return tuple(out)


def pair_count(arm: ArmModel, pairs: PairOptions) -> int:
    """How many pairs of locks a run of ``pairs`` classifies."""
    per_joint: dict[int, int] = {}
    for lock, _ in pairs.single(arm).grid(arm):
        per_joint[lock.joint] = per_joint.get(lock.joint, 0) + 1
    return sum(per_joint[f] * per_joint[g] for f, g in pairs.pair_list(arm))
