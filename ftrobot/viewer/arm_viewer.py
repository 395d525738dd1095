"""The :class:`ArmViewer`: an arm in meshcat with its tool frame, locked joint, loops and workspace.

:class:`ArmViewer` starts meshcat's server (:mod:`ftrobot.viewer.server`) and
drives it through Pinocchio's ``MeshcatVisualizer``. meshcat is imported when
a viewer is made, not with this module.
"""

from __future__ import annotations

import tempfile
import warnings
import webbrowser
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, Task
from ftrobot.arm.self_motion import SelfMotion, self_motion
from ftrobot.exceptions import InvalidOptionError, ViewerError
from ftrobot.files import atomic_write_text
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.viewer import limits_view as lv
from ftrobot.viewer import loop_animation as la
from ftrobot.viewer import plan_view as pv
from ftrobot.viewer.billboards import Billboard, colorbar_png, draw_billboard, text_png
from ftrobot.viewer.browser import screenshot_url
from ftrobot.viewer.scene import (
    BACKGROUND,
    LOCKED_RGBA,
    Placement,
    aim_camera,
    arm_points,
    bounding_sphere,
    draw_triad,
    geometry_placements,
    joint_axis_transform,
    meshcat_geometry,
    phong,
    play_animation,
    send_animation,
    stop_animation,
    viewer_geometry,
)
from ftrobot.viewer.server import (
    MeshcatSession,
    check_host,
    check_port,
    connection_error,
    connection_errors,
)
from ftrobot.viewer.workspace import (
    WorkspacePoints,
    default_point_size,
    load_workspace,
    point_colors,
)

if TYPE_CHECKING:
    from ftrobot.kinematics.self_motion import SelfMotionLoop


@dataclass(frozen=True)
class LimitsShown:
    """Result of :meth:`ArmViewer.show_limits`.

    Attributes:
        limits: The box and the run it came from.
        dials: Where each joint's ranges are drawn.
        points: The FTW points drawn, or ``None``.
        message: One line saying what is shown.
    """

    limits: lv.LimitsFile
    dials: list[lv.JointDial]
    points: lv.LimitsPoints | None
    message: str


@dataclass(frozen=True)
class LockResult:
    """Result of :meth:`ArmViewer.lock`.

    Attributes:
        joint: The locked joint (1-based).
        sigma_after_failure: Minimum singular value of the post-failure Jacobian (Eq. (2)).
        k: K of Eq. (3) at the same configuration (the worst joint's value).
        worst_joint: The critical joint at that configuration.
        self_motion: The self-motion left to the other joints in the requested task.
    """

    joint: int
    sigma_after_failure: float
    k: float
    worst_joint: int
    self_motion: SelfMotion


