"""A box of artificial joint limits in the viewer: each joint's range on its axis, the FTW points.

:func:`load_limits` reads and checks the JSON of ``ftrobot limits --json``
(``docs/limits.md``) and takes one task's box ``B*``. :func:`draw_ranges`
draws, at each joint's origin and in the plane normal to its axis, an
annulus sector per range: the joint's physical range in grey, its side
``[a_f, b_f]`` of ``B*`` in green (in front of the grey on both faces), and a
dark needle at the joint's angle in the shown configuration. Angle 0 of a
joint points along the direction its link takes at that joint's zero (the
next joint's origin, or a fixed normal to the axis), so the needle turns with
the link. :func:`ftw_points` measures ``W(B*)`` and ``FTW(B*)`` again on the
run's fresh samples (the same evaluators as ``ftrobot limits``), so the
points can be drawn; :func:`draw_points` draws them. meshcat is imported
only when something is drawn, the evaluators only when points are measured.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.failure.box import TWO_PI, JointBox, box_from_sides, physical_box
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.viewer.plan_view import read_robot_json
from ftrobot.viewer.scene import meshcat_geometry
from ftrobot.viewer.skeleton import joint_axis

#: Viewer folder of everything drawn for a box.
ROOT = "ftrobot/limits"
#: Colours (RGB in [0, 1]): the physical range, the box side, the needle, the FTW
#: points and the points of W(B*) not in FTW(B*). The sectors are unlit, so they
#: show these colours exactly.
PHYSICAL_RGB = (0.62, 0.62, 0.62)
BOX_RGB = (0.05, 0.75, 0.15)
NEEDLE_RGB = (0.12, 0.12, 0.12)
FTW_RGB = (0.0, 0.45, 0.85)
W_RGB = (0.75, 0.75, 0.80)
#: Largest angle of one piece of a drawn sector [rad].
SECTOR_PIECE = math.radians(4.0)


@dataclass(frozen=True)
class LimitsFile:
    """One task's box of the JSON of ``ftrobot limits --json``, checked against the arm.

    Attributes:
        source: Where it was read from.
        robot: Robot name.
        task: ``"pose"`` or ``"position"``.
        box: The best box ``B*``.
        physical: The physical limits' box.
        samples: Samples per sample set of the run.
        seed: The search's seed.
        validation_seed: The fresh samples' seed (every number of the JSON is on them).
        restarts: IK restarts per sample.
        angle_count: Lock angles per joint (3-D task).
        loop_points: Configurations kept per loop (6-D task).
        counts: ``|W(B*)|``, ``|FTW(B*)|`` on the fresh samples as the JSON has them.
        r_max: R_max [m] the JSON's measures imply (their ``value`` over their
            share of the R_max sphere; ``None`` when they do not, a count of 0).
    """

    source: str
    robot: str
    task: str
    box: JointBox
    physical: JointBox
    samples: int
    seed: int
    validation_seed: int
    restarts: int
    angle_count: int
    loop_points: int
    counts: tuple[int, int]
    r_max: float | None

    @property
    def centre_q(self) -> FloatArray:
        """The centre of ``B*`` [rad], a full-turn joint's taken into its physical range."""
        c = self.box.centre
        lo = self.physical.domain_lower
        return np.where(self.box.wraps, lo + np.mod(c - lo, TWO_PI), c)


def _int(data: Mapping[str, Any], key: str, where: str, minimum: int = 0) -> int:
    value = data.get(key)
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise FileFormatError(f"{where}: {key!r} must be an integer >= {minimum}, got {value!r}")
    return value


def _implied_r_max(measure: Any, task: str) -> float | None:
    """R_max [m] of a measure object (``value`` over ``percent`` of the R_max sphere)."""
    if not isinstance(measure, Mapping):
        return None
    value, percent = measure.get("value"), measure.get("percent")
    if not (isinstance(value, (int, float)) and isinstance(percent, (int, float))) or not percent:
        return None
    volume = float(value) / (float(percent) / 100.0) / (math.pi**2 if task == "pose" else 1.0)
    return float((volume / (4.0 / 3.0 * math.pi)) ** (1.0 / 3.0))


