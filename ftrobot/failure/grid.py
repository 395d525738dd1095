"""Post-failure workspaces: what the arm still reaches with joint f locked at angle theta.

K (Eq. (3)) is local: it says how well the arm moves at one configuration
after a joint locks. This module measures the global consequence. For every
failed joint ``f`` and lock angle ``theta`` the arm becomes
:meth:`ArmModel.locked(f, theta) <ftrobot.arm.model.ArmModel.locked>`, a
serial chain of ``n - 1`` joints, and the same Monte Carlo samples as
:func:`~ftrobot.workspace.analysis.analyze` (same seed: sample ``i`` is the same
target pose) are classified for it by the same compiled kernel, IK, restarts
and wrist test. With ``N`` samples in the ball of radius ``R = 1.1 R_max`` (the
pre-failure ``R_max``) and ``N_x`` of them reached after the failure,

.. math:: V^{(f,\\theta)}_r \\approx \\frac{N^{(f,\\theta)}_{3d}}{N} \\frac{4}{3}\\pi R^3,
          \\qquad V^{(f,\\theta)}_{6d} \\approx \\frac{N^{(f,\\theta)}_{6d}}{N}
          \\frac{4}{3}\\pi R^3 \\pi^2

as Eq. (11)-(12), and the **retained fraction** is the binomial proportion

.. math:: \\rho^{(f,\\theta)} = \\frac{|A^{(f,\\theta)} \\cap A|}{|A|}

with ``A`` the samples reached before the failure and ``A^(f, theta)`` those
reached after it. The **guaranteed workspace** is the set of samples reached
after every failure of the grid, ``\\bigcap_{f,\\theta} A^{(f,\\theta)}``.

A configuration of the locked arm is a configuration of the arm before the
failure, so a target the unlocked arm cannot reach the locked arm cannot
reach either. The locked arm is therefore asked only about the samples the
unlocked arm reached (in the task at hand); :attr:`FailureOptions.prefilter`
turns this off, for checking.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel, JointLock, Task
from ftrobot.exceptions import InvalidOptionError
from ftrobot.files import make_folder
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import Analysis, analyze, run_params, stored_volumes
from ftrobot.workspace.classify import ASK_POSE, ASK_POSITION, POS_ANY, POSE_ANY
from ftrobot.workspace.estimate import VolumeEstimate
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import WristReach, wrist_reach, wrist_reach_samples
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.run_store import RunStore, check_holds_only, params_digest

#: The failure tasks, with the per-sample flag that says "reached" and the measure's name.
TASK_FLAG: dict[str, int] = {"position": POS_ANY, "pose": POSE_ANY}
TASK_MEASURE: dict[str, str] = {"position": "V_r", "pose": "V_6d"}
TASK_KEY: dict[str, str] = {"position": "r", "pose": "6d"}
FAILURE_TASKS: tuple[Task, ...] = ("position", "pose")

#: Lock angles per joint by default: evenly over the joint's range (plus its design angle).
DEFAULT_ANGLE_COUNT = 12
#: Most lock angles per joint (one every 0.1 degree of a full turn).
MAX_ANGLE_COUNT = 3600


@dataclass(frozen=True)
class Proportion:
    """A binomial proportion ``count / of`` with its standard error and exact interval.

    Attributes:
        count: Successes.
        of: Trials (0 gives NaN fraction and error).
    """

    count: int
    of: int

    def _estimate(self) -> VolumeEstimate:
        return VolumeEstimate("proportion", self.count, self.of, 1.0, "", 1.0)

    @property
    def fraction(self) -> float:
        """``count / of``."""
        return self.count / self.of if self.of else math.nan

    @property
    def stderr(self) -> float:
        """Binomial standard error of :attr:`fraction`."""
        return self._estimate().fraction_stderr if self.of else math.nan

    def ci95(self) -> tuple[float, float]:
        """Clopper-Pearson 95% interval of :attr:`fraction`."""
        return self._estimate().interval(0.95) if self.of else (math.nan, math.nan)

    def to_dict(self) -> dict[str, Any]:
        """``{"fraction", "stderr", "ci95", "count", "of"}`` (JSON: NaN as null)."""
        return {
            "fraction": _finite(self.fraction),
            "stderr": _finite(self.stderr),
            "ci95": [_finite(x) for x in self.ci95()],
            "count": self.count,
            "of": self.of,
        }


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def lock_angles(
    arm: ArmModel, joint: int, count: int = DEFAULT_ANGLE_COUNT
) -> tuple[tuple[float, ...], int]:
    """The default lock angles of ``joint`` [rad] and the index of its design angle.

    ``count`` angles evenly over the joint's range (a full-turn joint: ``count``
    angles a turn apart by ``2 pi / count`` from its lower limit, the upper
    limit being the same angle; a limited joint: both limits and ``count - 2``
    angles between), plus the design-point angle unless it is one of them,
    in increasing order.

    Raises:
        InvalidOptionError: ``joint`` out of range or ``count < 1``.
    """
    j = arm.check_joint(joint)
    if count < 1:
        raise InvalidOptionError(f"the number of lock angles must be >= 1, got {count}")
    lo, hi = float(arm.lower[j - 1]), float(arm.upper[j - 1])
    if arm.wraps[j - 1]:
        grid = [lo + 2 * math.pi * k / count for k in range(count)]
    elif count == 1:
        grid = [0.5 * (lo + hi)]
    else:
        grid = [float(x) for x in np.linspace(lo, hi, count)]
    design = float(arm.design_q[j - 1])
    for k, a in enumerate(grid):
        if _same_angle(a, design, bool(arm.wraps[j - 1])):
            grid[k] = design  # the same lock, named by the design angle
            return tuple(sorted(grid)), sorted(grid).index(design)
    angles = sorted([*grid, design])
    return tuple(angles), angles.index(design)


def lock_angles_with_design(arm: ArmModel, joint: int, count: int) -> tuple[tuple[float, ...], int]:
    """``count`` lock angles of ``joint`` [rad], its design angle among them, and its index.

    The two-failure run's grid (``ftrobot failure --failures 2``: 7 angles a
    joint by default). A full-turn joint: ``count`` angles ``2 pi / count``
    apart starting from the design angle, each brought into ``[lower, lower +
    2 pi)``. A limited joint: the grid of :func:`lock_angles` with ``count - 1``
    angles plus the design angle; when the design angle is on that grid, the
    grid of ``count`` angles if the design angle is on it too, else the
    ``count - 1`` angles (the one case with fewer than ``count``). Increasing order.

    Raises:
        InvalidOptionError: ``joint`` out of range or ``count < 1``.
    """
    j = arm.check_joint(joint)
    if count < 1:
        raise InvalidOptionError(f"the number of lock angles must be >= 1, got {count}")
    design = float(arm.design_q[j - 1])
    if arm.wraps[j - 1]:
        lo = float(arm.lower[j - 1])
        grid = [design] + [
            lo + (design + 2 * math.pi * k / count - lo) % (2 * math.pi) for k in range(1, count)
        ]
        angles = sorted(grid)
        return tuple(angles), angles.index(design)
    if count == 1:
        return (design,), 0
    narrow, at = lock_angles(arm, j, count - 1)
    if len(narrow) == count:
        return narrow, at
    wider, at_wider = lock_angles(arm, j, count)
    return (wider, at_wider) if len(wider) == count else (narrow, at)


def _same_angle(a: float, b: float, wraps: bool) -> bool:
    d = abs(a - b)
    if wraps:
        d = abs((d + math.pi) % (2 * math.pi) - math.pi)
    return d <= 1e-9


def _check_distinct(angles: tuple[float, ...], wraps: bool, joint: int) -> None:
    """Refuse two lock angles that are one lock (within 1e-9 rad, or a turn apart).

    Such angles would be measured twice, and their store folders
    (:func:`lock_folder`, nine decimals) could be one folder.

    Raises:
        InvalidOptionError: Two angles are the same lock of ``joint``.
    """
    for i, a in enumerate(angles):
        for b in angles[:i]:
            if _same_angle(a, b, wraps) or f"{a:+.9f}" == f"{b:+.9f}":
                near = abs(a - b) <= 1e-9 or f"{a:+.9f}" == f"{b:+.9f}"
                turn = "" if near else " (a full-turn joint: angles a turn apart are one lock)"
                raise InvalidOptionError(
                    f"lock angles {math.degrees(b):.10g} and {math.degrees(a):.10g} deg are the "
                    f"same lock of joint {joint}{turn}; give each --angle once"
                )


@dataclass(frozen=True)
class FailureOptions:
    """What ``ftrobot failure`` locks and measures.

    Attributes:
        joints: Failed joints, 1-based (``None``: every joint).
        angle_count: Lock angles per joint when ``angles`` is not given (:func:`lock_angles`).
        angles: The same explicit lock angles for every joint [rad] (``None``: the default grid).
        tasks: ``"position"`` (V_r) and/or ``"pose"`` (V_6d).
        prefilter: Ask the locked arm only about samples the unlocked arm reached.
        count_design: ``angle_count`` includes the design angle
            (:func:`lock_angles_with_design`, the two-failure grid) instead of
            being the grid's count plus the design angle (:func:`lock_angles`).
    """

    joints: tuple[int, ...] | None = None
    angle_count: int = DEFAULT_ANGLE_COUNT
    angles: tuple[float, ...] | None = None
    tasks: tuple[Task, ...] = FAILURE_TASKS
    prefilter: bool = True
    count_design: bool = False

    def __post_init__(self) -> None:
        if not 1 <= self.angle_count <= MAX_ANGLE_COUNT:
            raise InvalidOptionError(
                f"the number of lock angles per joint must be between 1 and {MAX_ANGLE_COUNT} "
                f"(one every 0.1 degree of a full turn), got {self.angle_count}"
            )
        if self.angles is not None:
            if not self.angles:
                raise InvalidOptionError("give at least one lock angle")
            bad = [a for a in self.angles if not math.isfinite(a)]
            if bad:
                raise InvalidOptionError(f"lock angles must be finite numbers, got {bad[0]}")
        if not self.tasks or any(t not in TASK_FLAG for t in self.tasks):
            raise InvalidOptionError(
                f"failure tasks are 'position' and/or 'pose', got {list(self.tasks)}"
            )
        if self.joints is not None and not self.joints:
            raise InvalidOptionError("give at least one joint to lock")

    def grid(self, arm: ArmModel) -> list[tuple[JointLock, bool]]:
        """Every ``(lock, is the design angle)`` of the run, joint by joint.

        Raises:
            InvalidOptionError: A joint out of range, or an angle outside a joint's limits.
        """
        joints = self.joints if self.joints is not None else tuple(range(1, arm.n + 1))
        out: list[tuple[JointLock, bool]] = []
        for joint in joints:
            j = arm.check_joint(joint)
            if self.angles is None:
                grid_of = lock_angles_with_design if self.count_design else lock_angles
                angles, design = grid_of(arm, j, self.angle_count)
                flags = [k == design for k in range(len(angles))]
            else:
                angles = tuple(float(a) for a in self.angles)
                _check_distinct(angles, bool(arm.wraps[j - 1]), j)
                d = float(arm.design_q[j - 1])
                flags = [_same_angle(a, d, bool(arm.wraps[j - 1])) for a in angles]
            for angle, is_design in zip(angles, flags, strict=True):
                lock = arm.locked(j, angle).failure  # checks the angle against the limits
                assert lock is not None
                out.append((lock, is_design))
        return out


@dataclass(frozen=True)
class LockedWorkspace:
    """The workspace left after one locked-joint failure.

    Attributes:
        lock: The failure.
        is_design_angle: The joint is locked at its design-point angle.
        reached: Task -> per-sample flags: reached by the locked arm.
        measures: Task -> post-failure V_r / V_6d.
        retained: Task -> retained fraction among the samples reached before the failure.
        iterations: Per sample, the IK steps the locked arm spent on it.
        seconds: Wall time [s] of this lock (reach of its wrist points and volumes).
    """

    lock: JointLock
    is_design_angle: bool
    reached: dict[str, np.ndarray]
    measures: dict[str, VolumeEstimate]
    retained: dict[str, Proportion]
    iterations: np.ndarray
    seconds: float

    def to_json(self, tasks: Sequence[str]) -> dict[str, Any]:
        """One entry of the JSON's ``locks`` list (keys of tasks not run are null)."""
        out: dict[str, Any] = {
            "joint": self.lock.joint,
            "joint_name": self.lock.name,
            "angle_rad": self.lock.angle,
            "is_design_angle": self.is_design_angle,
        }
        for task in FAILURE_TASKS:
            key = TASK_KEY[task]
            run = task in tasks
            out[TASK_MEASURE[task]] = self.measures[task].to_dict() if run else None
            out[f"retained_{key}"] = self.retained[task].to_dict() if run else None
        return out


