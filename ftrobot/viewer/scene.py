"""Geometry of the meshcat scene: visual model, placements, triad and camera framing.

Transforms are 4 x 4 homogeneous matrices in the arm's base frame [m].
meshcat is imported only when something is drawn.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, TypeAlias

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import ViewerError
from ftrobot.jacobian.matrix import FloatArray

#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0
#: Background gradient (top, bottom) as RGB in [0, 1]: light and unsaturated,
#: so the arm's colours stand out (and tests can tell the arm from it).
BACKGROUND = ((0.97, 0.97, 0.97), (0.80, 0.82, 0.85))
LOCKED_RGBA = (0.9, 0.05, 0.05, 1.0)
#: Viewer path where meshcat's server keeps the animation (see :func:`send_animation`).
ANIMATION_NODE = "/ftrobot_animation"

#: (viewer path, transform, scale or None) of a node that moves with the arm.
Placement: TypeAlias = tuple[str, FloatArray, list[float] | None]
#: (viewer path, property, three.js track type, value) of an animated property,
#: such as ``("a/<object>", "material.color", "color", [r, g, b])``.
Keyframe: TypeAlias = tuple[str, str, str, list[float]]


def meshcat_geometry() -> Any:
    """The ``meshcat.geometry`` module (imported on first use)."""
    import meshcat.geometry

    return meshcat.geometry


def phong(color: int) -> Any:
    """A meshcat Phong material of colour ``0xRRGGBB``."""
    return meshcat_geometry().MeshPhongMaterial(color=color)


def rotation_y_to(axis: ArrayLike) -> FloatArray:
    """A rotation taking +y (the axis of three.js cylinders) to ``axis``."""
    y = np.asarray(axis, dtype=float)
    y = y / np.linalg.norm(y)
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def homogeneous(rotation: ArrayLike, translation: ArrayLike) -> FloatArray:
    """The 4 x 4 transform with ``rotation`` (3 x 3) and ``translation`` [m]."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def visual_geometry(arm: ArmModel) -> tuple[pin.Model, pin.GeometryModel]:
    """The arm's chain model and its visual geometry (:func:`viewer_geometry`, no notice)."""
    model, geom, _ = viewer_geometry(arm)
    return model, geom


def viewer_geometry(arm: ArmModel) -> tuple[pin.Model, pin.GeometryModel, str]:
    """The arm's chain model and its visual geometry, reduced and rebased as :func:`load_arm` did.

    Meshes are looked up in ``arm.package_dirs`` (``--package-dir``,
    ``ROS_PACKAGE_PATH``, the URDF's folder and its parents). When one cannot
    be found, or the URDF has no visual geometry, the kinematic skeleton
    (:func:`~ftrobot.viewer.skeleton.skeleton_geometry`) is drawn instead.

    Returns:
        ``(model, geometry, notice)``; ``notice`` is one line saying the
        skeleton is drawn and why (``""``: the URDF's own geometry).

    Raises:
        ViewerError: No URDF, an unloadable model, or a reduced model of the wrong size.
    """
    from ftrobot.arm.urdf_chain import rebase
    from ftrobot.viewer.skeleton import skeleton_geometry

    if arm.urdf_path is None:
        raise ViewerError(f"{arm.name} has no URDF file; the viewer needs its visual geometry")
    urdf = str(arm.urdf_path)
    try:
        full = (
            pin.buildModelFromXML(arm.model_xml) if arm.model_xml else pin.buildModelFromUrdf(urdf)
        )
    except (ValueError, RuntimeError) as e:
        raise ViewerError(f"cannot load the model of {urdf}: {e}") from e
    notice = ""
    try:
        geom = pin.buildGeomFromUrdf(
            full, urdf, pin.GeometryType.VISUAL, package_dirs=list(arm.package_dirs)
        )
    except (ValueError, RuntimeError) as e:
        why = str(e).strip().splitlines()[0].rstrip(".") if str(e).strip() else type(e).__name__
        notice = (
            f"{why}; drawing the kinematic skeleton instead (give the folder that holds the "
            "package with --package-dir DIR or ROS_PACKAGE_PATH)"
        )
        geom = None
    if geom is not None and geom.ngeoms == 0:
        notice, geom = f"{urdf} has no visual geometry; drawing the kinematic skeleton", None
    if geom is None:
        return arm.model, skeleton_geometry(arm), notice
    model = full
    if arm.locked_joints:
        locked = [int(full.getJointId(name)) for name in arm.locked_joints]
        model, geom = pin.buildReducedModel(full, geom, locked, pin.neutral(full))
    if model.nq != arm.n:
        raise ViewerError(f"reduced visual model of {arm.name} has {model.nq} joints, not {arm.n}")
    if arm.base_placement is not None:
        rebase(model, arm.base_placement, geom)
    return model, geom, notice


def arm_points(arm: ArmModel, configs: Iterable[ArrayLike]) -> FloatArray:
    """Joint origins and the tool point at each configuration, ``k x 3`` [m]."""
    model, data = arm.model, arm.data
    pts = []
    for q in configs:
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        pts += [data.oMi[i].translation.copy() for i in range(1, model.njoints)]
        pts.append(data.oMf[arm.tip_id].translation.copy())
    return np.array(pts)


def bounding_sphere(pts: FloatArray) -> tuple[FloatArray, float]:
    """Centre of the bounding box and the largest distance from it (at least 0.1 m)."""
    center = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    return center, max(float(np.linalg.norm(pts - center, axis=1).max()), 0.1)