def load_limits(
    source: str | Path | Mapping[str, Any], arm: ArmModel, task: str | None = None
) -> LimitsFile:
    """Read the JSON of ``ftrobot limits --json`` and take the box of ``task``.

    Args:
        source: The file or its parsed dict.
        arm: The arm it is shown on.
        task: ``"pose"`` or ``"position"``; ``None``: pose when the file holds
            it, else position.

    Raises:
        FileFormatError: Not JSON, missing keys, or a malformed box (a side
            outside the physical limits, a joint missing).
        ViewerError: The file is for another robot.
        InvalidOptionError: The file holds no box of ``task``.
    """
    keys = ("robot", "samples", "seed", "validation_seed", "tasks")
    data, where = read_robot_json(
        source, "limits file", "limits", keys, {"robot", "tasks"}, arm.name, "--limits"
    )
    robot = str(data["robot"])
    tasks = data["tasks"]
    if not isinstance(tasks, Mapping):
        raise FileFormatError(f"{where}: 'tasks' must map 'position' and 'pose' to results")
    held = [t for t in ("pose", "position") if isinstance(tasks.get(t), Mapping)]
    if not held:
        raise FileFormatError(f"{where}: 'tasks' holds no task's result")
    chosen = task if task is not None else held[0]
    if chosen not in held:
        raise InvalidOptionError(
            f"{where} holds no {chosen} task's box (it ran --task {held[0]}); give --task {held[0]}"
        )
    result = tasks[chosen]
    try:
        box = box_from_sides(arm, result.get("box") or [])
    except InvalidOptionError as e:
        raise FileFormatError(f"{where}: the {chosen} task's box: {e}") from e
    counts = []
    optimised = result.get("optimised")
    for key in ("W", "FTW"):
        m = optimised.get(key) if isinstance(optimised, Mapping) else None
        count = m.get("count") if isinstance(m, Mapping) else None
        if not isinstance(count, int) or isinstance(count, bool) or count < 0:
            raise FileFormatError(f"{where}: the {chosen} task needs optimised {key} counts")
        counts.append(count)
    w = optimised.get("W") if isinstance(optimised, Mapping) else None
    return LimitsFile(
        source=where,
        robot=robot,
        task=chosen,
        box=box,
        physical=physical_box(arm),
        samples=_int(data, "samples", where, 1),
        seed=_int(data, "seed", where),
        validation_seed=_int(data, "validation_seed", where),
        restarts=_int(data, "restarts", where),
        angle_count=_int(data, "angle_count", where, 2),
        loop_points=_int(data, "loop_points", where, 2),
        counts=(counts[0], counts[1]),
        r_max=_implied_r_max(w, chosen),
    )


@dataclass(frozen=True)
class LimitsPoints:
    """``W(B*)`` and ``FTW(B*)`` measured again on the run's fresh samples.

    Attributes:
        position: The sample positions, ``N x 3`` [m] (the poses' positions in 6-D).
        w: Per sample: in ``W(B*)``.
        ftw: Per sample: in ``FTW(B*)``.
        radius: Radius of the sampled sphere [m] (``1.1 R_max``).
        r_max: R_max [m] of the pre-failure run.
        note: Empty, or one line saying how the counts differ from the JSON's.
    """

    position: FloatArray
    w: np.ndarray
    ftw: np.ndarray
    radius: float
    r_max: float
    note: str


