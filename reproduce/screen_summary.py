"""The screen stage of a screened sweep over every order: distributions, ranks, cost.

Reads a store of ``ftrobot sweep --measures full --screen-samples N`` (read
only, so it can run while the sweep does) and prints, over the designs with
screen measures:

* how many designs the store holds, and the screen's state (full, dropped,
  pending: :func:`ftrobot.sweep.screen.screen_state`);
* for each front objective (R_max, V_6d, the fault-tolerant volume, the least
  retained 6-D fraction over the screen's locks) its quantiles over the
  designs, and where Robot 1 (1234567) and Robot 2 (7642315) rank (in a store
  of the paper's Jacobian only: another Jacobian's orders are other arms);
* the rank correlations between the objectives;
* the designs that no other design dominates on the screen estimates, and the
  ten best by each objective;
* the screen's CPU cost per design.

With ``--csv OUT`` it writes one row per design (order, R_max, each screen
estimate with its standard error, status); with ``--plot PNG`` the histogram
of each objective with Robot 1 and Robot 2 marked.

Usage::

    python reproduce/screen_summary.py results/ranking_v3.sqlite [--csv OUT] [--plot PNG]
"""

from __future__ import annotations

import argparse
import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.sweep.report import named_designs
from ftrobot.sweep.screen import (
    Objectives,
    dominance_counts,
    point_estimates,
    screen_state,
    store_levels,
)
from ftrobot.sweep.store import SweepStore

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


def _stderr(block: Mapping[str, Any], name: str) -> float:
    m = block[name]
    p = m["count"] / m["samples"]
    return math.sqrt(p * (1.0 - p) / m["samples"])


def _least_stderr(block: Mapping[str, Any]) -> float:
    """Binomial s.e. of the least retained 6-D fraction's lock (the first such lock)."""
    rows = [(r[4] / r[5], r[5]) for r in block["failure"]["retained"] if r[5] > 0]
    if not rows:
        return math.nan
    p, n = min(rows)
    return math.sqrt(p * (1.0 - p) / n)


def _sphere_scale(designs: Sequence[Mapping[str, Any]]) -> float:
    """Percent of the R_max sphere per unit fraction of the sampled ball (100 * 1.1^3)."""
    m = designs[0]["screen"]["V_6d"]
    return float(m["percent"] / (m["count"] / m["samples"]))


def _rank_corr(a: np.ndarray, b: np.ndarray) -> float:
    ra = np.argsort(np.argsort(a))
    rb = np.argsort(np.argsort(b))
    return float(np.corrcoef(ra, rb)[0, 1])


def summarize(designs: Sequence[dict[str, Any]], meta: Mapping[str, Any]) -> dict[str, Any]:
    """The figures printed, as a dict (points are R_max [m] and fractions)."""
    screened = [d for d in designs if d.get("screen")]
    objectives = Objectives.of(screened)
    points = np.array([point_estimates(d["r_max_m"], d["screen"], objectives) for d in screened])
    orders = [d["order"] for d in screened]
    params = meta["params"]
    n_joints = len(designs[0]["dh"])
    state = screen_state(designs, float(params["alpha"]), n_joints, store_levels(params))
    cpu = np.array([d["screen"]["cost"]["cpu_seconds"] for d in screened])
    wall = np.array([d["screen"]["cost"]["seconds"] for d in screened])
    full_cpu = np.array(
        [d["measures"]["cost"]["cpu_seconds"] for d in designs if d.get("measures")]
    )
    return {
        "named": named_designs(params),
        "scale": np.array([1.0, _sphere_scale(screened), _sphere_scale(screened), 100.0]),
        "objectives": objectives,
        "orders": orders,
        "points": points,
        "state": state,
        "screen_cpu": cpu,
        "screen_wall": wall,
        "full_cpu": full_cpu,
        "stderr": np.array(
            [
                [
                    _stderr(d["screen"], "V_6d"),
                    _stderr(d["screen"], objectives.ft),
                    _least_stderr(d["screen"]),
                ]
                for d in screened
            ]
        ),
    }


