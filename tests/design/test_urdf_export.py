from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from ftrobot import (
    PAPER_JACOBIAN,
    dh_forward_kinematics,
    dh_to_urdf,
    fault_tolerance,
    load_arm,
    synthesize,
)
from ftrobot.arm.robots import paper_robot_urdf
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.files import load_jacobian

from conftest import REPO, assert_equal_but_rounding, finite_difference_jacobian


@pytest.mark.parametrize("name", ["robot1", "robot2"])
def test_committed_urdf_is_regenerated_identically(name: str) -> None:
    committed = (REPO / "urdf" / f"{name}.urdf").read_text()
    assert_equal_but_rounding(
        paper_robot_urdf(name), committed, f"urdf/{name}.urdf (run python -m ftrobot.regenerate)"
    )


#: Committed arms of a ranking: file prefix -> ``--jacobian`` of ``ftrobot design`` (None: Eq. 6).
RANKED_ARMS = {"recommended": None, "optimized": "docs/data/jacobian_optimized.csv"}


@pytest.mark.parametrize(
    "path",
    sorted(p for prefix in RANKED_ARMS for p in (REPO / "urdf").glob(f"{prefix}_*.urdf")),
    ids=lambda p: p.stem,
)
def test_committed_ranked_arm_is_its_order_synthesized(path: Path) -> None:
    """``urdf/recommended_ORDER.urdf`` holds what ``ftrobot design --order ORDER --urdf`` writes,
    and ``urdf/optimized_ORDER.urdf`` the same with ``--jacobian docs/data/jacobian_optimized.csv``
    (bit for bit on the machine that wrote it, to 1e-12 on others)."""
    prefix, order = path.stem.split("_")
    source = RANKED_ARMS[prefix]
    jacobian = PAPER_JACOBIAN if source is None else load_jacobian(REPO / source)
    syn = synthesize(jacobian, [int(c) for c in order])
    option = "" if source is None else f" --jacobian {source}"
    assert_equal_but_rounding(
        dh_to_urdf(syn.dh, path.stem),
        path.read_text(),
        f"{path.name} (run ftrobot design{option} --order {order} --urdf urdf/{path.name})",
    )


@pytest.mark.parametrize("name", ["robot1", "robot2"])
def test_both_loaders_read_it(name: str) -> None:
    path = REPO / "urdf" / f"{name}.urdf"
    robot = yourdfpy.URDF.load(str(path))
    assert len(robot.actuated_joints) == 7
    assert "tool" in robot.link_map
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == 7 and model.existFrame("tool")
    assert all(j.shortname() == "JointModelRZ" for j in list(model.joints)[1:])
    np.testing.assert_allclose(model.lowerPositionLimit, -math.pi)
    np.testing.assert_allclose(model.upperPositionLimit, math.pi)


def _urdf_for(order, tmp_path):  # type: ignore[no-untyped-def]
    syn = synthesize(PAPER_JACOBIAN, order)
    path = tmp_path / f"r{syn.order_string}.urdf"
    path.write_text(dh_to_urdf(syn.dh, "r" + syn.order_string))
    return syn, load_arm(path)


@pytest.mark.parametrize("order", ["1234567", "7642315", "3517246", "6273451"])
def test_pinocchio_fk_equals_dh_reference(order: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    syn, arm = _urdf_for(order, tmp_path)
    rng = np.random.default_rng(int(order))
    worst = 0.0
    for q in rng.uniform(-math.pi, math.pi, size=(1000, 7)):
        ref = dh_forward_kinematics(syn.dh, q)
        got = arm.forward_kinematics(q)
        worst = max(
            worst,
            np.abs(ref[:3, :3] - got.rotation).max(),
            np.abs(ref[:3, 3] - got.translation).max(),
        )
    assert worst < 1e-9


def test_pinocchio_jacobian_equals_finite_differences(robot1) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(7)
    for q in rng.uniform(-math.pi, math.pi, size=(5, 7)):
        np.testing.assert_allclose(
            robot1.jacobian(q), finite_difference_jacobian(robot1, q), atol=1e-6
        )


@pytest.mark.parametrize("order", ["1234567", "7642315"])
def test_k_at_design_angles_equals_k_of_built_jacobian(order: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    syn, arm = _urdf_for(order, tmp_path)
    np.testing.assert_allclose(arm.design_q, syn.dh.design_angles, atol=1e-15)
    assert arm.k(arm.design_q) == pytest.approx(fault_tolerance(syn.jacobian).k, abs=1e-9)
    assert round(arm.k(arm.design_q), 3) == 0.516
    assert round(fault_tolerance(syn.jacobian_requested).k, 3) == 0.518


def test_custom_limits_and_bad_limits() -> None:
    dh = synthesize(PAPER_JACOBIAN).dh
    text = dh_to_urdf(dh, "x", lower=-2.0, upper=[2.0] * 7)
    assert 'lower="-2.0" upper="2.0"' in text
    with pytest.raises(InvalidOptionError):
        dh_to_urdf(dh, "x", lower=1.0, upper=0.0)
    with pytest.raises(InvalidOptionError):
        dh_to_urdf(dh, "x", lower=[0.0] * 3)
    with pytest.raises(InvalidOptionError):
        dh_to_urdf(dh, "bad name")
