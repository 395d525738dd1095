"""Synthesis: from a desired spatial Jacobian to joint axes and a DH table.

The Jacobian is taken at the tool point, which sits at the origin of the
Jacobian's frame. A revolute column ``[v_i; w_i]`` with ``|w_i| = 1`` and
``v_i . w_i = 0`` is produced by an axis of direction ``w_i`` through the point
``p_i = w_i x v_i``, the point of the axis closest to the tool point (then
``v_i = w_i x (0 - p_i)``). Consecutive axes give the common normals, and those
the standard DH table of Table I.

Conventions (those of Table I):

* ``z_{i-1}`` is axis ``i`` with the sign of ``w_i``; ``a_i >= 0`` and ``x_i``
  points along the common normal from axis ``i`` to axis ``i+1``.
* Frame 0 has its origin at the foot of the first common normal on axis 1 and
  ``x_0 = x_1``, so ``d_1 = 0`` and ``theta_1 = 0``.
* The last row ends at the tool frame: ``z_n`` along the last axis
  (``alpha_n = 0``), ``x_n`` from the last axis to the tool point, so ``a_n``
  is that distance, and the tool frame's origin is the tool point.

Degenerate geometry gets these documented choices, never a crash:

* **Intersecting** consecutive axes: ``a_i = 0`` and ``x_i`` is
  ``z_{i-1} x z_i`` normalized (so ``0 < alpha_i < pi``).
* **Parallel** consecutive axes: the common normal is not unique; the one
  through the origin of frame ``i-1`` is taken (``d_i = 0``); for the first
  pair, the one through the point of axis 1 nearest the tool point.
* **Coincident** consecutive axes: ``a_i = 0``, ``x_i = x_{i-1}``.
* **Tool point on the last axis**: ``a_n = 0`` and ``x_n = x_{n-1}``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.design.dh import DHRow, DHTable
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray, as_spatial_jacobian, format_order, parse_order
from ftrobot.jacobian.realizability import REALIZABLE_TOL, check_realizable, project_realizable

_PARALLEL_TOL = 1e-9


@dataclass(frozen=True)
class Synthesis:
    """A robot synthesized from a Jacobian in a given column order.

    Attributes:
        order: 1-based column order used (``(1, ..., n)`` is the identity).
        jacobian_requested: The input Jacobian with its columns reordered.
        jacobian: The realizable Jacobian actually built (after projection),
            in the Jacobian's frame; equal to the robot's Jacobian at the
            design angles at the tool point.
        axis_points: ``n x 3`` point of each joint axis nearest the tool point.
        axis_directions: ``n x 3`` unit direction of each axis.
        frames: ``(n+1) x 4 x 4`` DH frames 0..n in the Jacobian's frame.
        dh: The standard DH table with the design angles.
        projection_change: Largest entry change made by the projection (0 if none).
    """

    order: tuple[int, ...]
    jacobian_requested: FloatArray
    jacobian: FloatArray
    axis_points: FloatArray
    axis_directions: FloatArray
    frames: FloatArray
    dh: DHTable
    projection_change: float

    @property
    def order_string(self) -> str:
        """The order as a string such as ``"7642315"``."""
        return format_order(self.order)

    @property
    def base_in_task(self) -> FloatArray:
        """Pose of DH frame 0 (the URDF base) in the Jacobian's frame, 4 x 4."""
        return self.frames[0]

    def common_normals(self) -> list[tuple[FloatArray, FloatArray]]:
        """Feet ``(on axis i, on axis i+1)`` of the common normals, in the Jacobian's frame."""
        out = []
        for i in range(1, self.dh.n):
            foot_next = self.frames[i][:3, 3]
            foot_here = foot_next - self.dh.rows[i - 1].a * self.frames[i][:3, 0]
            out.append((foot_here, foot_next))
        return out


