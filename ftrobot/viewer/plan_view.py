"""A planned path in the viewer: the motion, and a failure case continuing with a locked joint.

:func:`load_plan` reads and checks the JSON of ``ftrobot plan --json``
(``docs/planning.md``). :func:`plan_frames` makes the animation's frames, one
per waypoint: the chosen motion's configurations ``q_0 .. q_N``, or, for a
failure ``(J, K)``, the motion up to waypoint ``K`` and then the locked arm's
continuation from ``q_K`` with joint ``J`` held at ``q_{K,J}``, computed by
the planner's own follower
(:func:`ftrobot.planning.continuation.follow_path`, the compiled kernel that
scored the failure), up to the waypoint where it stops. The ``draw_*``
functions put the parts that do not move in the scene: the path as a line
(the reached part purple, the part a failure does not reach grey) with a
dot per waypoint, and a red sphere at the waypoint where the joint locks.
meshcat is imported only when something is drawn.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import FileFormatError, InvalidOptionError, ViewerError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.planning.path import UNIT_TOL, TaskPath, make_path, rotation_of
from ftrobot.viewer.scene import homogeneous, meshcat_geometry, rotation_y_to

#: Viewer folder of everything drawn for a plan.
ROOT = "ftrobot/plan"
#: RGB of the path's reached part, its part not reached, and the lock marker.
PATH_RGB = (0.60, 0.10, 0.75)
UNREACHED_RGB = (0.55, 0.55, 0.55)
LOCK_RGB = (0.9, 0.05, 0.05)
#: Largest coordinate of a waypoint [m] (as for workspace points).
MAX_COORDINATE = 1e6


@dataclass(frozen=True)
class PlanFile:
    """The JSON of ``ftrobot plan --json``, checked against the arm it is shown on.

    Attributes:
        source: Where it was read from.
        robot: Robot name.
        path: The resampled task path.
        step: The step bound [rad].
        plans: ``name -> (q, failures)``: the motion's configurations
            (``reached x n`` [rad]) and its failures as the JSON lists them.
    """

    source: str
    robot: str
    path: TaskPath
    step: float
    plans: dict[str, tuple[FloatArray, list[dict[str, Any]]]]


def _read_json(source: str | Path | Mapping[str, Any], what: str) -> tuple[Any, str]:
    """A JSON file (or an already parsed object) and its name for messages."""
    if not isinstance(source, (str, Path)):
        return source, what
    name = str(source)
    try:
        return json.loads(Path(source).read_text(encoding="utf-8")), name
    except UnicodeDecodeError as e:
        raise FileFormatError(
            f"{what} {name} is not a JSON text file (byte {e.start} is not UTF-8)"
        ) from e
    except RecursionError as e:
        raise FileFormatError(f"{what} {name} is nested too deeply") from e
    except (OSError, json.JSONDecodeError) as e:
        raise FileFormatError(f"cannot read {what} {name}: {e}") from e


def read_robot_json(
    source: str | Path | Mapping[str, Any],
    what: str,
    command: str,
    keys: Sequence[str],
    required: set[str],
    arm_name: str,
    option: str,
) -> tuple[Mapping[str, Any], str]:
    """The JSON of ``ftrobot COMMAND --json`` for the arm ``arm_name``, and its name.

    Raises:
        FileFormatError: Not JSON, or not an object holding ``required``.
        ViewerError: The file is for another robot (the message gives the command for it).
    """
    data, where = _read_json(source, what)
    if not isinstance(data, Mapping) or not required <= set(data):
        listed = ", ".join(f"'{k}'" for k in keys[:-1]) + f" and '{keys[-1]}'"
        raise FileFormatError(
            f"{where}: expected the JSON of `ftrobot {command} --json` (an object with {listed})"
        )
    robot = str(data["robot"])
    if robot != arm_name:
        raise ViewerError(
            f"{what} {where} is for robot {robot!r}, not {arm_name!r}; "
            f"run: ftrobot view {robot} {option} {where}"
        )
    return data, where


def _path_of(rows: Any, task: str, where: str) -> TaskPath:
    width = 7 if task == "pose" else 3
    try:
        arr = np.asarray(rows, dtype=float)
    except (TypeError, ValueError) as e:
        raise FileFormatError(f"{where}: 'path' must be a list of waypoints: {e}") from e
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != width:
        raise FileFormatError(
            f"{where}: 'path' of a {task} task holds one row of {width} numbers a waypoint"
        )
    if not np.all(np.isfinite(arr)) or np.any(np.abs(arr[:, :3]) > MAX_COORDINATE):
        raise FileFormatError(f"{where}: waypoints must be finite, within {MAX_COORDINATE:g} m")
    if task == "position":
        return make_path("position", arr)
    norms = np.linalg.norm(arr[:, 3:], axis=1)
    if np.any(np.abs(norms - 1.0) > UNIT_TOL):
        bad = int(np.argmax(np.abs(norms - 1.0)))
        raise FileFormatError(f"{where}: waypoint {bad}'s quaternion is not unit")
    rotations = np.array([rotation_of(r[3:] / n) for r, n in zip(arr, norms, strict=True)])
    return make_path("pose", arr[:, :3], rotations)


def load_plan(source: str | Path | Mapping[str, Any], arm: ArmModel) -> PlanFile:
    """Read the JSON of ``ftrobot plan --json`` and check it against ``arm``.

    Raises:
        FileFormatError: Not JSON, missing keys, or values of the wrong shape
            or out of range (a motion's ``q`` with other than ``arm.n`` joints
            or more rows than waypoints, NaN, a quaternion not unit).
        ViewerError: The plan is for another robot.
    """
    keys = ("robot", "task", "step_rad", "path", "plans")
    required = {"robot", "task", "path", "plans"}
    data, where = read_robot_json(source, "plan file", "plan", keys, required, arm.name, "--plan")
    robot = str(data["robot"])
    task = data["task"]
    if task not in ("pose", "position"):
        raise FileFormatError(f"{where}: 'task' must be 'pose' or 'position', got {task!r}")
    step = data.get("step_rad")
    if not (isinstance(step, (int, float)) and not isinstance(step, bool) and 0 < step <= math.pi):
        raise FileFormatError(f"{where}: 'step_rad' must be a number in (0, pi], got {step!r}")
    path = _path_of(data["path"], task, where)
    plans = data["plans"]
    if not isinstance(plans, Mapping) or not plans:
        raise FileFormatError(f"{where}: 'plans' must map motion names to their plans")
    out: dict[str, tuple[FloatArray, list[dict[str, Any]]]] = {}
    for name, p in plans.items():
        if not isinstance(p, Mapping) or "q" not in p or not isinstance(p.get("failures"), list):
            raise FileFormatError(f"{where}: plan {name!r} needs 'q' and 'failures'")
        try:
            q = np.asarray(p["q"], dtype=float)
        except (TypeError, ValueError) as e:
            raise FileFormatError(f"{where}: plan {name!r}: malformed 'q': {e}") from e
        q = q.reshape(0, arm.n) if q.size == 0 else q
        if q.ndim != 2 or q.shape[1] != arm.n or q.shape[0] > len(path):
            raise FileFormatError(
                f"{where}: plan {name!r}: 'q' must hold at most {len(path)} rows of {arm.n} "
                f"joint angles (one a waypoint reached), got shape {list(q.shape)}"
            )
        if not np.all(np.isfinite(q)) or np.any(np.abs(q) > 1e3):
            raise FileFormatError(f"{where}: plan {name!r}: joint angles must be finite radians")
        out[str(name)] = (q, [dict(f) for f in p["failures"] if isinstance(f, Mapping)])
    return PlanFile(where, robot, path, float(step), out)


def parse_fail(text: str) -> tuple[int, int]:
    """``--fail J@K``: joint ``J`` (1-based) and waypoint ``K`` (0-based), unchecked ranges.

    Raises:
        InvalidOptionError: Not two integers ``J@K``.
    """
    match = re.fullmatch(r"\s*([+-]?\d+)\s*@\s*([+-]?\d+)\s*", str(text))
    if match is None:
        raise InvalidOptionError(
            f"--fail must be J@K (joint J, 1-based, locking at waypoint K, 0-based), got {text!r}"
        )
    return int(match.group(1)), int(match.group(2))


@dataclass(frozen=True)
class PlanFrames:
    """What :meth:`~ftrobot.viewer.ArmViewer.show_plan` animates.

    Attributes:
        name: The motion (``planned``, ``tracking``, ``k_greedy``).
        frames: The configuration at each frame, one frame a waypoint, ``frames x n`` [rad].
        waypoints: The waypoint of each frame (``0, 1, ..``).
        joint: The locked joint (1-based), or ``None`` for the motion itself.
        lock_frame: The frame where the joint locks (waypoint ``K``), or ``None``.
        completed: The frames reach the path's last waypoint.
        stopped_at: The first waypoint not reached (``None`` when completed).
        reason: ``"completed"`` or why the motion (or the locked arm) stopped.
        recorded: The JSON's entry of the failure (``None`` without a failure or
            when the JSON does not list it).
        message: What is shown, one line.
    """

    name: str
    frames: FloatArray
    waypoints: np.ndarray
    joint: int | None
    lock_frame: int | None
    completed: bool
    stopped_at: int | None
    reason: str
    recorded: dict[str, Any] | None
    message: str


def _plan_message(plan: PlanFile, name: str, q: FloatArray, entry: list[dict[str, Any]]) -> str:
    count = len(plan.path)
    survived = sum(bool(f.get("survived")) for f in entry)
    done = (
        "completes the path"
        if len(q) == count
        else f"stops before waypoint {len(q)} of 0..{count - 1}"
    )
    return (
        f"plan {name!r} of {plan.robot}: {len(q)} of {count} waypoints ({plan.path.task} task, "
        f"step bound {plan.step:g} rad), {done}; {survived}/{len(entry)} failures survived "
        "by the JSON"
    )


def plan_frames(
    arm: ArmModel, plan: PlanFile, name: str = "planned", fail: tuple[int, int] | None = None
) -> PlanFrames:
    """The frames of motion ``name`` of ``plan``, or of its failure ``fail = (J, K)``.

    The failure's continuation is :func:`~ftrobot.planning.continuation.follow_path`
    with the plan's step bound and the planner's default tolerances, the
    same follower that scored the failure for the JSON.

    Raises:
        InvalidOptionError: ``name`` is not in the file, ``J`` is not a joint
            (``1..n``), or ``K`` is not a waypoint the motion reached.
    """
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.planning.continuation import FollowOptions, follow_path

    if name not in plan.plans:
        raise InvalidOptionError(
            f"--plan-name {name!r} is not in {plan.source}; it holds {', '.join(plan.plans)}"
        )
    q, failures = plan.plans[name]
    count = len(plan.path)
    if len(q) == 0:
        raise InvalidOptionError(f"plan {name!r} of {plan.source} reaches no waypoint: no motion")
    if fail is None:
        done = len(q) == count
        return PlanFrames(
            name=name,
            frames=q.copy(),
            waypoints=np.arange(len(q)),
            joint=None,
            lock_frame=None,
            completed=done,
            stopped_at=None if done else len(q),
            reason="completed" if done else "not_reached",
            recorded=None,
            message=_plan_message(plan, name, q, failures),
        )
    joint, k = fail
    if not 1 <= joint <= arm.n:
        raise InvalidOptionError(f"--fail {joint}@{k}: joint {joint} is not in 1..{arm.n}")
    if not 0 <= k < len(q):
        reached = f"waypoints 0..{len(q) - 1}" if len(q) < count else f"0..{count - 1}"
        raise InvalidOptionError(
            f"--fail {joint}@{k}: waypoint {k} is not one plan {name!r} reached ({reached})"
        )
    follow = follow_path(
        BatchEngine(arm), plan.path, q[k], k, FollowOptions(step=plan.step), joint=joint
    )
    frames = np.vstack([q[:k], follow.q])
    recorded = next(
        (dict(f) for f in failures if f.get("joint") == joint and f.get("waypoint") == k), None
    )
    angle = float(q[k, joint - 1])
    if follow.completed:
        outcome = f"the locked arm completes the path (waypoints {k}..{count - 1})"
    else:
        last = k + len(follow.q) - 1
        outcome = (
            f"the locked arm does not complete the path: it reaches waypoints {k}..{last} and "
            f"stops before waypoint {follow.stopped_at} of 0..{count - 1} ({follow.reason})"
        )
    message = (
        f"plan {name!r} of {plan.robot}, joint {joint} locks at waypoint {k} at "
        f"{angle:.4f} rad (red): {outcome}"
    )
    if recorded is not None and bool(recorded.get("survived")) != follow.completed:
        message += (
            f"; note: {plan.source} records this failure as "
            f"{'survived' if recorded.get('survived') else 'not survived'}"
        )
    return PlanFrames(
        name=name,
        frames=frames,
        waypoints=np.arange(len(frames)),
        joint=joint,
        lock_frame=k,
        completed=follow.completed,
        stopped_at=follow.stopped_at,
        reason=follow.reason,
        recorded=recorded,
        message=message,
    )


def tube_mesh(points: FloatArray, radius: float) -> tuple[FloatArray, np.ndarray]:
    """Vertices and triangles of a square tube of half-width ``radius`` [m] through ``points``."""
    verts: list[FloatArray] = []
    faces: list[list[int]] = []
    for a, b in itertools.pairwise(points):
        d = b - a
        if float(np.linalg.norm(d)) < 1e-12:
            continue
        frame = rotation_y_to(d)
        x, z = radius * frame[:, 0], radius * frame[:, 2]
        ring = [x + z, -x + z, -x - z, x - z]
        base = len(verts)
        verts += [a + r for r in ring] + [b + r for r in ring]
        for i in range(4):
            j = (i + 1) % 4
            faces += [[base + i, base + j, base + 4 + j], [base + i, base + 4 + j, base + 4 + i]]
    return np.array(verts, dtype=float).reshape(-1, 3), np.array(faces, dtype=np.int64)


def draw_path(vis: Any, path: TaskPath, reached: int, size: float) -> None:
    """The path as a tube through its waypoints, with a dot at each.

    Args:
        vis: The ``meshcat.Visualizer``.
        path: The task path.
        reached: Waypoints ``0 .. reached - 1`` are drawn in :data:`PATH_RGB`,
            the rest (from the last one reached) in grey.
        size: The arm's length scale [m].
    """
    mg = meshcat_geometry()
    pts = np.asarray(path.positions, dtype=float)
    parts = {"reached": (pts[:reached], PATH_RGB)}
    if reached < len(pts):
        parts["unreached"] = (pts[max(reached - 1, 0) :], UNREACHED_RGB)
    for key, (segment, color) in parts.items():
        if len(segment) >= 2:
            vertices, faces = tube_mesh(segment, 0.006 * size)
            if len(faces):
                mesh = mg.TriangularMeshGeometry(vertices, faces)
                vis[f"{ROOT}/path/{key}"].set_object(mesh, mg.MeshBasicMaterial(color=_hex(color)))
        dots = segment if key == "reached" else segment[1:]
        if len(dots):
            colors = np.tile(np.asarray(color, dtype=np.float32), (len(dots), 1))
            cloud = mg.PointCloud(dots.T.astype(np.float32), colors.T, size=0.02 * size)
            vis[f"{ROOT}/path/{key}_waypoints"].set_object(cloud)


def draw_lock_marker(vis: Any, position: FloatArray, size: float) -> None:
    """A red sphere (unlit) at the waypoint where the joint locks."""
    mg = meshcat_geometry()
    node = vis[f"{ROOT}/lock_waypoint"]
    node.set_object(mg.Sphere(0.03 * size), mg.MeshBasicMaterial(color=_hex(LOCK_RGB)))
    node.set_transform(homogeneous(np.eye(3), position))


def _hex(rgb: tuple[float, float, float]) -> int:
    r, g, b = (round(255 * c) for c in rgb)
    return (r << 16) | (g << 8) | b


__all__ = [
    "PlanFile",
    "PlanFrames",
    "draw_lock_marker",
    "draw_path",
    "load_plan",
    "parse_fail",
    "plan_frames",
    "tube_mesh",
]
