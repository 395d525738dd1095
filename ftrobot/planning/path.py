"""Task paths: waypoints read from CSV or generated (lines, circles), and their resampling.

A task is a list of waypoints ``x_0 .. x_N`` in the base frame of the arm:
poses (6-D: a position [m] and a rotation) or positions (3-D). A path file
holds one waypoint a line, ``x,y,z`` or ``x,y,z,qw,qx,qy,qz`` (metres, a unit
quaternion, scalar first), with an optional header line. :func:`resample`
makes consecutive waypoints close: each segment is cut into the fewest equal
pieces whose translation is at most ``spacing_m`` and whose rotation angle is
at most ``spacing_deg`` (positions interpolated linearly, rotations along the
geodesic, ``R_a exp(t log(R_a^T R_b))``).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray

PathTask = Literal["pose", "position"]

#: Default resampling: 1 cm and 2 degrees between consecutive waypoints.
DEFAULT_SPACING: tuple[float, float] = (0.01, 2.0)
#: Most waypoints a resampled path may have (a guard against a spacing far too fine).
MAX_WAYPOINTS = 20_000
#: A quaternion is unit when its norm is within this of 1 (it is then normalised):
#: six decimals a component are enough.
UNIT_TOL = 1e-5


@dataclass(frozen=True)
class TaskPath:
    """Waypoints of a task in the arm's base frame.

    Attributes:
        task: ``"pose"`` (6-D) or ``"position"`` (3-D).
        positions: ``(N + 1) x 3`` positions [m].
        rotations: ``(N + 1) x 3 x 3`` rotations (identity rows for a position task,
            which ignores them).
    """

    task: PathTask
    positions: FloatArray
    rotations: FloatArray

    def __post_init__(self) -> None:
        if self.task not in ("pose", "position"):
            raise InvalidOptionError(f"task must be 'pose' or 'position', got {self.task!r}")
        p, r = self.positions, self.rotations
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1 or r.shape != (p.shape[0], 3, 3):
            raise InvalidOptionError(
                f"a path is N x 3 positions and N x 3 x 3 rotations; got {p.shape}, {r.shape}"
            )
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            raise InvalidOptionError("a path's waypoints must be finite numbers")

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def rows(self) -> list[list[float]]:
        """One JSON row per waypoint: ``[x, y, z, qw, qx, qy, qz]`` (pose) or ``[x, y, z]``."""
        out = []
        for p, r in zip(self.positions, self.rotations, strict=True):
            row = [float(v) for v in p]
            if self.task == "pose":
                row += [float(v) for v in quaternion_of(r)]
            out.append(row)
        return out

    def segment_sizes(self) -> tuple[FloatArray, FloatArray]:
        """Translation [m] and rotation angle [rad] of each of the ``N`` segments."""
        dp = np.linalg.norm(np.diff(self.positions, axis=0), axis=1)
        angles = np.array(
            [
                float(np.linalg.norm(pin.log3(a.T @ b)))
                for a, b in zip(self.rotations[:-1], self.rotations[1:], strict=True)
            ]
        )
        return dp, angles


def rotation_of(quaternion: ArrayLike) -> FloatArray:
    """The rotation matrix of a unit quaternion ``(qw, qx, qy, qz)``."""
    w, x, y, z = (float(v) for v in np.asarray(quaternion, dtype=float))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_of(rotation: ArrayLike) -> FloatArray:
    """The unit quaternion ``(qw, qx, qy, qz)`` of a rotation matrix, ``qw >= 0``."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    out = np.array([q.w, q.x, q.y, q.z])
    return -out if out[0] < 0 else out


def make_path(task: PathTask, positions: ArrayLike, rotations: ArrayLike | None = None) -> TaskPath:
    """A :class:`TaskPath` from positions [m] and, for a pose task, rotations."""
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(positions, dtype=float)))
    if rotations is None:
        if task == "pose":
            raise InvalidOptionError("a pose path needs a rotation per waypoint")
        r = np.broadcast_to(np.eye(3), (p.shape[0], 3, 3)).copy()
    else:
        r = np.ascontiguousarray(np.asarray(rotations, dtype=float).reshape(-1, 3, 3))
    return TaskPath(task, p, r)


def _numbers(cells: list[str], line: int, where: str) -> list[float] | None:
    try:
        values = [float(c) for c in cells]
    except ValueError:
        return None
    if not all(math.isfinite(v) for v in values):
        raise FileFormatError(
            f"{where} line {line}: {','.join(cells)!r} holds NaN or inf; give finite numbers"
        )
    return values


