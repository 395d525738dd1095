"""Fault-tolerance profiles of several arms, side by side (issue 5).

:func:`compare` checks every arm first (:func:`~ftrobot.studies.profile.check_arm`:
enough joints for the task, names that differ), then runs the profile of
:mod:`ftrobot.studies.profile` on each; :class:`Comparison` holds them and
prints them as one table, a column per robot.

For each arm with one degree of redundancy in the 6-D task (``n = m + 1 = 7``)
it also takes K at its best configuration on the design point's self-motion
loop (:func:`~ftrobot.kinematics.self_motion.maximize_k`: the configuration a
K-maximising redundancy resolution moves to without moving the tool), and,
with :attr:`~ftrobot.workspace.options.VolumeOptions.self_motion`, the global
``V_FT_best`` and ``V_FT_loop`` of :mod:`ftrobot.workspace.self_motion_volumes`.
Any other arm, or the 3-D task, has no one-dimensional self-motion loop at a
pose; its cells say "n/a" and :class:`DesignLoop` says why.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ftrobot.arm.model import TASKS, ArmModel
from ftrobot.arm.scale import K_S_MIN
from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.pairs import PairOptions, TwoFailureAnalysis, two_failure_analysis
from ftrobot.kinematics.self_motion import maximize_k, trace_self_motion
from ftrobot.studies.profile import ProfileOptions, RobotProfile, check_arm, run_profile
from ftrobot.workspace.estimate import VolumeEstimate
from ftrobot.workspace.options import VolumeOptions

#: Width of a robot's column in :meth:`Comparison.table` [characters].
COLUMN_WIDTH = 22


def percent_interval(estimate: VolumeEstimate) -> tuple[float, float, float]:
    """``(low, percent, high)``: a volume in percent of the R_max sphere, 95% interval."""
    lo, hi = estimate.ci95_percent()
    return lo, estimate.percent, hi


def _cell(lo: float, value: float, hi: float) -> str:
    return f"{value:.2f} [{lo:.2f},{hi:.2f}]"


#: Prefixes of the self-motion measures (their own rows, "n/a" for arms without a loop).
SELF_MOTION_MEASURES = ("V_FT_best(", "V_FT_loop(")


@dataclass(frozen=True)
class DesignLoop:
    """K at its best configuration on the design point's self-motion loop (6-D task).

    Attributes:
        robot: Robot name.
        reason: Why there is no loop (``""`` when there is one): the arm has not
            ``m + 1 = 7`` joints, or the task is the 3-D one.
        note: The table's cell without a loop, ``"n/a (6 joints)"`` or ``"n/a (3-D task)"``.
        k: Largest K (Eq. (3)) on the loop, refined (:func:`maximize_k`); NaN without a loop.
        q: Its configuration [rad] (empty without a loop).
        k_start: K at the design point.
        closed: The trace closed.
        length: Arc length of the loop [rad].
    """

    robot: str
    reason: str
    note: str = ""
    k: float = float("nan")
    q: tuple[float, ...] = ()
    k_start: float = float("nan")
    closed: bool = False
    length: float = float("nan")

    @property
    def applies(self) -> bool:
        """The arm has a one-dimensional self-motion loop in the task."""
        return not self.reason

    def to_json(self) -> dict[str, Any]:
        """``{"k_best", "q_rad", "k_design", "closed", "length_rad"}``, or ``{"n/a": reason}``."""
        if not self.applies:
            return {"n/a": self.reason}
        return {
            "k_best": self.k,
            "q_rad": list(self.q),
            "k_design": self.k_start,
            "closed": self.closed,
            "length_rad": self.length,
        }


def no_loop_reason(arm: ArmModel, task: str) -> str:
    """Why ``arm`` has no one-dimensional self-motion loop in ``task`` (``""``: it has one)."""
    if task != "pose":
        return (
            "the self-motion tracer follows the 6-D task (n = m + 1 = 7 joints); in the 3-D "
            "task the self-motion has n - 3 dimensions"
        )
    if arm.n != 7:
        return (
            f"{arm.n} joints: a self-motion loop needs one degree of redundancy in the 6-D "
            "task (n = m + 1 = 7)"
        )
    return ""


def design_loop(arm: ArmModel, task: str) -> DesignLoop:
    """The design point's self-motion loop and K at its best configuration on it."""
    reason = no_loop_reason(arm, task)
    if reason:
        note = "n/a (3-D task)" if task != "pose" else f"n/a ({arm.n} joints)"
        return DesignLoop(arm.name, reason, note)
    loop = trace_self_motion(arm, arm.design_q)
    if loop.stop_reason == "singular_start":
        why = "J loses rank at the design point, so no loop was traced: give --design-q"
        return DesignLoop(arm.name, why, "n/a (singular design point)")
    best = maximize_k(arm, arm.design_q, loop=loop)
    return DesignLoop(
        arm.name,
        "",
        "",
        float(best.k),
        tuple(float(x) for x in best.q),
        loop.k_start,
        loop.closed,
        loop.length,
    )


