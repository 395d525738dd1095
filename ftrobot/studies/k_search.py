"""Local search for the configuration of largest K (Eq. (3)) within the joint limits.

K is not smooth (a minimum of minimum singular values), hence a simplex
search: Nelder-Mead from each start, every result clipped to the limits, and
every start kept as a candidate too, so the search never returns less than
its best start. One function serves the comparison of arms (with row weights
for the scale-free K) and the tool-offset study (with its tie-break).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Literal, NamedTuple, get_args

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, Task, task_rows
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.fault_tolerance import fault_tolerance, fault_tolerance_measure
from ftrobot.jacobian.matrix import FloatArray

#: How :func:`maximize_k` chooses among candidates of equal K: the first one
#: (starts in the order given), or, among those within a relative 1e-9 of the
#: largest K, the one of smallest ``sigma_1`` (the best scale-free ratio
#: ``K / sigma_1`` when K's maximum is a plateau set by one joint).
TieBreak = Literal["first", "smallest_sigma_1"]
TIE_BREAKS: tuple[TieBreak, ...] = get_args(TieBreak)
#: Relative tolerance within which two K count as equal for ``"smallest_sigma_1"``.
TIE_RTOL = 1e-9


class KMaximum(NamedTuple):
    """The best configuration :func:`maximize_k` found.

    Attributes:
        q: The configuration [rad], within the joint limits.
        k: K there (of the weighted task rows).
    """

    q: FloatArray
    k: float


def nelder_mead_candidates(
    negative_k: Callable[[FloatArray], float],
    starts: Iterable[FloatArray],
    lower: FloatArray,
    upper: FloatArray,
    maxiter: int = 600,
) -> list[FloatArray]:
    """Nelder-Mead on ``negative_k`` from each start; every result and start as candidates.

    Each result is clipped to ``[lower, upper]``; the start itself is kept as
    a candidate too, so a search never returns worse than where it began.
    Callers evaluate the candidates and choose among them.
    """
    from scipy.optimize import minimize

    out: list[FloatArray] = []
    for q0 in starts:
        res = minimize(
            negative_k,
            q0,
            method="Nelder-Mead",
            options={"maxiter": maxiter, "xatol": 1e-7, "fatol": 1e-12},
        )
        out.extend((np.clip(res.x, lower, upper), np.asarray(q0, dtype=float)))
    return out


def maximize_k(
    arm: ArmModel,
    task: Task,
    starts: ArrayLike,
    *,
    row_weights: ArrayLike | None = None,
    tie_break: TieBreak = "first",
    maxiter: int = 600,
) -> KMaximum:
    """Maximize K of ``diag(w) J(q)`` (Eq. (3)) over joint space within the limits.

    Nelder-Mead from each start (:func:`nelder_mead_candidates`), joint values
    clipped to the limits. Single configurations go through Pinocchio
    (:meth:`~ftrobot.arm.model.ArmModel.jacobian`) and NumPy's SVD (the
    threaded batch kernel costs more per call, and its K of a rank-deficient
    ``^f J`` is ~1e-8 rather than ~1e-16).

    Args:
        arm: The arm.
        task: ``"pose"`` (6-D) or ``"position"`` (3-D, the linear rows).
        starts: ``k x n`` start configurations [rad], within the limits.
        row_weights: Six weights of the ``[v; w]`` rows, e.g.
            ``(1/R, 1/R, 1/R, 1, 1, 1)`` for the scale-free K of an arm of reach
            ``R`` [m]; default none (K of ``J`` itself).
        tie_break: Which of several candidates of equal K to return (:data:`TieBreak`).
        maxiter: Nelder-Mead iterations per start.

    Returns:
        The best configuration [rad] and its K.

    Raises:
        InvalidOptionError: No start, a start of the wrong length, six weights
            missing, ``maxiter < 1`` or an unknown tie-break.
    """
    rows = task_rows(task)
    qs = np.asarray(starts, dtype=float)
    if qs.ndim != 2 or qs.shape[0] == 0 or qs.shape[1] != arm.n:
        raise InvalidOptionError(
            f"starts must be k x {arm.n} configurations with k >= 1, got shape {qs.shape}"
        )
    if maxiter < 1:
        raise InvalidOptionError(f"maxiter must be >= 1, got {maxiter}")
    if tie_break not in TIE_BREAKS:
        raise InvalidOptionError(
            f"tie_break must be one of {', '.join(TIE_BREAKS)}, got {tie_break!r}"
        )
    weights = None
    if row_weights is not None:
        w = np.asarray(row_weights, dtype=float)
        if w.shape != (6,):
            raise InvalidOptionError(f"row_weights must hold 6 values, got shape {w.shape}")
        weights = w[rows, None]
    lower, upper = arm.lower, arm.upper

    def task_jacobian(q: FloatArray) -> FloatArray:
        jac = arm.jacobian(np.clip(q, lower, upper))[rows]
        return jac if weights is None else jac * weights

    def negative_k(q: FloatArray) -> float:
        return -fault_tolerance_measure(task_jacobian(q))

    candidates = nelder_mead_candidates(negative_k, qs, lower, upper, maxiter)
    measured = [fault_tolerance(task_jacobian(q)) for q in candidates]
    ks = [ft.k for ft in measured]
    best_k = max(ks)
    if tie_break == "first":
        best = ks.index(best_k)
    else:
        tie = TIE_RTOL * max(1.0, abs(best_k))
        near = [i for i, k in enumerate(ks) if k >= best_k - tie]
        best = min(near, key=lambda i: float(measured[i].singular_values[0]))
    return KMaximum(candidates[best], ks[best])
