"""``ftrobot plan``: output, and bad input as one line with exit status 2 and nothing written."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.commands import plan as plan_command
from ftrobot.planning.continuation import DEFAULT_STEP
from ftrobot.planning.path import DEFAULT_SPACING, quaternion_of

from conftest import assert_nontrivial_png, run_cli


def _line(arm: ArmModel, length: float = 0.1) -> str:
    p = arm.forward_kinematics(arm.design_q).translation
    return ",".join(f"{v:.6f}" for v in (*p, *(p + np.array([length, 0.0, 0.0]))))


def test_defaults_in_the_help_are_the_modules() -> None:
    assert float(plan_command._DEFAULT_STEP_TEXT) == DEFAULT_STEP
    assert tuple(float(v) for v in plan_command._DEFAULT_SPACING_TEXT.split(",")) == (
        DEFAULT_SPACING
    )


def test_plan_writes_the_json_and_the_plot(robot1: ArmModel, tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    code, stdout, stderr = run_cli(
        [
            "plan", "robot1", "--line", _line(robot1), "--spacing", "0.05,5",
            "--json", str(out), "--plot", str(tmp_path / "plots"), "--verify",
        ]
    )  # fmt: skip
    assert code == 0, stderr
    data = json.loads(out.read_text())
    assert list(data) == ["robot", "task", "step_rad", "path", "plans", "checks"]
    assert data["step_rad"] == DEFAULT_STEP and data["task"] == "pose"
    assert len(data["path"]) == 3
    # the default orientation of --line is the tool's at the design point
    tool = robot1.forward_kinematics(robot1.design_q)
    np.testing.assert_allclose(data["path"][0][3:], quaternion_of(tool.rotation), atol=1e-12)
    assert set(data["plans"]) == {"planned", "tracking", "k_greedy"}
    for name, p in data["plans"].items():
        assert len(p["failures"]) == 21
        assert name in stdout
        check = data["checks"][name]
        assert check["confirmed"] == check["survived"] == sum(f["survived"] for f in p["failures"])
        assert check["position_error_m"] <= 1e-9
    assert "confirmed on Pinocchio" in stdout
    assert_nontrivial_png(tmp_path / "plots" / "robot1_plan.png")


def test_a_path_file_in_the_position_task(robot1: ArmModel, tmp_path: Path) -> None:
    p = robot1.forward_kinematics(robot1.design_q).translation
    csv = tmp_path / "path.csv"
    csv.write_text(
        "x,y,z\n"
        + "\n".join(",".join(f"{v:.6f}" for v in p + np.array([0, 0.02 * i, 0])) for i in range(3))
        + "\n"
    )
    out = tmp_path / "plan.json"
    code, _, stderr = run_cli(
        ["plan", "robot1", "--path", str(csv), "--task", "position", "--json", str(out)]
    )
    assert code == 0, stderr
    data = json.loads(out.read_text())
    assert data["task"] == "position" and len(data["path"][0]) == 3
    assert len(data["path"]) == 5  # 0.04 m at 0.01 m


def _refused(argv: list[str], tmp_path: Path, needle: str) -> str:
    out = tmp_path / "plan.json"
    code, stdout, stderr = run_cli([*argv, "--json", str(out), "--plot", str(tmp_path / "p")])
    assert code == 2, (stdout, stderr)
    assert len(stderr.strip().splitlines()) == 1, stderr
    assert re.search(needle, stderr), stderr
    assert not out.exists() and not (tmp_path / "p").exists()
    return stderr


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("", "no waypoint"),
        ("x,y,z,qw,qx,qy,qz\n", "no waypoint"),
        ("1,2\n", "line 1"),
        ("0,0,1,1,0,0,0\n0,nan,1,1,0,0,0\n", "line 2.*NaN"),
        ("0,0,1,1,0,0,0\n0,0,1,0.5,0,0,0\n", "line 2.*norm"),
    ],
)
def test_bad_path_files(tmp_path: Path, text: str, needle: str) -> None:
    csv = tmp_path / "path.csv"
    csv.write_text(text)
    _refused(["plan", "robot1", "--path", str(csv)], tmp_path, needle)


def test_bad_options(robot1: ArmModel, tmp_path: Path) -> None:
    line = _line(robot1)
    _refused(["plan", "robot1", "--line", "0,0,0,nan,0,0"], tmp_path, "--line")
    _refused(["plan", "robot1", "--line", line, "--step", "0"], tmp_path, "--step")
    _refused(["plan", "robot1", "--line", line, "--spacing", "0.01"], tmp_path, "--spacing")
    _refused(["plan", "robot1", "--circle", "0,0,0,-1"], tmp_path, "--circle")
    _refused(["plan", "robot1", "--line", line, "--orientation", "1,1,0,0"], tmp_path, "unit")
    _refused(["plan", "robot1", "--path", str(tmp_path / "none.csv")], tmp_path, "--path")


def test_a_waypoint_out_of_reach_is_named_by_index(robot1: ArmModel, tmp_path: Path) -> None:
    p = robot1.forward_kinematics(robot1.design_q).translation
    far = p + np.array([40.0, 0.0, 0.0])  # far beyond the sum of robot1's link lengths
    line = ",".join(f"{v:.6f}" for v in (*p, *far))
    err = _refused(
        ["plan", "robot1", "--line", line, "--spacing", "4,5"], tmp_path, r"waypoint \d+"
    )
    index = int(re.search(r"waypoint (\d+)", err).group(1))  # type: ignore[union-attr]
    reach = sum(
        float(np.linalg.norm(robot1.model.jointPlacements[i].translation)) for i in range(1, 8)
    ) + float(np.linalg.norm(robot1.model.frames[robot1.tip_id].placement.translation))
    beyond = next(k for k in range(11) if np.linalg.norm(p + np.array([4.0 * k, 0, 0])) > reach)
    assert 0 < index <= beyond


def test_a_step_bound_that_makes_the_path_impossible(robot1: ArmModel, tmp_path: Path) -> None:
    _refused(
        ["plan", "robot1", "--line", _line(robot1), "--spacing", "0.05,5", "--step", "0.001"],
        tmp_path,
        r"--step 0.001.*waypoint 1",
    )