def parse_path_csv(text: str, task: PathTask, where: str = "the path") -> TaskPath:
    """Waypoints from CSV text: ``x,y,z`` or ``x,y,z,qw,qx,qy,qz`` a line, one optional header.

    A pose task needs the quaternion on every line; a position task takes
    either form and ignores the quaternion. Blank lines are skipped.

    Raises:
        FileFormatError: No waypoint, a line of another width, a cell that is
            not a number (other than on the first line, the header), NaN or
            inf, or a quaternion that is not unit (named by line).
    """
    positions: list[list[float]] = []
    rotations: list[FloatArray] = []
    width: int | None = None
    for number, cells in enumerate(csv.reader(io.StringIO(text)), start=1):
        cells = [c.strip() for c in cells]
        if not cells or all(not c for c in cells):
            continue
        values = _numbers(cells, number, where)
        if values is None:
            if number == 1:
                continue  # the header
            raise FileFormatError(f"{where} line {number}: {','.join(cells)!r} is not numbers")
        if len(values) not in (3, 7) or (width is not None and len(values) != width):
            raise FileFormatError(
                f"{where} line {number}: {len(values)} numbers; each line is x,y,z or "
                "x,y,z,qw,qx,qy,qz (metres, a unit quaternion), the same on every line"
            )
        width = len(values)
        if task == "pose" and width != 7:
            raise FileFormatError(
                f"{where} line {number}: a pose task needs x,y,z,qw,qx,qy,qz on every line "
                "(or use --task position)"
            )
        positions.append(values[:3])
        if width == 7:
            quat = np.array(values[3:])
            norm = float(np.linalg.norm(quat))
            if abs(norm - 1.0) > UNIT_TOL:
                raise FileFormatError(
                    f"{where} line {number}: the quaternion has norm {norm:.6g}, not 1"
                )
            rotations.append(rotation_of(quat / norm))
        else:
            rotations.append(np.eye(3))
    if not positions:
        raise FileFormatError(f"{where} holds no waypoint (one x,y,z[,qw,qx,qy,qz] a line)")
    return make_path(task, positions, np.array(rotations))


def read_path_csv(path: str | Path, task: PathTask) -> TaskPath:
    """:func:`parse_path_csv` of a file.

    Raises:
        FileFormatError: The file cannot be read, or as :func:`parse_path_csv`.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f"cannot read path file {path}: {e}") from e
    return parse_path_csv(text, task, where=f"path file {path}")


def line_path(
    task: PathTask, start: ArrayLike, end: ArrayLike, rotation: ArrayLike | None = None
) -> TaskPath:
    """The straight segment from ``start`` to ``end`` [m] at a fixed ``rotation``."""
    r = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    return make_path(task, np.array([start, end], dtype=float), np.array([r, r]))


def circle_path(
    task: PathTask,
    center: ArrayLike,
    radius: float,
    normal: ArrayLike = (0.0, 0.0, 1.0),
    rotation: ArrayLike | None = None,
    pieces: int = 8,
) -> TaskPath:
    """A full circle of ``radius`` [m] about ``center`` in the plane normal to ``normal``.

    It starts and ends at ``center + radius u`` with ``u`` the unit vector of
    the plane nearest the base ``x`` axis (``y`` if the normal is along ``x``),
    runs anticlockwise about ``normal`` and keeps a fixed ``rotation``;
    ``pieces`` corners, refined by :func:`resample`.
    """
    c = np.asarray(center, dtype=float)
    nz = np.asarray(normal, dtype=float)
    if not (radius > 0 and math.isfinite(radius)) or not float(np.linalg.norm(nz)) > 0:
        raise InvalidOptionError("a circle needs a radius > 0 m and a normal that is not zero")
    nz = nz / np.linalg.norm(nz)
    ref = np.array([1.0, 0.0, 0.0]) if abs(nz[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = ref - nz * float(ref @ nz)
    u /= np.linalg.norm(u)
    v = np.cross(nz, u)
    t = np.linspace(0.0, 2 * math.pi, pieces + 1)
    pts = c + radius * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    r = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    return make_path(task, pts, np.broadcast_to(r, (len(t), 3, 3)))


def resample(path: TaskPath, spacing_m: float, spacing_deg: float) -> TaskPath:
    """Cut each segment into the fewest equal pieces within ``spacing_m`` [m] and ``spacing_deg``.

    The given waypoints are kept; a circle's corners, for instance, are
    joined by chords (give more corners for a rounder circle). Rotations are
    ignored in a position task.

    Raises:
        InvalidOptionError: A spacing that is not positive, or one so fine
            that the path would have more than :data:`MAX_WAYPOINTS` waypoints.
    """
    if not (spacing_m > 0 and spacing_deg > 0) or not all(
        math.isfinite(v) for v in (spacing_m, spacing_deg)
    ):
        raise InvalidOptionError("--spacing takes two numbers above 0: metres and degrees")
    dp, angles = path.segment_sizes()
    if path.task == "position":
        angles = np.zeros_like(angles)
    pieces = np.maximum(
        1, np.ceil(np.maximum(dp / spacing_m, np.degrees(angles) / spacing_deg) - 1e-9)
    ).astype(int)
    total = int(pieces.sum()) + 1
    if total > MAX_WAYPOINTS:
        raise InvalidOptionError(
            f"--spacing {spacing_m:g},{spacing_deg:g} gives {total} waypoints, more than "
            f"{MAX_WAYPOINTS}; give a coarser spacing"
        )
    positions = [path.positions[0]]
    rotations = [path.rotations[0]]
    for i, count in enumerate(pieces):
        a, b = path.rotations[i], path.rotations[i + 1]
        w = pin.log3(a.T @ b)
        for j in range(1, count + 1):
            t = j / count
            positions.append(path.positions[i] + t * (path.positions[i + 1] - path.positions[i]))
            rotations.append(b if j == count else a @ pin.exp3(t * w))
    return make_path(path.task, np.array(positions), np.array(rotations))
