"""Figures of an artificial-limit study (:mod:`ftrobot.failure.limits`).

* :func:`plot_tradeoff`: ``W`` and ``FTW`` (% of the R_max sphere, 95%
  bands, fresh samples) of the trade-off boxes against their scale: 0 the
  best box's centre, 1 the best box, 2 the physical limits; one panel per task;
* :func:`plot_limits_slice`: a slab ``|y| <= thickness / 2`` of the fresh
  samples in the x-z plane, each sample coloured by its membership (outside
  ``W``, in ``W`` only, in ``FTW``) for the physical limits and for ``B*``;
  a row per task.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ftrobot.plots.figure import pyplot, save

if TYPE_CHECKING:
    from ftrobot.failure.limits import FreshMasks, LimitsStudy, TaskLimits

#: Colour and marker size of each membership class (:data:`ftrobot.failure.limits.MEMBERSHIP`).
CLASS_STYLE = (("0.82", 2.0), ("C0", 4.0), ("C3", 7.0))
#: The boxes of the slice's panels: key of :class:`~ftrobot.failure.limits.FreshMasks`, title.
SLICE_BOXES = (("physical", "physical limits"), ("optimised", "B*"))


def plot_tradeoff(study: LimitsStudy, out_png: str | Path) -> Path:
    """W and FTW of the trade-off boxes against the scale, with 95% bands; one panel a task."""
    plt = pyplot()
    tasks = [(t, r) for t, r in study.tasks.items() if r is not None]
    fig, axes = plt.subplots(
        1, len(tasks), figsize=(6.0 * len(tasks), 4.4), squeeze=False, constrained_layout=True
    )
    for ax, (task, result) in zip(axes[0], tasks, strict=True):
        x = np.array([s for s, _, _ in result.tradeoff])
        for key, label, color in (("w", "W(B)", "C0"), ("ftw", "FTW(B)", "C3")):
            est = [getattr(m, key) for _, _, m in result.tradeoff]
            y = np.array([e.percent for e in est])
            band = np.array([e.ci95_percent() for e in est])
            ax.plot(x, y, "o-", ms=3, color=color, label=label)
            ax.fill_between(x, band[:, 0], band[:, 1], color=color, alpha=0.2, lw=0)
        ax.axvline(1.0, color="k", lw=0.8, ls=":")
        ax.set_yscale("symlog", linthresh=0.1)
        ax.set_ylim(bottom=0.0)
        ax.set_xlabel("box scale (0: centre of B*, 1: B*, 2: physical limits)")
        ax.set_ylabel("% of the R_max sphere (fresh samples)")
        ax.set_title(f"{'3-D positions' if task == 'position' else '6-D poses'}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"{study.robot}: pre-failure and failure-tolerant workspace of the artificial limits "
        f"({study.options.samples:,} fresh samples, 95% bands)"
    )
    return save(fig, out_png)


def slice_tasks(study: LimitsStudy) -> list[tuple[str, TaskLimits]]:
    """The tasks of ``study`` whose per-sample masks were kept (what the slice can draw)."""
    return [(t, r) for t, r in study.tasks.items() if r is not None and r.masks is not None]


def _slice_panel(
    ax: Any, result: TaskLimits, masks: FreshMasks, box: str, title: str, slab: float
) -> None:
    """One panel: the slab's samples of one box, a scatter per class labelled with its counts."""
    from ftrobot.failure.limits import MEMBERSHIP

    classes = masks.classes(box)
    inside = np.abs(masks.positions[:, 1]) <= slab / 2
    measured = getattr(result, box)
    for k, (name, (color, size)) in enumerate(zip(MEMBERSHIP, CLASS_STYLE, strict=True)):
        mine = classes == k
        keep = inside & mine
        ax.scatter(
            masks.positions[keep, 0],
            masks.positions[keep, 2],
            s=size,
            color=color,
            edgecolors="none",
            label=f"{name}: {int(keep.sum()):,} in the slab, {int(mine.sum()):,} in all",
        )
    ax.plot([0.0], [0.0], "k+", ms=12)
    ax.set_aspect("equal")
    lim = 1.05 * masks.radius
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(
        f"{'3-D positions' if result.task == 'position' else '6-D poses'}, {title}: "
        f"W {measured.w.percent:.2f}%, FTW {measured.ftw.percent:.2f}%",
        fontsize=10,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left", markerscale=2.0)


def plot_limits_slice(
    study: LimitsStudy, out_png: str | Path, thickness: float | None = None
) -> Path:
    """A slab ``|y| <= thickness / 2`` of the fresh samples, drawn in the x-z plane.

    Each sample is coloured by its membership for the physical limits (left)
    and for ``B*`` (right): outside ``W``, in ``W`` only, in ``FTW``; one row
    per task whose masks were kept (:func:`slice_tasks`). ``thickness``
    defaults to ``0.2 R_max``. Each class's legend gives its samples in the
    slab and in all, the latter the study's counts.

    Raises:
        ValueError: No task of ``study`` kept its masks.
    """
    tasks = slice_tasks(study)
    if not tasks:
        raise ValueError("no task of the study kept its per-sample masks")
    plt = pyplot()
    fig, axes = plt.subplots(
        len(tasks), 2, figsize=(11.0, 5.4 * len(tasks)), squeeze=False, constrained_layout=True
    )
    slab = 0.0
    for row, (_, result) in zip(axes, tasks, strict=True):
        masks = result.masks
        assert masks is not None
        slab = 0.2 * masks.r_max if thickness is None else float(thickness)
        for ax, (box, title) in zip(row, SLICE_BOXES, strict=True):
            _slice_panel(ax, result, masks, box, title, slab)
    fig.suptitle(
        f"{study.robot}: |y| <= {slab / 2:.3g} m of the {study.options.samples:,} fresh "
        "samples, by membership of W and FTW"
    )
    return save(fig, out_png)


__all__ = ["CLASS_STYLE", "SLICE_BOXES", "plot_limits_slice", "plot_tradeoff", "slice_tasks"]
