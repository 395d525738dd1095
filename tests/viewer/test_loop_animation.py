"""The self-motion loop in the viewer: what the page gets, checked against Pinocchio and matplotlib.

The animation and the drawn objects are read back from the page meshcat's
server builds (:meth:`ArmViewer.static_html`: one msgpack command per
object, transform and animation), so these tests see what a browser gets.
Browser tests (the page replaying the loop, a screenshot) are in test_viewer.py.
"""

from __future__ import annotations

import base64
import math
import re
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import matplotlib
import numpy as np
import pinocchio as pin
import pytest

from ftrobot import DHTable, dh_to_urdf, load_arm
from ftrobot.arm.model import ArmModel
from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError, ViewerError
from ftrobot.kinematics.self_motion import maximize_k, trace_self_motion
from ftrobot.viewer import ArmViewer, LoopAnimation
from ftrobot.viewer import loop_animation as la
from ftrobot.viewer.scene import ANIMATION_NODE

VIRIDIS = matplotlib.colormaps["viridis"]


def page_commands(html: str) -> list[dict[str, Any]]:
    """The meshcat commands a static page replays, in its order."""
    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def animation_clips(commands: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The last animation's tracks by node path: {path: {property: (times, values)}}."""
    anims = [c for c in commands if c["type"] == "set_animation"]
    assert anims, "the page holds no animation"
    out: dict[str, dict[str, Any]] = {}
    for entry in anims[-1]["animations"]:
        tracks = {}
        for track in entry["clip"]["tracks"]:
            times = [key["time"] for key in track["keys"]]
            values = np.array([key["value"] for key in track["keys"]])
            tracks[track["name"].removeprefix(".")] = (times, values)
        out[entry["path"]] = tracks
    return out


def float32_attribute(geometry: dict[str, Any], name: str) -> np.ndarray:
    """A Float32 attribute (position, color) of a lowered meshcat BufferGeometry, ``N x 3``."""
    return np.frombuffer(geometry["data"]["attributes"][name]["array"].data, np.float32).reshape(
        -1, 3
    )


def tool_pose(arm: ArmModel, q: np.ndarray) -> pin.SE3:
    """The tool placement by Pinocchio's own forward kinematics (not the tracer's kernel)."""
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, np.asarray(q, dtype=float))
    return data.oMf[arm.tip_id].copy()


def joint_origins(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.asarray(q, dtype=float))
    return np.array([data.oMi[i].translation for i in range(1, arm.model.njoints)])


def quaternion_xyzw(rotation: np.ndarray) -> np.ndarray:
    """three.js order (x, y, z, w), sign fixed by w >= 0."""
    q = pin.Quaternion(rotation).coeffs()  # x, y, z, w
    return np.asarray(q if q[3] >= 0 else -q)


@pytest.fixture(scope="module")
def shown(robot1: ArmModel) -> Iterator[tuple[ArmViewer, LoopAnimation, list[dict[str, Any]]]]:
    """Robot 1's loop through its design point in a viewer, and the page's commands."""
    with ArmViewer(robot1) as viewer:
        anim = viewer.show_self_motion(robot1.design_q)
        yield viewer, anim, page_commands(viewer.static_html())


def test_one_frame_per_traced_point(robot1: ArmModel, shown: Any) -> None:
    viewer, anim, commands = shown
    loop = anim.loop
    count = len(loop.points)
    assert loop.closed and count < la.MAX_POINTS
    np.testing.assert_array_equal(anim.point_index, np.arange(count))
    np.testing.assert_array_equal(anim.frames, loop.points)
    clips = animation_clips(commands)
    assert len(clips) > 10
    for tracks in clips.values():
        for times, values in tracks.values():
            assert times == list(range(count)) and len(values) == count
    # The arm moves: some link's origin sweeps a real distance.
    links = [tracks["position"][1] for p, tracks in clips.items() if p.startswith("/meshcat/arm/")]
    assert max(np.ptp(positions, axis=0).max() for positions in links) > 0.2 * viewer._size
    assert anim.duration == pytest.approx((count - 1) / 30)


