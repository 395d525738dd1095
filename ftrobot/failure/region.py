"""A region that must be failure tolerant (``ftrobot limits --objective region``).

The region file is a CSV, one point a line, in the robot's base frame:

* ``x,y,z`` [m]: positions (the 3-D task only), or
* ``x,y,z,qw,qx,qy,qz``: poses, the orientation a quaternion (any norm > 0,
  normalised here); its positions serve the 3-D task too.

Blank lines and lines starting with ``#`` are skipped, and so is a first line
of column names. With the region's points ``X`` the search maximises

.. math:: \\rho(B) = \\frac{|X \\cap FTW(B)|}{|X|}

and says whether it reaches 1. The evaluators are those of the sampled
workspace on the region's points instead of random samples: the traced loops
of each pose (:mod:`ftrobot.failure.loop_points`, every converged attempt of
the design point, the position solution and ``R`` random restarts), and the
position IK of the arm and of each locked arm on the lock grid (the design
point, then the restarts) with the box-clamped IK of
:class:`~ftrobot.failure.position_ftw.PositionFTW`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.failure.grid import lock_angles
from ftrobot.failure.loop_points import (
    LoopPoints,
    point_arrays,
    point_params,
    point_samples,
)
from ftrobot.failure.pose_ftw import PoseFTW
from ftrobot.failure.position_ftw import PositionFTW
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.kinematics.self_motion import TraceOptions
from ftrobot.workspace.classify import ASK_ALL, POSE_ANY, Samples
from ftrobot.workspace.options import RESTART_IK
from ftrobot.workspace.sampling import quaternion_to_matrix

#: Most points of a region file.
MAX_REGION_POINTS = 100_000


@dataclass(frozen=True)
class Region:
    """The points of a region file.

    Attributes:
        path: The file.
        positions: ``k x 3`` [m].
        rotations: ``k x 3 x 3`` (``None``: a file of positions).
    """

    path: Path
    positions: np.ndarray
    rotations: np.ndarray | None

    @property
    def size(self) -> int:
        """Number of points."""
        return int(self.positions.shape[0])


def read_region(path: str | Path) -> Region:
    """Read and check a region file (module docstring).

    Raises:
        FileFormatError: Missing or unreadable, empty, a line that is not 3 or 7
            finite numbers, lines of both kinds, a zero quaternion, too many points.
    """
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise FileFormatError(f"cannot read the region file {file}: {e}") from e
    rows: list[list[float]] = []
    first = True
    for number, line in enumerate(text.splitlines(), start=1):
        item = line.strip()
        if not item or item.startswith("#"):
            continue
        parts = [p.strip() for p in item.split(",")]
        try:
            values = [float(p) for p in parts]
        except ValueError as e:
            if first and any(c.isalpha() for c in item):
                first = False
                continue  # a line of column names
            raise FileFormatError(
                f"region file {file}, line {number}: not numbers ({item[:60]!r})"
            ) from e
        first = False
        if len(values) not in (3, 7):
            raise FileFormatError(
                f"region file {file}, line {number}: {len(values)} columns; give x,y,z or "
                "x,y,z,qw,qx,qy,qz"
            )
        if not all(math.isfinite(v) for v in values):
            raise FileFormatError(f"region file {file}, line {number}: a number is not finite")
        if rows and len(values) != len(rows[0]):
            raise FileFormatError(
                f"region file {file}, line {number}: {len(values)} columns where the first "
                f"point has {len(rows[0])}; give positions or poses, not both"
            )
        if len(values) == 7 and math.hypot(*values[3:]) <= 1e-12:
            raise FileFormatError(f"region file {file}, line {number}: the quaternion is zero")
        rows.append(values)
        if len(rows) > MAX_REGION_POINTS:
            raise FileFormatError(f"region file {file}: more than {MAX_REGION_POINTS} points")
    if not rows:
        raise FileFormatError(f"region file {file} holds no points")
    data = np.array(rows, float)
    rotations = None
    if data.shape[1] == 7:
        quat = data[:, 3:] / np.linalg.norm(data[:, 3:], axis=1, keepdims=True)
        rotations = quaternion_to_matrix(np.ascontiguousarray(quat))
    return Region(file, np.ascontiguousarray(data[:, :3]), rotations)


def check_region(region: Region, r_max: float, task: str) -> None:
    """Refuse a region outside the ``R_max`` sphere, or without poses for the 6-D task.

    Raises:
        InvalidOptionError: A point farther than ``R_max`` from the base, or a
            file of positions for the pose task.
    """
    if task == "pose" and region.rotations is None:
        raise InvalidOptionError(
            f"the region file {region.path} holds positions; the 6-D task needs poses "
            "x,y,z,qw,qx,qy,qz (or --task position)"
        )
    dist = np.linalg.norm(region.positions, axis=1)
    far = np.flatnonzero(dist > r_max)
    if far.size:
        k = int(far[0])
        raise InvalidOptionError(
            f"point {k + 1} of the region file {region.path} is {dist[k]:.4g} m from the base, "
            f"beyond R_max = {r_max:.4g} m: no configuration reaches it"
        )


def _restarts(arm: ArmModel, count: int, restarts: int, seed: int) -> np.ndarray:
    """``count x restarts x n`` configurations uniform in the physical ranges (one stream)."""
    rng = np.random.default_rng([seed, 2027])
    return rng.uniform(arm.lower, arm.upper, size=(count, restarts, arm.n))


def region_pose_ftw(
    arm: ArmModel,
    region: Region,
    restarts: int,
    seed: int,
    points: int,
    ik: IKOptions | None = None,
) -> PoseFTW:
    """The 6-D evaluator of the region's poses: their traced loops.

    Raises:
        InvalidOptionError: The region has no poses.
    """
    if region.rotations is None:
        raise InvalidOptionError("the 6-D task needs a region of poses")
    engine = BatchEngine(arm, ik)
    c = engine.chain
    n, k = arm.n, region.size
    rest = _restarts(arm, k, restarts, seed)
    samples = Samples(
        region.positions, np.ascontiguousarray(region.rotations), rest, np.full(k, ASK_ALL, np.int8)
    )
    loops = restarts + 1
    lo, hi, q, count, recorded, stop = point_arrays(k, loops, points, n)
    point_samples(
        samples,
        c.arrays,
        np.asarray(arm.design_q, float),
        engine.options.params(engine.length_scale),
        RESTART_IK.params(engine.length_scale),
        task_rows_of("pose"),
        np.full(k, POSE_ANY, np.int64),
        point_params(TraceOptions(), engine.length_scale),
        lo,
        hi,
        q,
        count,
        recorded,
        stop,
    )
    rows, slots = np.nonzero(stop != tk.NOT_TRACED)
    traced = LoopPoints(
        k,
        rows.astype(np.int64),
        q[rows, slots],
        count[rows, slots],
        recorded[rows, slots],
        lo[rows, slots],
        hi[rows, slots],
        stop[rows, slots],
        0.0,
    )
    return PoseFTW(arm, traced)


def region_position_ftw(
    arm: ArmModel,
    region: Region,
    restarts: int,
    seed: int,
    angle_count: int,
    ik: IKOptions | None = None,
) -> PositionFTW:
    """The 3-D evaluator of the region's positions: IK before, and after each grid lock."""
    ik_opts = ik or IKOptions()
    rest = _restarts(arm, region.size, restarts, seed)
    p = region.positions

    def reached(model: ArmModel, starts: np.ndarray) -> np.ndarray:
        design = BatchEngine(model, ik_opts)
        again = BatchEngine(model, RESTART_IK, design.length_scale)
        out = design.ik(p, q0=model.design_q, mode="position").success.copy()
        for r in range(starts.shape[1]):
            todo = np.flatnonzero(~out)
            if todo.size == 0:
                break
            res = again.ik(p[todo], q0=starts[todo, r], mode="position")
            out[todo[res.success]] = True
        return out

    before = reached(arm, rest)
    angles, reach = [], []
    for joint in range(1, arm.n + 1):
        grid, _ = lock_angles(arm, joint, angle_count)
        rows = []
        for theta in grid:
            locked = arm.locked(joint, theta)
            rows.append(reached(locked, np.delete(rest, joint - 1, axis=2)) & before)
        angles.append(np.array(grid))
        reach.append(np.array(rows))
    return PositionFTW.of_points(arm, before, angles, reach, p, rest, ik_opts, RESTART_IK)


__all__ = [
    "MAX_REGION_POINTS",
    "Region",
    "check_region",
    "read_region",
    "region_pose_ftw",
    "region_position_ftw",
]
