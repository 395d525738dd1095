"""Figures of a comparison of arms (:class:`ftrobot.studies.compare.Comparison`).

:func:`plot_comparison` writes the three of them in one folder:

* ``compare_k_histograms.png`` (:func:`plot_k_histograms`): K on the fixed
  bins, IK-reached and at uniform random configurations, a panel per robot;
* ``compare_volumes.png`` (:func:`plot_volumes`): the global volumes in percent
  of the R_max sphere with their 95% intervals;
* ``compare_critical_joints.png`` (:func:`plot_critical_joints`): how often
  each joint's failure sets K, in the 6-D and the 3-D task.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ftrobot.arm.model import TASKS
from ftrobot.plots.figure import pyplot, save
from ftrobot.studies.compare import Comparison, percent_interval
from ftrobot.studies.k_histogram import K_BINS

#: Resolution of the comparison figures [dots per inch].
DPI = 110


def plot_k_histograms(comparison: Comparison, path: str | Path) -> Path:
    """K on :data:`~ftrobot.studies.k_histogram.K_BINS`, a panel per robot."""
    profs = comparison.profiles
    count = len(profs)
    fig, axes = pyplot().subplots(
        1, count, figsize=(3.3 * count, 3.6), sharey=True, squeeze=False, constrained_layout=True
    )
    labels = ["0"] + [f"{b:g}" for b in K_BINS[1:-1]]
    x = np.arange(len(K_BINS) - 1)
    for ax, p in zip(axes[0], profs, strict=True):
        ax.bar(x - 0.2, p.k_histogram.fractions(), 0.4, label="IK-reached, 6-D-reachable")
        ax.bar(x + 0.2, p.k_histogram_random.fractions(), 0.4, label="uniform random q")
        ax.set_xticks(x, labels, rotation=90, fontsize=7)
        ax.set_title(f"{p.robot} (R_max {p.analysis.r_max:.2f} m)", fontsize=9)
        ax.set_xlabel("K bin (lower edge)")
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("fraction")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Distribution of K ({'6-D' if profs[0].task == 'pose' else '3-D'} task)")
    return save(fig, path, dpi=DPI)


def plot_volumes(comparison: Comparison, path: str | Path) -> Path:
    """The global volumes of each robot in percent of its R_max sphere (95% intervals)."""
    profs = comparison.profiles
    count = len(profs)
    names = list(profs[0].analysis.report.measures)
    fig, ax = pyplot().subplots(figsize=(max(6.0, 1.6 * len(names) * count / 3), 4))
    width = 0.8 / count
    for i, p in enumerate(profs):
        vals = [percent_interval(p.analysis.report.measures[n]) for n in names]
        mid = np.array([v[1] for v in vals])
        err = np.array([[v[1] - v[0] for v in vals], [v[2] - v[1] for v in vals]])
        xs = np.arange(len(names)) + (i - (count - 1) / 2) * width
        ax.bar(xs, mid, width, yerr=err, capsize=3, label=p.robot)
        for xi, v in zip(xs, vals, strict=True):
            if v[1] < 5:  # small volumes (K > 0.2) would not show: print them
                ax.text(xi, v[2] + 0.8, f"{v[1]:.2f}", ha="center", fontsize=7, rotation=90)
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("% of the R_max sphere (95% interval)")
    ax.set_title("Global volumes")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save(fig, path, dpi=DPI)


def plot_critical_joints(comparison: Comparison, path: str | Path) -> Path:
    """Share of random configurations at which each joint's failure sets K, per robot."""
    profs = comparison.profiles
    count = len(profs)
    fig, axes = pyplot().subplots(
        1, count, figsize=(3.0 * count, 3.2), sharey=True, squeeze=False, constrained_layout=True
    )
    for ax, p in zip(axes[0], profs, strict=True):
        joints = np.arange(1, p.n + 1)
        for j, t in enumerate(TASKS):
            if t not in p.critical:
                continue
            c = np.asarray(p.critical[t].counts, dtype=float)
            ax.bar(joints + (j - 0.5) * 0.4, c / c.sum(), 0.4, label="6-D" if j == 0 else "3-D")
        ax.set_xticks(joints)
        ax.set_title(p.robot, fontsize=9)
        ax.set_xlabel("worst (critical) joint")
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("fraction of random configurations")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Which joint's failure sets K")
    return save(fig, path, dpi=DPI)


def plot_comparison(comparison: Comparison, folder: str | Path) -> list[Path]:
    """Write ``compare_k_histograms.png``, ``compare_volumes.png`` and
    ``compare_critical_joints.png`` in ``folder``; returns the paths."""
    out_dir = Path(folder)
    return [
        plot_k_histograms(comparison, out_dir / "compare_k_histograms.png"),
        plot_volumes(comparison, out_dir / "compare_volumes.png"),
        plot_critical_joints(comparison, out_dir / "compare_critical_joints.png"),
    ]
