"""Tests of ftrobot.plots.convergence: Fig. 2 from points and from the CSV of analyze."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.plots.convergence import plot_convergence, plot_convergence_csv, read_convergence_csv
from ftrobot.workspace.convergence import ConvergencePoint, convergence_csv

from conftest import assert_nontrivial_png


@pytest.fixture
def convergence_file(tmp_path: Path) -> Path:
    points = []
    for n in (1000, 3000, 10_000, 30_000):
        for name, unit, p in (("V_r", "m^3", 0.72), ("V_FT(K>0.2)", "m^3 rad^3", 0.004)):
            lo, hi = 100 * (p - 2 * np.sqrt(p * (1 - p) / n)), 100 * (p + 2 * np.sqrt(p / n))
            points.append(ConvergencePoint(name, n, 100.0 * p, lo, hi, p, unit))
    path = tmp_path / "robot1_convergence.csv"
    path.write_text(convergence_csv(points))
    return path


def test_convergence_csv_round_trip(convergence_file: Path) -> None:
    points = read_convergence_csv(convergence_file)
    assert len(points) == 8
    assert points[0].measure == "V_r" and points[0].samples == 1000
    assert points[-1].unit == "m^3 rad^3"


def test_plot_convergence_csv(convergence_file: Path, tmp_path: Path) -> None:
    out = plot_convergence_csv(convergence_file, tmp_path / "fig2.png")
    assert_nontrivial_png(out)
    one = plot_convergence_csv(convergence_file, tmp_path / "ft.png", measures=["V_FT(K>0.2)"])
    assert_nontrivial_png(one)


def test_plot_convergence_csv_bad_input(convergence_file: Path, tmp_path: Path) -> None:
    with pytest.raises(InvalidOptionError, match="available: V_r"):
        plot_convergence_csv(convergence_file, tmp_path / "x.png", measures=["V_6d"])
    bad = tmp_path / "bad.csv"
    bad.write_text("measure,samples\nV_r,10\n")
    with pytest.raises(FileFormatError, match="lacks column"):
        plot_convergence_csv(bad, tmp_path / "x.png")
    with pytest.raises(FileFormatError, match="cannot read"):
        plot_convergence_csv(tmp_path / "missing.csv", tmp_path / "x.png")


def test_plot_convergence_from_points(convergence_file: Path, tmp_path: Path) -> None:
    points = read_convergence_csv(convergence_file)
    out = plot_convergence(points, tmp_path / "deep" / "fig2.png", title="robot1")
    assert out == tmp_path / "deep" / "fig2.png"
    assert_nontrivial_png(out)
    with pytest.raises(InvalidOptionError, match="at least one"):
        plot_convergence([], tmp_path / "x.png")
