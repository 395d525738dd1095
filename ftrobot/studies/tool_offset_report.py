"""The tool-offset study as CSV rows and text tables.

:func:`rows` and :func:`to_csv` flatten a
:class:`~ftrobot.studies.tool_offset.ToolOffsetStudy` (one record per offset
and task, :data:`CSV_COLUMNS`); :func:`format_table` prints it whole and
:func:`format_tool_offset_trend` prints the short trend of ``ftrobot compare``.
"""

from __future__ import annotations

import csv
import io
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ftrobot.studies.tool_offset import ToolOffsetStudy

#: Header of :func:`to_csv`: the keys of each record of :func:`rows`.
CSV_COLUMNS = (
    "tool_offset_m",
    "task",
    "m",
    "k_mean",
    "k_median",
    "k_p90",
    "k_max",
    "elbow_sigma_mean",
    "elbow_sigma_median",
    "elbow_sigma_p90",
    "elbow_sigma_max",
    "ratio_median",
    "ratio_max",
    "sigma_max_median",
    "best_k",
    "best_elbow_sigma",
    "best_sigma_max",
    "best_bound",
    "best_ratio",
    "best_worst_joint",
    *(f"best_q{i}_deg" for i in range(1, 8)),
)


def rows(study: ToolOffsetStudy) -> list[dict[str, Any]]:
    """One flat record per offset and task, keyed by :data:`CSV_COLUMNS`."""
    out = []
    for p in study.points:
        for r in (p.pose, p.position):
            rec: dict[str, Any] = {
                "tool_offset_m": p.tool_offset,
                "task": r.task,
                "m": r.m,
                "k_mean": r.k.mean,
                "k_median": r.k.median,
                "k_p90": r.k.p90,
                "k_max": r.k.max,
                "elbow_sigma_mean": r.elbow_sigma.mean,
                "elbow_sigma_median": r.elbow_sigma.median,
                "elbow_sigma_p90": r.elbow_sigma.p90,
                "elbow_sigma_max": r.elbow_sigma.max,
                "ratio_median": r.ratio.median,
                "ratio_max": r.ratio.max,
                "sigma_max_median": r.sigma_max.median,
                "best_k": r.best_k,
                "best_elbow_sigma": r.best_elbow_sigma,
                "best_sigma_max": r.best_sigma_max,
                "best_bound": r.best_bound,
                "best_ratio": r.best_ratio,
                "best_worst_joint": r.best_worst_joint,
            }
            for i, qi in enumerate(r.best_q, start=1):
                rec[f"best_q{i}_deg"] = math.degrees(qi)
            out.append(rec)
    return out


def to_csv(study: ToolOffsetStudy) -> str:
    """CSV text, header :data:`CSV_COLUMNS`, one line per offset and task."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows(study))
    return buf.getvalue()


def format_table(study: ToolOffsetStudy) -> str:
    """A plain-text table: sampled median / p90 / max and best K per task."""
    lines = [
        f"PA-10-like arm, {study.samples} uniform samples (seed {study.seed}), best = "
        f"Nelder-Mead from the top {study.starts}; s4 = sigma_m with the elbow locked; "
        "r = K / (sigma_1 sqrt((n-m)/n)), 1 = Eq. (4) optimum; bound = "
        "sigma_1 sqrt((n-m)/n) at the best q",
        f"{'offset':>6} {'task':>4} {'K med':>8} {'K p90':>8} {'K max':>8} "
        f"{'s4 med':>8} {'s4 max':>8} {'r max':>6} {'best K':>8} {'s4@best':>8} "
        f"{'bound':>8} {'ratio':>6} {'worst':>5}",
    ]
    for p in study.points:
        for r in (p.pose, p.position):
            lines.append(
                f"{p.tool_offset:>6.2f} {r.m:>3}D {r.k.median:>8.4f} {r.k.p90:>8.4f} "
                f"{r.k.max:>8.4f} {r.elbow_sigma.median:>8.4f} {r.elbow_sigma.max:>8.4f} "
                f"{r.ratio.max:>6.3f} {r.best_k:>8.4f} {r.best_elbow_sigma:>8.4f} "
                f"{r.best_bound:>8.4f} {r.best_ratio:>6.3f} {r.best_worst_joint:>5}"
            )
    return "\n".join(lines)


def format_tool_offset_trend(study: ToolOffsetStudy) -> str:
    """The short trend ``ftrobot compare`` prints for the PA-10-like arm."""
    lines = [
        f"PA-10-like arm against the tool offset ({study.samples:,} uniform samples, best of "
        f"{study.starts} Nelder-Mead starts; ratio = K / (sigma_1 sqrt((n-m)/n)), optimum 1)",
        f"{'offset [m]':>10} {'6-D K best':>11} {'6-D crit':>8} {'3-D K med':>10} "
        f"{'3-D K best':>11} {'3-D ratio':>9} {'3-D crit':>8}",
    ]
    for p in study.points:
        lines.append(
            f"{p.tool_offset:>10.2f} {p.pose.best_k:>11.2g} {p.pose.best_worst_joint:>8} "
            f"{p.position.k.median:>10.4f} {p.position.best_k:>11.4f} "
            f"{p.position.best_ratio:>9.3f} {p.position.best_worst_joint:>8}"
        )
    return "\n".join(lines)
