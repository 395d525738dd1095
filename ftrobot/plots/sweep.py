"""Fig. 3: the maximum reach of many designs in increasing order, named designs marked.

* :func:`plot_reach_sorted`: from plain R_max values and the designs to mark.
* :func:`plot_fig3`: from the designs of a sweep store
  (:meth:`ftrobot.sweep.store.SweepStore.designs`), Robot 1 and Robot 2 marked.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import InvalidOptionError
from ftrobot.plots.figure import pyplot, save
from ftrobot.sweep.report import NAMED, ascending


def plot_reach_sorted(
    r_max_values: ArrayLike,
    out_png: str | Path,
    marks: Mapping[str, float] | None = None,
    title: str | None = None,
    xlabel: str = "design index (increasing R_max)",
) -> Path:
    """Fig. 3: R_max of every design in increasing order, named designs marked.

    Args:
        r_max_values: Maximum reach of each design [m].
        out_png: Output image.
        marks: Label -> R_max [m] of designs to mark, e.g.
            ``{"robot1": 9.41, "robot2": 7.94}``; each is drawn at the sorted
            index whose value is nearest.
        title: Figure title (default: the number of designs).
        xlabel: Label of the horizontal axis.

    Raises:
        InvalidOptionError: No values, or a non-finite one.
    """
    values = np.sort(np.asarray(r_max_values, dtype=float).reshape(-1))
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise InvalidOptionError("plot_reach_sorted needs one or more finite R_max values [m]")
    plt = pyplot()
    x = np.arange(1, values.size + 1)
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    ax.plot(x, values, ".-" if values.size < 200 else "-", color="tab:blue", label="designs")
    for i, (label, r) in enumerate((marks or {}).items()):
        idx = int(np.argmin(np.abs(values - float(r))))
        color = f"C{(i + 1) % 10}"
        ax.plot(x[idx], float(r), "os"[i % 2], color=color, ms=8, label=f"{label}: {r:.2f} m")
        ax.annotate(
            f"{label}",
            (x[idx], float(r)),
            textcoords="offset points",
            xytext=(-50 if idx > values.size / 2 else 8, 10),
            color=color,
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel("maximum reach R_max [m]")
    ax.set_title(title or f"Maximum reach of {values.size} designs")
    ax.set_xlim(0, values.size + 1)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return save(fig, out_png)


def plot_fig3(
    designs: Sequence[dict[str, Any]],
    path: str | Path,
    title: str | None = None,
    named: Mapping[str, str] = NAMED,
) -> Path:
    """Fig. 3 of a sweep: R_max of every design in increasing order, Robot 1 and 2 marked.

    Args:
        designs: Records of a sweep store (``order`` and ``r_max_m`` [m] each).
        path: Output image.
        title: Figure title (default: the number of column orders).
        named: Order -> name marked on the curve (the paper's robots by default;
            :func:`ftrobot.sweep.report.named_designs` gives a store's).

    Raises:
        InvalidOptionError: No designs.
    """
    if not designs:
        raise InvalidOptionError("plot_fig3 needs at least one design; the store holds none yet")
    ranked = ascending(designs, "r_max_m")
    marks = {
        f"{label} ({d['order']})": float(d["r_max_m"])
        for order, label in named.items()
        for d in ranked
        if d["order"] == order
    }
    return plot_reach_sorted(
        [d["r_max_m"] for d in ranked],
        path,
        marks,
        title=title or f"Maximum reach of {len(ranked)} column orders of Eq. (6)",
        xlabel="permutation index (increasing R_max)",
    )
