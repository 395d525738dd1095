"""Fig. 2: the Monte Carlo estimates against the sample count, with their 95% bands.

:func:`plot_convergence` draws the points of
:func:`ftrobot.workspace.convergence.convergence`; :func:`plot_convergence_csv`
draws them from the CSV that ``ftrobot analyze --plot`` wrote
(:func:`read_convergence_csv` reads it back).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.plots.figure import pyplot, save
from ftrobot.workspace.convergence import CONVERGENCE_COLUMNS, ConvergencePoint


def plot_convergence(points: list[ConvergencePoint], path: str | Path, title: str = "") -> Path:
    """Fig. 2: each estimate against N with its 95% band (one panel per measure).

    Args:
        points: From :func:`ftrobot.workspace.convergence.convergence`.
        path: Output image.
        title: Figure title.

    Raises:
        InvalidOptionError: No points.
    """
    if not points:
        raise InvalidOptionError("plot_convergence needs at least one convergence point")
    plt = pyplot()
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
    return save(fig, path, dpi=110)


def read_convergence_csv(csv_path: str | Path) -> list[ConvergencePoint]:
    """Parse the CSV written by ``ftrobot analyze --plot`` into convergence points.

    Raises:
        FileFormatError: Unreadable file, missing columns or non-numeric values.
    """
    path = Path(csv_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f"cannot read convergence CSV {path}: {e}") from e
    reader = csv.DictReader(text.splitlines())
    missing = set(CONVERGENCE_COLUMNS) - set(reader.fieldnames or [])
    if missing:
        raise FileFormatError(
            f"convergence CSV {path} lacks column(s) {', '.join(sorted(missing))}; "
            f"the header must be {','.join(CONVERGENCE_COLUMNS)}"
        )
    points = []
    for lineno, row in enumerate(reader, start=2):
        try:
            points.append(
                ConvergencePoint(
                    measure=row["measure"],
                    samples=int(row["samples"]),
                    value=float(row["value"]),
                    ci_low=float(row["ci95_low"]),
                    ci_high=float(row["ci95_high"]),
                    percent=float(row["percent"]),
                    unit=row["unit"],
                )
            )
        except (TypeError, ValueError) as e:
            raise FileFormatError(f"{path}:{lineno}: malformed row: {e}") from e
    if not points:
        raise FileFormatError(f"convergence CSV {path} holds no rows")
    return points


def plot_convergence_csv(
    csv_path: str | Path,
    out_png: str | Path,
    measures: Sequence[str] | None = None,
    title: str = "",
) -> Path:
    """Fig. 2: each estimate against the sample count N with its 95% band.

    Args:
        csv_path: The ``<robot>_convergence.csv`` of ``ftrobot analyze --plot``.
        out_png: Output image.
        measures: Measures to draw (default all), e.g. ``["V_FT(K>0.2)"]`` for Fig. 2 itself.
        title: Figure title.

    Raises:
        FileFormatError: A malformed CSV.
        InvalidOptionError: A requested measure is not in the CSV (lists those that are).
    """
    points = read_convergence_csv(csv_path)
    if measures is not None:
        have = list(dict.fromkeys(p.measure for p in points))
        unknown = [m for m in measures if m not in have]
        if unknown or not measures:
            raise InvalidOptionError(
                f"measure(s) {unknown or list(measures)} not in {csv_path}; "
                f"available: {', '.join(have)}"
            )
        points = [p for p in points if p.measure in measures]
    return plot_convergence(points, out_png, title=title)
