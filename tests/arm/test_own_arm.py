"""Arms nobody here wrote (issue 29): example-robot-data's Baxter, PR2 and Panda, unedited.

Every check compares ftrobot's chain with Pinocchio's full model of the same
unedited file: the tip pose relative to the base frame and the Jacobian
rotated into it, at random configurations.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import rtbdata

from ftrobot.arm.model import load_arm
from ftrobot.arm.robots import example_robot_data_share
from ftrobot.arm.scale import characteristic_length, scale_free_k, scaled_arm
from ftrobot.exceptions import FrameNotFoundError, URDFError

ROBOTS = example_robot_data_share() / "robots"
BAXTER = ROBOTS / "baxter_description" / "urdf" / "baxter.urdf"
PR2 = ROBOTS / "pr2_description" / "urdf" / "pr2.urdf"
PANDA = ROBOTS / "panda_description" / "urdf" / "panda.urdf"
#: KUKA's LBR iiwa 14 R820 as Robotics Toolbox's data package ships it (the test extra's
#: ``rtb-data``): a ``tool0`` leaf, 0.44 mm offsets between joint axes, zero fixed-joint axes.
IIWA = (
    Path(rtbdata.__file__).parent
    / "xacro"
    / "kuka_description"
    / "kuka_lbr_iiwa"
    / "urdf"
    / "lbr_iiwa_14_r820.urdf"
)

#: (URDF, tip): the tips these files need, as a user passes them with --tip.
ARMS = [
    (BAXTER, "left_gripper"),
    (PR2, "l_gripper_tool_frame"),
    (PR2, "l_gripper_r_finger_tip_link"),  # a tip inside the gripper: mimic joints on the way
    (PANDA, "panda_hand_tcp"),
    (IIWA, "tool0"),
]


def _xml_chain(path: Path, tip_link: str) -> list[str]:
    """Revolute and continuous, non-mimic joints from the tip link back to a non-revolute one."""
    root = ET.parse(path).getroot()
    to = {j.find("child").get("link"): j for j in root.findall("joint")}  # type: ignore[union-attr]
    names, link = [], tip_link
    while link in to:
        j = to[link]
        kind = j.get("type")
        if kind in ("revolute", "continuous"):
            if j.find("mimic") is None:
                names.append(j.get("name"))
        elif kind != "fixed" and j.find("mimic") is None:
            break
        link = j.find("parent").get("link")  # type: ignore[union-attr]
    return names[::-1]


def _full_q(full: pin.Model, arm, q: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The full model's configuration: the chain's joints at ``q``, every other one neutral."""
    qf = pin.neutral(full)
    for name, value in zip(arm.joint_names, q, strict=True):
        j = full.joints[full.getJointId(name)]
        if j.nq == 2:  # continuous: (cos, sin)
            qf[j.idx_q : j.idx_q + 2] = (np.cos(value), np.sin(value))
        else:
            qf[j.idx_q] = value
    return qf


