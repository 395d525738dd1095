"""Fault-tolerance profiles of several arms, side by side (issue 5).

:func:`compare` checks every arm first (:func:`~ftrobot.studies.profile.check_arm`:
enough joints for the task, names that differ), then runs the profile of
:mod:`ftrobot.studies.profile` on each; :class:`Comparison` holds them and
prints them as one table, a column per robot.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ftrobot.arm.model import TASKS, ArmModel
from ftrobot.exceptions import InvalidOptionError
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


@dataclass(frozen=True)
class Comparison:
    """Profiles of several arms (:func:`compare`), in the order given."""

    profiles: tuple[RobotProfile, ...]

    def rows(self) -> list[tuple[str, list[str]]]:
        """The table's rows: a label and one cell per robot."""
        profs = self.profiles
        rows: list[tuple[str, list[str]]] = [
            ("joints", [str(p.n) for p in profs]),
            ("R_max [m]", [f"{p.analysis.r_max:.3f}" for p in profs]),
        ]
        for name in profs[0].analysis.report.measures:
            cells = []
            for p in profs:
                est = p.analysis.report.measures.get(name)
                cells.append("-" if est is None else _cell(*percent_interval(est)))
            rows.append((f"{name} [%]", cells))
        rows += [
            ("K at design point", [f"{p.analysis.k_design:.4f}" for p in profs]),
            ("K best", [f"{p.best.k:.4f}" for p in profs]),
            ("K best, R_max = 1", [f"{p.best.k_scaled:.4f}" for p in profs]),
        ]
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
        return "\n".join(lines)

    def to_json(self) -> list[dict[str, Any]]:
        """One object per robot (:meth:`RobotProfile.to_json`)."""
        return [p.to_json() for p in self.profiles]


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
            :func:`~ftrobot.studies.profile.profile` takes them.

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
    counts = ProfileOptions(**kwargs)
    if on_checked is not None:
        on_checked()
    out = []
    for arm in arms:
        progress = on_robot(arm.name) if on_robot is not None else None
        out.append(run_profile(arm, opts, counts, progress))
    return Comparison(tuple(out))
