"""The tool-offset study drawn: K and the elbow-lock sigma against the tool offset.

One figure (:func:`plot_tool_offset`) of a
:class:`~ftrobot.studies.tool_offset.ToolOffsetStudy`: a column per task space
(6-D pose, 3-D positioning), K and ``^4 sigma_m`` above, the scale-free ratio
``K / (sigma_1 sqrt((n-m)/n))`` (Eq. (4) optimum 1) below.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ftrobot.arm.model import TASKS
from ftrobot.jacobian.fault_tolerance import optimal_k
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.plots.figure import pyplot, save
from ftrobot.studies.tool_offset import TaskResult, ToolOffsetStudy


def plot_tool_offset(study: ToolOffsetStudy, path: str | Path) -> Path:
    """Draw K and the elbow-lock sigma against the tool offset, both task spaces.

    Top row: K and ``^4 sigma_m`` (sampled median and maximum, best found)
    with the Eq. (4) optimum ``sigma sqrt((n-m)/n)`` for ``sigma`` the median
    over the samples of ``sigma_1(J)`` (dashed) and ``sigma_1`` at the best
    configuration (dotted). Bottom row: the scale-free ratio, optimum 1. The
    format follows the suffix (``.png``, ``.pdf``).
    """
    x = study.offsets
    fig, axes = pyplot().subplots(2, 2, figsize=(11, 7.5), sharex=True, constrained_layout=True)
    for col, task in enumerate(TASKS):
        res = [p.task(task) for p in study.points]
        _draw_k(axes[0, col], x, res)
        _draw_ratio(axes[1, col], x, res)
    fig.suptitle(
        f"PA-10-like arm: fault tolerance vs tool offset ({study.samples} samples, "
        f"seed {study.seed})"
    )
    return save(fig, path)


def _draw_k(ax: Any, x: FloatArray, res: Sequence[TaskResult]) -> None:
    m = res[0].m
    ax.plot(
        x,
        [optimal_k(m, r.n, r.sigma_max.median) for r in res],
        "k--",
        label="Eq. (4) optimum, sigma = median sigma_1",
    )
    ax.plot(x, [r.best_bound for r in res], "k:", lw=1, label="Eq. (4) optimum at best q")
    ax.plot(x, [r.best_k for r in res], "o-", color="C0", label="K, best found")
    ax.plot(x, [r.k.max for r in res], "s:", color="C0", label="K, sampled max")
    ax.plot(x, [r.k.median for r in res], "^-", color="C2", label="K, sampled median")
    ax.plot(x, [r.best_elbow_sigma for r in res], "x-", color="C3", label="sigma_4 at best q")
    ax.plot(x, [r.elbow_sigma.median for r in res], "v:", color="C3", label="sigma_4, median")
    ax.set_title(f"{m}-D {'pose' if m == 6 else 'positioning'} task")
    ax.set_ylabel("K, sigma" + (" [m]" if m == 3 else ""))
    ax.set_ylim(bottom=0.0)
    if max(r.k.max for r in res) < 1e-9:
        ax.text(
            0.5,
            0.45,
            "joint 4 locked: rank 5 at every q,\nso K = sigma_4 = 0 for every tool offset",
            transform=ax.transAxes,
            ha="center",
        )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def _draw_ratio(ax: Any, x: FloatArray, res: Sequence[TaskResult]) -> None:
    ax.axhline(1.0, color="k", ls="--", label="Eq. (4) optimum")
    ax.plot(x, [r.best_ratio for r in res], "o-", color="C0", label="best found")
    ax.plot(x, [r.ratio.max for r in res], "s:", color="C0", label="sampled max")
    ax.plot(x, [r.ratio.median for r in res], "^-", color="C2", label="sampled median")
    ax.set_ylim(0.0, 1.05)
    ax.set_xlabel("tool offset along joint 7 [m]")
    ax.set_ylabel("K / (sigma_1 sqrt((n-m)/n))")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