def joint_axes(jacobian: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Axis lines of a realizable Jacobian: points ``w_i x v_i`` and directions ``w_i``."""
    j = as_spatial_jacobian(jacobian)
    v, w = j[:3].T, j[3:].T
    w = w / np.linalg.norm(w, axis=1, keepdims=True)
    return np.cross(w, v), w


def _project_on_line(point: FloatArray, p: FloatArray, u: FloatArray) -> FloatArray:
    return p + float((point - p) @ u) * u


def _any_perpendicular(u: FloatArray) -> FloatArray:
    trial = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = trial - float(trial @ u) * u
    return x / np.linalg.norm(x)


def _common_normal(
    p1: FloatArray,
    u1: FloatArray,
    p2: FloatArray,
    u2: FloatArray,
    reference: FloatArray,
    x_prev: FloatArray | None,
    length_tol: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Feet on line 1 and line 2 and the unit normal direction x (from 1 to 2)."""
    c = np.cross(u1, u2)
    cn = float(np.linalg.norm(c))
    if cn > _PARALLEL_TOL:
        dp = p2 - p1
        t1 = float(np.cross(dp, u2) @ c) / cn**2
        t2 = float(np.cross(dp, u1) @ c) / cn**2
        f1, f2 = p1 + t1 * u1, p2 + t2 * u2
        dist = float(np.linalg.norm(f2 - f1))
        if dist > length_tol:
            return f1, f2, (f2 - f1) / dist
        mid = 0.5 * (f1 + f2)
        return mid, mid, c / cn  # intersecting axes
    f1 = _project_on_line(reference, p1, u1)  # parallel axes
    f2 = _project_on_line(f1, p2, u2)
    dist = float(np.linalg.norm(f2 - f1))
    if dist > length_tol:
        return f1, f2, (f2 - f1) / dist
    x = x_prev if x_prev is not None else _any_perpendicular(u1)  # coincident axes
    return f1, f1, x


def _frame(x: FloatArray, z: FloatArray, origin: FloatArray) -> FloatArray:
    t = np.eye(4)
    t[:3, 0], t[:3, 1], t[:3, 2], t[:3, 3] = x, np.cross(z, x), z, origin
    return t


def _angle_about(a: FloatArray, b: FloatArray, axis: FloatArray) -> float:
    return math.atan2(float(np.cross(a, b) @ axis), float(a @ b))


def synthesize(
    jacobian: ArrayLike,
    order: str | Sequence[int] | None = None,
    *,
    realize: Literal["check", "project"] = "project",
    tol: float = 0.02,
) -> Synthesis:
    """Synthesize joint axes and a standard DH table from a 6 x n Jacobian.

    Args:
        jacobian: Desired 6 x n Jacobian ``[v; w]`` at the tool point.
        order: Column order (e.g. ``"7642315"``); identity when omitted.
        realize: ``"check"`` requires every column realizable to
            :data:`~ftrobot.jacobian.realizability.REALIZABLE_TOL`; ``"project"``
            (default) projects columns within ``tol`` of realizable with
            :func:`~ftrobot.jacobian.realizability.project_realizable` and rejects the
            others. Eq. (6)'s printed digits need the projection.
        tol: Largest residual that ``"project"`` accepts.

    Raises:
        InvalidJacobianError: Malformed Jacobian.
        InvalidOrderError: ``order`` is not a permutation of ``1..n``.
        NotRealizableError: A column is not (nearly) a revolute column.
    """
    j = as_spatial_jacobian(jacobian)
    n = j.shape[1]
    perm = parse_order(order, n) if order is not None else tuple(range(1, n + 1))
    requested = j[:, [p - 1 for p in perm]]
    if realize == "check":
        built = check_realizable(requested)
    elif realize == "project":
        check_realizable(requested, tol=tol)
        built = project_realizable(requested)
    else:
        raise InvalidOptionError(f"realize must be 'check' or 'project', got {realize!r}")
    points, dirs = joint_axes(built)
    scale = max(1.0, float(np.abs(points).max()))
    length_tol = 1e-9 * scale
    tool = np.zeros(3)

    frames = np.empty((n + 1, 4, 4))
    x_prev: FloatArray | None = None
    reference = _project_on_line(tool, points[0], dirs[0])
    for i in range(1, n):  # frame i: z along axis i+1, x along normal (axis i -> i+1)
        f1, f2, x = _common_normal(
            points[i - 1], dirs[i - 1], points[i], dirs[i], reference, x_prev, length_tol
        )
        if i == 1:
            frames[0] = _frame(x, dirs[0], f1)
        frames[i] = _frame(x, dirs[i], f2)
        x_prev, reference = x, f2
    foot = _project_on_line(tool, points[-1], dirs[-1])
    dist = float(np.linalg.norm(tool - foot))
    x_tool = (tool - foot) / dist if dist > length_tol else frames[n - 1][:3, 0]
    if n == 1:
        frames[0] = _frame(x_tool, dirs[0], foot)
    frames[n] = _frame(x_tool, dirs[-1], tool)

    rows = []
    for i in range(1, n + 1):
        prev, cur = frames[i - 1], frames[i]
        z0, x0, o0 = prev[:3, 2], prev[:3, 0], prev[:3, 3]
        z1, x1, o1 = cur[:3, 2], cur[:3, 0], cur[:3, 3]
        first = i == 1 and n > 1  # frame 0 is built with d_1 = 0 and x_0 = x_1
        rows.append(
            DHRow(
                alpha=_angle_about(z0, z1, x1),
                a=float((o1 - o0) @ x1),
                d=0.0 if first else float((o1 - o0) @ z0),
                theta=0.0 if first else _angle_about(x0, x1, z0),
            )
        )
    return Synthesis(
        order=perm,
        jacobian_requested=requested,
        jacobian=built,
        axis_points=points,
        axis_directions=dirs,
        frames=frames,
        dh=DHTable(tuple(rows)),
        projection_change=float(np.abs(built - requested).max()),
    )


__all__ = ["REALIZABLE_TOL", "Synthesis", "joint_axes", "synthesize"]