@dataclass(frozen=True)
class FailureAnalysis:
    """Result of :func:`failure_analysis`.

    Attributes:
        pre: The analysis of the arm before any failure (same samples).
        options: What was locked and measured.
        locks: One :class:`LockedWorkspace` per failure, joint by joint, angles increasing.
        seconds: Wall time of the post-failure part [s].
    """

    pre: Analysis
    options: FailureOptions
    locks: tuple[LockedWorkspace, ...]
    seconds: float
    wraps: tuple[bool, ...] = ()

    def pre_arm_wraps(self, joint: int) -> bool:
        """Whether ``joint``'s range is a full turn (its lock angles wrap)."""
        return bool(self.wraps[joint - 1]) if self.wraps else False

    @property
    def tasks(self) -> tuple[Task, ...]:
        """The tasks measured."""
        return self.options.tasks

    @property
    def joints(self) -> list[int]:
        """The failed joints, in order."""
        return list(dict.fromkeys(lk.lock.joint for lk in self.locks))

    def pre_reached(self, task: str) -> np.ndarray:
        """Per-sample flags: reached before the failure in ``task``."""
        return (self.pre.results.flags & TASK_FLAG[task]) != 0

    def guaranteed(self, task: str) -> tuple[VolumeEstimate, Proportion]:
        """The samples reached after every failure: volume, and share of the pre-failure ones."""
        mask = self.pre_reached(task).copy()
        for lk in self.locks:
            mask &= lk.reached[task]
        pre = self.pre_reached(task)
        return (
            _volume(TASK_MEASURE[task], mask, self.pre, task),
            Proportion(int(mask.sum()), int(pre.sum())),
        )

    def per_joint(self) -> list[dict[str, Any]]:
        """Per joint: least, mean and largest retained fraction over its angles; the worst angle."""
        out = []
        for joint in self.joints:
            locks = [lk for lk in self.locks if lk.lock.joint == joint]
            row: dict[str, Any] = {"joint": joint, "joint_name": locks[0].lock.name}
            for task in FAILURE_TASKS:
                key = TASK_KEY[task]
                if task not in self.tasks:
                    for stat in ("min", "mean", "max"):
                        row[f"retained_{key}_{stat}"] = None
                    row[f"worst_angle_{key}_rad"] = None
                    continue
                fr = np.array([lk.retained[task].fraction for lk in locks])
                some = bool(np.isfinite(fr).any())  # all NaN: nothing reached before the failure
                worst = int(np.nanargmin(fr)) if some else 0
                row[f"retained_{key}_min"] = _finite(float(np.nanmin(fr))) if some else None
                row[f"retained_{key}_mean"] = _finite(float(np.nanmean(fr))) if some else None
                row[f"retained_{key}_max"] = _finite(float(np.nanmax(fr))) if some else None
                row[f"worst_angle_{key}_rad"] = locks[worst].lock.angle
            out.append(row)
        return out

    def worst_joint(self, task: str) -> int:
        """The joint whose least retained fraction (over its angles) is smallest.

        Ties (several joints that keep nothing at some angle) go to the joint whose
        mean over its angles is smallest.
        """
        key = TASK_KEY[task]

        def badness(row: dict[str, Any]) -> tuple[float, float]:
            low, mean = row[f"retained_{key}_min"], row[f"retained_{key}_mean"]
            return (math.inf if low is None else low, math.inf if mean is None else mean)

        return int(min(self.per_joint(), key=badness)["joint"])

    def least_retained(self, task: str) -> Proportion:
        """The smallest retained fraction over every joint and angle."""
        return min((lk.retained[task] for lk in self.locks), key=lambda p: p.fraction)

    def survivors(self, task: str) -> np.ndarray:
        """Per sample, how many design-angle failures it survives (-1: not reached before)."""
        count = np.zeros(len(self.pre.results), dtype=np.int64)
        for lk in self.locks:
            if lk.is_design_angle:
                count += lk.reached[task]
        return np.where(self.pre_reached(task), count, -1)

    def workspace_points(self, limit: int = 2000) -> dict[str, Any]:
        """``Analysis.workspace_points`` of the pre-failure run (positions, K, 6-D flags) and,
        per task, the joints whose design-angle failure each point survives."""
        base = self.pre.workspace_points(limit)
        count = min(len(self.pre.results), max(limit * 4, 1))
        pre_r = self.pre_reached("position")[:count]
        keep = np.flatnonzero(pre_r)[:limit]
        design = [lk for lk in self.locks if lk.is_design_angle]
        out: dict[str, Any] = {**base, "design_angle_joints": [lk.lock.joint for lk in design]}
        for task in self.tasks:
            out[f"survives_{TASK_KEY[task]}"] = [
                [lk.lock.joint for lk in design if lk.reached[task][i]] for i in keep
            ]
        return out

    def to_json(self, workspace_limit: int = 2000) -> dict[str, Any]:
        """The stable JSON form (documented in ``docs/failure.md``)."""
        opts = self.pre.options
        pre = {}
        guaranteed: dict[str, Any] = {}
        for task in FAILURE_TASKS:
            name = TASK_MEASURE[task]
            run = task in self.tasks
            pre[name] = self.pre.report.measures[name].to_dict() if run else None
            if run:
                vol, frac = self.guaranteed(task)
                guaranteed[name] = vol.to_dict()
                guaranteed[f"retained_{TASK_KEY[task]}"] = frac.to_dict()
            else:
                guaranteed[name] = None
                guaranteed[f"retained_{TASK_KEY[task]}"] = None
        return {
            "robot": self.pre.robot,
            "samples": opts.samples,
            "seed": opts.seed,
            "restarts": opts.restarts,
            "tasks": list(self.tasks),
            "r_max_m": self.pre.r_max,
            "prefilter": self.options.prefilter,
            "pre": pre,
            "locks": [lk.to_json(self.tasks) for lk in self.locks],
            "per_joint": self.per_joint(),
            "guaranteed": guaranteed,
            "seconds": self.seconds,
            "workspace_points": self.workspace_points(workspace_limit),
        }

    def table(self) -> str:
        """Per lock: post-failure volumes and retained fractions; then per joint and overall."""
        tasks = self.tasks
        lines = [
            f"Post-failure workspace of {self.pre.robot} ({self.pre.options.samples:,} samples, "
            f"seed {self.pre.options.seed}, restarts {self.pre.options.restarts}; volumes in % of "
            "the R_max sphere ± s.e.; retained = share of the pre-failure samples still reached)"
        ]
        head = f"{'joint':>5} {'angle [deg]':>11} "
        for task in tasks:
            name = TASK_MEASURE[task]
            head += f"{name + ' [%]':>16} {'retained ' + TASK_KEY[task]:>22} "
        lines.append(head.rstrip())
        row = f"{'-':>5} {'(none)':>11} "
        for task in tasks:
            est = self.pre.report.measures[TASK_MEASURE[task]]
            row += f"{est.percent:>8.2f} ± {est.percent_stderr:<5.2f} {'1':>22} "
        lines.append(row.rstrip())
        for lk in self.locks:
            mark = "*" if lk.is_design_angle else " "
            row = f"{lk.lock.joint:>5} {math.degrees(lk.lock.angle):>10.1f}{mark} "
            for task in tasks:
                est = lk.measures[task]
                p = lk.retained[task]
                lo, hi = p.ci95()
                row += (
                    f"{est.percent:>8.2f} ± {est.percent_stderr:<5.2f} "
                    f"{p.fraction:>7.3f} [{lo:.3f},{hi:.3f}] "
                )
            lines.append(row.rstrip())
        lines.append("(* the design-point angle)")
        for task in tasks:
            key = TASK_KEY[task]
            vol, frac = self.guaranteed(task)
            least = self.least_retained(task)
            lines.append(
                f"{TASK_MEASURE[task]}: worst joint {self.worst_joint(task)} (least retained "
                f"{least.fraction:.3f}); guaranteed after any single failure of the grid: "
                f"{vol.percent:.2f} ± {vol.percent_stderr:.2f} % of the R_max sphere, "
                f"{frac.fraction:.3f} of the pre-failure workspace"
            )
            least_of = [(r["joint"], r[f"retained_{key}_min"]) for r in self.per_joint()]
            per = ", ".join(f"{j}: {'-' if v is None else f'{v:.3f}'}" for j, v in least_of)
            lines.append(f"  least retained {key} per joint: {per}")
        return "\n".join(lines)


