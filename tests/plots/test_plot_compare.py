"""Tests of ftrobot.plots.compare: the three figures of a comparison of arms."""

from __future__ import annotations

from pathlib import Path

import pytest

from ftrobot import load_robot
from ftrobot.plots.compare import (
    plot_comparison,
    plot_critical_joints,
    plot_k_histograms,
    plot_volumes,
)
from ftrobot.studies.compare import Comparison, compare
from ftrobot.workspace.options import VolumeOptions

from conftest import assert_nontrivial_png


@pytest.fixture(scope="module")
def comparison() -> Comparison:
    arms = [load_robot("robot1"), load_robot("pa10")]
    options = VolumeOptions(samples=300, seed=0, track_path=False)
    return compare(arms, options, reach_samples=2000, joint_samples=200, starts=1, maxiter=20)


def test_plot_comparison_writes_three_figures(comparison: Comparison, tmp_path: Path) -> None:
    paths = plot_comparison(comparison, tmp_path / "cmp")
    names = ["compare_k_histograms.png", "compare_volumes.png", "compare_critical_joints.png"]
    assert paths == [tmp_path / "cmp" / n for n in names]
    for path in paths:
        assert_nontrivial_png(path)


@pytest.mark.parametrize("draw", [plot_k_histograms, plot_volumes, plot_critical_joints])
def test_each_figure_alone(comparison: Comparison, tmp_path: Path, draw) -> None:  # type: ignore[no-untyped-def]
    assert_nontrivial_png(draw(comparison, tmp_path / "one.png"))