def ftw_points(arm: ArmModel, limits: LimitsFile, reach_samples: int = 1_000_000) -> LimitsPoints:
    """Measure ``W(B*)`` and ``FTW(B*)`` on the run's fresh samples, per sample.

    The pre-failure run and the task's evaluator are those of ``ftrobot
    limits`` (:func:`ftrobot.failure.limits.pre_analysis` and
    :func:`~ftrobot.failure.limits.prepare`) with the file's samples, seeds,
    restarts, lock angles and kept loop configurations; ``reach_samples``
    must be the run's (it sets R_max and so the sampled sphere). The counts
    are compared with the file's.
    """
    from ftrobot.failure.limits import LimitsOptions, pre_analysis, prepare
    from ftrobot.workspace.sampling import workspace_positions

    options = LimitsOptions(
        tasks=(limits.task,),
        samples=limits.samples,
        seed=limits.seed,
        validation_seed=limits.validation_seed if limits.validation_seed != limits.seed else None,
        restarts=limits.restarts,
        angle_count=limits.angle_count,
        points=limits.loop_points,
        reach_samples=reach_samples,
    )
    pre = pre_analysis(arm, options, limits.validation_seed)
    prep = prepare(arm, limits.task, pre, options)
    got = prep.evaluator.count_box(limits.box)
    w, ftw = (got.w, got.ftw) if limits.task == "pose" else got
    w, ftw = np.asarray(w, bool), np.asarray(ftw, bool)
    radius = pre.options.radius_factor * pre.r_max
    position = workspace_positions(limits.validation_seed, 0, limits.samples, radius)
    found = (int(w.sum()), int(ftw.sum()))
    note = ""
    if found != limits.counts:
        note = (
            f"the {found[1]} FTW points measured here differ from the {limits.counts[1]} of "
            f"{limits.source}"
        )
        if limits.r_max is not None and abs(limits.r_max - pre.r_max) > 1e-6 * pre.r_max:
            note += (
                f" (R_max {pre.r_max:.4f} m here, {limits.r_max:.4f} m in the run: give the "
                "run's --reach-samples)"
            )
    return LimitsPoints(position, w, ftw, radius, pre.r_max, note)


def _unit_normal(axis: FloatArray, hint: FloatArray) -> FloatArray:
    """``hint`` made normal to ``axis`` (a fixed normal when ``hint`` is along it)."""
    u = hint - axis * float(hint @ axis)
    if float(np.linalg.norm(u)) < 1e-6:
        ref = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = ref - axis * float(ref @ axis)
    return np.asarray(u / np.linalg.norm(u), dtype=float)


@dataclass(frozen=True)
class JointDial:
    """Where a joint's ranges are drawn.

    Attributes:
        joint: 1-based.
        origin: The joint's origin [m].
        axis: Its unit axis.
        zero: Unit normal to the axis where angle 0 points.
        radius: Outer radius of its sectors [m].
    """

    joint: int
    origin: FloatArray
    axis: FloatArray
    zero: FloatArray
    radius: float

    def point(self, angle: float, r: float) -> FloatArray:
        """The point at ``angle`` [rad] and distance ``r`` [m] from the origin, in the dial."""
        v = np.cross(self.axis, self.zero)
        return np.asarray(
            self.origin + r * (math.cos(angle) * self.zero + math.sin(angle) * v), dtype=float
        )


def joint_dials(arm: ArmModel, q: FloatArray, size: float) -> list[JointDial]:
    """The dial of every joint at ``q`` (radii grow where joint origins coincide)."""
    model = arm.model
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    out: list[JointDial] = []
    for j in range(1, model.njoints):
        local = joint_axis(model, j)
        placement = data.oMi[j]
        # The joint's frame at its zero: undo its own rotation about the axis.
        zero_frame = placement.rotation @ pin.exp3(-float(q[j - 1]) * local)
        if j + 1 < model.njoints:
            hint = model.jointPlacements[j + 1].translation
        else:
            hint = model.frames[arm.tip_id].placement.translation
        axis = zero_frame @ local
        zero = zero_frame @ _unit_normal(local, np.asarray(hint, dtype=float))
        origin = np.asarray(placement.translation, dtype=float)
        near = sum(np.linalg.norm(d.origin - origin) < 0.05 * size for d in out)
        out.append(JointDial(j, origin, axis, _unit_normal(axis, zero), 0.25 * size * 1.25**near))
    return out


