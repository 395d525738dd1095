"""Convergence of the Monte Carlo estimates with the sample count (Fig. 2).

The data of the figure: every estimate at growing sample counts, and its CSV.
:mod:`ftrobot.plots.convergence` reads that CSV back and draws it.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ftrobot.workspace.estimate import Thresholds, VolumeEstimate, estimate_volumes
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults

#: Columns of :func:`convergence_csv`, in order.
CONVERGENCE_COLUMNS = ("measure", "samples", "value", "ci95_low", "ci95_high", "percent", "unit")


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


def points_at(n: int, measures: Mapping[str, VolumeEstimate]) -> list[ConvergencePoint]:
    """The convergence points of ``measures`` estimated from the first ``n`` samples."""
    out = []
    for name, est in measures.items():
        lo, hi = est.ci95_value()
        out.append(ConvergencePoint(name, n, est.value, lo, hi, est.percent, est.unit))
    return out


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
        out += points_at(n, estimate_volumes(results, r_max, options, thresholds, upto=n).measures)
    return out


def convergence_csv(points: list[ConvergencePoint]) -> str:
    """CSV: ``measure,samples,value,ci95_low,ci95_high,percent,unit``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CONVERGENCE_COLUMNS)
    for p in points:
        w.writerow([p.measure, p.samples, p.value, p.ci_low, p.ci_high, p.percent, p.unit])
    return buf.getvalue()
