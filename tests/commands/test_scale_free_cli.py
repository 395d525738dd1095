"""The scale-free reading in ``compare``, and a singular design point's advice (issue 29).

``compare``'s scale-free row must be ``analyze``'s scale-free reading for the
same seed and samples (the same function on the same analysis), must leave the
paper's numbers as they are, and must count nothing for an S-R-S arm whose only
K > 0 is 0.44 mm offsets. The singular-design-point warning must say that no
design point helps exactly when K is 0 at every configuration (the PA-10-like
arm in the pose task), and keep the ``--design-q`` advice otherwise.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftrobot.arm.model import ArmModel, Task, load_arm
from ftrobot.arm.robots import load_robot
from ftrobot.cli import main

SMALL = ["--samples", "600", "--reach-samples", "3000", "--no-progress"]
SCALE_FREE = ["--scale-free-samples", "400"]


@pytest.fixture(scope="module")
def offset_urdf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The PA-10-like S-R-S arm with its shoulder and wrist axes 0.44 mm apart (the iiwa's case)."""
    from ftrobot.arm.pa10 import pa10_dh
    from ftrobot.design.urdf_export import dh_to_urdf

    dh = pa10_dh()
    rows = list(dh.rows)
    for i in (1, 5):
        rows[i] = dataclasses.replace(rows[i], a=0.00044)
    path = tmp_path_factory.mktemp("offset") / "offset.urdf"
    path.write_text(dh_to_urdf(dataclasses.replace(dh, rows=tuple(rows)), "offset"))
    return path


def _compare(
    robots: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str]
) -> tuple[list[dict[str, Any]], str]:
    out = tmp_path / "compare.json"
    argv = ["compare", *robots, *SMALL, "--joint-samples", "200", "--failure-angles", "0"]
    assert main([*argv, *extra, "--json", str(out)]) == 0
    return json.loads(out.read_text()), capsys.readouterr().out


