"""Tests of ftrobot.plots.sweep: Fig. 3 from values and from the designs of a store."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import ROBOT1_ORDER, ROBOT2_ORDER, format_order
from ftrobot.plots.sweep import plot_fig3, plot_reach_sorted

from conftest import assert_nontrivial_png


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


def test_plot_fig3(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    orders = [format_order(ROBOT1_ORDER), format_order(ROBOT2_ORDER), "7654321", "1234576"]
    designs = [
        {"order": o, "r_max_m": float(r)}
        for o, r in zip(orders, rng.uniform(6, 12, 4), strict=True)
    ]
    out = plot_fig3(designs, tmp_path / "plots" / "sweep_rmax.png")
    assert_nontrivial_png(out)
    with pytest.raises(InvalidOptionError, match="at least one design"):
        plot_fig3([], tmp_path / "x.png")
