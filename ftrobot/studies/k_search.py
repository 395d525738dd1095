"""Local search for the configuration of largest K (Eq. (3)) within the joint limits."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from ftrobot.jacobian.matrix import FloatArray


def nelder_mead_candidates(
    negative_k: Callable[[FloatArray], float],
    starts: Iterable[FloatArray],
    lower: FloatArray,
    upper: FloatArray,
    maxiter: int = 600,
) -> list[FloatArray]:
    """Nelder-Mead on ``negative_k`` from each start; every result and start as candidates.

    K is not smooth (a minimum of minimum singular values), hence a simplex
    search. Each result is clipped to ``[lower, upper]``; the start itself is
    kept as a candidate too, so a search never returns worse than where it began.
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
