"""Convergence of the Monte Carlo estimates with the sample count (Fig. 2)."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ftrobot.workspace.estimate import Thresholds, estimate_volumes
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults


@dataclass(frozen=True)
class ConvergencePoint:
    """One measure at one sample count."""

    measure: str
    samples: int
    value: float
    ci_low: float
    ci_high: float
    percent: float
    unit: str


def sample_counts(total: int, points: int = 24, first: int = 1000) -> list[int]:
    """Log-spaced sample counts from ``first`` (or less) to ``total``."""
    lo = min(first, total)
    grid = np.unique(np.round(np.geomspace(lo, total, points)).astype(int))
    return [int(g) for g in grid]


def convergence(
    results: SampleResults,
    r_max: float,
    options: VolumeOptions,
    thresholds: Thresholds,
    counts: list[int] | None = None,
) -> list[ConvergencePoint]:
    """Every default-reading estimate with its 95% interval at growing sample counts."""
    out = []
    for n in counts or sample_counts(len(results)):
        report = estimate_volumes(results, r_max, options, thresholds, upto=n)
        for name, est in report.measures.items():
            lo, hi = est.ci95_value()
            out.append(ConvergencePoint(name, n, est.value, lo, hi, est.percent, est.unit))
    return out


def convergence_csv(points: list[ConvergencePoint]) -> str:
    """CSV: ``measure,samples,value,ci95_low,ci95_high,percent,unit``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["measure", "samples", "value", "ci95_low", "ci95_high", "percent", "unit"])
    for p in points:
        w.writerow([p.measure, p.samples, p.value, p.ci_low, p.ci_high, p.percent, p.unit])
    return buf.getvalue()


def plot_convergence(points: list[ConvergencePoint], path: str | Path, title: str = "") -> Path:
    """Fig. 2 style: each estimate against N with its 95% band (one panel per measure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(p.measure for p in points))
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        pts = [p for p in points if p.measure == name]
        n = np.array([p.samples for p in pts])
        v = np.array([p.value for p in pts])
        ax.fill_between(
            n, [p.ci_low for p in pts], [p.ci_high for p in pts], alpha=0.3, label="95% interval"
        )
        ax.plot(n, v, "o-", ms=3, label="estimate")
        ax.set_xscale("log")
        ax.set_xlabel("samples N")
        ax.set_ylabel(f"{name} [{pts[0].unit}]")
        ax.set_title(name)
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
