"""Figures of a post-failure analysis (:mod:`ftrobot.failure.grid`).

* :func:`plot_failure_map`: the retained fraction against the lock angle, one
  curve per failed joint with its 95% (Clopper-Pearson) band, one panel per task;
* :func:`plot_failure_slice`: a slab through the base of the sampled
  workspace, each pre-failure reachable point coloured by how many
  single-joint failures at their design angles it survives;
* :func:`plot_pair_map`: the ``n x n`` map of the least retained fraction per
  pair of locked joints (``ftrobot failure --failures 2``), and
  :func:`plot_pair_maps` several arms' maps side by side.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ftrobot.plots.figure import pyplot, save

if TYPE_CHECKING:
    from ftrobot.failure.grid import FailureAnalysis
    from ftrobot.failure.pairs import TwoFailureAnalysis


def plot_failure_map(result: FailureAnalysis, out_png: str | Path) -> Path:
    """Retained fraction against lock angle [deg] per joint, with 95% bands; both tasks."""
    from ftrobot.failure.grid import TASK_MEASURE

    plt = pyplot()
    tasks = result.tasks
    fig, axes = plt.subplots(
        1, len(tasks), figsize=(6.0 * len(tasks), 4.4), squeeze=False, constrained_layout=True
    )
    for ax, task in zip(axes[0], tasks, strict=True):
        for i, joint in enumerate(result.joints):
            locks = [lk for lk in result.locks if lk.lock.joint == joint]
            x = np.array([math.degrees(lk.lock.angle) for lk in locks])
            y = np.array([lk.retained[task].fraction for lk in locks])
            band = np.array([lk.retained[task].ci95() for lk in locks])
            if result.pre_arm_wraps(joint) and len(x) > 1:  # a full turn: close the curve
                x, y, band = (
                    np.append(x, x[0] + 360.0),
                    np.append(y, y[0]),
                    np.vstack([band, band[:1]]),
                )
            color = f"C{i % 10}"
            ax.plot(x, y, "o-", ms=3, color=color, label=f"joint {joint}")
            ax.fill_between(x, band[:, 0], band[:, 1], color=color, alpha=0.2, lw=0)
            design = [k for k, lk in enumerate(locks) if lk.is_design_angle]
            if design:
                ax.plot(x[design], y[design], "*", ms=11, color=color, mec="k", mew=0.5)
        ax.set_ylim(0.0, 1.02)
        ax.set_xlabel("lock angle [deg] (star: design-point angle)")
        ax.set_ylabel(f"retained fraction of the pre-failure {TASK_MEASURE[task]}")
        ax.set_title(f"{'3-D positions' if task == 'position' else '6-D poses'}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    fig.suptitle(
        f"{result.pre.robot}: workspace kept after one locked joint "
        f"({result.pre.options.samples:,} samples, 95% bands)"
    )
    return save(fig, out_png)


def plot_failure_slice(
    result: FailureAnalysis, out_png: str | Path, thickness: float | None = None
) -> Path:
    """A slab ``|z| <= thickness / 2`` of the samples, coloured by design-angle failures survived.

    Each pre-failure reachable sample is drawn at its target position with the
    number of single-joint failures (each joint locked at its design-point
    angle) after which it is still reached; one panel per task.
    """
    from ftrobot.failure.grid import TASK_MEASURE
    from ftrobot.workspace.sampling import workspace_samples

    pre = result.pre
    count = len(pre.results)
    radius = pre.options.radius_factor * pre.r_max
    lower = np.zeros(1)
    positions = workspace_samples(pre.options.seed, 0, count, radius, lower, lower, 0).positions
    slab = 0.2 * pre.r_max if thickness is None else float(thickness)
    inside = np.abs(positions[:, 2]) <= slab / 2
    design = sum(1 for lk in result.locks if lk.is_design_angle)
    plt = pyplot()
    tasks = result.tasks
    fig, axes = plt.subplots(
        1, len(tasks), figsize=(5.6 * len(tasks), 5.2), squeeze=False, constrained_layout=True
    )
    cmap = plt.get_cmap("viridis", design + 1)
    for ax, task in zip(axes[0], tasks, strict=True):
        survived = result.survivors(task)
        keep = inside & (survived >= 0)
        sc = ax.scatter(
            positions[keep, 0],
            positions[keep, 1],
            c=survived[keep],
            s=6,
            cmap=cmap,
            vmin=-0.5,
            vmax=design + 0.5,
            edgecolors="none",
        )
        ax.plot([0.0], [0.0], "k+", ms=12)
        ax.set_aspect("equal")
        lim = 1.05 * radius
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{TASK_MEASURE[task]}: {int(keep.sum())} reachable samples")
        ax.grid(alpha=0.3)
        bar = fig.colorbar(sc, ax=ax, ticks=range(design + 1), shrink=0.8)
        bar.set_label(f"design-angle failures survived (of {design})")
    fig.suptitle(f"{pre.robot}: |z| <= {slab / 2:.3g} m through the base")
    return save(fig, out_png)


def plot_pair_map(result: TwoFailureAnalysis, out_png: str | Path) -> Path:
    """The least retained fraction of the positions per pair of locked joints, ``n x n``."""
    return plot_pair_maps([result], out_png)


def plot_pair_maps(results: list[TwoFailureAnalysis], out_png: str | Path) -> Path:
    """One ``n x n`` map per arm, side by side: cell ``(f, g)`` is pair ``{f, g}``'s least
    retained fraction over its angle pairs (symmetric; blank: the diagonal and pairs not run),
    the worst pair framed."""
    from ftrobot.failure.pairs import least_matrix

    plt = pyplot()
    fig, axes = plt.subplots(
        1,
        len(results),
        figsize=(5.4 * len(results) + 0.8, 4.8),
        squeeze=False,
        constrained_layout=True,
    )
    image = None
    for ax, result in zip(axes[0], results, strict=True):
        least = least_matrix(result)
        n = least.shape[0]
        image = ax.imshow(np.ma.masked_invalid(least), vmin=0.0, vmax=1.0, cmap="viridis")
        for f in range(n):
            for g in range(n):
                v = least[f, g]
                if math.isfinite(v):
                    color = "w" if v < 0.5 else "k"
                    ax.text(g, f, f"{v:.2f}", ha="center", va="center", fontsize=7, color=color)
        wf, wg = result.worst_pair()
        for r, c in ((wf - 1, wg - 1), (wg - 1, wf - 1)):
            ax.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, ec="r", lw=2))
        ticks = list(range(n))
        ax.set_xticks(ticks, [str(j + 1) for j in ticks])
        ax.set_yticks(ticks, [str(j + 1) for j in ticks])
        ax.set_xlabel("locked joint g")
        ax.set_ylabel("locked joint f")
        vol, _ = result.guaranteed_two()
        ax.set_title(
            f"{result.pre.robot}: worst pair {wf}-{wg}; guaranteed "
            f"{vol.percent:.1f} ± {vol.percent_stderr:.1f} %",
            fontsize=10,
        )
    if image is not None:
        bar = fig.colorbar(image, ax=list(axes[0]), shrink=0.85)
        bar.set_label("least retained fraction of the positions (over the angle pairs)")
    first = results[0]
    fig.suptitle(
        f"Two locked joints, 3-D task ({first.pre.options.samples:,} samples, "
        f"{first.options.angle_count} angles a joint)"
    )
    return save(fig, out_png)
