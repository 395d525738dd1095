"""Realizability of a spatial Jacobian by revolute joints.

A column ``[v; w]`` of a revolute joint has a unit angular part, ``|w| = 1``,
and a linear part perpendicular to it, ``v . w = 0`` (Section II): the tool
point moves on a circle about the joint axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import NotRealizableError
from ftrobot.jacobian.matrix import FloatArray, as_spatial_jacobian

#: Default tolerance on the residuals for a column to count as realizable.
REALIZABLE_TOL = 1e-6


@dataclass(frozen=True)
class Realizability:
    """Per-column realizability residuals.

    Attributes:
        norm_residual: ``| |w_i| - 1 |`` per column.
        orthogonality_residual: ``|v_i . w_i| / |w_i|`` per column.
    """

    norm_residual: FloatArray
    orthogonality_residual: FloatArray

    @property
    def max_residual(self) -> float:
        """The largest residual over all columns and both conditions."""
        return float(max(self.norm_residual.max(), self.orthogonality_residual.max()))

    def is_realizable(self, tol: float = REALIZABLE_TOL) -> bool:
        """True when every residual is at most ``tol``."""
        return self.max_residual <= tol


def realizability(jacobian: ArrayLike) -> Realizability:
    """Residuals of the revolute-joint conditions for each column of a 6 x n J."""
    j = as_spatial_jacobian(jacobian)
    v, w = j[:3], j[3:]
    wn = np.linalg.norm(w, axis=0)
    dots = np.abs(np.einsum("ij,ij->j", v, w)) / np.where(wn > 0, wn, 1.0)
    return Realizability(norm_residual=np.abs(wn - 1.0), orthogonality_residual=dots)


def check_realizable(jacobian: ArrayLike, tol: float = REALIZABLE_TOL) -> FloatArray:
    """Return J if every column is realizable, else raise naming the first bad column.

    Raises:
        NotRealizableError: With the column's 1-based index and residuals.
    """
    j = as_spatial_jacobian(jacobian)
    res = realizability(j)
    bad = np.flatnonzero((res.norm_residual > tol) | (res.orthogonality_residual > tol))
    if bad.size:
        c = int(bad[0])
        raise NotRealizableError(
            c + 1, float(res.norm_residual[c]), float(res.orthogonality_residual[c]), tol
        )
    return j


def project_realizable(jacobian: ArrayLike) -> FloatArray:
    """Nearest realizable columns: normalize ``w``, then drop ``v``'s part along it.

    ``w' = w / |w|`` and ``v' = v - (v . w') w'``: the axis direction is kept
    and the tool point's velocity is made tangent to its circle. Eq. (6)'s
    printed digits move by at most about 0.01 and K from 0.518 to about 0.516.

    Raises:
        NotRealizableError: A column has ``w = 0`` (a prismatic column).
    """
    j = as_spatial_jacobian(jacobian)
    out = j.copy()
    for c in range(j.shape[1]):
        w = j[3:, c]
        norm = float(np.linalg.norm(w))
        if norm < 1e-12:
            raise NotRealizableError(c + 1, 1.0, 0.0, REALIZABLE_TOL)
        w = w / norm
        v = j[:3, c]
        out[3:, c] = w
        out[:3, c] = v - float(v @ w) * w
    return out
