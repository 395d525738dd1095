from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ftrobot import (
    FrameNotFoundError,
    UnknownRobotError,
    URDFError,
    bundled_names,
    load_arm,
    load_robot,
)
from ftrobot.arm.robots import example_robot_data_share

from conftest import REPO


def test_bundled_names() -> None:
    assert {"robot1", "robot2", "panda", "xarm7"} <= set(bundled_names())


@pytest.mark.parametrize("name", ["panda", "xarm7"])
def test_real_arms_match_pinocchio_on_their_own_urdf(name: str) -> None:
    arm = load_robot(name)
    assert arm.n == 7
    full = pin.buildModelFromUrdf(str(arm.urdf_path))
    data = full.createData()
    fid = full.getFrameId(arm.tip)
    rng = np.random.default_rng(11)
    for q in arm.random_configurations(50, rng):
        qf = pin.neutral(full)
        qf[:7] = q
        pin.framesForwardKinematics(full, data, qf)
        np.testing.assert_allclose(
            arm.forward_kinematics(q).homogeneous, data.oMf[fid].homogeneous, atol=1e-12
        )


def test_panda_fingers_are_locked() -> None:
    arm = load_robot("panda")
    assert set(arm.locked_joints) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert arm.tip == "panda_hand_tcp"


def test_example_robot_data_share_found() -> None:
    assert (example_robot_data_share() / "robots").is_dir()


def test_k_and_jacobian_shapes(robot1) -> None:  # type: ignore[no-untyped-def]
    q = robot1.design_q
    assert robot1.jacobian(q).shape == (6, 7)
    assert robot1.fault_tolerance(q, "position").m == 3
    assert robot1.k(q, "position") > 0


def _write(tmp_path, body: str):  # type: ignore[no-untyped-def]
    p = tmp_path / "x.urdf"
    p.write_text(body)
    return p


def test_missing_tip_lists_frames() -> None:
    with pytest.raises(FrameNotFoundError, match=r"available frames: .*link_3"):
        load_arm(REPO / "urdf" / "robot1.urdf", tip="nope")


def test_bad_urdfs(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(URDFError, match="does not exist"):
        load_arm(tmp_path / "missing.urdf")
    with pytest.raises(URDFError, match="well-formed"):
        load_arm(_write(tmp_path, "<robot name='x'><link name='a'></robot>"))
    prismatic = """<robot name="p"><link name="a"/><link name="b"/><link name="tool"/>
      <joint name="s" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
      <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
      <joint name="t" type="fixed"><parent link="b"/><child link="tool"/></joint></robot>"""
    with pytest.raises(URDFError, match="not revolute"):
        load_arm(_write(tmp_path, prismatic))
    continuous = prismatic.replace('type="prismatic"', 'type="continuous"')
    with pytest.raises(URDFError, match="zero length"):  # loads as a full-turn joint
        load_arm(_write(tmp_path, continuous))
    no_joint = """<robot name="p"><link name="a"/><link name="tool"/>
      <joint name="t" type="fixed"><parent link="a"/><child link="tool"/></joint></robot>"""
    with pytest.raises(URDFError, match="not moved by any joint"):
        load_arm(_write(tmp_path, no_joint))


def test_tip_on_a_finger_is_not_a_revolute_chain() -> None:
    with pytest.raises(URDFError, match="not revolute"):
        load_robot("panda", tip="panda_leftfinger")


def test_unknown_robot_lists_bundled() -> None:
    with pytest.raises(UnknownRobotError, match="robot1"):
        load_robot("robot9")


def test_limits_clip_and_wrap(robot1) -> None:  # type: ignore[no-untyped-def]
    q = np.array([4.0, -4.0, 0.1, 3.2, -3.2, 7.0, 0.0])
    c = robot1.clip_to_limits(q)
    assert robot1.within_limits(c)
    np.testing.assert_allclose(np.cos(c), np.cos(q), atol=1e-12)  # full-turn joints wrap


@pytest.mark.parametrize("name", ["panda", "xarm7"])
def test_real_arms_have_a_nonsingular_design_point(name: str) -> None:
    arm = load_robot(name)
    assert arm.within_limits(arm.design_q)
    assert arm.k(arm.design_q) > 0.04  # the middle of the ranges would give K = 0


def test_length_scale_is_half_the_placement_lengths(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Placements of 1.0 (joint 2, tilted), 0.7 (joint 3), 0.4 (joint 4) and 0.3 m (tool)."""
    from ftrobot import DHRow, DHTable, dh_to_urdf
    from ftrobot.kinematics.chain import chain_from_arm

    rows = [(1.5708, 0.6, 0.8, 0.0), (-1.5708, 0.7, 0.0, 0.3), (0.0, 0.4, 0.0, -0.5)]
    rows += [(0.0, 0.3, 0.0, 1.0)]
    path = tmp_path / "lengths.urdf"
    path.write_text(dh_to_urdf(DHTable(tuple(DHRow(*r) for r in rows)), "lengths"))
    arm = load_arm(path)
    assert arm.length_scale == pytest.approx((1.0 + 0.7 + 0.4 + 0.3) / 2, rel=1e-14)
    assert chain_from_arm(arm).length_scale == arm.length_scale
    tiny = tmp_path / "tiny.urdf"
    tiny.write_text(dh_to_urdf(DHTable((DHRow(0.0, 1e-4, 0.0, 0.0),)), "tiny"))
    assert load_arm(tiny).length_scale == 1e-3  # floored


def test_length_scale_of_the_bundled_arms_matches_their_joint_origins() -> None:
    """From the URDF: joint origins on the chain, then the tool's fixed offset."""
    import xml.etree.ElementTree as ET

    arm = load_robot("robot1")
    root = ET.parse(arm.urdf_path).getroot()
    lengths = [
        float(np.linalg.norm([float(x) for x in j.find("origin").get("xyz").split()]))  # type: ignore[union-attr]
        for j in root.iter("joint")
    ]
    assert arm.length_scale == pytest.approx(sum(lengths) / 2, rel=1e-12)