def geometry_placements(viz: Any, q: FloatArray) -> list[Placement]:
    """Placements of the visual objects of a Pinocchio ``MeshcatVisualizer`` at ``q``."""
    model, data = viz.model, viz.data
    geom, gdata = viz.visual_model, viz.visual_data
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    out: list[Placement] = []
    for i, obj in enumerate(geom.geometryObjects):
        scale = [float(s) for s in obj.meshScale]
        # np.allclose(scale, 1.0), without its cost at every frame of an animation
        unit = all(abs(s - 1.0) <= 1e-8 + 1e-5 for s in scale)
        out.append(
            (
                viz.getViewerNodeName(obj, pin.GeometryType.VISUAL),
                np.asarray(gdata.oMg[i].homogeneous),
                None if unit else scale,
            )
        )
    return out


def joint_axis_transform(model: pin.Model, data: pin.Data, q: FloatArray, joint: int) -> FloatArray:
    """A transform putting a cylinder (along +y) on the axis of ``joint`` at ``q``."""
    jac = pin.computeJointJacobian(model, data, q, joint)  # LOCAL frame, also runs FK
    axis = data.oMi[joint].rotation @ jac[3:, model.joints[joint].idx_v]
    return homogeneous(rotation_y_to(axis), data.oMi[joint].translation)


def draw_triad(vis: Any, size: float) -> None:
    """Three cylinders (x red, y green, z blue) under ``ftrobot/tool_frame``.

    Args:
        vis: The ``meshcat.Visualizer``.
        size: Length scale of the arm [m]; the axes are ``0.2 * size`` long.
    """
    length, radius = 0.2 * size, 0.012 * size
    axes = {"x": (0, 0xE02020), "y": (1, 0x20B020), "z": (2, 0x2040E0)}
    for name, (i, color) in axes.items():
        direction = np.eye(3)[i]
        node = vis[f"ftrobot/tool_frame/{name}"]
        node.set_object(meshcat_geometry().Cylinder(length, radius), phong(color))
        node.set_transform(homogeneous(rotation_y_to(direction), 0.5 * length * direction))


def aim_camera(vis: Any, center: FloatArray, radius: float, view_dir: FloatArray) -> FloatArray:
    """Shift the scene so ``center`` is at the origin and back the camera off along ``view_dir``.

    meshcat's camera orbits the scene origin, so the scene (and its grid) is
    moved instead of the camera's target. The camera goes at the distance where
    a sphere of ``radius`` fits the vertical field of view.

    Args:
        vis: The ``meshcat.Visualizer``.
        center: Point to look at, in the base frame [m].
        radius: Radius of the sphere to fit [m].
        view_dir: Unit vector from ``center`` towards the camera.

    Returns:
        The camera offset from ``center`` [m].
    """
    shift = homogeneous(np.eye(3), -center)
    for path in ("/meshcat", "/Grid", "/Axes"):
        vis[path].set_transform(shift)
    half_fov = math.radians(CAMERA_FOV_DEG) / 2
    offset = 1.1 * radius / math.sin(half_fov) * view_dir
    # /Cameras/default/rotated is three.js's y-up frame: (x, z, -y) of ours.
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )
    return np.asarray(offset, dtype=float)


def play_animation(
    vis: Any,
    frames: Sequence[Sequence[Placement]],
    fps: int,
    repetitions: int,
    properties: Sequence[Sequence[Keyframe]] | None = None,
    play: bool = True,
) -> Any:
    """Send a meshcat animation with one frame per list of placements.

    Args:
        vis: The ``meshcat.Visualizer``.
        frames: The placements of every moving node, frame by frame.
        fps: Frames per second.
        repetitions: How many times the animation plays.
        properties: Other animated properties, frame by frame (as many as ``frames``).
        play: Start playing; otherwise the page shows the first frame.

    Returns:
        The ``meshcat.animation.Animation`` (send it again with :func:`send_animation`).
    """
    from meshcat.animation import Animation

    anim = Animation(default_framerate=fps)
    for i, placements in enumerate(frames):
        with anim.at_frame(vis, i) as frame:
            for path, transform, scale in placements:
                frame[path].set_transform(transform)
                if scale is not None:
                    frame[path].set_property("scale", "vector3", scale)
            for path, name, jstype, value in properties[i] if properties else ():
                frame[path].set_property(name, jstype, value)
    send_animation(vis, anim, repetitions, play)
    return anim


class _AnimationAt:
    """meshcat's ``SetAnimation`` command, kept by the server at :data:`ANIMATION_NODE`."""

    def __init__(self, command: Any) -> None:
        self.command = command

    def lower(self) -> dict[str, Any]:
        data: dict[str, Any] = self.command.lower()
        data["path"] = ANIMATION_NODE
        return data


def send_animation(vis: Any, anim: Any, repetitions: int, play: bool = True) -> None:
    """(Re)load ``anim`` in the page: playing, or paused at its first frame.

    meshcat's server replays its scene tree, node by node from the root, to
    a page that connects and into :meth:`~ftrobot.viewer.ArmViewer.static_html`.
    An animation sent the usual way is kept at the root, so it reaches such a
    page before the objects it animates, and a track on an object's own
    properties (a material's colour) cannot bind to it. Kept at
    :data:`ANIMATION_NODE`, a top-level node made after the scene's, it
    arrives after them. The page itself ignores the command's path.

    Args:
        vis: The ``meshcat.Visualizer``.
        anim: A ``meshcat.animation.Animation``.
        repetitions: How many times the animation plays.
        play: Start playing; otherwise the page shows the first frame.
    """
    from meshcat.commands import SetAnimation

    vis.window.send(_AnimationAt(SetAnimation(anim, play=play, repetitions=repetitions)))


def stop_animation(vis: Any) -> None:
    """Replace the playing animation with an empty one."""
    from meshcat.animation import Animation

    send_animation(vis, Animation(), repetitions=1, play=False)