def sector_mesh(
    dial: JointDial, lower: float, upper: float, r_in: float, r_out: float, lift: float = 0.0
) -> tuple[FloatArray, np.ndarray]:
    """Vertices and triangles of the annulus sector ``[lower, upper]`` x ``[r_in, r_out]``.

    ``lift`` moves it along the axis [m].
    """
    pieces = max(1, math.ceil((upper - lower) / SECTOR_PIECE))
    angles = np.linspace(lower, upper, pieces + 1)
    shift = lift * dial.axis
    inner = [dial.point(a, r_in) + shift for a in angles]
    outer = [dial.point(a, r_out) + shift for a in angles]
    vertices = np.array([p for pair in zip(inner, outer, strict=True) for p in pair])
    faces = []
    for i in range(pieces):
        a, b, c, d = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
        faces += [[a, b, d], [a, d, c]]
    return vertices, np.array(faces, dtype=np.int64)


def _hex(rgb: tuple[float, float, float]) -> int:
    r, g, b = (round(255 * c) for c in rgb)
    return (r << 16) | (g << 8) | b


def draw_ranges(
    vis: Any, arm: ArmModel, q: FloatArray, box: JointBox, size: float
) -> list[JointDial]:
    """Draw each joint's physical range (grey), box side (green) and angle at ``q`` (needle).

    Returns:
        The dials, joint by joint.
    """
    mg = meshcat_geometry()
    physical = physical_box(arm)
    dials = joint_dials(arm, q, size)
    for dial in dials:
        f = dial.joint - 1
        r_out = dial.radius
        r_in = 0.65 * r_out
        lift = 0.004 * size
        parts = [
            ("physical", physical.lower[f], physical.upper[f], r_in, r_out, 0.0, PHYSICAL_RGB),
            ("box_front", box.lower[f], box.upper[f], r_in, r_out, lift, BOX_RGB),
            ("box_back", box.lower[f], box.upper[f], r_in, r_out, -lift, BOX_RGB),
        ]
        half = math.radians(2.0)
        angle = float(q[f])
        for side, sign in (("front", 1.0), ("back", -1.0)):
            parts.append(
                (
                    f"needle_{side}",
                    angle - half,
                    angle + half,
                    0.0,
                    1.12 * r_out,
                    2 * sign * lift,
                    NEEDLE_RGB,
                )
            )
        for name, lo, hi, a, b, up, rgb in parts:
            vertices, faces = sector_mesh(dial, float(lo), float(hi), a, b, up)
            mesh = mg.TriangularMeshGeometry(vertices, faces)
            vis[f"{ROOT}/joint{dial.joint}/{name}"].set_object(
                mesh, mg.MeshBasicMaterial(color=_hex(rgb))
            )
    return dials


def draw_points(vis: Any, points: LimitsPoints, size: float) -> None:
    """The FTW points (blue) and the other points of ``W(B*)`` (light grey, smaller)."""
    from ftrobot.viewer.workspace import default_point_size

    mg = meshcat_geometry()
    for name, mask, rgb, scale in (
        ("ftw_points", points.ftw, FTW_RGB, 0.8),
        ("w_points", points.w & ~points.ftw, W_RGB, 0.4),
    ):
        pts = points.position[mask]
        if not len(pts):
            continue
        colors = np.tile(np.asarray(rgb, dtype=np.float32), (len(pts), 1))
        spacing = min(default_point_size(points.position[points.w], 1e-3 * size), 0.04 * size)
        cloud = mg.PointCloud(pts.T.astype(np.float32), colors.T, size=scale * spacing)
        vis[f"{ROOT}/{name}"].set_object(cloud)


__all__ = [
    "JointDial",
    "LimitsFile",
    "LimitsPoints",
    "draw_points",
    "draw_ranges",
    "ftw_points",
    "joint_dials",
    "load_limits",
    "sector_mesh",
]
