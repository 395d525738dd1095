"""Every ROBOT command on unedited URDFs nobody here wrote, with only ``--tip`` (issue 29).

Baxter's left arm, PR2's left arm (two continuous joints, behind a prismatic
torso lift) and Panda's file from example-robot-data, and KUKA's LBR iiwa 14
from Robotics Toolbox's data package, as installed. Each command
must print the chain it used; the numbers it reports are checked against
Pinocchio's full model of the same file. Sample counts are tiny.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import rtbdata

from ftrobot.arm.model import load_arm
from ftrobot.arm.robots import example_robot_data_share
from ftrobot.cli import main

ROBOTS = example_robot_data_share() / "robots"
ARMS = {
    "baxter": (ROBOTS / "baxter_description" / "urdf" / "baxter.urdf", "left_gripper"),
    "pr2": (ROBOTS / "pr2_description" / "urdf" / "pr2.urdf", "l_gripper_tool_frame"),
    "panda": (ROBOTS / "panda_description" / "urdf" / "panda.urdf", "panda_hand_tcp"),
    # KUKA's LBR iiwa 14 from Robotics Toolbox's data package (the test extra's rtb-data)
    "iiwa": (
        Path(rtbdata.__file__).parent
        / "xacro/kuka_description/kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.urdf",
        "tool0",
    ),
}
TINY = ["--samples", "200", "--reach-samples", "2000", "--no-progress"]


def _distance_from_base(path: Path, arm, q) -> float:  # type: ignore[no-untyped-def]
    """|tip - base origin| at ``q`` from Pinocchio's full model of the unedited file."""
    full = pin.buildModelFromUrdf(str(path))
    data = full.createData()
    qf = pin.neutral(full)
    for name, value in zip(arm.joint_names, q, strict=True):
        j = full.joints[full.getJointId(name)]
        if j.nq == 2:
            qf[j.idx_q : j.idx_q + 2] = (np.cos(value), np.sin(value))
        else:
            qf[j.idx_q] = value
    pin.framesForwardKinematics(full, data, qf)
    base = data.oMf[full.getFrameId(arm.base)]
    return float(np.linalg.norm((base.inverse() * data.oMf[full.getFrameId(arm.tip)]).translation))


