"""``ftrobot view --plan`` and ``--limits``: frames against Pinocchio, a real server and Chromium.

The plan and limits files are made by the real commands at small sizes (module
fixtures). The animation is read back from the page meshcat's server builds
(:meth:`ArmViewer.static_html`), as in test_loop_animation.py.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from test_loop_animation import animation_clips, page_commands
from test_viewer import (  # noqa: F401 (fixtures)
    assert_arm_drawn,
    chromium,
    open_chromium,
    shared_chromium,
)

from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.planning.continuation import FollowOptions, follow_path
from ftrobot.viewer import LOCKED_RGBA, ArmViewer
from ftrobot.viewer import limits_view as lv
from ftrobot.viewer import plan_view as pv

from conftest import run_cli

# Configuration A's line of docs/planning.md, at 5 cm: 11 waypoints, tracking loses failures.
LINE_A = [
    "--line", "4.345,-0.225,-1.164,4.245,-0.63,-1.439",
    "--orientation", "0.118048,-0.096100,-0.778343,-0.609107",
    "--spacing", "0.05,5",
]  # fmt: skip
# The cheap settings of tests/commands/test_limits_cli.py.
SMALL_LIMITS = [
    "--samples", "200", "--restarts", "1", "--starts", "2", "--reach-samples", "2000",
    "--angles", "2", "--resolution", "10", "--no-progress", "--task", "pose",
]  # fmt: skip


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    code, _, stderr = run_cli(["plan", "robot1", *LINE_A, "--json", str(out)])
    assert code == 0, stderr
    return out


@pytest.fixture(scope="module")
def limits_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("limits") / "limits.json"
    code, _, stderr = run_cli(["limits", "robot1", *SMALL_LIMITS, "--json", str(out)])
    assert code == 0, stderr
    return out


def _tool(arm: ArmModel, q: np.ndarray) -> pin.SE3:
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, np.asarray(q, dtype=float))
    return data.oMf[arm.tip_id].copy()


def _lost(plan_file: Path, name: str = "tracking") -> dict[str, Any]:
    """The first failure of ``name`` after waypoint 1 that the JSON records as not survived."""
    data = json.loads(plan_file.read_text())
    failures = data["plans"][name]["failures"]
    return next(f for f in failures if not f["survived"] and f["waypoint"] >= 2)


def test_plan_frames_are_the_fk_of_the_plans_q(robot1: ArmModel, plan_file: Path) -> None:
    data = json.loads(plan_file.read_text())
    q = np.array(data["plans"]["planned"]["q"])
    with ArmViewer(robot1) as viewer:
        anim = viewer.show_plan(plan_file)
        commands = page_commands(viewer.static_html())
    np.testing.assert_array_equal(anim.frames, q)
    assert anim.completed and anim.joint is None and "completes the path" in anim.message
    clips = animation_clips(commands)
    triad = clips["/meshcat/ftrobot/tool_frame"]
    times, positions = triad["position"]
    assert times == list(range(len(q)))
    for i, qi in enumerate(q):
        tool = _tool(robot1, qi)
        np.testing.assert_allclose(positions[i], tool.translation, atol=1e-9)
        np.testing.assert_allclose(tool.translation, data["path"][i][:3], atol=1e-9)
    # Each link's key is its Pinocchio placement at the waypoint's q.
    model, geom = viewer._viz.model, viewer._viz.visual_model
    mdata, gdata = model.createData(), pin.GeometryData(geom)
    for i in (0, len(q) // 2, len(q) - 1):
        pin.forwardKinematics(model, mdata, q[i])
        pin.updateGeometryPlacements(model, mdata, geom, gdata)
        for g, obj in enumerate(geom.geometryObjects):
            node = "/meshcat/" + viewer._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            np.testing.assert_allclose(clips[node]["position"][1][i], gdata.oMg[g].translation)
    # The path is drawn through the waypoints.
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    assert f"/meshcat/{pv.ROOT}/path/reached" in objects
    assert f"/meshcat/{pv.ROOT}/path/unreached" not in objects


def test_a_lost_failure_stops_where_the_planner_stopped(robot1: ArmModel, plan_file: Path) -> None:
    lost = _lost(plan_file)
    j, k = lost["joint"], lost["waypoint"]
    plan = pv.load_plan(plan_file, robot1)
    q = plan.plans["tracking"][0]
    with ArmViewer(robot1) as viewer:
        anim = viewer.show_plan(plan, "tracking", (j, k))
        commands = page_commands(viewer.static_html())
    assert not anim.completed and anim.stopped_at == lost["stopped_at"]
    assert anim.reason == lost["reason"] and anim.recorded == lost
    assert f"stops before waypoint {lost['stopped_at']}" in anim.message
    assert "note" not in anim.message
    assert len(anim.frames) == lost["stopped_at"]
    np.testing.assert_array_equal(anim.frames[: k + 1], q[: k + 1])
    # After the lock joint j stays put and the tool is on every waypoint reached (Pinocchio).
    assert np.all(anim.frames[k:, j - 1] == q[k, j - 1])
    for w, qw in enumerate(anim.frames):
        tool = _tool(robot1, qw)
        np.testing.assert_allclose(tool.translation, plan.path.positions[w], atol=1e-9)
        assert np.linalg.norm(pin.log3(tool.rotation @ plan.path.rotations[w].T)) < 1e-9
    # The same continuation as the planner's follower, frame for frame.
    follow = follow_path(BatchEngine(robot1), plan.path, q[k], k, FollowOptions(plan.step), j)
    np.testing.assert_array_equal(anim.frames[k:], follow.q)
    # The locked joint's links turn red at frame k and its axis marker appears then.
    clips = animation_clips(commands)
    red = [p for p, t in clips.items() if "material.color" in t]
    assert red
    for path in red:
        colours = clips[path]["material.color"][1]
        np.testing.assert_allclose(colours[k:], np.tile(LOCKED_RGBA[:3], (len(colours) - k, 1)))
        assert not np.allclose(colours[:k], LOCKED_RGBA[:3])
    scale = clips["/meshcat/ftrobot/locked_axis"]["scale"][1]
    assert np.all(scale[:k] < 1e-5) and np.all(scale[k:] == 1.0)
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert f"/meshcat/{pv.ROOT}/path/unreached" in objects
    assert f"/meshcat/{pv.ROOT}/lock_waypoint" in objects


def test_a_survived_failure_completes(robot1: ArmModel, plan_file: Path) -> None:
    plan = pv.load_plan(plan_file, robot1)
    entry = next(f for f in plan.plans["planned"][1] if f["survived"] and f["waypoint"] == 2)
    anim = pv.plan_frames(robot1, plan, "planned", (entry["joint"], 2))
    assert anim.completed and anim.stopped_at is None and len(anim.frames) == len(plan.path)
    assert "the locked arm completes the path" in anim.message


def _one_line_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str], needle: str) -> None:
    from ftrobot.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ftrobot") and err.count("\n") == 1, err
    assert needle in err, err


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--fail", "8@0"], "joint 8 is not in 1..7"),
        (["--fail", "0@0"], "joint 0 is not in 1..7"),
        (["--fail", "1@11"], "waypoint 11 is not one plan 'planned' reached (0..10)"),
        (["--fail", "1@-1"], "waypoint -1"),
        (["--fail", "one"], "--fail must be J@K"),
        (["--lock", "2"], "give --plan or --lock"),
        (["--q", "design"], "give --plan or --q"),
    ],
)
def test_cli_bad_plan_options(
    plan_file: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    _one_line_exit_2(
        ["view", "robot1", "--plan", str(plan_file), *extra, "--no-serve"], capsys, needle
    )


def test_cli_bad_plan_files(
    plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _one_line_exit_2(["view", "robot2", "--plan", str(plan_file), "--no-serve"], capsys, "'robot1'")
    data = json.loads(plan_file.read_text())
    for name, text, needle in (
        ("broken.json", '{"robot": "robot1",', "cannot read plan file"),
        ("list.json", "[1, 2]", "expected the JSON of `ftrobot plan --json`"),
        ("nan.json", json.dumps({**data, "path": [[math.nan] * 7]}), "waypoints must be finite"),
        (
            "wide.json",
            json.dumps({**data, "plans": {"planned": {"q": [[0.0] * 6], "failures": []}}}),
            "rows of 7 joint angles",
        ),
    ):
        bad = tmp_path / name
        bad.write_text(text)
        _one_line_exit_2(["view", "robot1", "--plan", str(bad), "--no-serve"], capsys, needle)
    _one_line_exit_2(["view", "robot1", "--fail", "1@0", "--no-serve"], capsys, "goes with --plan")


def test_cli_plan_failure_prints_where_it_stops(
    plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ftrobot.cli import main

    lost = _lost(plan_file)
    fail = f"{lost['joint']}@{lost['waypoint']}"
    html = tmp_path / "fail.html"
    argv = ["view", "robot1", "--plan", str(plan_file), "--plan-name", "tracking"]
    assert main([*argv, "--fail", fail, "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert "the locked arm does not complete the path" in out
    assert f"stops before waypoint {lost['stopped_at']} of 0..10 ({lost['reason']})" in out


# --- the box of artificial limits -------------------------------------------------------


def test_limits_dials_follow_pinocchio(robot1: ArmModel, limits_file: Path) -> None:
    """The needle of each joint points along its link (Pinocchio), the sectors span the sides."""
    limits = lv.load_limits(limits_file, robot1)
    assert limits.task == "pose"
    q = limits.centre_q
    assert bool(limits.box.contains(q))
    with ArmViewer(robot1) as viewer:
        shown = viewer.show_limits(limits)
        commands = page_commands(viewer.static_html())
    np.testing.assert_allclose(viewer.q, q)
    data = robot1.model.createData()
    pin.forwardKinematics(robot1.model, data, q)
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    for dial in shown.dials:
        j = dial.joint
        np.testing.assert_allclose(dial.origin, data.oMi[j].translation, atol=1e-12)
        np.testing.assert_allclose(
            dial.axis, data.oMi[j].rotation @ lv.joint_axis(robot1.model, j), atol=1e-12
        )
        # Angle 0 turned by q_j: the link's own direction at q (the next origin, projected).
        nxt = data.oMi[j + 1].translation if j < robot1.n else robot1.tool_position(q)
        link = nxt - dial.origin
        link -= dial.axis * float(link @ dial.axis)
        if np.linalg.norm(link) > 1e-6:
            needle = dial.point(float(q[j - 1]), 1.0) - dial.origin
            np.testing.assert_allclose(needle, link / np.linalg.norm(link), atol=1e-9)
        # The green sector's vertices: at the box's angles, in the plane normal to the axis.
        geometry = objects[f"/meshcat/{lv.ROOT}/joint{j}/box_front"]["geometries"][0]
        vertices = np.frombuffer(
            geometry["data"]["attributes"]["position"]["array"].data, np.float32
        ).reshape(-1, 3)
        rel = vertices - dial.origin
        v = np.cross(dial.axis, dial.zero)
        angles = np.unwrap(np.arctan2(rel @ v, rel @ dial.zero))
        lo, hi = limits.box.lower[j - 1], limits.box.upper[j - 1]
        angles += 2 * math.pi * round((lo - angles[0]) / (2 * math.pi))
        assert angles.min() == pytest.approx(lo, abs=1e-5)
        assert angles.max() == pytest.approx(hi, abs=1e-5)


def test_limits_points_reproduce_the_runs_counts(robot1: ArmModel, limits_file: Path) -> None:
    limits = lv.load_limits(limits_file, robot1)
    points = lv.ftw_points(robot1, limits, reach_samples=2000)
    assert (int(points.w.sum()), int(points.ftw.sum())) == limits.counts
    assert points.note == "" and limits.r_max == pytest.approx(points.r_max, rel=1e-9)
    assert np.all(np.linalg.norm(points.position, axis=1) <= points.radius)
    other = lv.ftw_points(robot1, limits, reach_samples=1000)
    assert other.r_max != points.r_max
    if (int(other.w.sum()), int(other.ftw.sum())) != limits.counts:
        assert "give the run's --reach-samples" in other.note


def test_cli_bad_limits(
    limits_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["view", "robot1", "--limits", str(limits_file), "--no-points", "--no-serve"]
    _one_line_exit_2([*base, "--task", "position"], capsys, "holds no position task's box")
    _one_line_exit_2(["view", "robot2", *base[2:]], capsys, "'robot1'")
    data = json.loads(limits_file.read_text())
    box = data["tasks"]["pose"]["box"]
    data["tasks"]["pose"]["box"] = [{**box[0], "upper_rad": box[0]["lower_rad"] + 7.0}, *box[1:]]
    bad = tmp_path / "box.json"
    bad.write_text(json.dumps(data))
    _one_line_exit_2(["view", "robot1", "--limits", str(bad), "--no-serve"], capsys, "360 deg")
    _one_line_exit_2(["view", "robot1", "--no-points", "--no-serve"], capsys, "--limits")


# --- in headless Chromium ---------------------------------------------------------------


def _pixels(png: Path) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB"), dtype=float)


def _red(img: np.ndarray) -> int:
    """Pixels of the locked joint's red (lit), below the label rows."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    mask = (r > 120) & (g < 0.35 * r) & (b < 0.35 * r)
    mask[: img.shape[0] // 6] = False
    return int(mask.sum())


def _green(img: np.ndarray) -> int:
    """Pixels of the box sides' unlit green."""
    target = 255 * np.array(lv.BOX_RGB)
    return int((np.abs(img - target).max(axis=2) < 12).sum())


@pytest.mark.browser
@pytest.mark.usefixtures("shared_chromium")
def test_screenshot_shows_the_locked_joint_red(
    plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:

    from ftrobot.cli import main

    lost = _lost(plan_file)
    base = ["view", "robot1", "--plan", str(plan_file), "--plan-name", "tracking"]
    still, failed = tmp_path / "plan.png", tmp_path / "fail.png"
    assert main([*base, "--screenshot", str(still)]) == 0
    assert (
        main([*base, "--fail", f"{lost['joint']}@{lost['waypoint']}", "--screenshot", str(failed)])
        == 0
    )
    capsys.readouterr()
    assert_arm_drawn(still)
    assert_arm_drawn(failed)
    # The tool triad's x axis is red too: the locked joint adds many more.
    before, after = _red(_pixels(still)), _red(_pixels(failed))
    assert after > 3 * max(before, 50), (before, after)


@pytest.mark.browser
@pytest.mark.usefixtures("shared_chromium")
def test_screenshot_shows_the_box_green(
    limits_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:

    from ftrobot.cli import main

    plain, boxed = tmp_path / "plain.png", tmp_path / "limits.png"
    assert main(["view", "robot1", "--screenshot", str(plain)]) == 0
    argv = ["view", "robot1", "--limits", str(limits_file), "--reach-samples", "2000"]
    assert main([*argv, "--screenshot", str(boxed)]) == 0
    out = capsys.readouterr().out
    assert "physical range grey, B* green" in out and "FTW(B*) points" in out
    before, after = _green(_pixels(plain)), _green(_pixels(boxed))
    assert before < 20 and after > 1000, (before, after)
