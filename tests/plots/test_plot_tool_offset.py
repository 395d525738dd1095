"""Tests of ftrobot.plots.tool_offset: the tool-offset study drawn."""

from __future__ import annotations

from pathlib import Path

from ftrobot.plots.tool_offset import plot_tool_offset
from ftrobot.studies.tool_offset import tool_offset_study

from conftest import assert_nontrivial_png


def test_plot_tool_offset(tmp_path: Path) -> None:
    study = tool_offset_study((0.0, 0.5, 1.0), samples=100, seed=1, starts=1, maxiter=30)
    out = plot_tool_offset(study, tmp_path / "plots" / "tool_offset.png")
    assert out == tmp_path / "plots" / "tool_offset.png"
    assert_nontrivial_png(out)
