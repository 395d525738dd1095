from __future__ import annotations

import math

import numpy as np
import pytest

from ftrobot import dh_forward_kinematics, dh_jacobian, load_robot
from ftrobot.arm.pa10 import (
    PA10_D,
    PA10_LIMITS_DEG,
    load_pa10,
    pa10_design_q,
    pa10_dh,
    pa10_urdf,
    shoulder_wrist_points,
)
from ftrobot.arm.robots import regenerate_bundled_urdfs
from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError

from conftest import REPO


def test_dh_table_is_the_public_pa10_7c_model() -> None:
    dh = pa10_dh()
    np.testing.assert_allclose(
        np.degrees(dh.array[:, 0]), [-90, 90, -90, 90, -90, 90, 0], atol=1e-12
    )
    np.testing.assert_allclose(dh.array[:, 1], 0.0)
    np.testing.assert_allclose(dh.array[:, 2], [0.317, 0, 0.450, 0, 0.480, 0, 0.070])
    np.testing.assert_allclose(dh.design_angles, pa10_design_q())
    assert pa10_dh(0.25).rows[-1].d == pytest.approx(PA10_D[-1] + 0.25)
    assert pa10_dh(0.25, wrist_to_tool=0.0).rows[-1].d == pytest.approx(0.25)


@pytest.mark.parametrize("offset", [0.0, 0.5])
def test_pinocchio_fk_and_jacobian_equal_the_dh_table(offset: float) -> None:
    arm, dh = load_pa10(offset), pa10_dh(offset)
    rng = np.random.default_rng(10)
    worst = 0.0
    qs = arm.random_configurations(1000, rng)
    for q in qs:
        ref = dh_forward_kinematics(dh, q)
        got = arm.forward_kinematics(q)
        worst = max(
            worst,
            np.abs(ref[:3, :3] - got.rotation).max(),
            np.abs(ref[:3, 3] - got.translation).max(),
        )
    assert worst < 1e-9
    for q in qs[:20]:
        np.testing.assert_allclose(arm.jacobian(q), dh_jacobian(dh, q), atol=1e-12)


def test_committed_urdf_is_regenerated_identically(tmp_path) -> None:  # type: ignore[no-untyped-def]
    committed = (REPO / "urdf" / "pa10.urdf").read_text()
    assert pa10_urdf() == committed, "urdf/pa10.urdf is stale: run python -m ftrobot.regenerate"
    written = regenerate_bundled_urdfs(tmp_path)
    assert tmp_path / "pa10.urdf" in written
    assert (tmp_path / "pa10.urdf").read_text() == committed


def test_bundled_robot_has_the_limits_and_design_point() -> None:
    arm = load_robot("pa10")
    assert arm.n == 7 and arm.tip == "tool"
    np.testing.assert_allclose(np.degrees(arm.upper), PA10_LIMITS_DEG)
    np.testing.assert_allclose(np.degrees(arm.lower), -np.array(PA10_LIMITS_DEG))
    np.testing.assert_allclose(arm.design_q, pa10_design_q(), atol=1e-15)
    assert arm.within_limits(arm.design_q)


def test_design_point_is_bent_non_singular_and_elbow_critical() -> None:
    arm = load_robot("pa10")
    q = arm.design_q
    assert abs(math.degrees(q[3])) == pytest.approx(90.0)  # elbow bent
    assert abs(math.sin(q[1])) > 0.5 and abs(math.sin(q[5])) > 0.5  # shoulder, wrist
    pos = arm.fault_tolerance(q, "position")
    assert pos.worst_joint == 4
    assert 0.98 * 0.07 <= pos.k <= 0.07 + 1e-12  # the structural maximum is d_7
    pose = arm.fault_tolerance(q, "pose")
    assert pose.sigma_after_failure[3] < 1e-12  # the elbow lock is fatal in 6-D
    assert np.delete(pose.sigma_after_failure, 3).min() > 0.14
    assert pose.singular_values[-1] > 0.25


def test_shoulder_and_wrist_are_spherical() -> None:
    dh = pa10_dh()
    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, size=(20, 7)):
        s, w = shoulder_wrist_points(dh, q)
        np.testing.assert_allclose(s, [0, 0, 0.317], atol=1e-15)
        jac = dh_jacobian(dh, q)
        tool = dh_forward_kinematics(dh, q)[:3, 3]
        # joints 1-3 (5-7) move the tool point as rotations about S (W)
        for i in (0, 1, 2):
            np.testing.assert_allclose(jac[:3, i], np.cross(jac[3:, i], tool - s), atol=1e-12)
        for i in (4, 5, 6):
            np.testing.assert_allclose(jac[:3, i], np.cross(jac[3:, i], tool - w), atol=1e-12)
        assert np.linalg.norm(tool - w) == pytest.approx(0.070)


@pytest.mark.parametrize("bad", [-0.1, -1e-9, math.nan, math.inf])
def test_bad_tool_offset_is_refused(bad: float) -> None:
    with pytest.raises(InvalidOptionError, match="tool_offset"):
        pa10_dh(bad)
    with pytest.raises(InvalidOptionError, match="tool_offset"):
        pa10_urdf(bad)
    with pytest.raises(InvalidOptionError, match="tool_offset"):
        load_pa10(bad)


def test_cli_negative_offset_exits_2_with_one_line(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["tool-offset", "--offsets=-0.5,0", "--samples", "10"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ">= 0" in err and "-0.5" in err


def test_full_turn_joints_clip_to_equivalent_angles() -> None:
    """Joints 5 (+-255 deg) and 7 (+-360 deg) span more than a turn: they wrap."""
    arm = load_robot("pa10")
    assert list(arm.wraps) == [False, False, False, False, True, False, True]
    rng = np.random.default_rng(4)
    for q in rng.uniform(3 * arm.lower, 3 * arm.upper, size=(50, 7)):
        clipped = arm.clip_to_limits(q)
        assert arm.within_limits(clipped)
        for i in (4, 6):  # same angle modulo 2 pi
            assert math.remainder(clipped[i] - q[i], 2 * math.pi) == pytest.approx(0, abs=1e-9)
