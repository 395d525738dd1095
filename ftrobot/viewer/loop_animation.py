"""The self-motion loop in the viewer: its frames coloured by K, the joints' paths, the best pose.

At a fixed tool pose a 7-joint arm can still move along its self-motion
loop (:mod:`ftrobot.kinematics.self_motion`), and K (Eq. (3)) changes along
it. :func:`loop_frames` picks the traced points the animation shows, in play
order, and colours each by K. The ``draw_*`` functions put the parts that
do not move in the scene: the path each joint origin traces along the loop,
coloured by K (:func:`draw_trails`); a stick figure of the configuration of
largest K (:func:`draw_best`); a sphere at the fixed tool point whose colour
the animation sets to the current K (:func:`draw_k_marker`); and pointers on
the colour bar (:func:`draw_pointer`). :meth:`ArmViewer.show_self_motion
<ftrobot.viewer.ArmViewer.show_self_motion>` puts them together. meshcat is
imported only when something is drawn, the tracer only when a loop is traced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.viewer.billboards import (
    COLORBAR_ASPECT,
    Billboard,
    colorbar_png,
    colorbar_point,
    text_png,
)
from ftrobot.viewer.scene import (
    Keyframe,
    arm_points,
    homogeneous,
    meshcat_geometry,
    rotation_y_to,
)
from ftrobot.viewer.workspace import colormap

if TYPE_CHECKING:
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.kinematics.self_motion import KMaximum, SelfMotionLoop

#: Most traced points the animation shows. A longer trace is subsampled to
#: every ``stride``-th point counted both ways from the start, with both ends
#: kept (:func:`shown_points`).
MAX_POINTS = 600
#: Colour of the configuration of largest K (stick figure and its colour-bar pointer).
BEST_RGB = (0.8, 0.0, 0.8)
#: Viewer folder of everything drawn for the loop.
ROOT = "ftrobot/self_motion"
#: The colour bar (a billboard; the pointers are placed on it).
COLORBAR = f"{ROOT}/colorbar"
#: The pointer that the animation moves to the current K on the colour bar.
POINTER = f"{COLORBAR}/pointer"
#: The pointer at the largest K on the loop.
BEST_POINTER = f"{COLORBAR}/best"
#: The sphere at the tool point whose colour the animation sets to the current K.
K_MARKER = f"{ROOT}/k_marker"
#: The stick figure of the configuration of largest K.
BEST_FIGURE = f"{ROOT}/best"
#: Where a pointer's origin lies across the colour-bar image (0 left edge, 1 right edge).
_POINTER_X = 0.01


@dataclass(frozen=True)
class LoopAnimation:
    """What :meth:`~ftrobot.viewer.ArmViewer.show_self_motion` animates.

    Attributes:
        loop: The traced self-motion.
        best: The configuration of largest K on it (``maximize_k``) and K there.
        shown: Rows of ``loop.points`` that are shown, in trace order: all of
            them, or a subsample of at most ``max_points`` (:func:`shown_points`).
        point_index: The row of ``loop.points`` at each animation frame, in play
            order: ``shown`` for a closed loop (the last point is the start
            again); for an arc, from the start to its last end, back to its
            first end and on to the start.
        colors: RGB in [0, 1] of K at every traced point, ``count x 3``.
        vmax: K at the top of the colour bar (the largest of the traced K and ``best.k``).
        cmap: The matplotlib colour map.
        fps: Frames per second.
        message: One line saying what is animated.
    """

    loop: SelfMotionLoop
    best: KMaximum
    shown: NDArray[np.intp]
    point_index: NDArray[np.intp]
    colors: FloatArray
    vmax: float
    cmap: str
    fps: int
    message: str

    @property
    def frames(self) -> FloatArray:
        """The configuration at each frame, ``frames x n`` [rad]."""
        return np.asarray(self.loop.points[self.point_index], dtype=float)

    @property
    def k(self) -> FloatArray:
        """K (Eq. (3)) at each frame."""
        return np.asarray(self.loop.k[self.point_index], dtype=float)

    @property
    def frame_colors(self) -> FloatArray:
        """RGB in [0, 1] of K at each frame, ``frames x 3``."""
        return self.colors[self.point_index]

    @property
    def duration(self) -> float:
        """Length of one play of the animation [s]."""
        return (len(self.point_index) - 1) / self.fps


def trace_loop(
    arm_or_engine: ArmModel | BatchEngine, q: ArrayLike, step: float | None = None
) -> SelfMotionLoop:
    """The self-motion loop through ``q``, traced by ``trace_self_motion``.

    Raises:
        InvalidOptionError: As ``trace_self_motion``, or ``J`` has lost rank
            at ``q`` (the self-motion is not one curve there).
    """
    from ftrobot.kinematics.self_motion import trace_self_motion

    loop = trace_self_motion(arm_or_engine, q, step)
    if loop.stop_reason == "singular_start":
        shown = ", ".join(f"{v:.4f}" for v in loop.q)
        raise InvalidOptionError(
            f"{loop.robot} is singular at q = ({shown}) (J has lost rank): its self-motion "
            "is not one curve there; start from a nearby configuration"
        )
    return loop


def shown_points(loop: SelfMotionLoop, max_points: int = MAX_POINTS) -> NDArray[np.intp]:
    """Rows of ``loop.points`` the animation shows, in trace order.

    Every traced point when there are at most ``max_points``; otherwise every
    ``stride``-th point counted both ways from the start, ``stride =
    ceil((count - 1) / (max_points - 3))``, and both ends: at most
    ``max_points`` points, the start among them.

    Raises:
        InvalidOptionError: ``max_points`` is below 4.
    """
    if not (isinstance(max_points, (int, np.integer)) and max_points >= 4):
        raise InvalidOptionError(f"max_points must be an integer >= 4, got {max_points!r}")
    count = len(loop.k)
    if count <= max_points:
        return np.arange(count)
    stride = math.ceil((count - 1) / (max_points - 3))
    s = loop.start_index
    both_ways = np.union1d(np.arange(s, -1, -stride), np.arange(s, count, stride))
    return np.union1d(both_ways, [0, count - 1]).astype(np.intp)


def play_order(loop: SelfMotionLoop, shown: NDArray[np.intp]) -> NDArray[np.intp]:
    """The row of ``loop.points`` at each frame (see :attr:`LoopAnimation.point_index`).

    A closed loop starts at its start (row 0) and ends there again, so it
    plays round and round. An arc plays from the start to its last end, back
    to its first end and on to the start, so each repetition starts where the
    last one ended.
    """
    if loop.closed or len(shown) < 2:
        return shown
    pos = int(np.searchsorted(shown, loop.start_index))
    return np.concatenate([shown[pos:], shown[-2::-1], shown[1 : pos + 1]])


def k_colors(k: ArrayLike, vmax: float, cmap: str = "viridis") -> FloatArray:
    """RGB in [0, 1] of each K on a colour map from 0 to ``vmax``, ``count x 3``.

    Raises:
        InvalidOptionError: Unknown colour map.
    """
    values = np.asarray(k, dtype=float) / vmax
    return np.asarray(colormap(cmap)(np.clip(values, 0.0, 1.0)), dtype=float)[:, :3]


def loop_frames(
    loop: SelfMotionLoop,
    best: KMaximum,
    max_points: int = MAX_POINTS,
    cmap: str = "viridis",
    fps: int = 30,
) -> LoopAnimation:
    """The frames of the animation of ``loop`` and their colours by K.

    Args:
        loop: A traced self-motion.
        best: The configuration of largest K on it.
        max_points: Most traced points shown (see :func:`shown_points`).
        cmap: A matplotlib colour map name.
        fps: Frames per second.

    Raises:
        InvalidOptionError: ``max_points`` below 4, ``fps`` not a positive
            integer, or an unknown colour map.
    """
    if not (isinstance(fps, (int, np.integer)) and fps >= 1):
        raise InvalidOptionError(f"fps must be an integer >= 1, got {fps!r}")
    shown = shown_points(loop, max_points)
    order = play_order(loop, shown)
    top = max(float(loop.k.max()), best.k)
    vmax = top if top > 0 else 1.0
    state = "closed loop" if loop.closed else f"arc ({', '.join(loop.ends)})"
    seconds = (len(order) - 1) / fps
    message = (
        f"self-motion of {loop.robot} (tool fixed): {state}, {loop.length:.4g} rad; "
        f"{len(shown)} of {len(loop.k)} traced points in {len(order)} frames "
        f"({seconds:.1f} s at {fps} fps); K from {loop.k_min:.4f} to {loop.k_max:.4f}, "
        f"largest on the loop {best.k:.4f} (magenta)"
    )
    if len(order) < 2:
        message = f"self-motion of {loop.robot}: one traced point ({loop.stop_reason}), no motion"
    return LoopAnimation(
        loop, best, shown, order, k_colors(loop.k, vmax, cmap), vmax, cmap, int(fps), message
    )


def rgb_int(rgb: ArrayLike) -> int:
    """``0xRRGGBB`` of an RGB triple in [0, 1]."""
    r, g, b = (round(255 * float(c)) for c in np.clip(np.asarray(rgb, dtype=float), 0, 1))
    return (r << 16) | (g << 8) | b


def draw_trails(vis: Any, origins: FloatArray, colors: FloatArray, min_move: float) -> list[int]:
    """Draw the path of each joint origin along the loop, coloured by K.

    Args:
        vis: The ``meshcat.Visualizer``.
        origins: Joint origins at the shown points, ``points x n x 3`` [m], in trace order.
        colors: RGB of K at the shown points, ``points x 3``.
        min_move: Joints whose origin moves less than this are not drawn [m].

    Returns:
        The joints (1-based) whose paths are drawn, under ``ROOT/trails/jointJ``.
    """
    mg = meshcat_geometry()
    drawn = []
    for j in range(origins.shape[1]):
        path = origins[:, j]
        if len(path) < 2 or float(np.ptp(path, axis=0).max()) <= min_move:
            continue
        # LineSegments take vertex pairs: p0 p1, p1 p2, ...
        ends = np.repeat(path, 2, axis=0)[1:-1]
        rgb = np.repeat(colors, 2, axis=0)[1:-1]
        geometry = mg.PointsGeometry(ends.T.astype(np.float32), rgb.T.astype(np.float32))
        line = mg.LineSegments(geometry, mg.LineBasicMaterial(vertexColors=True))
        vis[f"{ROOT}/trails/joint{j + 1}"].set_object(line)
        dots = mg.PointCloud(
            path.T.astype(np.float32), colors.T.astype(np.float32), size=4 * min_move
        )
        vis[f"{ROOT}/trails/joint{j + 1}_points"].set_object(dots)
        drawn.append(j + 1)
    return drawn


def draw_best(vis: Any, points: FloatArray, radius: float) -> None:
    """A stick figure (magenta) through the joint origins and tool point of one configuration.

    Args:
        vis: The ``meshcat.Visualizer``.
        points: Joint origins and then the tool point, ``(n + 1) x 3`` [m].
        radius: Radius of the sticks [m]; the joints are spheres of twice it.
    """
    mg = meshcat_geometry()
    material = mg.MeshLambertMaterial(color=rgb_int(BEST_RGB), opacity=0.6, transparent=True)
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        length = float(np.linalg.norm(b - a))
        if length < radius:
            continue
        node = vis[f"{BEST_FIGURE}/link{i + 1}"]
        node.set_object(mg.Cylinder(length, radius), material)
        node.set_transform(homogeneous(rotation_y_to(b - a), 0.5 * (a + b)))
    for i, p in enumerate(points):
        node = vis[f"{BEST_FIGURE}/joint{i + 1}"]
        node.set_object(mg.Sphere(2 * radius), material)
        node.set_transform(homogeneous(np.eye(3), p))


def draw_k_marker(vis: Any, position: FloatArray, radius: float, rgb: ArrayLike) -> None:
    """A sphere at the (fixed) tool point, of colour ``rgb`` (the first frame's K).

    Its material is unlit (``MeshBasicMaterial``), so it shows its colour exactly.
    """
    mg = meshcat_geometry()
    vis[K_MARKER].set_object(mg.Sphere(radius), mg.MeshBasicMaterial(color=rgb_int(rgb)))
    vis[K_MARKER].set_transform(homogeneous(np.eye(3), position))


def pointer_position(k: float, vmax: float) -> FloatArray:
    """Where a pointer's origin goes on the colour bar for ``k`` (see :func:`colorbar_point`)."""
    return colorbar_point(k / vmax, _POINTER_X)


def draw_pointer(vis: Any, path: str, rgb: ArrayLike, k: float, vmax: float) -> None:
    """A triangle left of the colour bar, pointing right at ``k`` on it.

    Drawn under the colour bar's billboard, in units of its width (see
    :func:`~ftrobot.viewer.billboards.draw_billboard`).
    """
    mg = meshcat_geometry()
    half, width, front = 0.06, 0.1, 0.01
    vertices = np.array([[0.0, -half, front], [width, 0.0, front], [0.0, half, front]])
    mesh = mg.TriangularMeshGeometry(vertices, np.array([[0, 1, 2]]))
    vis[path].set_object(mesh, mg.MeshBasicMaterial(color=rgb_int(rgb)))
    vis[path].set_transform(homogeneous(np.eye(3), pointer_position(k, vmax)))


def frame_keyframes(anim: LoopAnimation) -> list[list[Keyframe]]:
    """The animated properties of each frame: the K marker's colour and the pointer's place."""
    out = []
    for k, rgb in zip(anim.k, anim.frame_colors, strict=True):
        position = pointer_position(float(k), anim.vmax)
        out.append(
            [
                (f"{K_MARKER}/<object>", "material.color", "color", [float(c) for c in rgb]),
                (POINTER, "position", "vector3", [float(c) for c in position]),
            ]
        )
    return out


def draw_loop(
    vis: Any, arm: ArmModel, anim: LoopAnimation, tool: FloatArray, size: float
) -> dict[str, Billboard]:
    """Draw the parts of ``anim`` that do not move, at the arm's scale.

    The joints' paths (:func:`draw_trails`), the stick figure of the
    configuration of largest K (:func:`draw_best`), the K marker at the tool
    (:func:`draw_k_marker`) and the pointers on the colour bar
    (:func:`draw_pointer`), all at the first frame.

    Args:
        vis: The ``meshcat.Visualizer``.
        arm: The arm.
        anim: The animation (:func:`loop_frames`).
        tool: The tool point [m].
        size: The arm's length scale [m] (sizes are fractions of it).

    Returns:
        The colour bar and the label, by viewer path, for the viewer to place
        beside the framed scene (:func:`~ftrobot.viewer.billboards.draw_billboard`).
    """
    loop, best = anim.loop, anim.best
    shown = loop.points[anim.shown]
    origins = arm_points(arm, shown).reshape(len(shown), -1, 3)[:, :-1]
    draw_trails(vis, origins, anim.colors[anim.shown], 0.005 * size)
    draw_best(vis, arm_points(arm, [best.q]), 0.012 * size)
    draw_k_marker(vis, tool, 0.06 * size, anim.frame_colors[0])
    draw_pointer(vis, BEST_POINTER, BEST_RGB, best.k, anim.vmax)
    draw_pointer(vis, POINTER, (0.0, 0.0, 0.0), float(anim.k[0]), anim.vmax)
    bar = colorbar_png(anim.vmax, anim.cmap, note="along the\nself-motion")
    label, aspect = text_png(
        f"{loop.robot}: self-motion, tool fixed; largest K on the loop "
        f"{best.k:.3g} (magenta), K at the start {loop.k_start:.3g}",
        color="#202020",
    )
    return {
        COLORBAR: Billboard(bar, 1.5, 0.0, 0.5, COLORBAR_ASPECT),
        f"{ROOT}/label": Billboard(label, 0.0, 1.15, 2.6, aspect),
    }
