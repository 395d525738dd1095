"""Workspace results for the viewer: loading, validation and colouring by K."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.validate import MAX_K_THRESHOLD

#: RGB of points not reachable with the full 6-D pose (grey).
UNREACHABLE_GREY = 0.55

#: Largest coordinate of a workspace point [m]: far beyond any arm's reach, and
#: small enough that the camera's distances and the point spacing cannot overflow.
MAX_COORDINATE = 1e6


@dataclass(frozen=True)
class WorkspacePoints:
    """The ``workspace_points`` of an analysis result.

    Attributes:
        robot: Robot name the result belongs to.
        position: Sample points, ``N x 3`` [m].
        k: K at each point.
        reachable_6d: Whether each point was reached with the full 6-D pose task.
    """

    robot: str
    position: FloatArray
    k: FloatArray
    reachable_6d: NDArray[np.bool_]


def load_workspace(
    result: str | Path | Mapping[str, Any], lock: int | None = None
) -> WorkspacePoints:
    """Read a workspace result (a JSON file or its parsed dict).

    K values above :data:`ftrobot.validate.MAX_K_THRESHOLD` (beyond any arm's
    reach) and coordinates beyond :data:`MAX_COORDINATE` are refused.

    Args:
        result: The ``--json`` of ``ftrobot analyze`` or ``ftrobot failure``.
        lock: With a ``ftrobot failure`` result, keep only the points the arm still
            reaches after joint ``lock`` fails at its design-point angle (6-D
            reachable: after that failure too; K is the pre-failure K there).
            Ignored for an ``analyze`` result.

    Raises:
        FileFormatError: Unreadable or binary file, missing keys, inconsistent
            lengths, or values out of range.
        InvalidOptionError: ``lock`` is not a joint the failure result locked at
            its design angle.
    """
    source = "workspace result"
    if isinstance(result, (str, Path)):
        source = str(result)
        try:
            result = json.loads(Path(result).read_text(encoding="utf-8"))
        except UnicodeDecodeError as e:
            raise FileFormatError(
                f"workspace result {source} is not a JSON text file (byte {e.start} is not "
                "UTF-8); give the --json output of ftrobot analyze"
            ) from e
        except RecursionError as e:
            raise FileFormatError(f"workspace result {source} is nested too deeply") from e
        except (OSError, json.JSONDecodeError) as e:
            raise FileFormatError(f"cannot read workspace result {source}: {e}") from e
    if not isinstance(result, Mapping) or "robot" not in result:
        raise FileFormatError(
            f"{source}: expected a JSON object with 'robot' and 'workspace_points'"
        )
    pts = result.get("workspace_points")
    if not isinstance(pts, Mapping) or not {"position", "k", "reachable_6d"} <= set(pts):
        raise FileFormatError(
            f"{source}: 'workspace_points' must hold 'position', 'k' and 'reachable_6d'"
        )
    try:
        position = np.asarray(pts["position"], dtype=float).reshape(-1, 3)
        k = np.asarray(pts["k"], dtype=float).reshape(-1)
        reach = np.asarray(pts["reachable_6d"], dtype=bool).reshape(-1)
    except (TypeError, ValueError) as e:
        raise FileFormatError(f"{source}: malformed workspace_points: {e}") from e
    if not len(position) == len(k) == len(reach):
        raise FileFormatError(
            f"{source}: {len(position)} positions, {len(k)} K values and "
            f"{len(reach)} reachable_6d flags; they must match"
        )
    if not np.all(np.isfinite(position)) or np.any(np.abs(position) > MAX_COORDINATE):
        raise FileFormatError(
            f"{source}: positions must be finite coordinates within {MAX_COORDINATE:g} m"
        )
    known = k[np.isfinite(k)]
    if np.any(np.isinf(k)) or np.any(known < 0) or np.any(known > MAX_K_THRESHOLD):
        raise FileFormatError(
            f"{source}: K values must lie in 0..{MAX_K_THRESHOLD:g}, or be null where not reached"
        )
    if lock is not None and "survives_r" in pts:
        locks = result.get("locks")
        locked = {
            int(x["joint"])
            for x in (locks if isinstance(locks, list) else [])
            if isinstance(x, Mapping) and isinstance(x.get("joint"), int)
        }
        keep, reach = _survivors(pts, lock, len(position), reach, source, locked)
        position, k = position[keep], k[keep]
    return WorkspacePoints(str(result["robot"]), position, k, reach)


def _survivors(
    pts: Mapping[str, Any],
    lock: int,
    count: int,
    reach: NDArray[np.bool_],
    source: str,
    locked: set[int],
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Points kept after joint ``lock``'s design-angle failure, and their 6-D flags.

    ``locked`` are the joints the run locked at any angle: the message then
    says whether the joint was left out (``--joints``) or only its design
    angle was (``--angle``).
    """
    joints = [int(j) for j in pts.get("design_angle_joints", [])]
    if lock not in joints:
        fix = (
            f"the run locked joint {lock} only at other angles (--angle); rerun ftrobot failure "
            "without --angle (the default grid has the design angle) or with the design angle "
            "among the --angle values"
            if lock in locked
            else f"run ftrobot failure with joint {lock} in --joints"
        )
        raise InvalidOptionError(
            f"{source} holds the design-angle failures of joints {joints}, not joint {lock}; " + fix
        )
    try:
        kept = np.array([lock in row for row in pts["survives_r"]], dtype=bool)
        six = pts.get("survives_6d")
        kept_6d = reach.copy() if six is None else np.array([lock in r for r in six], dtype=bool)
    except TypeError as e:
        raise FileFormatError(f"{source}: malformed survives lists: {e}") from e
    if len(kept) != count or len(kept_6d) != count:
        raise FileFormatError(f"{source}: survives lists do not match the {count} positions")
    return kept, (kept_6d & reach)[kept]


def colormap(cmap: str) -> Any:
    """The matplotlib colour map named ``cmap``.

    Raises:
        InvalidOptionError: Unknown colour map.
    """
    import matplotlib

    try:
        return matplotlib.colormaps[cmap]
    except KeyError as e:
        raise InvalidOptionError(f"unknown matplotlib colour map {cmap!r}") from e


def point_colors(ws: WorkspacePoints, cmap: str = "viridis") -> tuple[FloatArray, float]:
    """RGB colours of the points by K (0 to the largest K), grey where not reachable in 6-D.

    Args:
        ws: The workspace points.
        cmap: A matplotlib colour map name.

    Returns:
        ``N x 3`` colours in [0, 1] and the K at the top of the colour map.

    Raises:
        InvalidOptionError: Unknown colour map.
    """
    finite = np.isfinite(ws.k)
    vmax = float(ws.k[finite].max()) if finite.any() and ws.k[finite].max() > 0 else 1.0
    scaled = np.clip(np.where(finite, ws.k, 0.0) / vmax, 0.0, 1.0)
    colors = np.asarray(colormap(cmap)(scaled))[:, :3]
    # Grey: not reachable in 6-D, or K unknown (null: pose IK from the design point failed).
    colors[~ws.reachable_6d | ~finite] = UNREACHABLE_GREY
    return colors, vmax


def default_point_size(position: FloatArray, min_span: float) -> float:
    """A point size from the points' spacing: 0.3 x the cube root of volume per point [m].

    Args:
        position: Points, ``N x 3`` [m].
        min_span: Smallest extent counted along each axis [m] (for flat clouds).
    """
    span = np.ptp(position, axis=0) if len(position) else np.ones(3)
    volume = float(np.prod(np.maximum(span, min_span)))
    return float(0.3 * (volume / max(len(position), 1)) ** (1 / 3))
