"""Tests of ftrobot.studies.compare and ``ftrobot compare``, end to end.

One small comparison of Robot 1 and the PA-10-like arm (6,000 workspace
samples, seed 0) is run once per module. The sample count was chosen by
measuring first: at 6,000 samples Robot 1 has 19 samples with K > 0.2 (95%
interval 0.25-0.66 % of the R_max sphere) and the PA-10-like arm none
(0-0.08 %), so the interval comparison below is decisive, not tuned.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from ftrobot.studies.k_histogram import K_BINS

from conftest import run_cli, table_i_urdf

MEASURES = ("V_r", "V_6d", "V_FT(K>0.2)", "V_FT(K>0)")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str, list[dict[str, Any]]]:
    folder = tmp_path_factory.mktemp("compare")
    code, out, err = run_cli(
        [
            "compare",
            "robot1",
            "pa10",
            "--samples",
            "6000",
            "--reach-samples",
            "20000",
            "--joint-samples",
            "3000",
            "--tool-offsets",
            "0,0.5",
            "--tool-offset-samples",
            "300",
            "--failure-angles",
            "1",
            "--json",
            str(folder / "compare.json"),
            "--plot",
            str(folder),
            "--no-progress",
        ]
    )
    assert code == 0, err
    return folder, out, json.loads((folder / "compare.json").read_text())


def test_json_has_one_object_per_robot_with_the_stable_keys(run_dir: Any) -> None:
    _, _, data = run_dir
    assert [d["robot"] for d in data] == ["robot1", "pa10"]
    for d in data:
        for key in ("robot", "samples", "seed", "r_max_m", "measures"):
            assert key in d
        assert d["samples"] == 6000 and d["seed"] == 0
        for name in MEASURES:
            m = d["measures"][name]
            for key in ("value", "unit", "percent", "percent_stderr", "ci95_percent"):
                assert key in m
            assert m["ci95_percent"][0] <= m["percent"] <= m["ci95_percent"][1]
        assert isinstance(d["critical_joint"], int) and 1 <= d["critical_joint"] <= 7
        hist = d["k_histogram"]
        assert hist["bins"] == list(K_BINS)
        assert len(hist["counts"]) == len(hist["bins"]) - 1
        # k_design is finite exactly where pose IK from the design point converged.
        assert sum(hist["counts"]) <= d["counts"]["reachable_6d"]
        assert sum(d["k_histogram_random"]["counts"]) == d["joint_samples"] == 3000
        assert math.isfinite(d["k_best"]) and math.isfinite(d["k_best_scaled"])
    assert "tool_offset_trend" in data[1]


def test_pa10_fault_tolerant_volume_is_below_robot1s(run_dir: Any) -> None:
    _, _, data = run_dir
    robot1, pa10 = data
    for name in ("V_FT(K>0.2)", "V_FT(K>0)"):
        assert (
            pa10["measures"][name]["ci95_percent"][1] < robot1["measures"][name]["ci95_percent"][0]
        )
    assert pa10["measures"]["V_FT(K>0)"]["count"] == 0  # K = 0 at every configuration in 6-D
    assert pa10["k_best"] < 1e-12 and robot1["k_best"] > 0.5


def test_pa10_critical_joint_is_the_elbow(run_dir: Any) -> None:
    _, _, data = run_dir
    pa10 = data[1]
    assert pa10["critical_joint"] == 4
    assert pa10["critical_joints"]["position"]["joint"] == 4
    assert pa10["critical_joints"]["pose"]["share"] > 0.99
    # Robot 1 has no dominant joint: none is worst at more than a third of the samples.
    assert data[0]["critical_joints"]["pose"]["share"] < 1 / 3


def test_post_failure_columns(run_dir: Any) -> None:
    """With the elbow locked, the PA-10-like arm's post-failure Jacobian has rank 5 at every
    configuration (docs/pa10.md), so its reachable poses have no 6-D volume: not one sample is
    kept, at any lock angle. Robot 1 keeps some after any failure of the grid."""
    _, out, data = run_dir
    robot1, pa10 = data
    for robot in data:
        f = robot["failure"]
        assert 7 <= f["locks"] <= 14  # one grid angle and the design angle per joint (or one)
        for key in ("r", "6d"):
            least = f[f"least_retained_{key}"]
            kept = f[f"guaranteed_retained_{key}"]
            assert kept["count"] <= least["count"]  # the guaranteed set lies in every lock's set
    assert pa10["failure"]["worst_joint_6d"] == 4
    assert pa10["failure"]["least_retained_6d"]["count"] == 0
    assert pa10["failure"]["least_retained_6d"]["of"] > 500
    assert robot1["failure"]["least_retained_6d"]["fraction"] > 0.02
    assert "least retained 6-D" in out and "guaranteed V_6d [%]" in out


def test_table_trend_and_plots(run_dir: Any) -> None:
    folder, out, _ = run_dir
    for label in ("R_max [m]", "V_FT(K>0.2) [%]", "K best, R_max = 1", "critical joint 3-D"):
        assert label in out
    assert "PA-10-like arm against the tool offset" in out
    for name in ("k_histograms", "volumes", "critical_joints", "tool_offset"):
        assert (folder / f"compare_{name}.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["compare", "robot1", "nosuchrobot"], "robot1, robot2, pa10"),
        (["compare", "pa10", "--tool-offsets", "0,-0.5"], "must be >= 0"),
        (["compare", "pa10", "--tool-offsets", "0,abc"], "comma-separated"),
        (["compare", "robot1", "robot1"], "more than once"),
        (["compare", "robot1", "--samples", "0"], "positive integer"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv: list[str], needle: str) -> None:
    code, out, err = run_cli(argv)
    assert code == 2
    assert err.count("\n") == 1 and needle in err
    assert out == ""


def test_six_joint_robot_gets_a_clear_message(tmp_path: Path) -> None:
    path = table_i_urdf(tmp_path, "six_joint", joints=6)
    code, out, err = run_cli(["compare", "robot1", str(path)])
    assert code == 2 and out == ""
    assert err.count("\n") == 1
    assert "six_joint has 6 joints" in err and "--task position" in err


def test_six_joint_robot_in_the_position_task(tmp_path: Path) -> None:
    path = table_i_urdf(tmp_path, "six_joint", joints=6)
    code, _out, err = run_cli(
        [
            "compare",
            str(path),
            "--task",
            "position",
            "--samples",
            "300",
            "--reach-samples",
            "2000",
            "--joint-samples",
            "300",
            "--json",
            str(tmp_path / "six.json"),
            "--no-progress",
        ]
    )
    assert code == 0, err
    (d,) = json.loads((tmp_path / "six.json").read_text())
    assert d["joints"] == 6 and d["task"] == "position"
    assert list(d["critical_joints"]) == ["position"]  # no 6-D K for 6 joints
    assert d["k_best_scaled"] == pytest.approx(d["k_best"] / d["r_max_m"])
