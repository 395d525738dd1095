"""The plan figure: which failures each motion survives, and K along the path.

Drawn from a :class:`~ftrobot.planning.plan.Plan`: one survival map per motion
(joint against waypoint; a cell is filled when the locked arm finishes the
path after that joint locks there), then K (Eq. (3)) of each motion against
the waypoint.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ftrobot.plots.figure import pyplot, save

if TYPE_CHECKING:
    from ftrobot.planning.plan import Plan


def plot_plan(plan: Plan, out: str | Path) -> Path:
    """Draw the survival maps and K along the path of ``plan``; returns the path written."""
    plt = pyplot()
    names = list(plan.results)
    n = len(plan.results[names[0]].q[0]) if len(plan.results[names[0]].q) else 7
    fig, axes = plt.subplots(
        len(names) + 1, 1, figsize=(9, 2.0 * len(names) + 2.6), constrained_layout=True
    )
    for ax, name in zip(axes[:-1], names, strict=True):
        result = plan.results[name]
        ax.imshow(
            result.survival_map(n),
            aspect="auto",
            cmap="Greens",
            vmin=0,
            vmax=1,
            interpolation="nearest",
            extent=(-0.5, len(plan.path) - 0.5, n + 0.5, 0.5),
        )
        ax.set_ylabel("locked joint")
        ax.set_title(
            f"{name}: {result.survived}/{len(result.failures)} failures survived "
            f"({100 * result.survival_rate:.1f}%)"
            + ("" if result.completed else f", stopped at waypoint {result.stopped_at}"),
            fontsize=9,
        )
    ax_k = axes[-1]
    for name in names:
        result = plan.results[name]
        ax_k.plot(range(len(result.k)), result.k, lw=1.4, label=name)
    ax_k.set_xlabel("waypoint")
    ax_k.set_ylabel(f"K (Eq. 3, {plan.path.task} task)")
    ax_k.set_ylim(bottom=0.0)
    ax_k.set_xlim(-0.5, len(plan.path) - 0.5)
    ax_k.legend(loc="best", fontsize=8)
    fig.suptitle(
        f"{plan.robot}: {plan.path.task} path of {len(plan.path)} waypoints, "
        f"step bound {plan.step:g} rad"
    )
    return save(fig, out)
