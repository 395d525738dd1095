"""Revolute Jacobian columns from three angles each, realizable by construction.

A revolute joint's column ``[v; w]`` (Section II) has a unit angular part,
``|w| = 1``, and a linear part perpendicular to it, ``v . w = 0``; at a length
scale ``L`` [m] (the distance from the joint's axis to the tool point) also
``|v| = L``. Three angles give every such column:

.. math::

    w &= (\\sin\\theta\\cos\\varphi,\\ \\sin\\theta\\sin\\varphi,\\ \\cos\\theta), \\\\
    u_1 &= \\partial w / \\partial\\theta
         = (\\cos\\theta\\cos\\varphi,\\ \\cos\\theta\\sin\\varphi,\\ -\\sin\\theta),
    \\qquad u_2 = (-\\sin\\varphi,\\ \\cos\\varphi,\\ 0), \\\\
    v &= L\\,(\\cos a\\, u_1 + \\sin a\\, u_2),

with ``(w, u_1, u_2)`` orthonormal for every ``theta``, ``phi``: the three
conditions hold to round-off for any angles, so an optimiser over the angles
needs no realizability constraints. The map is singular only at the poles
``w = +-e_z`` (``sin theta = 0``), where ``phi`` and ``a`` turn the same circle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import InvalidJacobianError, InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray, as_spatial_jacobian


@dataclass(frozen=True)
class RevoluteResiduals:
    """How far each column of a 6 x n Jacobian is from a revolute column at length ``L``.

    Attributes:
        norm: ``| |w_i| - 1 |`` per column.
        orthogonality: ``|w_i . v_i|`` per column [m].
        length: ``| |v_i| - L |`` per column [m].
    """

    norm: FloatArray
    orthogonality: FloatArray
    length: FloatArray

    @property
    def max_residual(self) -> float:
        """The largest of the three residuals over all columns."""
        return float(max(self.norm.max(), self.orthogonality.max(), self.length.max()))


def check_length(length: float) -> float:
    """Validate a length scale ``L`` [m]: finite and positive.

    Raises:
        InvalidOptionError: Not a finite number > 0.
    """
    try:
        value = float(length)
    except (TypeError, ValueError) as e:
        raise InvalidOptionError(
            f"the length scale must be a number in metres, got {length!r}"
        ) from e
    if not np.isfinite(value) or value <= 0.0:
        raise InvalidOptionError(
            f"the length scale |v_i| must be a finite length > 0 [m] (1 for Eq. (5)-(6)), "
            f"got {length!r}"
        )
    return value


def revolute_columns(angles: ArrayLike, length: float = 1.0) -> FloatArray:
    """The 6 x k Jacobian ``[v; w]`` of k revolute columns from their angles.

    Args:
        angles: ``k x 3`` rows ``(theta, phi, a)`` [rad], as in the module docstring.
        length: The length scale ``L = |v_i|`` [m].

    Returns:
        The ``6 x k`` columns, ``v`` on top.

    Raises:
        InvalidOptionError: ``angles`` is not ``k x 3`` and finite, or ``length <= 0``.
    """
    return revolute_columns_and_derivatives(angles, length)[0]


def revolute_columns_and_derivatives(
    angles: ArrayLike, length: float = 1.0
) -> tuple[FloatArray, FloatArray]:
    """The columns of :func:`revolute_columns` and their derivatives by the angles.

    Args:
        angles: ``k x 3`` rows ``(theta, phi, a)`` [rad].
        length: The length scale ``L`` [m].

    Returns:
        ``(J, dJ)``: the ``6 x k`` columns and ``dJ[i, p]``, the derivative of
        column ``i`` by its angle ``p`` (``k x 3 x 6``) [per rad]. Column ``i``
        depends only on its own three angles.

    Raises:
        InvalidOptionError: ``angles`` is not ``k x 3`` and finite, or ``length <= 0``.
    """
    scale = check_length(length)
    x = np.asarray(angles, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or not np.all(np.isfinite(x)):
        raise InvalidOptionError(
            f"column angles must be a finite k x 3 array of (theta, phi, a) [rad], "
            f"got shape {x.shape}"
        )
    st, ct = np.sin(x[:, 0])[:, None], np.cos(x[:, 0])[:, None]
    sp, cp = np.sin(x[:, 1]), np.cos(x[:, 1])
    sa, ca = np.sin(x[:, 2])[:, None], np.cos(x[:, 2])[:, None]
    w = np.column_stack([st[:, 0] * cp, st[:, 0] * sp, ct[:, 0]])
    u1 = np.column_stack([ct[:, 0] * cp, ct[:, 0] * sp, -st[:, 0]])
    u2 = np.column_stack([-sp, cp, np.zeros_like(sp)])
    v = scale * (ca * u1 + sa * u2)
    # dw/dtheta = u1, dw/dphi = sin(theta) u2; du1/dtheta = -w, du1/dphi = cos(theta) u2;
    # du2/dphi = -(sin(theta) w + cos(theta) u1).
    dw = np.stack([u1, st * u2, np.zeros_like(u1)], axis=1)
    dv = scale * np.stack(
        [-ca * w, ca * ct * u2 - sa * (st * w + ct * u1), -sa * u1 + ca * u2], axis=1
    )
    return np.vstack([v.T, w.T]), np.concatenate([dv, dw], axis=2)


def column_angles(jacobian: ArrayLike) -> FloatArray:
    """The angles ``(theta, phi, a)`` [rad] of each revolute column of a 6 x k Jacobian.

    The inverse of :func:`revolute_columns` (with ``L = |v_i|``): ``theta =
    acos(w_z)``, ``phi = atan2(w_y, w_x)``, ``a = atan2(v . u_2, v . u_1)``.

    Raises:
        InvalidJacobianError: Not 6 x k, or a column with ``w = 0``.
    """
    j = np.asarray(jacobian, dtype=float)
    if j.ndim != 2 or j.shape[0] != 6 or j.shape[1] == 0 or not np.all(np.isfinite(j)):
        raise InvalidJacobianError(
            f"column_angles needs a finite 6 x k Jacobian [v; w], got shape {j.shape}"
        )
    v, w = j[:3].T, j[3:].T
    wn = np.linalg.norm(w, axis=1)
    if np.any(wn == 0.0):
        c = int(np.flatnonzero(wn == 0.0)[0]) + 1
        raise InvalidJacobianError(f"column {c} has w = 0: not a revolute joint's column")
    w = w / wn[:, None]
    theta = np.arccos(np.clip(w[:, 2], -1.0, 1.0))
    phi = np.arctan2(w[:, 1], w[:, 0])
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi), np.cos(phi)
    u1 = np.column_stack([ct * cp, ct * sp, -st])
    u2 = np.column_stack([-sp, cp, np.zeros_like(sp)])
    a = np.arctan2(np.einsum("ij,ij->i", v, u2), np.einsum("ij,ij->i", v, u1))
    return np.column_stack([theta, phi, a])


def revolute_residuals(jacobian: ArrayLike, length: float = 1.0) -> RevoluteResiduals:
    """Per-column residuals of ``|w_i| = 1``, ``w_i . v_i = 0`` and ``|v_i| = L``.

    Args:
        jacobian: A 6 x n Jacobian ``[v; w]``.
        length: The length scale ``L`` [m].

    Raises:
        InvalidJacobianError: Not a 6 x n Jacobian with n > 6.
        InvalidOptionError: ``length <= 0``.
    """
    scale = check_length(length)
    j = as_spatial_jacobian(jacobian)
    v, w = j[:3], j[3:]
    return RevoluteResiduals(
        norm=np.abs(np.linalg.norm(w, axis=0) - 1.0),
        orthogonality=np.abs(np.einsum("ij,ij->j", v, w)),
        length=np.abs(np.linalg.norm(v, axis=0) - scale),
    )
