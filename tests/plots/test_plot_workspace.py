"""Tests of ftrobot.plots.workspace: the K histogram and the workspace slice."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.plots.workspace import plot_k_histogram, plot_workspace_slice

from conftest import assert_nontrivial_png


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