@pytest.mark.parametrize("robot", sorted(ARMS))
def test_analyze_prints_the_chain_and_measures_from_the_base(
    robot: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, tip = ARMS[robot]
    arm = load_arm(path, tip)
    out = tmp_path / "a.json"
    argv = ["analyze", str(path), "--tip", tip, *TINY, "--scale-free-samples", "200"]
    assert main([*argv, "--store", str(tmp_path / "s"), "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert arm.chain_line() in printed
    assert "singular" in printed  # the middle of the ranges is singular for all four
    data = json.loads(out.read_text())
    assert data["scale_free"]["samples"] == 200
    # R_max is a distance from the base frame's origin: at least the design point's (from
    # Pinocchio's full model), at most the first joint's distance plus the chain's length
    from ftrobot.arm.scale import characteristic_length

    first = float(np.linalg.norm(arm.model.jointPlacements[1].translation))
    assert _distance_from_base(path, arm, arm.design_q) <= data["r_max_m"] + 1e-9
    assert data["r_max_m"] <= first + characteristic_length(arm) + 1e-9


@pytest.mark.parametrize("robot", sorted(ARMS))
def test_failure_self_motion_compare_and_view_take_the_tip(
    robot: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, tip = ARMS[robot]
    arm = load_arm(path, tip)
    failure = ["failure", str(path), "--tip", tip, *TINY, "--angles", "1", "--joints", "4"]
    assert main([*failure, "--store", str(tmp_path / "f")]) == 0
    assert arm.chain_line() in capsys.readouterr().out
    loop = tmp_path / "loop.json"
    # the iiwa's mid-range point is straight up, where J loses rank and self-motion stops
    # (clearly, tested below); the user gives a design point, as the warning says
    start = ["--design-q", "0.3,0.5,0.2,1.2,0.3,0.5,0.1"] if robot == "iiwa" else []
    assert main(["self-motion", str(path), "--tip", tip, *start, "--json", str(loop)]) == 0
    assert arm.chain_line() in capsys.readouterr().out
    traced = json.loads(loop.read_text())
    assert len(traced["q"]) == 7
    compare = ["compare", str(path), "--tip", tip, *TINY, "--joint-samples", "200"]
    assert main([*compare, "--failure-angles", "0"]) == 0
    assert arm.chain_line() in capsys.readouterr().out
    html = tmp_path / "arm.html"
    assert main(["view", str(path), "--tip", tip, "--html", str(html)]) == 0
    assert arm.chain_line() in capsys.readouterr().out
    assert html.stat().st_size > 0


def test_design_q_takes_negative_values_after_a_space(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, tip = ARMS["baxter"]
    q = "-0.3,-0.5,0.2,1.2,0.3,0.5,0.1"
    out = tmp_path / "ft.json"
    argv = ["fault-tolerance", str(path), "--tip", tip, "--design-q", q, "--samples", "50"]
    assert main([*argv, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["q_design"] == [float(v) for v in q.split(",")]
    arm = load_arm(path, tip, design_q=data["q_design"])
    assert data["k_design"] == pytest.approx(arm.k(arm.design_q), rel=1e-12)
    # the configuration of largest K it reports has that K, and no less than the design point's
    assert data["k_best"] == pytest.approx(arm.k(data["q_best"]), rel=1e-9)
    assert data["k_best"] >= data["k_design"]
    assert "singular" not in capsys.readouterr().out


def test_a_missing_tool_is_one_line_naming_tip(capsys: pytest.CaptureFixture[str]) -> None:
    path, _ = ARMS["baxter"]
    assert main(["self-motion", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tip FRAME" in err[0] and "left_gripper" in err[0]


def test_sub_millimetre_offsets_are_not_a_fault_tolerant_workspace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The iiwa's case: an S-R-S arm (the PA-10-like one) whose only K > 0 is 0.44 mm offsets.

    With the offsets zeroed the locked elbow leaves every configuration singular
    (V_FT(K>0) = 0); with them the paper's reading counts K of order 1e-5 and the
    scale-free one counts nothing, and the warning says so.
    """
    from ftrobot.arm.pa10 import pa10_dh
    from ftrobot.design.urdf_export import dh_to_urdf

    dh = pa10_dh()
    rows = list(dh.rows)
    for i in (1, 5):  # shoulder and wrist axes 0.44 mm apart
        rows[i] = dataclasses.replace(rows[i], a=0.00044)
    results = {}
    for label, table in (("zero", dh), ("offset", dataclasses.replace(dh, rows=tuple(rows)))):
        urdf = tmp_path / f"{label}.urdf"
        urdf.write_text(dh_to_urdf(table, label))
        out = tmp_path / f"{label}.json"
        argv = ["analyze", str(urdf), "--samples", "1500", "--reach-samples", "3000"]
        argv += ["--scale-free-samples", "1500", "--no-progress", "--store", str(tmp_path / label)]
        assert main([*argv, "--json", str(out)]) == 0
        results[label] = (json.loads(out.read_text()), capsys.readouterr().out)
    zero, _ = results["zero"]
    assert zero["measures"]["V_FT(K>0)"]["count"] == 0
    offset, printed = results["offset"]
    paper = offset["measures"]["V_FT(K>0)"]
    assert paper["count"] > 100  # the paper's reading counts the offsets
    assert offset["scale_free"]["count"] == 0
    assert offset["scale_free"]["ci95_percent"][0] == 0.0
    assert "warning: offset's V_FT(K>0)" in printed and "rests on small K" in printed
    # independently: K of the offset arm is of order 1e-5 at random configurations
    arm = load_arm(tmp_path / "offset.urdf")
    ks = np.array([arm.k(q) for q in arm.random_configurations(20, np.random.default_rng(0))])
    assert ks.max() < 1e-3 and np.median(ks) > 1e-6


def test_the_iiwa_s_offsets_are_not_a_fault_tolerant_workspace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 29's acceptance on the unedited iiwa, with no option at all.

    Its tool frame is found (``tool0``, the one leaf of the 7-joint chain), the
    paper's V_FT(K>0) counts its 0.44 mm offsets, the scale-free reading is 0
    within its interval, and both warnings say why.
    """
    path, tip = ARMS["iiwa"]
    out = tmp_path / "iiwa.json"
    argv = ["analyze", str(path), "--samples", "1500", "--reach-samples", "3000"]
    argv += ["--scale-free-samples", "1500", "--no-progress", "--store", str(tmp_path / "s")]
    assert main([*argv, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"tip '{tip}', the one leaf that ends the longest revolute chain" in printed
    data = json.loads(out.read_text())
    paper = data["measures"]["V_FT(K>0)"]
    # 1500 samples of a 13-14 % share: 200 counts is below it by more than 4 binomial s.e.
    assert paper["count"] > 100
    assert data["scale_free"]["count"] == 0 and data["scale_free"]["ci95_percent"][0] == 0.0
    assert "rests on small K" in printed
    assert "no design point makes this arm fault tolerant in the pose task at the scale-free" in (
        printed
    )


def test_self_motion_at_a_singular_design_point_is_one_line_with_the_way_out(
    capsys: pytest.CaptureFixture[str],
) -> None:
    path, tip = ARMS["iiwa"]
    assert main(["self-motion", str(path), "--tip", tip]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "J has lost rank" in err[0] and "--design-q" in err[0]


#: A design point away from the iiwa's and Baxter's singular mid-range points.
AWAY = "0.3,0.5,0.2,1.2,0.3,0.5,0.1"


@pytest.mark.parametrize("robot", ["iiwa", "baxter"])
def test_the_rest_of_the_tour_takes_the_tip(
    robot: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """failure's other methods and two failures, limits and plan on the unedited file."""
    path, tip = ARMS[robot]
    arm = load_arm(path, tip, design_q=[float(v) for v in AWAY.split(",")])
    own = [str(path), "--tip", tip, "--design-q", AWAY]
    tiny = ["--samples", "20", "--reach-samples", "200", "--no-progress"]
    runs = {
        "loops": ["failure", *own, *tiny, "--method", "loops", "--task", "pose", "--joints", "4"],
        "pairs": ["failure", *own, *tiny, "--failures", "2", "--pairs", "2-4", "--angles", "1"],
        "limits": ["limits", *own, *tiny, "--task", "position", "--starts", "1", "--angles", "2"],
    }
    for name, argv in runs.items():
        assert main([*argv, "--store", str(tmp_path / name)]) == 0, name
        assert arm.chain_line() in capsys.readouterr().out, name
    # a 3 cm line through the tool point of the design point: the planned motion follows it
    p = arm.tool_position(arm.design_q)
    line = ",".join(f"{v:.6f}" for v in (*p, p[0] + 0.03, p[1], p[2]))
    out = tmp_path / "plan.json"
    argv = ["plan", *own, "--line", line, "--task", "position", "--json", str(out)]
    assert main(argv) == 0
    assert arm.chain_line() in capsys.readouterr().out
    plan = json.loads(out.read_text())["plans"]["planned"]
    tips = np.array([arm.tool_position(q) for q in plan["q"]])
    assert np.allclose(tips[0], p, atol=1e-6) and np.allclose(tips[-1][0], p[0] + 0.03, atol=1e-6)