def _volume(name: str, mask: np.ndarray, pre: Analysis, task: str) -> VolumeEstimate:
    """Eq. (11) or (12) of the samples in ``mask``, on the pre-failure sampling ball."""
    opts = pre.options
    radius = opts.radius_factor * pre.r_max
    v3 = 4.0 / 3.0 * math.pi * radius**3
    six = task == "pose"
    return VolumeEstimate(
        name,
        int(np.count_nonzero(mask)),
        len(mask),
        v3 * math.pi**2 if six else v3,
        "m^3 rad^3" if six else "m^3",
        100.0 * opts.radius_factor**3,
    )


#: The file in a failure store that says which method made it (``ftrobot failure --method``).
METHOD_FILE = "method.json"


def is_failure_store_entry(path: Path) -> bool:
    """Whether ``path`` (an entry of a folder) belongs in a failure store.

    Its method file, the pre-failure run ``pre/``, one ``lock*`` folder per
    lock, one ``pair*`` folder per pair of locks (``--failures 2``,
    :mod:`ftrobot.failure.pairs`), and the temporary files of interrupted writes.
    """
    name = path.name
    if name.startswith(".") and name.endswith(".tmp"):
        return True
    if name == METHOD_FILE:
        return not path.is_dir()
    return path.is_dir() and (name == "pre" or name.startswith(("lock", "pair")))


