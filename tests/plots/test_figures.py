"""Figures from stored results (ftrobot.plots.figures): written, non-trivial, bad input rejected."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.plots.figures import (
    plot_convergence_csv,
    plot_k_histogram,
    plot_reach_sorted,
    plot_workspace_slice,
    read_convergence_csv,
)
from ftrobot.workspace.convergence import ConvergencePoint, convergence_csv


def assert_nontrivial_png(path: Path) -> None:
    """A PNG of reasonable size with many colours (so something was drawn)."""
    from PIL import Image

    assert path.is_file()
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000
    with Image.open(path) as img:
        pixels = np.asarray(img.convert("RGB")).reshape(-1, 3)
    assert img.size[0] > 300 and img.size[1] > 300
    colours = np.unique(pixels, axis=0)
    assert len(colours) > 50
    # Not a blank canvas: a real share of the pixels is not the background.
    background = np.all(pixels == pixels[0], axis=1).mean()
    assert background < 0.97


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


@pytest.fixture
def analysis_file(tmp_path: Path) -> Path:
    rng = np.random.default_rng(0)
    count = 3000
    pos = rng.uniform(-1.0, 1.0, size=(count, 3)) * 9.0
    reach6 = rng.uniform(size=count) < 0.5
    k = np.where(reach6, rng.uniform(0.0, 0.5, size=count), np.nan)
    data = {
        "robot": "robot1",
        "samples": count,
        "workspace_points": {
            "position": pos.round(6).tolist(),
            "k": [None if np.isnan(x) else float(x) for x in k],  # as Analysis.to_json writes
            "reachable_6d": reach6.tolist(),
        },
    }
    path = tmp_path / "robot1.json"
    path.write_text(json.dumps(data))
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


def test_plot_reach_sorted(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    values = rng.uniform(5.0, 9.5, size=120)
    out = plot_reach_sorted(
        values, tmp_path / "fig3.png", marks={"robot1": 9.4, "robot2": float(values[3])}
    )
    assert_nontrivial_png(out)
    with pytest.raises(InvalidOptionError):
        plot_reach_sorted([], tmp_path / "x.png")
    with pytest.raises(InvalidOptionError):
        plot_reach_sorted([1.0, float("nan")], tmp_path / "x.png")


def test_plot_k_histogram(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    k = [*rng.uniform(0.0, 0.52, size=2000).tolist(), None, float("nan")]
    out = plot_k_histogram(k, tmp_path / "k.png", thresholds=(0.0, 0.2), k_max=0.5196)
    assert_nontrivial_png(out)
    with pytest.raises(InvalidOptionError, match="finite"):
        plot_k_histogram([None, float("nan")], tmp_path / "x.png")


@pytest.mark.parametrize("plane", ["xz", "xy", "yz"])
def test_plot_workspace_slice(analysis_file: Path, tmp_path: Path, plane: str) -> None:
    out = plot_workspace_slice(analysis_file, tmp_path / f"slice_{plane}.png", plane=plane)
    assert_nontrivial_png(out)


def test_plot_workspace_slice_bad_input(analysis_file: Path, tmp_path: Path) -> None:
    with pytest.raises(InvalidOptionError, match="xy"):
        plot_workspace_slice(analysis_file, tmp_path / "x.png", plane="ab")
    with pytest.raises(InvalidOptionError, match="positive"):
        plot_workspace_slice(analysis_file, tmp_path / "x.png", thickness=0.0)
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"robot": "robot1"}))
    with pytest.raises(FileFormatError, match="workspace_points"):
        plot_workspace_slice(other, tmp_path / "x.png")
