"""Convergence of ``ftrobot optimize-jacobian``: K against iteration for every start.

Drawn from a :class:`~ftrobot.jacobian.optimize.JacobianOptimization`. Left:
K (Eq. (3)) of each iterate, warm start then epigraph, with the Eq. (4)
bound and the best K. Right: the distance to the best K on a log scale,
which shows the rate of each phase and the starts that end on another
local maximum.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ftrobot.exceptions import InvalidOptionError
from ftrobot.plots.figure import pyplot, save

if TYPE_CHECKING:
    from ftrobot.jacobian.optimize import JacobianOptimization

#: Distances to the best K below this are drawn at it (round-off).
_FLOOR = 1e-16


def plot_optimization(result: JacobianOptimization, path: str | Path) -> Path:
    """Draw K against iteration for every start of ``result``; return the path written.

    Each start is one line; the marker on it is the switch from the soft-min
    warm start (L-BFGS-B) to the epigraph (SLSQP).

    Args:
        result: From :func:`~ftrobot.jacobian.optimize.optimize_jacobian`.
        path: Output image; the format follows the suffix.

    Raises:
        InvalidOptionError: ``result`` has no starts.
    """
    if not result.starts:
        raise InvalidOptionError("plot_optimization needs a result with at least one start")
    plt = pyplot()
    fig, (ax_k, ax_gap) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for s in result.starts:
        it = np.arange(len(s.history))
        colour = f"C{s.index % 10}"
        ax_k.plot(it, s.history, lw=1.0, color=colour, alpha=0.8)
        ax_k.plot([s.warm_iterations], [s.history[s.warm_iterations]], "o", ms=3, color=colour)
        gap = np.maximum(result.k - s.history, _FLOOR)
        ax_gap.semilogy(it, gap, lw=1.0, color=colour, alpha=0.8)
        ax_gap.plot([s.warm_iterations], [gap[s.warm_iterations]], "o", ms=3, color=colour)
    ax_k.axhline(
        result.bound, color="k", ls="--", lw=1.0, label=f"Eq. (4) bound {result.bound:.4f}"
    )
    ax_k.axhline(result.k, color="C3", ls=":", lw=1.0, label=f"best K {result.k:.6f}")
    ax_k.set_ylim(bottom=0.0, top=1.08 * result.bound)
    ax_k.set_xlabel("iteration (dot: warm start -> epigraph)")
    ax_k.set_ylabel("K (Eq. 3)")
    ax_k.set_title(
        f"6 x {result.joints} revolute Jacobians, |v_i| = {result.length:g} m, "
        f"{len(result.starts)} starts"
    )
    ax_k.legend(loc="lower right", fontsize=8)
    ax_k.grid(True, alpha=0.3)
    ax_gap.set_xlabel("iteration")
    ax_gap.set_ylabel("best K - K")
    ax_gap.set_title(f"distance to the best K (K / bound = {result.fraction_of_bound:.4f})")
    ax_gap.grid(True, which="both", alpha=0.3)
    return save(fig, path)
