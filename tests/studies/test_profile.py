"""Tests of ftrobot.studies.profile: the arm check, the options, and compare's wiring."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

import pytest

from ftrobot.arm.model import load_arm
from ftrobot.arm.robots import load_robot
from ftrobot.exceptions import InvalidOptionError
from ftrobot.studies.compare import compare
from ftrobot.studies.profile import ProfileOptions, check_arm, min_joints, profile
from ftrobot.workspace.options import VolumeOptions

from conftest import table_i_urdf

# The module, not the function ftrobot.studies re-exports under the same name.
compare_module = importlib.import_module("ftrobot.studies.compare")


def test_check_arm(tmp_path: Path) -> None:
    six = load_arm(table_i_urdf(tmp_path, "six_joint", joints=6), "tool")
    with pytest.raises(InvalidOptionError, match=r"6 joints.*--task position"):
        check_arm(six, "pose")
    check_arm(six, "position")  # the 3-D task is fine
    three = load_arm(table_i_urdf(tmp_path, "three_joint", joints=3), "tool")
    with pytest.raises(InvalidOptionError, match="3-D fault-tolerance measure needs at least 4"):
        check_arm(three, "position")
    assert (min_joints("pose"), min_joints("position")) == (7, 4)


def test_profile_checks_the_arm_before_any_work(tmp_path: Path) -> None:
    six = load_arm(table_i_urdf(tmp_path, "six_joint", joints=6), "tool")
    with pytest.raises(InvalidOptionError, match="6 joints"):
        profile(six, VolumeOptions(samples=10))


@pytest.mark.parametrize("field", ["joint_samples", "starts", "maxiter"])
def test_profile_options_refuse_counts_below_one(field: str) -> None:
    with pytest.raises(InvalidOptionError, match=r"must be >= 1, got .*0"):
        ProfileOptions(**{field: 0})


def test_compare_checks_each_arm_once_and_all_before_profiling(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    checked: list[str] = []
    profiled: list[str] = []
    real_check = compare_module.check_arm

    def count_check(arm: Any, task: Any) -> None:
        checked.append(arm.name)
        real_check(arm, task)

    def fake_profile(arm: Any, options: Any, counts: Any, progress: Any) -> str:
        profiled.append(arm.name)
        return arm.name

    monkeypatch.setattr(compare_module, "check_arm", count_check)
    monkeypatch.setattr(compare_module, "run_profile", fake_profile)
    arms = [load_robot("robot1"), load_robot("robot2")]
    result = compare(arms, joint_samples=10)
    assert checked == ["robot1", "robot2"] and profiled == ["robot1", "robot2"]
    assert result.profiles == ("robot1", "robot2")
    six = load_arm(table_i_urdf(tmp_path, "six_joint", joints=6), "tool")
    checked.clear()
    profiled.clear()
    with pytest.raises(InvalidOptionError, match="six_joint has 6 joints"):
        compare([*arms, six])
    assert checked == ["robot1", "robot2", "six_joint"] and profiled == []
    with pytest.raises(InvalidOptionError, match="starts"):
        compare(arms, starts=0)
    assert profiled == []