def test_every_frame_keeps_the_start_tool_pose(robot1: ArmModel, shown: Any) -> None:
    _, anim, commands = shown
    start = tool_pose(robot1, anim.loop.q)
    for q in anim.frames:
        pose = tool_pose(robot1, q)
        assert np.linalg.norm(pose.translation - start.translation) < 1e-9
        assert np.linalg.norm(pin.log3(pose.rotation @ start.rotation.T)) < 1e-9
    triad = animation_clips(commands)["/meshcat/ftrobot/tool_frame"]
    np.testing.assert_allclose(triad["position"][1], np.tile(start.translation, (len(anim.k), 1)))
    quats = triad["quaternion"][1] * np.sign(triad["quaternion"][1][:, 3:4])
    np.testing.assert_allclose(quats, np.tile(quaternion_xyzw(start.rotation), (len(anim.k), 1)))


def test_the_arm_frames_are_pinocchio_placements(robot1: ArmModel, shown: Any) -> None:
    """Each geometry node's keys are its placement at the frame's configuration."""
    viewer, anim, commands = shown
    clips = animation_clips(commands)
    model, geom = viewer._viz.model, viewer._viz.visual_model
    data, gdata = model.createData(), pin.GeometryData(geom)
    for i in (0, 1, len(anim.k) // 3, len(anim.k) - 1):
        pin.forwardKinematics(model, data, anim.frames[i])
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for g, obj in enumerate(geom.geometryObjects):
            tracks = clips[
                "/meshcat/" + viewer._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            ]
            np.testing.assert_allclose(tracks["position"][1][i], gdata.oMg[g].translation)


def test_colours_follow_k(robot1: ArmModel, shown: Any) -> None:
    """The K marker's colour keys, the pointer's height and the joints' paths follow K."""
    _, anim, commands = shown
    loop = anim.loop
    # K along the loop is the K of Eq. (3) at each frame (numpy SVDs of Pinocchio's J), to
    # the 1e-8 the tracer's eigenvalues of J J^T resolve.
    numpy_k = np.array([robot1.fault_tolerance(q).k for q in anim.frames])
    np.testing.assert_allclose(anim.k, numpy_k, rtol=0, atol=1e-8)
    assert anim.vmax == max(loop.k.max(), anim.best.k)
    expected = VIRIDIS(anim.k / anim.vmax)[:, :3]
    clips = animation_clips(commands)
    marker = clips[f"/meshcat/{la.K_MARKER}/<object>"]["material.color"][1]
    np.testing.assert_array_equal(marker, expected)
    # The pointer's height on the colour bar is an increasing affine function of K.
    height = clips[f"/meshcat/{la.POINTER}"]["position"][1][:, 1]
    slope, offset = np.polyfit(anim.k, height, 1)
    assert slope > 0 and np.abs(height - (offset + slope * anim.k)).max() < 1e-12
    # Every moving joint's path: vertices at its origin, coloured by K there.
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    origins = np.array([joint_origins(robot1, q) for q in loop.points[anim.shown]])
    colours = VIRIDIS(loop.k[anim.shown] / anim.vmax)[:, :3]
    drawn = 0
    for j in range(robot1.n):
        path = f"/meshcat/{la.ROOT}/trails/joint{j + 1}"
        if path not in objects:
            assert np.ptp(origins[:, j], axis=0).max() < 0.01 * shown[0]._size
            continue
        drawn += 1
        geometry = objects[path]["geometries"][0]
        pairs = np.repeat(np.arange(len(anim.shown)), 2)[1:-1]
        np.testing.assert_allclose(
            float32_attribute(geometry, "position"), origins[pairs, j], atol=1e-6
        )
        np.testing.assert_allclose(float32_attribute(geometry, "color"), colours[pairs], atol=1e-7)
    assert drawn >= 5


def test_the_best_configuration_is_marked(robot1: ArmModel, shown: Any) -> None:
    _, anim, commands = shown
    best = anim.best
    assert best.k >= anim.loop.k.max()
    assert best.k == maximize_k(robot1, anim.loop.q).k
    start, pose = tool_pose(robot1, anim.loop.q), tool_pose(robot1, best.q)
    assert np.linalg.norm(pose.translation - start.translation) < 1e-9
    transforms = {
        c["path"]: np.array(c["matrix"]).reshape(4, 4).T
        for c in commands
        if c["type"] == "set_transform"
    }
    origins = joint_origins(robot1, best.q)
    for i, origin in enumerate(origins):
        np.testing.assert_allclose(
            transforms[f"/meshcat/{la.BEST_FIGURE}/joint{i + 1}"][:3, 3], origin, atol=1e-6
        )
    tool = transforms[f"/meshcat/{la.BEST_FIGURE}/joint{len(origins) + 1}"][:3, 3]
    np.testing.assert_allclose(tool, start.translation, atol=1e-6)
    pointer = transforms[f"/meshcat/{la.BEST_POINTER}"][:3, 3]
    np.testing.assert_allclose(pointer, la.pointer_position(best.k, anim.vmax), atol=1e-6)


def test_the_animation_comes_after_what_it_animates(shown: Any) -> None:
    """A page replays the server's tree from its root: the animation must come last."""
    _, _, commands = shown
    kinds = [(c["type"], c["path"]) for c in commands]
    at = kinds.index(("set_animation", ANIMATION_NODE))
    assert at > kinds.index(("set_object", f"/meshcat/{la.K_MARKER}"))
    assert at == max(i for i, (kind, _) in enumerate(kinds) if kind == "set_animation")


def test_show_removes_the_loop(robot1: ArmModel) -> None:
    with ArmViewer(robot1) as viewer:
        viewer.lock(3, animate=False)
        viewer.show_self_motion()
        assert viewer.locked_joint is None
        assert viewer.self_motion is not None
        viewer.show(robot1.design_q)
        assert viewer.self_motion is None
        commands = page_commands(viewer.static_html())
        assert not [c for c in commands if la.ROOT in c["path"]]
        assert not animation_clips(commands)


def test_a_long_trace_is_subsampled(robot1: ArmModel) -> None:
    with ArmViewer(robot1) as viewer:
        anim = viewer.show_self_motion(max_points=40)
        commands = page_commands(viewer.static_html())
    count = len(anim.loop.k)
    assert len(anim.shown) <= 40 and {0, count - 1} <= set(anim.shown.tolist())
    stride = math.ceil((count - 1) / 37)
    assert np.diff(anim.shown).max() <= stride
    np.testing.assert_array_equal(anim.point_index, anim.shown)
    for tracks in animation_clips(commands).values():
        for times, _ in tracks.values():
            assert times == list(range(len(anim.shown)))


@pytest.mark.parametrize("count", [1, 2, 5, 40, 41, 100, 1001])
@pytest.mark.parametrize("max_points", [4, 5, 40])
def test_subsampling_keeps_the_start_and_ends(count: int, max_points: int) -> None:
    for start in sorted({0, count // 3, count - 1}):
        loop = SimpleNamespace(k=np.zeros(count), start_index=start, closed=False)
        idx = la.shown_points(loop, max_points)  # type: ignore[arg-type]
        if count <= max_points:
            np.testing.assert_array_equal(idx, np.arange(count))
            continue
        assert len(idx) <= max_points and {0, start, count - 1} <= set(idx.tolist())
        assert np.all(np.diff(idx) > 0) and idx[-1] == count - 1


def test_an_arc_plays_to_both_ends_and_back(panda: ArmModel) -> None:
    """Panda's limits cut a loop into an arc: start -> last end -> first end -> start."""
    arcs = []
    for q in panda.random_configurations(4, np.random.default_rng(5)):
        loop = trace_self_motion(panda, q)
        if not loop.closed:
            arcs.append(loop)
    assert arcs
    for loop in arcs:
        best = maximize_k(panda, loop.q, loop=loop)
        anim = la.loop_frames(loop, best, max_points=60)
        order, shown = anim.point_index, anim.shown
        assert order[0] == order[-1] == loop.start_index
        assert {0, len(loop.k) - 1} <= set(order.tolist())
        position = np.searchsorted(shown, order)
        assert np.all(np.abs(np.diff(position)) == 1)  # neighbours on the arc, frame to frame
        assert len(order) == 2 * (len(shown) - 1) + 1


def test_bad_options_raise(robot1: ArmModel, tmp_path: Path) -> None:
    loop = trace_self_motion(robot1, robot1.design_q)
    best = maximize_k(robot1, loop.q, loop=loop)
    with pytest.raises(InvalidOptionError, match="max_points must be an integer >= 4"):
        la.loop_frames(loop, best, max_points=3)
    with pytest.raises(InvalidOptionError, match="fps must be an integer >= 1"):
        la.loop_frames(loop, best, fps=0)
    with pytest.raises(InvalidOptionError, match="unknown matplotlib colour map 'nope'"):
        la.loop_frames(loop, best, cmap="nope")
    other = load_arm(table_urdf(tmp_path))
    with ArmViewer(other) as viewer, pytest.raises(ViewerError, match="'robot1'"):
        viewer.show_self_motion(loop=loop)


def table_urdf(folder: Path, rows: list[list[float]] | None = None, name: str = "arm") -> Path:
    """A URDF from DH rows (alpha [rad], a [m], d [m], theta [rad])."""
    if rows is None:
        rows = [[math.radians(90), 0.3, 0.1, 0.2]] * 7
    path = folder / f"{name}.urdf"
    path.write_text(dh_to_urdf(DHTable.from_array(rows), name))
    return path


def spherical_urdf(folder: Path) -> Path:
    """A spherical shoulder and wrist with an elbow: singular with the elbow straight (q4 = 0)."""
    d = math.radians
    rows = [[d(-90), 0, 0.4, 0], [d(90), 0, 0, 0], [d(-90), 0, 0.5, 0], [d(90), 0, 0, 0]]
    rows += [[d(-90), 0, 0.45, 0], [d(90), 0, 0, 0], [0, 0, 0.1, 0]]
    return table_urdf(folder, rows, "spherical")


def test_cli_self_motion_html(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    html = tmp_path / "loop.html"
    assert main(["view", "robot1", "--self-motion", "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert "self-motion of robot1 (tool fixed): closed loop" in out and f"wrote {html}" in out
    clips = animation_clips(page_commands(html.read_text()))
    assert f"/meshcat/{la.K_MARKER}/<object>" in clips


def test_cli_best_shows_the_largest_k(
    robot1: ArmModel, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    best = maximize_k(robot1, robot1.design_q)
    assert main(["view", "robot1", "--best", "--no-serve"]) == 0
    assert f"largest K on the self-motion loop through --q: {best.k:.4f}" in capsys.readouterr().out
    # a check after --best's search still refuses in one line: the search's line waits for it
    bad = tmp_path / "workspace.json"
    bad.write_text("{}")
    assert main(["view", "robot1", "--best", "--no-serve", "--workspace", str(bad)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1, (out, err)
    html = tmp_path / "best.html"
    assert main(["view", "robot1", "--best", "--self-motion", "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert f"largest K on the self-motion loop through --q: {best.k:.4f}" in out
    # The page shows the arm at the best configuration: frame 0 of every node.
    clips = animation_clips(page_commands(html.read_text()))
    with ArmViewer(robot1) as viewer:
        viewer.show(best.q)
        static = {
            c["path"]: np.array(c["matrix"]).reshape(4, 4).T
            for c in page_commands(viewer.static_html())
            if c["type"] == "set_transform" and c["path"].startswith("/meshcat/arm/")
        }
    for path, matrix in static.items():
        np.testing.assert_allclose(clips[path]["position"][1][0], matrix[:3, 3], atol=1e-9)
    triad = clips["/meshcat/ftrobot/tool_frame"]["position"][1]
    assert np.abs(triad - tool_pose(robot1, robot1.design_q).translation).max() < 1e-9


def test_cli_bad_input_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    six = table_urdf(tmp_path, [[math.radians(90), 0.3, 0.1, 0.2]] * 6, "six")
    spherical = spherical_urdf(tmp_path)
    for argv, message in (
        (["view", "robot1", "--self-motion", "--lock", "3"], "not both"),
        (["view", str(six), "--self-motion", "--no-serve"], "n = m + 1 = 7"),
        (["view", str(six), "--best", "--no-serve"], "n = m + 1 = 7"),
        (
            ["view", str(spherical), "--q", "0.3,0.8,-0.4,0,0.5,0.9,-0.2", "--self-motion"],
            "singular",
        ),
        (["view", "panda", "--q", "0,0,0,0.5,0,1.5,0", "--self-motion"], "outside its limits"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("ftrobot: error:") and err.count("\n") == 1, err
        assert message in err, (message, err)


def test_a_screenshot_pauses_the_animation_at_its_first_frame(
    robot1: ArmModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The page a screenshot renders holds the animation paused; it plays again afterwards."""
    import ftrobot.viewer.arm_viewer as arm_viewer

    def play_option(viewer: ArmViewer) -> bool:
        commands = page_commands(viewer.static_html())
        return bool([c for c in commands if c["type"] == "set_animation"][-1]["options"]["play"])

    seen: list[bool] = []

    def fake_screenshot(url: str, path: Path, width: int, height: int) -> Path:
        seen.append(play_option(viewer))
        return Path(path)

    monkeypatch.setattr(arm_viewer, "screenshot_url", fake_screenshot)
    with ArmViewer(robot1) as viewer:
        viewer.show_self_motion(max_points=20)
        assert play_option(viewer)
        viewer.screenshot(tmp_path / "live.png")
        viewer.screenshot(tmp_path / "static.png", static=True)
        assert play_option(viewer)
    assert seen == [False, False]
