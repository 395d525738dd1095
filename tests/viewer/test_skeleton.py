"""The kinematic skeleton the viewer draws when a URDF's meshes cannot be found (issue 29)."""

from __future__ import annotations

import itertools
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_viewer import (  # noqa: F401 (fixtures)
    assert_arm_drawn,
    chromium,
    open_chromium,
    shared_chromium,
)

from ftrobot.arm.model import load_arm
from ftrobot.arm.robots import example_robot_data_share, mesh_dirs
from ftrobot.cli import main
from ftrobot.viewer.skeleton import JOINT_RGBA, skeleton_geometry

BAXTER = example_robot_data_share() / "robots" / "baxter_description" / "urdf" / "baxter.urdf"


def test_links_join_the_joint_origins_and_discs_lie_on_the_axes() -> None:
    """At random configurations, from Pinocchio's placements of the skeleton's objects."""
    arm = load_arm(BAXTER, "left_gripper")
    geom = skeleton_geometry(arm)
    data, gdata = arm.model.createData(), geom.createData()
    for q in arm.random_configurations(3, np.random.default_rng(0)):
        pin.framesForwardKinematics(arm.model, data, q)
        pin.updateGeometryPlacements(arm.model, data, geom, gdata)
        points = [np.zeros(3)] + [data.oMi[j].translation for j in range(1, arm.model.njoints)]
        points.append(data.oMf[arm.tip_id].translation)
        ends = []
        for obj, placed in zip(geom.geometryObjects, gdata.oMg, strict=True):
            if obj.name.startswith("skeleton_link"):
                half = placed.rotation[:, 2] * obj.geometry.halfLength
                ends.append((placed.translation - half, placed.translation + half))
            elif obj.name.startswith("skeleton_joint"):
                j = int(obj.name.rsplit("_", 1)[1])
                np.testing.assert_allclose(placed.translation, data.oMi[j].translation, atol=1e-12)
                # the disc's axis is the joint's axis: the joint's angular velocity direction
                jac = pin.computeJointJacobian(arm.model, data, q, j)
                axis = data.oMi[j].rotation @ jac[3:, arm.model.joints[j].idx_v]
                assert abs(abs(placed.rotation[:, 2] @ axis) - 1.0) < 1e-9
        pairs = itertools.pairwise(points)
        kept = [(a, b) for a, b in pairs if np.linalg.norm(b - a) > 1e-9]
        assert len(ends) == len(kept)
        for (a, b), (start, end) in zip(kept, ends, strict=True):
            np.testing.assert_allclose(start, a, atol=1e-12)
            np.testing.assert_allclose(end, b, atol=1e-12)


def test_mesh_folders_follow_the_options_then_ros_package_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"{tmp_path / 'r1'}:{tmp_path / 'r2'}")
    urdf = tmp_path / "pkg" / "urdf" / "arm.urdf"
    got = mesh_dirs(urdf, ("/given",))
    assert got[:3] == ("/given", str(tmp_path / "r1"), str(tmp_path / "r2"))
    assert str(tmp_path / "pkg") in got  # NAME/urdf/arm.urdf finds NAME's meshes


@pytest.mark.browser
@pytest.mark.usefixtures("shared_chromium")
def test_view_without_meshes_warns_once_and_draws_the_skeleton(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    copy = tmp_path / "alone" / "baxter.urdf"  # the file without its package around it
    copy.parent.mkdir()
    shutil.copy(BAXTER, copy)
    png = tmp_path / "skeleton.png"
    q = "0.3,-0.5,0.2,1.2,0.3,0.5,0.1"
    assert (
        main(["view", str(copy), "--tip", "left_gripper", "--q", q, "--screenshot", str(png)]) == 0
    )
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if "skeleton" in line]
    assert len(warnings) == 1 and "could not be found" in warnings[0]
    assert "--package-dir" in warnings[0]
    assert_arm_drawn(png)
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    orange = np.abs(img - 255 * np.array(JOINT_RGBA[:3])).max(axis=2) < 60
    assert orange.mean() > 0.002, "no joint disc of the skeleton is drawn"
    # with the package found again, the meshes are drawn, not the skeleton
    share = str(BAXTER.parents[4])
    argv = ["view", str(copy), "--tip", "left_gripper", "--package-dir", share, "--no-serve"]
    assert main(argv) == 0
    assert "skeleton" not in capsys.readouterr().err