@dataclass(frozen=True)
class ScaleFree:
    """One arm's scale-free reading (``ftrobot analyze``'s, see :mod:`ftrobot.arm.scale`).

    Attributes:
        length: The characteristic length ``L`` every length was divided by [m].
        estimate: ``V_FT(K_s > K_S_MIN)`` in percent of the R_max sphere, on the
            first :attr:`VolumeEstimate.samples` samples of the arm's analysis.
    """

    length: float
    estimate: VolumeEstimate

    def to_json(self) -> dict[str, Any]:
        """``{"length_m", "value", "percent", "ci95_percent", "count", "samples", ...}``,
        the ``scale_free`` key of ``ftrobot analyze --json``."""
        return {"length_m": self.length, **self.estimate.to_dict()}


@dataclass(frozen=True)
class Comparison:
    """Profiles of several arms (:func:`compare`), in the order given.

    Attributes:
        profiles: One per arm.
        loops: The design point's self-motion loop of each arm (empty: not computed).
        self_motion: ``V_FT_best`` and ``V_FT_loop`` were asked for.
        pairs: Each arm's two-failure analysis on the same samples (empty: not computed).
        scale_free: Each arm's scale-free reading (empty: not computed), which
            the CLI adds (:func:`ftrobot.commands.common.scale_free_reading`).
    """

    profiles: tuple[RobotProfile, ...]
    loops: tuple[DesignLoop, ...] = ()
    self_motion: bool = False
    pairs: tuple[TwoFailureAnalysis, ...] = ()
    scale_free: tuple[ScaleFree, ...] = ()

    def rows(self) -> list[tuple[str, list[str]]]:
        """The table's rows: a label and one cell per robot."""
        profs = self.profiles
        rows: list[tuple[str, list[str]]] = [
            ("joints", [str(p.n) for p in profs]),
            ("R_max [m]", [f"{p.analysis.r_max:.3f}" for p in profs]),
        ]
        for name in profs[0].analysis.report.measures:
            if name.startswith(SELF_MOTION_MEASURES):
                continue
            cells = []
            for p in profs:
                est = p.analysis.report.measures.get(name)
                cells.append("-" if est is None else _cell(*percent_interval(est)))
            rows.append((f"{name} [%]", cells))
        if self.scale_free:
            rows += [
                (
                    f"V_FT(K_s>{K_S_MIN:g}) [%]",
                    [_cell(*percent_interval(r.estimate)) for r in self.scale_free],
                ),
                ("L, scale-free [m]", [f"{r.length:.3f}" for r in self.scale_free]),
            ]
        rows += [
            ("K at design point", [f"{p.analysis.k_design:.4f}" for p in profs]),
            ("K best", [f"{p.best.k:.4f}" for p in profs]),
            ("K best, R_max = 1", [f"{p.best.k_scaled:.4f}" for p in profs]),
        ]
        if self.loops:
            rows.append(
                (
                    "K best on design loop",
                    [f"{d.k:.4f}" if d.applies else d.note for d in self.loops],
                )
            )
        if self.self_motion:
            rows += self._self_motion_rows()
        for t in TASKS:
            label = "critical joint 6-D" if t == "pose" else "critical joint 3-D"
            cells = [
                f"{p.critical[t].joint} ({100 * p.critical[t].share:.0f}%)"
                if t in p.critical
                else "-"
                for p in profs
            ]
            rows.append((label, cells))
        if any(p.failure is not None for p in profs):
            rows += _failure_rows(profs)
        if self.pairs:
            rows += _pair_rows(self.pairs)
        return rows

    def _self_motion_rows(self) -> list[tuple[str, list[str]]]:
        """``V_FT_best`` and ``V_FT_loop`` per threshold, percent +- standard error."""
        names: list[str] = []
        for p in self.profiles:
            names += [
                n
                for n in p.analysis.report.measures
                if n.startswith(SELF_MOTION_MEASURES) and n not in names
            ]
        rows = []
        for name in names:
            cells = []
            for p, d in zip(self.profiles, self.loops, strict=True):
                est = p.analysis.report.measures.get(name)
                if est is not None:
                    cells.append(f"{est.percent:.2f} +- {est.percent_stderr:.2f}")
                else:
                    cells.append(d.note or "-")
            rows.append((f"{name} [%]", cells))
        return rows

    def table(self) -> str:
        """One table: a column per robot, volumes in percent of the R_max sphere [95%]."""
        first = self.profiles[0].analysis
        task = first.options.task
        width = COLUMN_WIDTH
        head = (
            f"Fault tolerance compared ({first.options.samples:,} workspace samples, seed "
            f"{first.options.seed}; K in the {'6-D' if task == 'pose' else '3-D positioning'} "
            f"task; volumes in % of the R_max sphere [95% interval]; critical joint over "
            f"{self.profiles[0].joint_samples:,} uniform joint configurations)"
        )
        lines = [head, f"{'':<{width}}" + "".join(f"{p.robot:>{width}}" for p in self.profiles)]
        lines += [
            f"{lab:<{width}}" + "".join(f"{c:>{width}}" for c in cells)
            for lab, cells in self.rows()
        ]
        if self.scale_free:
            lines.append(
                f"V_FT(K_s>{K_S_MIN:g}): the scale-free reading of `ftrobot analyze`, every length "
                "over the arm's length L (the chain's length from its first joint to the tip), "
                f"on the first {self.scale_free[0].estimate.samples:,} of the samples"
            )
        return "\n".join(lines)

    def to_json(self) -> list[dict[str, Any]]:
        """One object per robot (:meth:`RobotProfile.to_json`), plus ``design_loop``
        (and ``two_failures``, ``scale_free`` when computed).

        With :attr:`self_motion`, an arm without a loop gets
        ``"self_motion": {"n/a": reason}`` (the others have the analysis's key).
        """
        out = [p.to_json() for p in self.profiles]
        for obj, d in zip(out, self.loops, strict=False):
            obj["design_loop"] = d.to_json()
            if self.self_motion and not d.applies:
                obj["self_motion"] = {"n/a": d.reason}
        for obj, two in zip(out, self.pairs, strict=False):
            obj["two_failures"] = two_failure_summary(two)
        for obj, reading in zip(out, self.scale_free, strict=False):
            obj["scale_free"] = reading.to_json()
        return out


