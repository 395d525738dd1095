"""``ftrobot limits``: the command, its JSON and URDF, and its refusals."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from conftest import LIMITS_SMALL as SMALL
from conftest import run_cli


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("limits")
    code, stdout, stderr = run_cli(
        [
            "limits",
            "robot1",
            *SMALL,
            "--json",
            str(out / "r.json"),
            "--urdf",
            str(out / "r.urdf"),
        ]
    )
    assert code == 0, stderr
    return out, stdout


def _measure(m: dict) -> None:
    for key in ("percent", "percent_stderr", "ci95_percent", "count", "samples", "value"):
        assert key in m
    lo, hi = m["ci95_percent"]
    assert lo <= m["percent"] <= hi
    assert m["samples"] == 200


def test_json_has_the_stable_layout(run: tuple[Path, str]) -> None:
    out, stdout = run
    data = json.loads((out / "r.json").read_text())
    assert data["robot"] == "robot1" and data["samples"] == 200
    assert data["seed"] == 0 and data["validation_seed"] == 1
    assert set(data["tasks"]) == {"position", "pose"}
    for task in ("position", "pose"):
        t = data["tasks"][task]
        assert [s["joint"] for s in t["box"]] == list(range(1, 8))
        for side in t["box"]:
            assert side["lower_rad"] <= side["upper_rad"] <= side["lower_rad"] + 2 * math.pi
        for part in ("physical", "optimised"):
            _measure(t[part]["W"])
            _measure(t[part]["FTW"])
            assert t[part]["FTW"]["count"] <= t[part]["W"]["count"]
        assert len(t["starts"]) == 2
        for s in t["starts"]:
            _measure(s["FTW"])
        scales = [p["scale"] for p in t["tradeoff"]]
        assert scales == sorted(scales) and scales[0] == 0.0 and scales[-1] == 2.0
        if task == "pose":  # the boxes nest, so the loops' W grows (the 3-D IK may miss)
            w = [p["W"]["count"] for p in t["tradeoff"]]
            assert w == sorted(w)
        assert t["tradeoff"][-1]["FTW"] == t["physical"]["FTW"]
    assert "B* [deg]" in stdout and "fresh samples" in stdout


def test_urdf_carries_the_box_and_loads(run: tuple[Path, str]) -> None:
    import yourdfpy

    from ftrobot.arm.robots import load_robot

    out, _ = run
    data = json.loads((out / "r.json").read_text())
    box = data["tasks"]["pose"]["box"]
    text = (out / "r.urdf").read_text()
    assert "ARTIFICIAL pre-failure joint limits" in text
    model = pin.buildModelFromUrdf(str(out / "r.urdf"))
    arm = load_robot(str(out / "r.urdf"))
    assert np.allclose(arm.lower, [s["lower_rad"] for s in box])
    assert np.allclose(arm.upper, [s["upper_rad"] for s in box])
    from ftrobot.failure.box import box_from_sides

    assert box_from_sides(arm, box).contains(arm.design_q, tol=1e-9)  # its design point too
    assert model.nq == 7
    urdf = yourdfpy.URDF.load(str(out / "r.urdf"), load_meshes=False, build_scene_graph=False)
    assert len(urdf.actuated_joint_names) == 7


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--resolution", "0"], "--resolution"),
        (["--validation-seed", "0"], "validation seed"),
        (["--starts", "0"], "--starts"),
        (["--task", "sideways"], "--task"),
    ],
)
def test_bad_options_are_one_line_and_write_nothing(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    out = tmp_path / "r.json"
    code, _, stderr = run_cli(["limits", "robot1", *SMALL, "--json", str(out), *extra])
    assert code == 2
    assert len(stderr.strip().splitlines()) == 1 and message in stderr
    assert not out.exists()


def test_an_output_may_not_overwrite_the_robot(tmp_path: Path) -> None:
    from ftrobot.arm.robots import robot_urdf_path

    urdf = tmp_path / "arm.urdf"
    urdf.write_text(robot_urdf_path("robot1").read_text())
    code, _, stderr = run_cli(["limits", str(urdf), *SMALL, "--urdf", str(urdf)])
    assert code == 2 and len(stderr.strip().splitlines()) == 1
    assert urdf.read_text() == robot_urdf_path("robot1").read_text()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "holds no points"),
        ("1,2\n", "columns"),
        ("100,0,0,1,0,0,0\n", "beyond R_max"),
        ("1,1,1\n", "needs poses"),
    ],
)
def test_bad_region_files_are_one_line_and_write_nothing(
    tmp_path: Path, text: str, message: str
) -> None:
    region = tmp_path / "region.csv"
    region.write_text(text)
    out = tmp_path / "r.json"
    code, _, stderr = run_cli(
        [
            "limits",
            "robot1",
            *SMALL,
            "--objective",
            "region",
            "--region",
            str(region),
            "--json",
            str(out),
        ]
    )
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not out.exists()


def test_region_needs_the_region_objective(tmp_path: Path) -> None:
    region = tmp_path / "region.csv"
    region.write_text("1,1,1\n")
    code, _, stderr = run_cli(["limits", "robot1", *SMALL, "--region", str(region)])
    assert code == 2 and "--objective region" in stderr