def test_compare_has_analyze_scale_free_reading_and_keeps_the_paper_numbers(
    offset_urdf: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robots = ["robot1", str(offset_urdf)]
    data, printed = _compare(robots, tmp_path, capsys, SCALE_FREE)
    plain, plain_printed = _compare(robots, tmp_path, capsys, ["--scale-free-samples", "0"])
    for i, robot in enumerate(robots):
        store = tmp_path / f"store{i}"
        out = tmp_path / f"analyze{i}.json"
        argv = ["analyze", robot, *SMALL, *SCALE_FREE, "--store", str(store)]
        assert main([*argv, "--json", str(out)]) == 0
        capsys.readouterr()
        alone = json.loads(out.read_text())
        # the same reading, key for key, as analyze's for the same seed and samples
        assert data[i]["scale_free"] == alone["scale_free"]
        assert data[i]["scale_free"]["samples"] == 400
        # the paper's readings do not move: the same as analyze's, and as without the row
        assert data[i]["measures"] == alone["measures"] == plain[i]["measures"]
        assert data[i]["r_max_m"] == alone["r_max_m"] == plain[i]["r_max_m"]
        assert "scale_free" not in plain[i]
        # the printed row is the JSON's estimate, in the table's cell format
        sf = data[i]["scale_free"]
        lo, hi = sf["ci95_percent"]
        assert f"{sf['percent']:.2f} [{lo:.2f},{hi:.2f}]" in printed
    assert "V_FT(K_s>0.001) [%]" in printed and "first 400 of the samples" in printed
    assert "V_FT(K_s>0.001)" not in plain_printed
    # the offset arm: the paper's reading counts its offsets, the scale-free one nothing
    robot1, offset = data
    assert offset["measures"]["V_FT(K>0)"]["count"] > 50
    assert offset["scale_free"]["count"] == 0
    assert robot1["scale_free"]["count"] > 0
    assert "warning: offset's V_FT(K>0)" in printed
    assert "the scale-free reading counts 0.00 %" in printed
    assert "warning: robot1's V_FT(K>0)" not in printed


def test_scale_free_length_is_the_chain_length(
    offset_urdf: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """L of the row is the sum of the link lengths from the first joint to the tool."""
    data, _ = _compare(["robot2"], tmp_path, capsys, ["--scale-free-samples", "100"])
    arm = load_robot("robot2")
    model = arm.model
    links = [np.linalg.norm(model.jointPlacements[i].translation) for i in range(2, arm.n + 1)]
    links.append(np.linalg.norm(model.frames[arm.tip_id].placement.translation))
    assert data[0]["scale_free"]["length_m"] == pytest.approx(sum(links), rel=1e-12)
    assert data[0]["scale_free"]["samples"] == 100


def _announced(arm: ArmModel, task: Task, capsys: pytest.CaptureFixture[str]) -> str:
    from ftrobot.commands.common import announce

    announce(arm, task)
    return capsys.readouterr().out


def _largest_k(arm: ArmModel, task: Task, count: int = 300, seed: int = 7) -> float:
    """Independently of the warning's search: K (Eq. 3) at other random configurations."""
    rng = np.random.default_rng(seed)
    return max(arm.k(q, task) for q in arm.random_configurations(count, rng))


NO_DESIGN_POINT = "no design point makes this arm fault tolerant in the pose task"


def test_pa10_warning_says_no_design_point_helps(capsys: pytest.CaptureFixture[str]) -> None:
    pa10 = load_robot("pa10")
    assert _largest_k(pa10, "pose") < 1e-12  # S-R-S, elbow locked: singular everywhere
    printed = _announced(pa10, "pose", capsys)
    assert "is singular in the pose task" in printed
    assert "K is 0 at every configuration tried" in printed and NO_DESIGN_POINT in printed
    assert "--design-q" not in printed
    # in the 3-D task the same arm is fault tolerant away from its design point: no such line
    assert _largest_k(pa10, "position") > 1e-2
    assert "no design point" not in _announced(pa10, "position", capsys)


def test_a_singular_robot1_design_point_keeps_the_design_q_advice(
    capsys: pytest.CaptureFixture[str],
) -> None:
    robot1 = load_robot("robot1", design_q=np.zeros(7))  # straight: J loses rank
    assert np.linalg.matrix_rank(robot1.jacobian(robot1.design_q), tol=1e-9) < 6
    assert _largest_k(robot1, "pose") > 1e-2
    printed = _announced(robot1, "pose", capsys)
    assert "is singular in the pose task" in printed and "give --design-q J1,..,J7" in printed
    assert "no design point" not in printed
    assert "singular" not in _announced(load_robot("robot1"), "pose", capsys)


def test_sub_millimetre_offsets_get_the_scale_free_advice(
    offset_urdf: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ftrobot.arm.scale import K_S_MIN, characteristic_length

    arm = load_arm(offset_urdf)
    largest = _largest_k(arm, "pose")
    assert 1e-9 < largest / characteristic_length(arm) < K_S_MIN  # K > 0, but tiny
    printed = _announced(arm, "pose", capsys)
    assert f"K_s < {K_S_MIN:g} at every configuration tried" in printed
    assert "no design point makes this arm fault tolerant in the pose task at the scale-free" in (
        printed
    )


def test_the_cli_prints_the_pa10_advice(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["self-motion", "pa10"]) == 0
    assert NO_DESIGN_POINT in capsys.readouterr().out
    assert main(["self-motion", "robot1"]) == 0
    assert "warning" not in capsys.readouterr().out


def test_compare_refuses_a_negative_scale_free_count(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "robot1", "--scale-free-samples", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scale-free-samples" in err[0]


def test_failure_numbers_are_already_scale_free() -> None:
    """``failure`` counts reached samples, no K: the arm with every length over L gives the same.

    That is why it has no scale-free reading (docs/failure.md): on
    :func:`~ftrobot.arm.scale.scaled_arm` every count, retained or guaranteed,
    is the one of the arm in metres, and nothing in its JSON is a K-based measure.
    """
    from ftrobot.arm.scale import characteristic_length, scaled_arm
    from ftrobot.failure.grid import FAILURE_TASKS, FailureOptions, failure_analysis
    from ftrobot.workspace.options import VolumeOptions

    arm = load_robot("robot1")
    options = VolumeOptions(samples=600, seed=0, task="pose")
    grid = FailureOptions(joints=(4,), angle_count=1)
    metres = failure_analysis(arm, options, grid, reach_samples=3000)
    scaled = failure_analysis(scaled_arm(arm), options, grid, reach_samples=3000)
    assert scaled.pre.r_max * characteristic_length(arm) == pytest.approx(metres.pre.r_max)
    assert len(metres.locks) == len(scaled.locks) >= 2
    for task in FAILURE_TASKS:
        for a, b in zip(metres.locks, scaled.locks, strict=True):
            assert a.measures[task].count == b.measures[task].count
            assert a.retained[task].count == b.retained[task].count
        assert metres.guaranteed(task)[0].count == scaled.guaranteed(task)[0].count
    assert metres.locks[0].measures["position"].count > 0
    assert "V_FT" not in json.dumps(metres.to_json()) and "V_FT" not in metres.table()