def two_failure_summary(result: TwoFailureAnalysis) -> dict[str, Any]:
    """The two-failure keys of ``ftrobot compare --json`` (3-D task): the worst pair, its
    least retained fraction, and the workspace guaranteed after any two failures of the grid."""
    volume, share = result.guaranteed_two()
    return {
        "angles_per_joint": result.options.angle_count,
        "pairs_of_locks": len(result.pairs),
        "worst_pair": list(result.worst_pair()),
        "least_retained_r": result.least_retained().retained.to_dict(),
        "least_retained_angles_rad": [lk.angle for lk in result.least_retained().locks],
        "guaranteed_two_V_r": volume.to_dict(),
        "guaranteed_two_retained_r": share.to_dict(),
    }


def _pair_rows(pairs: Sequence[TwoFailureAnalysis]) -> list[tuple[str, list[str]]]:
    """Worst pair, its least retained fraction and the workspace kept after any two failures."""
    worst, least, kept = [], [], []
    for two in pairs:
        f, g = two.worst_pair()
        low = two.least_retained().retained
        lo, hi = low.ci95()
        volume, _ = two.guaranteed_two()
        worst.append(f"{f}-{g}")
        least.append(f"{low.fraction:.3f} [{lo:.3f},{hi:.3f}]")
        kept.append(_cell(*percent_interval(volume)))
    return [
        ("worst failed pair 3-D", worst),
        ("least retained, 2 failures", least),
        ("guaranteed V_r, 2 fail. [%]", kept),
    ]