def print_summary(s: Mapping[str, Any], top: int = 10) -> None:
    """Print :func:`summarize`'s figures."""
    objectives: Objectives = s["objectives"]
    points: np.ndarray = s["points"]
    orders: list[str] = s["orders"]
    n = len(orders)
    counts = s["state"].counts()
    print(f"designs with screen measures: {n}; screen state: {counts}")
    print(f"front objectives: {', '.join(objectives.labels)}")
    scale = s["scale"]
    print("\nquantiles over the designs (" + ", ".join(f"{q:g}" for q in QUANTILES) + "):")
    for i, label in enumerate(objectives.labels):
        col = points[:, i] * scale[i]
        qs = np.nanquantile(col, QUANTILES)
        print(f"  {label:28s} " + "  ".join(f"{x:7.3f}" for x in qs))
    for order, name in s["named"].items():
        if order not in orders:
            continue
        k = orders.index(order)
        ranks = []
        for i in range(points.shape[1]):
            col = points[:, i]
            ranks.append(f"{points[k, i] * scale[i]:.3f} (rank {int(np.sum(col > col[k])) + 1})")
        print(f"  {name} ({order}): " + "; ".join(ranks))
    med = np.nanmedian(s["stderr"], axis=0) * scale[1:]
    print(
        f"\nmedian standard errors [points]: V_6d {med[0]:.2f}, {objectives.ft} {med[1]:.2f}, "
        f"least retained 6-D {med[2]:.2f}"
    )
    print("\nrank correlations (Spearman):")
    for i in range(4):
        for j in range(i + 1, 4):
            c = _rank_corr(points[:, i], points[:, j])
            print(f"  {objectives.names[i]} / {objectives.names[j]}: {c:+.2f}")
    dominated = dominance_counts(points)
    front = [orders[k] for k in np.flatnonzero(dominated == 0)]
    print(f"\nnot dominated on the screen estimates: {len(front)} designs")
    for i, label in enumerate(objectives.labels):
        best = np.argsort(-np.nan_to_num(points[:, i], nan=-np.inf))[:top]
        print(
            f"  best {top} by {label}: "
            + ", ".join(f"{orders[k]} {points[k, i] * scale[i]:.2f}" for k in best)
        )
    cpu, wall, full = s["screen_cpu"], s["screen_wall"], s["full_cpu"]
    print(
        f"\nscreen cost per design: CPU {np.mean(cpu):.2f} s mean "
        f"[{np.quantile(cpu, 0.05):.2f}, {np.quantile(cpu, 0.95):.2f}] (5-95%), "
        f"wall {np.mean(wall):.2f} s; total CPU {np.sum(cpu):.0f} s"
    )
    if full.size:
        print(
            f"full stage: {full.size} designs, CPU {np.mean(full):.1f} s mean "
            f"[{np.min(full):.1f}, {np.max(full):.1f}]"
        )


def write_csv(s: Mapping[str, Any], path: Path) -> None:
    """One row per design: order, the screen estimates in %, their standard errors, status."""
    objectives: Objectives = s["objectives"]
    status = s["state"].status
    scale = s["scale"]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            [
                "order",
                "r_max_m",
                "V_6d_pct_of_sphere",
                "V_6d_se",
                f"{objectives.ft}_pct",
                f"{objectives.ft}_se",
                "least_retained_6d_screen_pct",
                "least_retained_6d_screen_se",
                "status",
            ]
        )
        for order, p, se in zip(s["orders"], s["points"], s["stderr"], strict=True):
            w.writerow(
                [
                    order,
                    f"{p[0]:.4f}",
                    f"{scale[1] * p[1]:.2f}",
                    f"{scale[1] * se[0]:.2f}",
                    f"{scale[2] * p[2]:.3f}",
                    f"{scale[2] * se[1]:.3f}",
                    f"{100 * p[3]:.2f}",
                    f"{100 * se[2]:.2f}",
                    status.get(order, ""),
                ]
            )


def plot(s: Mapping[str, Any], path: Path) -> None:
    """A histogram of each objective over the designs, Robot 1 and Robot 2 marked."""
    from ftrobot.plots.figure import pyplot, save

    plt = pyplot()
    objectives: Objectives = s["objectives"]
    points, orders = s["points"], s["orders"]
    scale = s["scale"]
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.2))
    for i, ax in enumerate(axes):
        col = points[:, i] * scale[i]
        ax.hist(col[np.isfinite(col)], bins=50, color="0.7")
        for order, name in s["named"].items():
            if order in orders:
                x = col[orders.index(order)]
                ax.axvline(x, color="C0" if name == "Robot 1" else "C3", lw=1.5, label=name)
        ax.set_xlabel(objectives.labels[i])
        ax.set_ylabel("designs")
    axes[0].legend(fontsize=8)
    of = "Eq. (6)" if s["named"] else "the sweep's Jacobian"
    fig.suptitle(f"screen estimates of {len(orders)} orders of {of}")
    fig.tight_layout()
    save(fig, path)


def main(argv: list[str] | None = None) -> None:
    """Read the store, print the figures, write the CSV and the plot if asked."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path)
    parser.add_argument("--csv", type=Path)
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args(argv)
    with SweepStore.read(args.store) as store:
        designs = store.designs()
        meta = {"params": store.params}
    s = summarize(designs, meta)
    print_summary(s)
    if args.csv:
        write_csv(s, args.csv)
    if args.plot:
        plot(s, args.plot)


if __name__ == "__main__":
    main()