class ArmViewer:
    """An arm in meshcat: pose and tool frame, a locked joint, self-motion, workspace.

    Args:
        arm: The arm to show (its URDF supplies the visual geometry).
        port: First web port to try [default 7000]; a busy one moves to the
            next free one (never past 65535), and :attr:`port_notice` says so.
        open_browser: Open the page in the default web browser.
        host: Address the web page listens on; default 127.0.0.1, this
            machine only (``"0.0.0.0"`` lets anyone on the network open it).
            meshcat's zmq port is on 127.0.0.1 whatever the host.
        view_direction: Direction from the base towards the camera, in the base frame.

    Attributes:
        arm: The arm.
        q: The configuration shown [rad].
        port: The web port actually used.
        port_notice: One line when the port moved, else ``None``.
        locked_joint: The joint marked as locked (1-based), or ``None``.
        self_motion: The self-motion loop shown (:meth:`show_self_motion`), or ``None``.

    Raises:
        ViewerError: No URDF or unloadable geometry, or the server did not start.
        InvalidOptionError: ``port`` is not in 1..65535, or ``host`` is not an
            address of this machine.
    """

    def __init__(
        self,
        arm: ArmModel,
        port: int | None = None,
        open_browser: bool = False,
        view_direction: ArrayLike = (1.0, 0.8, 0.8),
        host: str | None = None,
    ) -> None:
        with warnings.catch_warnings():  # meshcat imports zmq.eventloop.ioloop (deprecated)
            warnings.simplefilter("ignore", DeprecationWarning)
            from pinocchio.visualize import MeshcatVisualizer

        first = check_port(port)
        address = check_host(host)
        model, geom, self.geometry_notice = viewer_geometry(arm)
        self.arm = arm
        self.q = arm.design_q.copy()
        self.locked_joint: int | None = None
        self.self_motion: la.LoopAnimation | None = None
        self._animation: tuple[Any, int] | None = None
        direction = np.asarray(view_direction, dtype=float)
        self._view_dir = direction / np.linalg.norm(direction)
        self._session = MeshcatSession(first, address)
        self.port, self.port_notice = self._session.port, self._session.port_notice
        self._vis = self._session.vis
        try:
            self._viz = MeshcatVisualizer(model, None, geom)
            self._viz.initViewer(viewer=self._vis)
            self._viz.loadViewerModel(rootNodeName="arm")
        except connection_errors() as e:
            self.close()
            raise connection_error(e) from e
        self._vis["/Background"].set_property("top_color", list(BACKGROUND[0]))
        self._vis["/Background"].set_property("bottom_color", list(BACKGROUND[1]))
        self._workspace: FloatArray | None = None
        self._trajectory: FloatArray | None = None
        # Points beyond the arm that the camera frames too (a plan's path, a box's arcs).
        self._scene_points: FloatArray | None = None
        # A screenshot shows the scene without its animation (a plan's still frame).
        self._still_screenshot = False
        self.plan: pv.PlanFrames | None = None
        self.limits: lv.LimitsFile | None = None
        self._center = np.zeros(3)
        self._radius = self._size = bounding_sphere(arm_points(arm, [self.q]))[1]
        self._billboards: dict[str, Billboard] = {}
        draw_triad(self._vis, self._size)
        self.show(self.q)
        if open_browser:
            webbrowser.open(self.url(), new=2)

    # --- server ----------------------------------------------------------
    def url(self) -> str:
        """The viewer's web address."""
        return str(self._session.server.web_url)

    def static_html(self) -> str:
        """A self-contained HTML page of the current scene (viewing it needs no server)."""
        return str(self._vis.static_html())

    def write_html(self, path: str | Path) -> Path:
        """Write :meth:`static_html` to ``path`` atomically (see :mod:`ftrobot.files`).

        Raises:
            OutputPathError: ``path`` is a directory, a device, or in a missing folder.
        """
        out = Path(path)
        atomic_write_text(out, self.static_html())
        return out

    def screenshot(
        self, path: str | Path, width: int = 800, height: int = 600, static: bool = False
    ) -> Path:
        """Save a PNG of the scene rendered by headless Chromium.

        An animation is paused at its first frame for the picture (the
        configuration :meth:`show` last set) and plays again afterwards; a
        plan's animation (:meth:`show_plan`) is taken out for the picture, which
        shows the plan's still frame.

        Args:
            path: Output PNG.
            width: Image width [px].
            height: Image height [px].
            static: Render :meth:`static_html` from a file instead of the live page.
        """
        if self._animation is not None:
            if self._still_screenshot:
                stop_animation(self._vis)
            else:
                send_animation(self._vis, self._animation[0], self._animation[1], play=False)
        try:
            if not static:
                return screenshot_url(self.url(), path, width, height)
            with tempfile.TemporaryDirectory(prefix="ftrobot-html-") as tmp:
                page = self.write_html(Path(tmp) / "scene.html")
                return screenshot_url(page.resolve().as_uri(), path, width, height)
        finally:
            if self._animation is not None and self._vis is not None:
                send_animation(self._vis, self._animation[0], self._animation[1], play=True)

    def close(self) -> None:
        """Stop the server (idempotent)."""
        self._vis = None
        self._session.close()

    def __enter__(self) -> ArmViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- scene -----------------------------------------------------------
    def show(self, q: ArrayLike, frame: bool = True) -> None:
        """Display the arm at ``q`` [rad] with the tool-frame triad at the tip.

        Args:
            q: Joint angles [rad].
            frame: Re-aim the camera (:meth:`frame_camera`) at the new pose.

        Raises:
            InvalidOptionError: Wrong length or non-finite entries.
        """
        self.q = self.arm.check_q(q).copy()
        if self._animation is not None:
            self._stop_animation()
        if self.self_motion is not None:
            self._clear_self_motion()
        if self.plan is not None:
            self._clear_plan()
        if self.limits is not None:
            self._clear_limits()
        self._viz.display(self.q)
        for path, transform, _ in self._extra_placements(self.q):
            self._vis[path].set_transform(transform)
        if frame:
            self.frame_camera()

    def frame_camera(self) -> FloatArray:
        """Put the camera where the whole arm (and workspace, if shown) is in view.

        meshcat's camera orbits the scene origin and this meshcat has no API to
        move that target, so the scene (and its grid) is shifted to put the
        centre of the arm's bounding box (joint origins and tool over the shown
        configuration and any animated self-motion, plus workspace points) at
        the origin. The camera goes along the view direction at the distance
        where the sphere around them fits the vertical field of view.

        Returns:
            The camera position in the base frame [m].
        """
        configs = [self.q] if self._trajectory is None else [self.q, *self._trajectory]
        pts = arm_points(self.arm, configs)
        if self._workspace is not None and len(self._workspace):
            pts = np.vstack([pts, self._workspace])
        if self._scene_points is not None and len(self._scene_points):
            pts = np.vstack([pts, self._scene_points])
        center, radius = bounding_sphere(pts)
        self._center, self._radius = center, radius + 0.1 * self._size
        offset = aim_camera(self._vis, center, self._radius, self._view_dir)
        for path, board in self._billboards.items():
            draw_billboard(self._vis, path, board, self._center, self._radius, self._view_dir)
        return np.asarray(center + offset, dtype=float)

    def lock(
        self,
        joint: int,
        task: Task = "pose",
        animate: bool = True,
        steps: int = 60,
        amplitude: float = 1.0,
    ) -> LockResult:
        """Mark ``joint`` as locked in red and report what the arm has left.

        The link the joint carries turns red (primitive geometry; Collada
        meshes keep their own colours) and a red cylinder marks its axis.

        Args:
            joint: Joint to lock, 1-based.
            task: Task for sigma and self-motion: ``"pose"`` (6-D) or ``"position"``.
            animate: Play the self-motion left (if any) in the viewer.
            steps: Integration steps of the self-motion.
            amplitude: Joint-space length of the self-motion [rad].

        Returns:
            The post-failure minimum singular value ``^j sigma_m`` at the shown
            configuration, K and the self-motion (for ``n = 7`` and the pose
            task the 6 x 6 post-failure Jacobian generically has none; the
            3 x 6 position-task Jacobian has a 3-D null space).

        Raises:
            InvalidOptionError: ``joint`` not in ``1..n`` (the message names the range).
        """
        joint = self.arm.check_joint(joint)
        self.unlock()
        ft = self.arm.fault_tolerance(self.q, task)
        sigma = float(ft.sigma_after_failure[joint - 1])
        for obj in self._joint_geometry(joint):
            node = self._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
            self._vis[node].set_property("color", list(LOCKED_RGBA))
        self.locked_joint = joint
        # Collada links keep their colours (meshcat's colour property skips
        # multi-material meshes), so the axis sticks out of the link.
        length, radius = 0.8 * self._size, 0.02 * self._size
        red = int(LOCKED_RGBA[0] * 255) << 16
        cylinder = meshcat_geometry().Cylinder(length, radius)
        self._vis["ftrobot/locked_axis"].set_object(cylinder, phong(red))
        png, aspect = text_png(
            f"joint {joint} locked: post-failure $\\sigma_{{\\min}}$ = {sigma:.3g} ({task}; "
            f"K = {ft.k:.3g} at joint {ft.worst_joint})"
        )
        self._billboards["ftrobot/lock_label"] = Billboard(png, 0.0, 1.15, 2.6, aspect)
        if animate:
            motion = self.animate_self_motion(joint, task, steps, amplitude)
        else:
            motion = self_motion(self.arm, self.q, joint, task, steps, amplitude)
            self.show(self.q)
        return LockResult(joint, sigma, ft.k, ft.worst_joint, motion)

    def unlock(self) -> None:
        """Undo :meth:`lock`: original colours, no axis marker, label or animation."""
        if self.locked_joint is None:
            return
        for obj in self._joint_geometry(self.locked_joint):
            self._viz.loadViewerGeometryObject(obj, pin.GeometryType.VISUAL)
        self._vis["ftrobot/locked_axis"].delete()
        self._vis["ftrobot/lock_label"].delete()
        self._billboards.pop("ftrobot/lock_label", None)
        self.locked_joint = None
        self._stop_animation()
        self.show(self.q)

    def animate_self_motion(
        self,
        joint: int,
        task: Task = "position",
        steps: int = 60,
        amplitude: float = 1.0,
        fps: int = 30,
        repetitions: int = 100,
    ) -> SelfMotion:
        """Animate the self-motion left when ``joint`` is locked (see :func:`self_motion`).

        The path is played forwards and back as a meshcat animation (it is
        also in :meth:`static_html`); when it has no null space nothing moves
        and :attr:`SelfMotion.message` says so.

        Args:
            joint: Locked joint, 1-based.
            task: ``"position"`` or ``"pose"``.
            steps: Integration steps.
            amplitude: Joint-space path length [rad].
            fps: Frames per second of the animation.
            repetitions: How many times the back-and-forth plays.
        """
        motion = self_motion(self.arm, self.q, joint, task, steps, amplitude)
        if len(motion.trajectory) < 2:
            return motion
        frames = np.vstack([motion.trajectory, motion.trajectory[-2::-1]])
        anim = play_animation(self._vis, [self._placements(qi) for qi in frames], fps, repetitions)
        self._animation = (anim, repetitions)
        self._trajectory = motion.trajectory
        self.frame_camera()
        return motion

    def show_self_motion(
        self,
        q: ArrayLike | None = None,
        step: float | None = None,
        *,
        loop: SelfMotionLoop | None = None,
        cmap: str = "viridis",
        max_points: int = la.MAX_POINTS,
        fps: int = 30,
        repetitions: int = 1000,
    ) -> la.LoopAnimation:
        """Animate the self-motion loop through ``q``: the tool stays put, K changes.

        The loop (:func:`~ftrobot.kinematics.self_motion.trace_self_motion`)
        plays as a meshcat animation with one frame per traced point (at most
        ``max_points`` of them; a longer trace is subsampled, see
        :func:`~ftrobot.viewer.loop_animation.shown_points`), starting at
        ``q``; it is also in :meth:`static_html`. The tool-frame triad stays
        at ``q``'s tool pose. Drawn with it: the path of every joint origin
        along the loop coloured by K (Eq. (3)); a sphere at the tool point whose
        colour is the current K; a colour bar (0 to the largest K) with a black
        pointer at the current K and a magenta one at the largest K on the
        loop; a magenta stick figure of that configuration
        (:func:`~ftrobot.kinematics.self_motion.maximize_k`); and a label.
        A locked joint is unlocked first (the loop moves every joint);
        :meth:`show` removes what this draws.

        Args:
            q: A configuration of the 7-joint arm [rad] (default: the shown one).
            step: The tracer's largest step [rad] (default 0.1).
            loop: The loop through ``q``, if already traced (then ``q`` and
                ``step`` are not used).
            cmap: A matplotlib colour map name.
            max_points: Most traced points shown (at least 4).
            fps: Frames per second.
            repetitions: How many times the loop plays.

        Raises:
            InvalidOptionError: Not a 7-joint arm, ``q`` malformed or outside
                the joint limits, ``J`` singular at ``q``, an unknown colour
                map, ``max_points`` below 4 or ``fps`` below 1.
            ViewerError: ``loop`` is another robot's.
        """
        from ftrobot.kinematics.engine import BatchEngine
        from ftrobot.kinematics.self_motion import maximize_k

        engine = BatchEngine(self.arm)
        if loop is None:
            loop = la.trace_loop(engine, self.q if q is None else q, step)
        elif loop.robot != self.arm.name:
            raise ViewerError(
                f"the self-motion loop is of robot {loop.robot!r} but the viewer shows "
                f"{self.arm.name!r}; trace it on {self.arm.name!r}"
            )
        best = maximize_k(engine, loop.q, loop=loop)
        anim = la.loop_frames(loop, best, max_points, cmap, fps)
        self.unlock()  # the loop moves every joint
        self.show(loop.q, frame=False)
        tool = self.arm.forward_kinematics(loop.q).translation
        self._billboards.update(la.draw_loop(self._vis, self.arm, anim, tool, self._size))
        if len(anim.point_index) > 1:
            frames = [self._placements(qi) for qi in anim.frames]
            keyframes = la.frame_keyframes(anim)
            played = play_animation(self._vis, frames, fps, repetitions, keyframes)
            self._animation = (played, repetitions)
            self._trajectory = anim.frames
        self.self_motion = anim
        self.frame_camera()
        return anim

    def show_workspace(
        self,
        result: str | Path | Mapping[str, Any] | WorkspacePoints,
        cmap: str = "viridis",
        point_size: float | None = None,
    ) -> WorkspacePoints:
        """Draw a workspace result as points coloured by K, with a colour bar.

        Points not reachable with the full 6-D pose are grey. The colour bar
        (0 to the largest K) is a textured plane right of the arm.

        Args:
            result: A workspace result JSON file, its dict (``robot``,
                ``workspace_points`` with ``position``, ``k``, ``reachable_6d``) or
                :func:`load_workspace`'s value.
            cmap: A matplotlib colour map name.
            point_size: Point size [m]; default from the points' spacing.

        Raises:
            ViewerError: The result is for another robot.
            FileFormatError: The result is malformed.
            InvalidOptionError: Unknown colour map.
        """
        ws = result if isinstance(result, WorkspacePoints) else load_workspace(result)
        if ws.robot != self.arm.name:
            raise ViewerError(
                f"workspace result is for robot {ws.robot!r} but the viewer shows "
                f"{self.arm.name!r}; run: ftrobot view {ws.robot} --workspace ..."
            )
        colors, vmax = point_colors(ws, cmap)
        if point_size is None:
            point_size = default_point_size(ws.position, 1e-3 * self._size)
        cloud = meshcat_geometry().PointCloud(
            ws.position.T.astype(np.float32), colors.T.astype(np.float32), size=point_size
        )
        self._vis["ftrobot/workspace/points"].set_object(cloud)
        self._workspace = ws.position
        bar = colorbar_png(vmax, cmap)
        self._billboards["ftrobot/workspace/colorbar"] = Billboard(bar, 1.5, 0.0, 0.5, 1 / 3)
        self.frame_camera()
        return ws

    def show_plan(
        self,
        plan: str | Path | Mapping[str, Any] | pv.PlanFile,
        name: str = "planned",
        fail: tuple[int, int] | None = None,
        fps: int = 4,
        repetitions: int = 1000,
    ) -> pv.PlanFrames:
        """Animate a planned motion along its path, or a failure case of it.

        One frame per waypoint (:func:`~ftrobot.viewer.plan_view.plan_frames`),
        played as a meshcat animation (also in :meth:`static_html`); the path
        is drawn as a line with a dot per waypoint. With ``fail = (J, K)`` the
        motion plays up to waypoint ``K``, then the locked arm's continuation
        (the planner's follower) with joint ``J`` held: from frame ``K`` on its
        links turn red and a red cylinder marks its axis; a red sphere marks
        waypoint ``K`` and the part of the path the locked arm does not reach
        is grey. The still scene (what :meth:`screenshot` shows) is the
        motion's first configuration, or for a failure the locked arm where
        it ends, with the joint red.

        Args:
            plan: The JSON of ``ftrobot plan --json`` (a file, its dict, or
                :func:`~ftrobot.viewer.plan_view.load_plan`'s value).
            name: The motion: ``planned``, ``tracking`` or ``k_greedy``.
            fail: ``(J, K)``: joint ``J`` (1-based) locks at waypoint ``K``.
            fps: Frames (waypoints) per second.
            repetitions: How many times the animation plays.

        Raises:
            FileFormatError: A malformed plan file.
            ViewerError: The plan is for another robot.
            InvalidOptionError: ``name`` not in the file, ``J`` or ``K`` out of range.
        """
        if not (isinstance(fps, (int, np.integer)) and fps >= 1):
            raise InvalidOptionError(f"fps must be an integer >= 1, got {fps!r}")
        data = plan if isinstance(plan, pv.PlanFile) else pv.load_plan(plan, self.arm)
        if data.robot != self.arm.name:
            raise ViewerError(f"the plan is for robot {data.robot!r}, not {self.arm.name!r}")
        anim = pv.plan_frames(self.arm, data, name, fail)
        self.unlock()
        still = anim.frames[-1] if anim.joint is not None else anim.frames[0]
        self.show(still, frame=False)
        reached = len(anim.frames)
        pv.draw_path(self._vis, data.path, reached, self._size)
        frames = [self._placements(q) for q in anim.frames]
        keyframes: list[list[Any]] = [[] for _ in frames]
        if anim.joint is not None and anim.lock_frame is not None:
            joint, k = anim.joint, anim.lock_frame
            pv.draw_lock_marker(self._vis, data.path.positions[k], self._size)
            objs = self._joint_geometry(joint)
            for obj in objs:
                node = self._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
                self._vis[node].set_property("color", list(LOCKED_RGBA))
            self.locked_joint = joint
            length, radius = 0.8 * self._size, 0.02 * self._size
            cylinder = meshcat_geometry().Cylinder(length, radius)
            red = phong(la.rgb_int(LOCKED_RGBA[:3]))
            self._vis["ftrobot/locked_axis"].set_object(cylinder, red)
            frames = [self._placements(q) for q in anim.frames]
            for i, placements in enumerate(frames):
                locked = i >= k
                # Before the lock the axis marker is shrunk out of sight.
                frames[i] = [
                    (p, t, [1.0, 1.0, 1.0] if locked else [1e-6, 1e-6, 1e-6])
                    if p == "ftrobot/locked_axis"
                    else (p, t, s)
                    for p, t, s in placements
                ]
                for obj in objs:
                    node = self._viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)
                    rgb = LOCKED_RGBA[:3] if locked else tuple(obj.meshColor[:3])
                    keyframes[i].append(
                        (f"{node}/<object>", "material.color", "color", [float(c) for c in rgb])
                    )
            self._viz.display(still)
            for path, transform, _ in self._extra_placements(still):
                self._vis[path].set_transform(transform)
        count = len(data.path)
        if anim.joint is None:
            text = f"{self.arm.name}: plan '{name}', {reached} of {count} waypoints"
        else:
            end = (
                "completes the path"
                if anim.completed
                else f"stops before waypoint {anim.stopped_at} ({anim.reason})"
            )
            text = (
                f"{self.arm.name}: plan '{name}', joint {anim.joint} locked at waypoint "
                f"{anim.lock_frame} (red): {end}"
            )
        label, aspect = text_png(text, color="#202020" if anim.joint is None else "#b00000")
        self._billboards[f"{pv.ROOT}/label"] = Billboard(label, 0.0, 1.15, 2.6, aspect)
        if len(frames) > 1:
            played = play_animation(self._vis, frames, fps, repetitions, keyframes)
            self._animation = (played, repetitions)
            self._still_screenshot = True
        self._trajectory = anim.frames
        self._scene_points = np.asarray(data.path.positions, dtype=float)
        self.plan = anim
        self.frame_camera()
        return anim

    def show_limits(
        self,
        limits: str | Path | Mapping[str, Any] | lv.LimitsFile,
        q: ArrayLike | None = None,
        points: lv.LimitsPoints | None = None,
        task: str | None = None,
    ) -> LimitsShown:
        """Show a box of artificial joint limits ``B*`` (``ftrobot limits --json``).

        The arm at ``q`` (default: the centre of the box), and at each joint,
        in the plane normal to its axis, its physical range (grey), its side
        of ``B*`` (green) and a needle at its angle
        (:func:`~ftrobot.viewer.limits_view.draw_ranges`); with ``points``
        (:func:`~ftrobot.viewer.limits_view.ftw_points`) the samples of
        ``FTW(B*)`` in blue and the rest of ``W(B*)`` in light grey.
        :meth:`show` removes what this draws.

        Args:
            limits: The JSON (a file, its dict, or
                :func:`~ftrobot.viewer.limits_view.load_limits`'s value).
            q: The configuration shown [rad].
            points: The FTW points, measured on the run's fresh samples.
            task: The task's box when ``limits`` is not loaded yet (default: pose if held).

        Raises:
            FileFormatError: A malformed file.
            ViewerError: The file is for another robot.
            InvalidOptionError: The file holds no box of ``task``, or a bad ``q``.
        """
        data = (
            limits if isinstance(limits, lv.LimitsFile) else lv.load_limits(limits, self.arm, task)
        )
        if data.robot != self.arm.name:
            raise ViewerError(f"the box is for robot {data.robot!r}, not {self.arm.name!r}")
        shown = data.centre_q if q is None else self.arm.check_q(q)
        self.unlock()
        self.show(shown, frame=False)
        dials = lv.draw_ranges(self._vis, self.arm, self.q, data.box, self._size)
        extra = [d.point(a, 1.12 * d.radius) for d in dials for a in (0, 1.6, 3.2, 4.8)]
        outside = [
            d.joint
            for d in dials
            if not data.box.contains(
                np.where(np.arange(self.arm.n) == d.joint - 1, self.q, data.box.centre)
            )
        ]
        line = (
            f"box B* of {data.robot} ({data.task} task, {data.source}) [deg]: {data.box.line()}; "
            "physical range grey, B* green, the shown angle black"
        )
        if outside:
            line += f"; joints {outside} are outside B* at the shown configuration"
        text = f"{data.robot}: artificial limits B* ({data.task}): grey physical, green B*"
        if points is not None:
            lv.draw_points(self._vis, points, self._size)
            ftw, w = int(points.ftw.sum()), int(points.w.sum())
            line += (
                f"; {ftw} FTW(B*) points (blue) and {w - ftw} more of W(B*) (light grey) of "
                f"{len(points.w)} fresh samples (seed {data.validation_seed})"
            )
            if points.note:
                line += f"; warning: {points.note}"
            text += f", blue FTW points ({ftw})"
        label, aspect = text_png(text, color="#202020")
        self._billboards[f"{lv.ROOT}/label"] = Billboard(label, 0.0, 1.15, 2.6, aspect)
        self._scene_points = np.array(extra)
        self.limits = data
        self.frame_camera()
        return LimitsShown(data, dials, points, line)

    # --- helpers ---------------------------------------------------------
    def _joint_geometry(self, joint: int) -> list[pin.GeometryObject]:
        """Visual objects carried by ``joint`` (its link and axis housing)."""
        objs = self._viz.visual_model.geometryObjects
        return [g for g in objs if int(g.parentJoint) == joint]

    def _extra_placements(self, q: FloatArray) -> list[tuple[str, FloatArray, None]]:
        """Transforms of the tool triad and the locked-axis marker at ``q``."""
        out: list[tuple[str, FloatArray, None]] = [
            ("ftrobot/tool_frame", np.asarray(self.arm.forward_kinematics(q).homogeneous), None)
        ]
        if self.locked_joint is not None:
            axis = joint_axis_transform(self._viz.model, self._viz.data, q, self.locked_joint)
            out.append(("ftrobot/locked_axis", axis, None))
        return out

    def _placements(self, q: FloatArray) -> list[Placement]:
        """(viewer path, transform, scale or None) of everything that moves with ``q``."""
        return [*geometry_placements(self._viz, q), *self._extra_placements(q)]

    def _stop_animation(self) -> None:
        stop_animation(self._vis)
        self._animation = None
        self._trajectory = None
        self._still_screenshot = False

    def _clear_limits(self) -> None:
        """Remove what :meth:`show_limits` drew."""
        self._vis[lv.ROOT].delete()
        self._billboards.pop(f"{lv.ROOT}/label", None)
        self._scene_points = None
        self.limits = None

    def _clear_plan(self) -> None:
        """Remove what :meth:`show_plan` drew (the locked joint's colours too)."""
        self._vis[pv.ROOT].delete()
        self._billboards.pop(f"{pv.ROOT}/label", None)
        self._scene_points = None
        plan, self.plan = self.plan, None
        if plan is not None and plan.joint is not None:
            for obj in self._joint_geometry(plan.joint):
                self._viz.loadViewerGeometryObject(obj, pin.GeometryType.VISUAL)
            self._vis["ftrobot/locked_axis"].delete()
            self.locked_joint = None

    def _clear_self_motion(self) -> None:
        """Remove what :meth:`show_self_motion` drew."""
        self._vis[la.ROOT].delete()
        for path in [p for p in self._billboards if p.startswith(la.ROOT + "/")]:
            del self._billboards[path]
        self.self_motion = None