def _failure_rows(profs: Sequence[RobotProfile]) -> list[tuple[str, list[str]]]:
    """Worst joint, least retained fraction and guaranteed workspace after one failure."""
    rows: list[tuple[str, list[str]]] = []
    for task, key, dim in (("position", "r", "3-D"), ("pose", "6d", "6-D")):
        worst, least, kept = [], [], []
        for p in profs:
            f = p.failure
            if f is None or task not in f.tasks:
                worst.append("-")
                least.append("-")
                kept.append("-")
                continue
            low = f.least_retained(task)
            lo, hi = low.ci95()
            volume, _ = f.guaranteed(task)
            worst.append(str(f.worst_joint(task)))
            least.append(f"{low.fraction:.3f} [{lo:.3f},{hi:.3f}]")
            kept.append(_cell(*percent_interval(volume)))
        rows += [
            (f"worst failed joint {dim}", worst),
            (f"least retained {dim}", least),
            (f"guaranteed V_{key} [%]", kept),
        ]
    return rows


def compare(
    arms: Sequence[ArmModel],
    options: VolumeOptions | None = None,
    *,
    on_robot: Callable[[str], Callable[[int], None] | None] | None = None,
    on_checked: Callable[[], None] | None = None,
    **kwargs: Any,
) -> Comparison:
    """The profile of each arm, after checking every arm first.

    Args:
        arms: The arms; names must differ.
        options: Volume options shared by all.
        on_robot: Called with each robot's name before its profile; may return
            a progress callback for its samples.
        on_checked: Called once every argument has been checked, before any work
            (the CLI compiles the kernels there).
        **kwargs: The fields of :class:`~ftrobot.studies.profile.ProfileOptions`
            (``reach_samples``, ``joint_samples``, ``starts``, ``maxiter``), as
            :func:`~ftrobot.studies.profile.profile` takes them, and ``pair_angles``:
            lock angles per joint of the two-failure analysis in the 3-D task
            (:class:`~ftrobot.failure.pairs.PairOptions`, the design angle among
            them; default 0: none), on each arm's own samples.

    With ``options.self_motion`` the 7-joint arms also get ``V_FT_best`` and
    ``V_FT_loop``; every other arm runs without them (its cells say "n/a").

    Raises:
        InvalidOptionError: No arm, a repeated name, too few joints for the
            task, or bad counts.
    """
    opts = options or VolumeOptions()
    if not arms:
        raise InvalidOptionError("give at least one robot to compare")
    names = [a.name for a in arms]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InvalidOptionError(f"robot {repeated[0]!r} is given more than once")
    for arm in arms:
        check_arm(arm, opts.task)
    pair_angles = int(kwargs.pop("pair_angles", 0))
    if pair_angles < 0:
        raise InvalidOptionError(f"pair_angles must be >= 0 (0: none), got {pair_angles}")
    counts = ProfileOptions(**kwargs)
    pair_opts = PairOptions(angle_count=pair_angles) if pair_angles else None
    if pair_opts is not None:
        for arm in arms:
            pair_opts.single(arm).grid(arm)  # too few joints, bad grids: refused before any work
    if on_checked is not None:
        on_checked()
    out = []
    loops = []
    pairs = []
    for arm in arms:
        progress = on_robot(arm.name) if on_robot is not None else None
        reason = no_loop_reason(arm, opts.task)
        arm_opts = replace(opts, self_motion=False) if reason else opts
        prof = run_profile(arm, arm_opts, counts, progress)
        out.append(prof)
        loops.append(design_loop(arm, opts.task))
        if pair_opts is not None:
            from ftrobot.failure.grid import failure_analysis

            single = failure_analysis(
                arm,
                failure=pair_opts.single(arm),
                reach_samples=counts.reach_samples,
                pre=prof.analysis,
            )
            pairs.append(
                two_failure_analysis(
                    arm, pairs=pair_opts, reach_samples=counts.reach_samples, single=single
                )
            )
    return Comparison(tuple(out), tuple(loops), opts.self_motion, tuple(pairs))
