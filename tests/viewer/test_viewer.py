"""Tests of ftrobot.viewer and ``ftrobot view`` on a real meshcat server and headless Chromium."""

from __future__ import annotations

import importlib.util
import json
import shutil
import socket
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.arm.self_motion import self_motion
from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError, ViewerError
from ftrobot.viewer import BACKGROUND, ArmViewer, Chromium, screenshot_url

CHROMIUM = "/usr/bin/chromium"


@pytest.fixture(scope="module")
def viewer(robot1: ArmModel) -> Iterator[ArmViewer]:
    with ArmViewer(robot1) as v:
        yield v


@pytest.fixture
def chromium(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Skip without Chromium; keep its profile and caches in the test's folder."""
    if not (Path(CHROMIUM).is_file() or shutil.which("chromium")):
        pytest.skip(f"headless Chromium not found at {CHROMIUM}: apt-get install chromium")
    for var in ("TMPDIR", "XDG_CONFIG_HOME", "XDG_CACHE_HOME"):
        folder = tmp_path / var.lower()
        folder.mkdir()
        monkeypatch.setenv(var, str(folder))


# The Chromium of open_chromium: the fixture is imported by the other viewer test modules,
# and pytest keeps a value for each module that holds it; they share this one.
_OPEN_CHROMIUM: list[Chromium] = []


@pytest.fixture(scope="session")
def open_chromium() -> Iterator[Chromium | None]:
    """One headless Chromium for the screenshots of the session's viewer tests.

    None without selenium or chromedriver. Between tests it shows a blank page.
    """
    found = Path(CHROMIUM).is_file() or shutil.which("chromium")
    if (
        not found
        or importlib.util.find_spec("selenium") is None
        or not shutil.which("chromedriver")
    ):
        yield None
        return
    if not _OPEN_CHROMIUM:
        _OPEN_CHROMIUM.append(Chromium())
    yield _OPEN_CHROMIUM[0]
    if _OPEN_CHROMIUM:
        _OPEN_CHROMIUM.pop().close()


@pytest.fixture
def shared_chromium(chromium: None, open_chromium: Chromium | None) -> Iterator[Chromium | None]:
    """The shared Chromium renders the test's screenshots (the CLI's too): it starts once.

    Without selenium or chromedriver it is None and each screenshot runs Chromium's one-shot
    ``--screenshot`` as before.
    """
    if open_chromium is None:
        yield None
        return
    with open_chromium.in_use():
        yield open_chromium
    open_chromium.driver.get("about:blank")


def workspace_file(path: Path, robot: str, n: int = 50) -> Path:
    rng = np.random.default_rng(1)
    data = {
        "robot": robot,
        "workspace_points": {
            "position": rng.uniform(-2, 2, size=(n, 3)).tolist(),
            "k": rng.uniform(0, 1, size=n).tolist(),
            "reachable_6d": (rng.random(n) < 0.8).tolist(),
        },
    }
    path.write_text(json.dumps(data))
    return path


def assert_arm_drawn(png: Path) -> None:
    """The arm's saturated colours cover a real part of the frame, inside it.

    The viewer's background is an unsaturated gradient (BACKGROUND) and the
    grid is grey, so a pixel belongs to the arm when it differs from the
    background of its row and is clearly coloured (robot1's links are orange
    and blue).
    """
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    h, w, _ = img.shape
    t = np.linspace(0.0, 1.0, h)[:, None]
    top, bottom = 255 * np.array(BACKGROUND[0]), 255 * np.array(BACKGROUND[1])
    background = (1 - t) * top + t * bottom
    corner = np.abs(img[-20:, :20] - background[-20:, None, :]).max(axis=2)
    assert np.median(corner) < 20, "the background is not the viewer's gradient"
    differs = np.abs(img - background[:, None, :]).max(axis=2) > 40
    arm = differs & (img.max(axis=2) - img.min(axis=2) > 60)
    arm[:25, w // 2 :] = False  # meshcat's "Open Controls" bar
    centre = arm[h // 10 : 9 * h // 10, w // 8 : 7 * w // 8]
    assert centre.mean() > 0.04, f"only {centre.mean():.1%} of the centre shows the arm"
    rows = np.flatnonzero(arm.any(axis=1))
    assert np.ptp(rows) > 0.3 * h, "the arm is drawn too small: the camera is not framing it"
    border = np.concatenate([arm[:3].ravel(), arm[-3:].ravel(), arm[:, :3].ravel()])
    assert border.mean() < 0.02, "the arm runs off the frame"


@pytest.mark.browser
def test_live_page_shows_the_arm(
    viewer: ArmViewer, shared_chromium: Chromium | None, tmp_path: Path
) -> None:
    viewer.unlock()
    viewer.show(viewer.arm.design_q)
    assert viewer.url().startswith("http://127.0.0.1:")
    png = viewer.screenshot(tmp_path / "live.png")
    assert_arm_drawn(png)


@pytest.mark.browser
def test_html_page_from_file_shows_the_arm(
    chromium: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    html = tmp_path / "robot1.html"
    assert main(["view", "robot1", "--html", str(html)]) == 0
    assert f"wrote {html}" in capsys.readouterr().out
    assert "MeshCat.Viewer" in html.read_text()
    # outside Chromium.in_use: screenshot_url starts and quits a Chromium of its own
    png = screenshot_url(html.resolve().as_uri(), tmp_path / "static.png")
    assert_arm_drawn(png)


def test_a_shared_chromium_needs_chromedriver(monkeypatch: pytest.MonkeyPatch) -> None:
    import ftrobot.viewer.browser as browser_module

    monkeypatch.setattr(browser_module, "find_chromium", lambda: CHROMIUM)
    monkeypatch.setattr(browser_module, "_chromedriver", lambda: None)
    with pytest.raises(ViewerError, match="needs selenium and chromedriver"):
        Chromium()


def test_lock_reports_post_failure_sigma(viewer: ArmViewer) -> None:
    arm = viewer.arm
    viewer.show(arm.design_q)
    result = viewer.lock(3, animate=False)
    expected = arm.fault_tolerance(arm.design_q).sigma_after_failure[2]
    assert result.sigma_after_failure == pytest.approx(expected)
    assert viewer.locked_joint == 3
    # 7 joints, pose task: the 6 x 6 post-failure Jacobian leaves no self-motion.
    assert result.self_motion.null_space_dim == 0
    assert "no self-motion" in result.self_motion.message
    moving = viewer.lock(3, task="position")
    assert moving.self_motion.null_space_dim == 3
    assert len(moving.self_motion.trajectory) > 1
    viewer.unlock()
    assert viewer.locked_joint is None


@pytest.mark.parametrize("joint", [0, 8, -1])
def test_lock_out_of_range_names_the_range(viewer: ArmViewer, joint: int) -> None:
    with pytest.raises(InvalidOptionError, match=r"1\.\.7"):
        viewer.lock(joint)


def test_workspace_of_another_robot_is_refused(viewer: ArmViewer, tmp_path: Path) -> None:
    ws = viewer.show_workspace(workspace_file(tmp_path / "own.json", "robot1"))
    assert ws.position.shape == (50, 3)
    with pytest.raises(ViewerError, match=r"'panda'.*'robot1'"):
        viewer.show_workspace(workspace_file(tmp_path / "other.json", "panda"))


def test_cli_bad_input_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = workspace_file(tmp_path / "other.json", "panda")
    binary = tmp_path / "binary.json"
    binary.write_bytes(bytes(range(256)))
    folder = tmp_path / "folder.html"
    folder.mkdir()
    out = tmp_path / "out.html"
    for argv, message in (
        (["view", "robot1", "--q", "0.1,0.2"], "--q needs 7"),
        (["view", "robot1", "--q", "a,b,c,d,e,f,g"], "--q must be"),
        (["view", "robot1", "--lock", "9"], "1..7"),
        (["view", "robot1", "--workspace", str(other)], "'panda'"),
        (["view", "robot1", "--workspace", str(binary)], "is not a JSON text file"),
        (["view", "robot1", "--workspace", str(tmp_path)], "is a directory, not a workspace"),
        (["view", "robot1", "--html", str(folder)], "is a directory; give a file name"),
        (["view", "robot1", "--html", str(tmp_path / "no" / "a.html")], "does not exist"),
        (["view", "robot1", "--html", "/dev/null"], "character device"),
        (["view", "robot1", "--html", str(out), "--screenshot", str(out)], "is also the --html"),
        (["view", "robot1", "--html", str(other), "--workspace", str(other)], "the --workspace"),
        (["view", str(tmp_path), "--no-serve"], "is a directory, not a URDF file"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("ftrobot: error:") and err.count("\n") == 1, err
        assert message in err, (message, err)
    assert folder.is_dir() and not out.exists() and not (tmp_path / "no").exists()
    assert json.loads(other.read_text())["robot"] == "panda"


def test_html_through_a_symlink_writes_its_target(tmp_path: Path) -> None:
    target = tmp_path / "pages" / "robot1.html"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "latest.html"
    link.symlink_to(target)
    assert main(["view", "robot1", "--html", str(link)]) == 0
    assert link.is_symlink() and "MeshCat.Viewer" in target.read_text()


def test_busy_port_moves_to_the_next_and_says_so(
    robot1: ArmModel, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with ArmViewer(robot1, port=port) as v:
            assert v.port != port
            assert f":{v.port}/" in v.url()
            assert v.port_notice is not None and str(port) in v.port_notice
        assert main(["view", "robot1", "--port", str(port), "--no-serve"]) == 0
        out = capsys.readouterr()
        assert f"port {port} is in use" in out.err
        assert "meshcat viewer: http://127.0.0.1:" in out.out


def test_self_motion_keeps_the_tool_still(robot1: ArmModel) -> None:
    """Position task, joint 3 locked: the tool stays put along the null-space path.

    Uncorrected Euler steps along the null space move the tool only at second
    order: ``|dx| <= h^2 / 2 |d^T H d| <= h^2 (n-1) R / 2`` with ``|d| = 1``, R
    the largest joint-to-tool distance (each Hessian block is bounded by it).
    Halving h then divides the per-step drift by about 4. With the
    Gauss-Newton correction the drift stays below 1e-6 m over the whole path.
    """
    arm, q0, joint = robot1, robot1.design_q, 3
    pts = [arm.data.oMi[i].translation for i in range(1, arm.n + 1)]
    arm.forward_kinematics(q0)
    reach = max(np.linalg.norm(arm.tool_position(q0) - p) for p in pts) + 1.0
    worst = []
    for steps in (20, 40):
        m = self_motion(arm, q0, joint, "position", steps=steps, amplitude=0.2, correct=False)
        assert m.null_space_dim == 3 and len(m.trajectory) == steps + 1
        assert np.all(m.trajectory[:, joint - 1] == q0[joint - 1])
        tool = np.array([arm.tool_position(q) for q in m.trajectory])
        per_step = np.linalg.norm(np.diff(tool, axis=0), axis=1)
        assert per_step.max() <= 0.5 * (arm.n - 1) * reach * m.step**2
        worst.append(per_step.max() / m.step**2)
    assert worst[1] == pytest.approx(worst[0], rel=0.25)  # O(h^2): the ratio is h-free
    fixed = self_motion(arm, q0, joint, "position", steps=40, amplitude=0.5)
    assert fixed.tool_drift.max() < 1e-6
    path = np.linalg.norm(np.diff(fixed.trajectory, axis=0), axis=1).sum()
    assert path == pytest.approx(0.5, rel=0.05)


def test_workspace_from_a_real_analysis(tmp_path: Path) -> None:
    """`ftrobot analyze --json` writes null K where the design-point IK failed."""
    from ftrobot import VolumeOptions, analyze, load_robot
    from ftrobot.viewer import load_workspace
    from ftrobot.viewer.workspace import point_colors

    arm = load_robot("robot1")
    data = analyze(arm, VolumeOptions(samples=1500), reach_samples=2000).to_json()
    assert None in data["workspace_points"]["k"]
    path = tmp_path / "a.json"
    path.write_text(json.dumps(data))
    ws = load_workspace(path)
    colors, vmax = point_colors(ws)
    assert np.all(np.isfinite(colors)) and vmax > 0
    assert len(ws.position) == len(data["workspace_points"]["position"])


def test_workspace_values_out_of_range_are_refused(tmp_path: Path) -> None:
    """Coordinates and K a real result cannot hold, which overflow the camera and colour bar."""
    import warnings

    from ftrobot.exceptions import FileFormatError
    from ftrobot.validate import MAX_K_THRESHOLD
    from ftrobot.viewer import load_workspace
    from ftrobot.viewer.workspace import MAX_COORDINATE, default_point_size, point_colors

    def result(position: list[list[float]], k: list[float | None]) -> dict[str, object]:
        points = {"position": position, "k": k, "reachable_6d": [True] * len(k)}
        return {"robot": "robot1", "workspace_points": points}

    edge = result([[MAX_COORDINATE, -MAX_COORDINATE, 0.0], [0.0, 0.0, 0.0]], [MAX_K_THRESHOLD, 0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the largest values accepted raise no numpy warning
        ws = load_workspace(edge)
        point_colors(ws)
        default_point_size(ws.position, 1e-3)
    for bad, message in (
        (result([[1e308, 0.0, 0.0], [0.0, 0.0, 0.0]], [0.1, 0.2]), "positions must be finite"),
        (result([[2e6, 0.0, 0.0], [0.0, 0.0, 0.0]], [0.1, 0.2]), "within 1e\\+06 m"),
        (result([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [1e308, 0.2]), "K values must lie in 0..1000"),
        (result([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [-0.1, None]), "K values must lie"),
    ):
        with pytest.raises(FileFormatError, match=message):
            load_workspace(bad)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n")
    with pytest.raises(FileFormatError, match=r"is not a JSON text file \(byte 0 is not UTF-8\)"):
        load_workspace(binary)


# --- the self-motion loop in a browser ------------------------------------------------

# Seeks the page's animation to each time and reads, at each, the K marker's colour, the
# pointer's place on the colour bar and the world matrices of the tool triad and of a link.
_SEEK_JS = """
const [times, link] = arguments;
const a = viewer.animator;
const find = (path) => viewer.scene_tree.find(path.split('/').filter(s => s)).object;
const marker = find('/meshcat/ftrobot/self_motion/k_marker/<object>');
const pointer = find('/meshcat/ftrobot/self_motion/colorbar/pointer');
const tool = find('/meshcat/ftrobot/tool_frame');
const body = find(link);
const out = {playing: a.playing, duration: a.duration, frames: []};
for (const t of times) {
    a.seek(t);
    viewer.scene.updateMatrixWorld(true);
    out.frames.push({
        color: marker.material.color.toArray(),
        pointer: pointer.position.toArray(),
        tool: Array.from(tool.matrixWorld.elements),
        link: Array.from(body.matrixWorld.elements),
    });
}
return out;
"""


@pytest.mark.browser
def test_self_motion_page_replays_the_loop(
    robot1: ArmModel,
    shared_chromium: Chromium | None,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The standalone page plays the loop: K colours, pointer, tool held still, arm moving.

    The page is read and then rendered in the module's Chromium: screenshot_url starts no
    other inside :meth:`Chromium.in_use`.
    """
    import time

    import pinocchio as pin

    from ftrobot.kinematics.self_motion import maximize_k, trace_self_motion
    from ftrobot.viewer import loop_animation as la
    from ftrobot.viewer.scene import visual_geometry

    html = tmp_path / "loop.html"
    assert main(["view", "robot1", "--self-motion", "--html", str(html)]) == 0
    capsys.readouterr()
    loop = trace_self_motion(robot1, robot1.design_q)
    anim = la.loop_frames(loop, maximize_k(robot1, loop.q, loop=loop))
    model, geom = visual_geometry(robot1)
    obj = geom.geometryObjects[len(geom.geometryObjects) - 1]
    link = f"/meshcat/arm/visuals/{obj.name}"
    frames = [0, 1, len(anim.k) // 3, len(anim.k) // 2, len(anim.k) - 2]
    if shared_chromium is None:
        pytest.skip("selenium or chromedriver not found: apt-get install chromium-driver")
    browser = shared_chromium.driver
    browser.get(html.resolve().as_uri())
    deadline = time.monotonic() + 60
    while not browser.execute_script(
        "return typeof viewer !== 'undefined' && viewer.animator.actions.length > 0"
    ):
        assert time.monotonic() < deadline, "the page did not load its animation"
        time.sleep(0.2)
    got = browser.execute_script(_SEEK_JS, [i / anim.fps for i in frames], link)
    assert got["playing"] and got["duration"] == pytest.approx(anim.duration, rel=1e-6)
    data, gdata = model.createData(), pin.GeometryData(geom)
    tool0 = np.array(got["frames"][0]["tool"]).reshape(4, 4).T
    for i, seen in zip(frames, got["frames"], strict=True):
        # float32 key values and times in the page: 1e-6 in colour, 1e-5 m in place.
        np.testing.assert_allclose(seen["color"], anim.frame_colors[i], atol=1e-6)
        expected = la.pointer_position(float(anim.k[i]), anim.vmax)
        np.testing.assert_allclose(seen["pointer"], expected, atol=1e-5)
        tool = np.array(seen["tool"]).reshape(4, 4).T
        np.testing.assert_allclose(tool, tool0, atol=1e-5)
        # The link relative to the tool: the scene's shift and y-up turn cancel.
        body = np.array(seen["link"]).reshape(4, 4).T
        pin.forwardKinematics(model, data, anim.frames[i])
        pin.updateGeometryPlacements(model, data, geom, gdata)
        tool_pose = robot1.forward_kinematics(anim.frames[i])
        relative = tool_pose.inverse() * gdata.oMg[len(geom.geometryObjects) - 1]
        np.testing.assert_allclose(
            (np.linalg.inv(tool) @ body)[:3, 3], relative.translation, atol=1e-5
        )
    import ftrobot.viewer.browser as browser_module

    def no_new_chromium(*args: object) -> None:
        raise AssertionError("screenshot_url started a Chromium of its own")

    monkeypatch.setattr(browser_module, "_start", no_new_chromium)
    png = screenshot_url(html.resolve().as_uri(), tmp_path / "loop.png")
    assert_arm_drawn(png)


@pytest.mark.browser
def test_self_motion_screenshot_from_the_cli(
    shared_chromium: Chromium | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "still.png"
    assert main(["view", "robot1", "--best", "--self-motion", "--screenshot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "largest K on the self-motion loop" in out and f"wrote {png}" in out
    assert_arm_drawn(png)
