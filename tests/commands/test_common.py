"""Checks shared by the commands: the arm's K bound, robot and store arguments, path checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ftrobot.commands.common import (
    arm_k_ceiling,
    chain_reach,
    check_k_min,
    check_paths,
    robot_file,
    store_files,
)
from ftrobot.exceptions import OptionValueError, OutputPathError
from ftrobot.validate import rotation_k_ceiling


@pytest.mark.parametrize("robot", ["robot1", "pa10", "panda"])
@pytest.mark.parametrize("task", ["pose", "position"])
def test_arm_k_ceiling_holds_over_the_arms_configurations(robot: str, task: str) -> None:
    """K at 300 uniform configurations never exceeds the bound; nor do the column norms."""
    from ftrobot import load_robot

    arm = load_robot(robot)
    ceiling, bound = arm_k_ceiling(arm, task)
    r = chain_reach(arm)
    rng = np.random.default_rng(11)
    ks = []
    for q in arm.random_configurations(300, rng):
        jac = arm.jacobian(q)
        assert np.all(np.linalg.norm(jac[:3], axis=0) <= r + 1e-9)  # |v_j| <= r_j
        ks.append(arm.k(q, task))
    assert max(ks) <= ceiling
    assert arm.k(arm.design_q, task) <= ceiling
    assert ((task == "pose") == ("pose task" in bound) and arm.name in bound) or "revolute" in bound


def test_the_pose_bound_of_a_seven_joint_arm_is_sqrt_2() -> None:
    from ftrobot import load_robot

    ceiling, bound = arm_k_ceiling(load_robot("robot1"), "pose")
    assert ceiling == pytest.approx(math.sqrt(2), rel=1e-15) == rotation_k_ceiling(7)
    assert "sqrt((n-1)/3)" in bound


def test_check_k_min_names_the_bound() -> None:
    from ftrobot import load_robot

    arms = [load_robot("robot1")]
    check_k_min([0.0, 0.2, math.sqrt(2)], arms, "pose")
    check_k_min(None, arms, "pose")
    with pytest.raises(OptionValueError, match=r"^--k-min must be a K threshold in 0\.\.1\.41421"):
        check_k_min([0.2, 1.5], arms, "pose")


def test_robot_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert robot_file("robot1") is None  # bundled
    assert robot_file("robot9") is None  # an unknown name: load_robot says which ones exist
    (tmp_path / "a.urdf").write_text("<robot/>")
    assert robot_file("a.urdf") == Path("a.urdf")
    (tmp_path / "d").mkdir()
    for name, match in (
        ("d", "is a directory, not a URDF file"),
        ("missing.urdf", "does not exist"),
        ("sub/missing", "does not exist"),
    ):
        with pytest.raises(OptionValueError, match=match):
            robot_file(name)


def test_store_files_are_the_database_and_its_sidecars() -> None:
    files = store_files("S.sqlite")
    assert {str(p) for p in files.values() if p is not None} == {
        "S.sqlite",
        "S.sqlite-wal",
        "S.sqlite-shm",
        "S.sqlite-journal",
    }
    assert store_files(None) == {}


def test_check_paths_in_a_folder_yet_to_be_made(tmp_path: Path) -> None:
    """Files in a missing ``--plot`` folder are checked against the inputs, not for existence."""
    plots = tmp_path / "plots"
    check_paths({}, {}, folders={"--plot": (plots, ["a.png"])})
    with pytest.raises(
        OutputPathError, match=r"^--plot \(a\.png\) .*plots/a\.png is also the --json"
    ):
        check_paths({"--json": plots / "a.png"}, {}, folders={"--plot": (plots, ["a.png"])})
    (tmp_path / "in.png").write_text("input")
    with pytest.raises(OutputPathError, match="is the ROBOT"):
        check_paths({}, {"ROBOT": tmp_path / "in.png"}, folders={"--plot": (tmp_path, ["in.png"])})
    check_paths({"--json": "-"}, {})  # standard output
    assert not plots.exists()


def test_check_paths_refuses_a_directory_inside_the_plot_folder(tmp_path: Path) -> None:
    (tmp_path / "a.png").mkdir()
    with pytest.raises(OutputPathError, match="is a directory"):
        check_paths({}, {}, folders={"--plot": (tmp_path, ["a.png"])})
