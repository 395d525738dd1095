"""Figures of an artificial-limit study (:mod:`ftrobot.failure.limits`).

* :func:`plot_tradeoff`: ``W`` and ``FTW`` (% of the R_max sphere, 95%
  bands, fresh samples) of the trade-off boxes against their scale: 0 the
  best box's centre, 1 the best box, 2 the physical limits; one panel per task.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ftrobot.plots.figure import pyplot, save

if TYPE_CHECKING:
    from ftrobot.failure.limits import LimitsStudy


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


__all__ = ["plot_tradeoff"]
