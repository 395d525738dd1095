"""Local fault-tolerance measures: K of Eq. (3) and the bound of Eq. (4).

For a locked failure of joint ``f`` the post-failure Jacobian ``^f J``
(Eq. (2)) is ``J`` without column ``f``; its minimum singular value
``^f sigma_m`` is the worst-case dexterity left. The measure

.. math:: \\mathcal{K} = \\min_{f=1}^{n} {}^f\\sigma_m  \\qquad (3)

is bounded for an isotropic Jacobian of norm ``sigma`` by

.. math:: \\mathcal{K} \\le \\sigma \\sqrt{(n-m)/n}. \\qquad (4)

Every function takes one ``m x n`` Jacobian; :func:`post_failure_sigmas` and
:func:`stacked_fault_tolerance` also take a stack ``... x m x n`` of them (the
configurations of a sample), with the same values as one call per Jacobian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftrobot.exceptions import InvalidJacobianError
from ftrobot.jacobian.matrix import FloatArray, as_jacobian


@dataclass(frozen=True)
class FaultTolerance:
    """Result of :func:`fault_tolerance`.

    Attributes:
        k: The measure K of Eq. (3).
        sigma_after_failure: ``^f sigma_m`` for ``f = 1..n`` (index ``f - 1``).
        worst_joint: 1-based joint whose failure gives K (the critical joint).
        singular_values: Singular values of the full Jacobian, descending.
        bound: The Eq. (4) bound ``sigma_1 sqrt((n-m)/n)`` with the largest
            singular value as ``sigma`` (equal to the norm for isotropic J).
    """

    k: float
    sigma_after_failure: FloatArray
    worst_joint: int
    singular_values: FloatArray
    bound: float

    @property
    def m(self) -> int:
        """Task-space dimension."""
        return int(self.singular_values.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.sigma_after_failure.shape[0])


@dataclass(frozen=True)
class StackedFaultTolerance:
    """Result of :func:`stacked_fault_tolerance` for a stack of shape ``S x m x n``.

    Attributes:
        k: K of Eq. (3) of each Jacobian, shape ``S``.
        sigma_after_failure: ``^f sigma_m`` (Eq. (2)), shape ``S x n`` (column ``f - 1``).
        worst_joint: 1-based critical joint of each Jacobian, shape ``S``.
        singular_values: Singular values of each Jacobian, descending, ``S x m``.
        bound: The Eq. (4) bound ``sigma_1 sqrt((n-m)/n)`` of each, shape ``S``.
    """

    k: FloatArray
    sigma_after_failure: FloatArray
    worst_joint: NDArray[np.int64]
    singular_values: FloatArray
    bound: FloatArray


def as_jacobians(jacobians: ArrayLike) -> FloatArray:
    """Validate one ``m x n`` Jacobian or a stack ``... x m x n``; return it as floats.

    Raises:
        InvalidJacobianError: Fewer than two dimensions, empty, non-finite, or
            ``m >= n`` (the checks of :func:`~ftrobot.jacobian.matrix.as_jacobian`).
    """
    try:
        array = np.array(jacobians, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidJacobianError(f"Jacobians are not a numeric array: {e}") from e
    if array.ndim <= 2:
        return as_jacobian(array)
    if array.size == 0:
        raise InvalidJacobianError(
            f"a stack of Jacobians must be non-empty, got an array of shape {array.shape}"
        )
    flat = array.reshape(-1, *array.shape[-2:])
    bad = np.flatnonzero(~np.all(np.isfinite(flat), axis=(1, 2)))
    if bad.size:
        index = np.unravel_index(int(bad[0]), array.shape[:-2])
        raise InvalidJacobianError(
            f"Jacobian {tuple(int(i) for i in index)} of the stack has a non-finite entry "
            "(NaN or inf)"
        )
    as_jacobian(flat[0])  # the m < n check, with its message
    return array


def post_failure_sigmas(jacobian: ArrayLike) -> FloatArray:
    """Minimum singular value of each post-failure Jacobian ``^f J`` (Eq. (2)).

    Args:
        jacobian: One ``m x n`` Jacobian, or a stack ``... x m x n``.

    Returns:
        ``^f sigma_m`` for ``f = 1..n`` in the last axis (index ``f - 1``):
        shape ``n``, or ``... x n`` for a stack.
    """
    return _post_failure_sigmas(as_jacobians(jacobian))


def _post_failure_sigmas(j: FloatArray) -> FloatArray:
    n = j.shape[-1]
    stacked = np.stack([np.delete(j, f, axis=-1) for f in range(n)], axis=-3)
    return np.asarray(np.linalg.svd(stacked, compute_uv=False)[..., -1], dtype=float)


def fault_tolerance_measure(jacobian: ArrayLike) -> float:
    """K of Eq. (3): the worst post-failure minimum singular value."""
    return float(post_failure_sigmas(jacobian).min())


def stacked_fault_tolerance(jacobians: ArrayLike) -> StackedFaultTolerance:
    """Eq. (2)-(4) for each Jacobian of a stack ``... x m x n`` (or of one ``m x n``).

    Equal, value for value, to :func:`fault_tolerance` of each Jacobian.
    """
    return _stacked(as_jacobians(jacobians))


def _stacked(j: FloatArray) -> StackedFaultTolerance:
    m, n = j.shape[-2:]
    sig = _post_failure_sigmas(j)
    sv = np.asarray(np.linalg.svd(j, compute_uv=False), dtype=float)
    return StackedFaultTolerance(
        k=sig.min(axis=-1),
        sigma_after_failure=sig,
        worst_joint=np.argmin(sig, axis=-1) + 1,
        singular_values=sv,
        bound=sv[..., 0] * optimal_k(m, n),
    )


def fault_tolerance(jacobian: ArrayLike) -> FaultTolerance:
    """K of Eq. (3) with every ``^f sigma_m``, the worst joint and the Eq. (4) bound."""
    ft = _stacked(as_jacobian(jacobian))
    return FaultTolerance(
        k=float(ft.k),
        sigma_after_failure=ft.sigma_after_failure,
        worst_joint=int(ft.worst_joint),
        singular_values=ft.singular_values,
        bound=float(ft.bound),
    )


def optimal_k(m: int, n: int, sigma: float = 1.0) -> float:
    """The Eq. (4) bound ``sigma sqrt((n-m)/n)`` for an isotropic J of norm ``sigma``."""
    return sigma * math.sqrt((n - m) / n)


def is_optimally_fault_tolerant(jacobian: ArrayLike, rtol: float = 1e-9) -> bool:
    """True when J is isotropic and every ``^f sigma_m`` equals the Eq. (4) bound.

    Equivalently (Section II): equal singular values and equal column norms.
    """
    ft = fault_tolerance(jacobian)
    sigma = float(ft.singular_values[0])
    if sigma == 0.0:
        return False
    isotropic = bool(np.all(np.abs(ft.singular_values - sigma) <= rtol * sigma))
    at_bound = bool(np.all(np.abs(ft.sigma_after_failure - ft.bound) <= rtol * sigma))
    return isotropic and at_bound