def check_failure_store(folder: str | Path) -> None:
    """Refuse a failure store folder that holds another store or other files.

    Raises:
        StoreError: An entry that is not of a failure store (an analyze run
            store's manifest or chunks, say); nothing is changed.
    """
    check_holds_only(Path(folder), is_failure_store_entry, "a failure store")


def lock_folder(store: Path, lock: JointLock) -> Path:
    """The store folder of one failure's chunks."""
    return store / f"lock{lock.joint}_{lock.angle:+.9f}rad"


def _locked_results(
    arm: ArmModel,
    lock: JointLock,
    pre: Analysis,
    options: VolumeOptions,
    ik: IKOptions,
    reach_samples: int,
    store: Path | None,
    resume: bool,
    asks: np.ndarray | None,
    progress: Callable[[int], None] | None,
) -> SampleResults:
    locked = arm.locked(lock.joint, lock.angle)
    engine = BatchEngine(locked, ik)
    params = {
        **run_params(locked, options, ik, reach_samples),
        "lock": {"joint": lock.joint, "angle_rad": lock.angle},
        "r_max": pre.r_max,
        "asks": None if asks is None else params_digest({"asks": asks.tolist()}),
    }
    run_store = RunStore(lock_folder(store, lock), params) if store is not None else None
    manifest = run_store.read_manifest() if run_store is not None else None
    wrist = None
    if options.wrist_test:
        if asks is not None and not np.any(asks & ASK_POSE):
            # no pose asked: the wrist test cuts pose IK only, so its reach is not needed
            wrist = WristReach(math.inf, math.inf)
        else:
            wrist = wrist_reach(engine, wrist_reach_samples(reach_samples), options.seed)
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