@pytest.mark.parametrize(("path", "tip"), ARMS, ids=lambda a: str(a).rsplit("/", 1)[-1])
def test_chain_fk_and_jacobian_match_the_full_model(path: Path, tip: str) -> None:
    arm = load_arm(path, tip)
    assert arm.joint_names == _xml_chain(path, tip)
    assert arm.n == 7
    full = pin.buildModelFromUrdf(str(path))
    data = full.createData()
    rng = np.random.default_rng(29)
    for q in arm.random_configurations(5, rng):
        qf = _full_q(full, arm, q)
        pin.framesForwardKinematics(full, data, qf)
        o_b = data.oMf[full.getFrameId(arm.base)]
        expected = o_b.inverse() * data.oMf[full.getFrameId(tip)]
        got = arm.forward_kinematics(q)
        np.testing.assert_allclose(got.homogeneous, expected.homogeneous, atol=1e-12)
        jac = pin.computeFrameJacobian(
            full, data, qf, full.getFrameId(tip), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        cols = [full.joints[full.getJointId(n)].idx_v for n in arm.joint_names]
        rot = o_b.rotation.T
        expected_j = np.vstack([rot @ jac[:3, cols], rot @ jac[3:, cols]])
        np.testing.assert_allclose(arm.jacobian(q), expected_j, atol=1e-12)


def test_baxter_base_is_the_arm_mount_and_the_sphere_is_centred_there() -> None:
    arm = load_arm(BAXTER, "left_gripper")
    root = ET.parse(BAXTER).getroot()
    first = next(j for j in root.findall("joint") if j.get("name") == arm.joint_names[0])
    assert arm.base == first.find("parent").get("link")  # type: ignore[union-attr]
    assert arm.base_placement is not None
    # the first joint's origin, in the base frame, is that joint's URDF origin
    xyz = [float(v) for v in first.find("origin").get("xyz").split()]  # type: ignore[union-attr]
    np.testing.assert_allclose(arm.model.jointPlacements[1].translation, xyz, atol=1e-12)
    torso = load_arm(BAXTER, "left_gripper", base="torso")
    assert torso.joint_names == arm.joint_names
    o_torso = torso.base_placement or pin.SE3.Identity()
    torso_mount = o_torso.inverse() * arm.base_placement
    for q in arm.random_configurations(3, np.random.default_rng(1)):
        np.testing.assert_allclose(
            torso.forward_kinematics(q).homogeneous,
            (torso_mount * arm.forward_kinematics(q)).homogeneous,
            atol=1e-12,
        )


def test_pr2_continuous_joints_are_full_turn_and_the_lift_is_locked() -> None:
    arm = load_arm(PR2, "l_gripper_tool_frame")
    root = ET.parse(PR2).getroot()
    continuous = {j.get("name") for j in root.findall("joint") if j.get("type") == "continuous"}
    for i, name in enumerate(arm.joint_names):
        assert bool(arm.wraps[i]) == (name in continuous)
        if name in continuous:
            assert (arm.lower[i], arm.upper[i]) == (-np.pi, np.pi)
    assert "torso_lift_joint" in arm.locked_joints
    assert any("full-turn" in note for note in arm.notes)
    assert any("torso_lift_joint" in note for note in arm.notes)
    with pytest.raises(URDFError, match=r"not revolute.*--base"):
        load_arm(PR2, "l_gripper_tool_frame", base="base_link")


def test_a_tip_in_the_gripper_locks_the_mimic_joints_and_says_so() -> None:
    arm = load_arm(PR2, "l_gripper_r_finger_tip_link")
    root = ET.parse(PR2).getroot()
    mimic = {j.get("name") for j in root.findall("joint") if j.find("mimic") is not None}
    on_path = ["l_gripper_r_finger_joint", "l_gripper_r_finger_tip_joint"]
    assert set(on_path) <= mimic
    assert not set(arm.joint_names) & mimic
    assert set(on_path) <= set(arm.locked_joints)
    assert any("mimic" in note and on_path[0] in note for note in arm.notes)


def test_a_missing_tool_names_tip_and_the_candidates() -> None:
    with pytest.raises(FrameNotFoundError, match=r"--tip FRAME.*left_gripper") as info:
        load_arm(BAXTER, None)
    assert "left_gripper" in info.value.candidates and "right_gripper" in info.value.candidates
    with pytest.raises(FrameNotFoundError, match="--base"):
        load_arm(BAXTER, "left_gripper", base="nowhere")


def test_the_one_leaf_of_the_longest_chain_is_the_tip(tmp_path: Path) -> None:
    links = "".join(f'<link name="l{i}"/>' for i in range(5)) + '<link name="side"/>'
    joints = "".join(
        f'<joint name="j{i}" type="{"continuous" if i == 2 else "revolute"}">'
        f'<parent link="l{i - 1}"/><child link="l{i}"/><origin xyz="0 0 0.3"/>'
        f'<axis xyz="0 {i % 2} {1 - i % 2}"/><limit lower="-2" upper="2" effort="1" velocity="1"/>'
        "</joint>"
        for i in range(1, 5)
    )
    side = (
        '<joint name="s" type="revolute"><parent link="l1"/><child link="side"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    )
    path = tmp_path / "four.urdf"
    path.write_text(f'<robot name="four">{links}{joints}{side}</robot>')
    arm = load_arm(path, None)
    assert arm.tip == "l4" and arm.n == 4
    assert any("no frame named 'tool'" in note and "--tip" in note for note in arm.notes)
    assert arm.locked_joints == ("s",)


def test_the_scaled_arm_has_the_scale_free_k() -> None:
    """Two routes to K_s: the arm's lengths divided by L, and J's linear rows divided by L."""
    arm = load_arm(BAXTER, "left_gripper")
    scaled = scaled_arm(arm)
    length = characteristic_length(arm)
    assert characteristic_length(scaled) == pytest.approx(1.0, rel=1e-12)
    rng = np.random.default_rng(3)
    for q in arm.random_configurations(5, rng):
        assert scaled.k(q) == pytest.approx(scale_free_k(arm, q), rel=1e-9, abs=1e-14)
        np.testing.assert_allclose(scaled.tool_position(q) * length, arm.tool_position(q))
        assert scale_free_k(arm, q, "position") == pytest.approx(arm.k(q, "position") / length)


def test_bundled_robots_keep_their_root_as_the_base() -> None:
    """robot1, robot2, pa10, panda and xarm7: numbers unchanged (no rebase)."""
    from ftrobot.arm.robots import BUNDLED, load_robot

    for name in BUNDLED:
        arm = load_robot(name)
        assert arm.base_placement is None, name
        full = pin.buildModelFromUrdf(str(BUNDLED[name].locate()))
        assert full.frames[full.getFrameId(arm.base)].placement.isIdentity(), name


def test_design_q_of_the_wrong_length_is_refused() -> None:
    from ftrobot.exceptions import InvalidOptionError

    with pytest.raises(InvalidOptionError, match=r"--design-q has 3 angles.*7 joints"):
        load_arm(BAXTER, "left_gripper", design_q=[0.1, 0.2, 0.3])
