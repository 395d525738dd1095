"""Local fault-tolerance measures: K of Eq. (3) and the bound of Eq. (4).

For a locked failure of joint ``f`` the post-failure Jacobian ``^f J``
(Eq. (2)) is ``J`` without column ``f``; its minimum singular value
``^f sigma_m`` is the worst-case dexterity left. The measure

.. math:: \\mathcal{K} = \\min_{f=1}^{n} {}^f\\sigma_m  \\qquad (3)

is bounded for an isotropic Jacobian of norm ``sigma`` by

.. math:: \\mathcal{K} \\le \\sigma \\sqrt{(n-m)/n}. \\qquad (4)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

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


def post_failure_sigmas(jacobian: ArrayLike) -> FloatArray:
    """Minimum singular value of each post-failure Jacobian ``^f J`` (Eq. (2))."""
    j = as_jacobian(jacobian)
    n = j.shape[1]
    stacked = np.stack([np.delete(j, f, axis=1) for f in range(n)])
    return np.asarray(np.linalg.svd(stacked, compute_uv=False)[:, -1], dtype=float)


def fault_tolerance_measure(jacobian: ArrayLike) -> float:
    """K of Eq. (3): the worst post-failure minimum singular value."""
    return float(post_failure_sigmas(jacobian).min())


def fault_tolerance(jacobian: ArrayLike) -> FaultTolerance:
    """K of Eq. (3) with every ``^f sigma_m``, the worst joint and the Eq. (4) bound."""
    j = as_jacobian(jacobian)
    m, n = j.shape
    sig = post_failure_sigmas(j)
    sv = np.asarray(np.linalg.svd(j, compute_uv=False), dtype=float)
    worst = int(np.argmin(sig))
    return FaultTolerance(
        k=float(sig[worst]),
        sigma_after_failure=sig,
        worst_joint=worst + 1,
        singular_values=sv,
        bound=optimal_k(m, n, float(sv[0])),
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
