"""Reports of a sweep store: summary and ranking table (text and CSV).

Fig. 3 of a store is drawn by :func:`ftrobot.plots.sweep.plot_fig3`.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ftrobot.jacobian.matrix import ROBOT1_ORDER, ROBOT2_ORDER, format_order

#: The paper's named designs.
NAMED = {format_order(ROBOT1_ORDER): "Robot 1", format_order(ROBOT2_ORDER): "Robot 2"}


def measure_names(designs: Sequence[dict[str, Any]]) -> list[str]:
    """``r_max_m`` then every volume measure present (``V_r``, ``V_6d``, ``V_FT(...)``)."""
    names = ["r_max_m"]
    for d in designs:
        for name in d.get("measures") or {}:
            if name not in names:
                names.append(name)
    return names


def value_of(design: dict[str, Any], name: str) -> float:
    """R_max [m] or a volume measure in percent of the R_max sphere (NaN if absent)."""
    if name == "r_max_m":
        return float(design["r_max_m"])
    m = (design.get("measures") or {}).get(name)
    return math.nan if m is None else float(m["percent"])


def ascending(designs: Sequence[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    """Designs sorted by a measure, smallest first (ties by order): Fig. 3's x axis."""
    return sorted(designs, key=lambda d: (value_of(d, name), d["order"]))


def rank_of(designs: Sequence[dict[str, Any]], order: str, name: str = "r_max_m") -> int | None:
    """1-based position of ``order`` in increasing order of a measure (``None`` if absent)."""
    for i, d in enumerate(ascending(designs, name), start=1):
        if d["order"] == order:
            return i
    return None


def _label(name: str) -> str:
    return "R_max [m]" if name == "r_max_m" else f"{name} [%]"


def summary(designs: Sequence[dict[str, Any]], meta: dict[str, Any], top: int = 5) -> str:
    """Text summary: parameters, R_max statistics, Robot 1/2 ranks, best and worst designs."""
    params = meta.get("params", {})
    lines = [
        f"{len(designs)} designs; measures {params.get('measures')}, reach samples "
        f"{params.get('reach_samples')}, ascent starts {params.get('ascent_starts')}, "
        f"base seed {params.get('base_seed')}"
        + (f", samples {params.get('samples')}" if params.get("measures") == "full" else ""),
    ]
    if not designs:
        return "\n".join([*lines, "the store holds no designs yet"])
    r = np.array([d["r_max_m"] for d in designs])
    k = np.array([d["k_design"] for d in designs])
    lines.append(
        f"R_max [m]: min {r.min():.4f}  median {np.median(r):.4f}  max {r.max():.4f}; "
        f"K at the design point: {k.min():.4f} .. {k.max():.4f}"
    )
    for order, label in NAMED.items():
        pos = rank_of(designs, order)
        if pos is not None:
            d = next(x for x in designs if x["order"] == order)
            lines.append(
                f"{label} ({order}): R_max {d['r_max_m']:.4f} m, index {pos} of {len(designs)} "
                f"in increasing order (rank {len(designs) - pos + 1} from the top)"
            )
    for name in measure_names(designs):
        ranked = ascending(designs, name)[::-1]
        lines.append("")
        lines.append(f"Best and worst by {_label(name)}:")
        n = len(ranked)
        best = list(range(min(top, n)))
        worst = list(range(max(n - top, len(best)), n))
        for i in best + ([-1] if worst and worst[0] > best[-1] + 1 else []) + worst:
            if i < 0:
                lines.append("    ...")
                continue
            d = ranked[i]
            tag = f"  {NAMED[d['order']]}" if d["order"] in NAMED else ""
            lines.append(f"  {i + 1:>5}. {d['order']}  {value_of(d, name):10.4f}{tag}")
    return "\n".join(lines)


def ranking_csv(designs: Sequence[dict[str, Any]]) -> str:
    """CSV, best R_max first: order, K, each measure and its rank (1 = largest)."""
    names = measure_names(designs)
    ranks = {
        name: {d["order"]: i for i, d in enumerate(ascending(designs, name)[::-1], start=1)}
        for name in names
    }
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    header = ["order", "name", "k_design"]
    for name in names:
        header += [name if name == "r_max_m" else f"{name}_percent", f"rank_{name}"]
        if name != "r_max_m":
            header.append(f"{name}_percent_stderr")
    writer.writerow(header)
    for d in ascending(designs, "r_max_m")[::-1]:
        row: list[Any] = [d["order"], NAMED.get(d["order"], ""), f"{d['k_design']:.6f}"]
        for name in names:
            row += [f"{value_of(d, name):.6f}", ranks[name][d["order"]]]
            if name != "r_max_m":
                m = (d.get("measures") or {}).get(name, {})
                row.append(f"{float(m.get('percent_stderr', math.nan)):.6f}")
        writer.writerow(row)
    return buf.getvalue()