def failure_asks(pre: Analysis, tasks: Sequence[str]) -> np.ndarray:
    """What the locked arm is asked about each sample: only what the unlocked arm reached.

    A sample reached before the failure in position is asked its position; one
    reached in pose, its pose too (:data:`~ftrobot.workspace.classify.ASK_POSE`;
    the pose IK starts from the position solution as well, so a pose asks both).
    With the position task alone no pose is asked.
    """
    flags = pre.results.flags
    asks = np.zeros(len(flags), dtype=np.int8)
    if "position" in tasks:
        asks[(flags & POS_ANY) != 0] |= ASK_POSITION
    if "pose" in tasks:
        asks[(flags & POSE_ANY) != 0] |= ASK_POSITION | ASK_POSE
    return asks


def failure_analysis(
    arm: ArmModel,
    options: VolumeOptions | None = None,
    failure: FailureOptions | None = None,
    *,
    reach_samples: int = 1_000_000,
    ik: IKOptions | None = None,
    store: str | Path | None = None,
    resume: bool = False,
    progress: Callable[[int], None] | None = None,
    on_lock: Callable[[JointLock], None] | None = None,
    pre: Analysis | None = None,
) -> FailureAnalysis:
    """The post-failure workspaces of ``arm`` for every lock of ``failure``'s grid.

    Args:
        arm: The arm before any failure.
        options: Volume options (samples, seed, restarts, chunk): the same as
            ``analyze``'s, so sample ``i`` is the same target before and after.
        failure: Joints, lock angles and tasks.
        reach_samples: Random joint vectors for R_max and the wrist reaches.
        ik: IK options of the batched engine.
        store: Folder for the chunks (``pre/`` and one folder per lock); ``None``: memory only.
        resume: Reuse the chunks already in ``store``.
        progress: Called with the number of samples finished by each chunk.
        on_lock: Called with each failure before its samples are classified.
        pre: The analysis of ``arm`` before any failure, if already run (its
            options then replace ``options``; ``store`` holds only the locks).

    Raises:
        InvalidOptionError: Bad joints, angles or tasks (see :class:`FailureOptions`).
    """
    opts = pre.options if pre is not None else options or VolumeOptions()
    fail = failure or FailureOptions()
    ik_opts = ik or IKOptions()
    grid = fail.grid(arm)
    folder = Path(store) if store is not None else None
    if folder is not None:
        check_failure_store(folder)
        make_folder(folder)  # the store folder itself; its parent must exist
    if pre is None:
        pre = analyze(
            arm,
            opts,
            reach_samples=reach_samples,
            ik=ik_opts,
            store=folder / "pre" if folder is not None else None,
            resume=resume,
            progress=progress,
        )
    post_opts = replace(opts, track_path=False)
    asks = failure_asks(pre, fail.tasks) if fail.prefilter else None
    t0 = time.perf_counter()
    locks = []
    for lock, is_design in grid:
        if on_lock is not None:
            on_lock(lock)
        t1 = time.perf_counter()
        res = _locked_results(
            arm,
            lock,
            pre,
            post_opts,
            ik_opts,
            reach_samples,
            folder,
            resume,
            asks,
            progress,
        )
        reached: dict[str, np.ndarray] = {}
        measures: dict[str, VolumeEstimate] = {}
        retained: dict[str, Proportion] = {}
        for task in fail.tasks:
            flag = TASK_FLAG[task]
            before = (pre.results.flags & flag) != 0
            after = (res.flags & flag) != 0
            if fail.prefilter:
                after &= before
            reached[task] = after
            measures[task] = _volume(TASK_MEASURE[task], after, pre, task)
            retained[task] = Proportion(int(np.count_nonzero(after & before)), int(before.sum()))
        locks.append(
            LockedWorkspace(
                lock,
                is_design,
                reached,
                measures,
                retained,
                res.iterations,
                time.perf_counter() - t1,
            )
        )
    return FailureAnalysis(
        pre, fail, tuple(locks), time.perf_counter() - t0, tuple(bool(w) for w in arm.wraps)
    )
