"""K at its best configuration, plain and scale-free (``R_max = 1``).

K's linear rows scale with the arm's size, its angular rows do not, so K of a
9 m arm and of a 1 m arm cannot be compared as they are. The scaled K is K
after all lengths are divided by ``R_max``, so that ``R_max = 1``: a revolute
column is ``[w x r; w]``, so dividing lengths by ``R_max`` divides the linear
rows of J by ``R_max`` and leaves the angular rows alone,

.. math:: J_s = \\mathrm{diag}(1/R_{max}, 1/R_{max}, 1/R_{max}, 1, 1, 1)\\, J,
          \\qquad K_s = \\min_f {}^f\\sigma_m(J_s)

(for the 3-D task ``K_s = K / R_max`` exactly). ``k_scaled`` maximizes ``K_s``
itself (its maximizer need not be K's). For reference, a 6 x 7 isotropic J of
norm 1 has ``K = sqrt(1/7) = 0.378`` by Eq. (4).

The search (:func:`~ftrobot.studies.k_search.maximize_k`) starts from the
design point and from the sampled configurations of largest K, ranked by the
batch kernel on the scaled Jacobians (:func:`scale_jacobians`); the search
itself weighs the rows by :func:`scale_free_weights`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ftrobot.arm.model import Task
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.studies.k_search import KMaximum, maximize_k


@dataclass(frozen=True)
class BestK:
    """The largest K found, plain and scale-free (``R_max = 1``).

    Attributes:
        k: Largest K [task units].
        q: Its configuration [rad].
        k_scaled: Largest scaled K.
        q_scaled: Its configuration [rad].
    """

    k: float
    q: tuple[float, ...]
    k_scaled: float
    q_scaled: tuple[float, ...]


def scale_jacobians(jacobians: FloatArray, r_max: float) -> FloatArray:
    """``k x 6 x n`` Jacobians with their linear rows divided by ``r_max`` [m]."""
    out = np.array(jacobians, dtype=float, copy=True)
    out[:, :3, :] /= r_max
    return out


def scale_free_weights(r_max: float) -> FloatArray:
    """Row weights ``(1/R_max, 1/R_max, 1/R_max, 1, 1, 1)`` of ``J_s`` (``r_max`` [m])."""
    return np.array([1 / r_max] * 3 + [1.0] * 3)


def best_k(
    engine: BatchEngine,
    task: Task,
    qs: FloatArray,
    jacobians: FloatArray,
    r_max: float,
    starts: int = 3,
    maxiter: int = 600,
) -> BestK:
    """K at its best configuration, plain and with lengths over ``r_max`` [m].

    Each search (:func:`~ftrobot.studies.k_search.maximize_k`) starts from the
    design point and from the ``starts`` configurations of ``qs`` whose
    scaled Jacobians have the largest K. In the 3-D task the scaled K is
    ``K / r_max`` at the same configuration (exact for the linear rows).

    Args:
        engine: The arm's batch engine (ranks the starts).
        task: ``"pose"`` or ``"position"``.
        qs: ``k x n`` sampled configurations [rad] within the limits.
        jacobians: Their ``k x 6 x n`` Jacobians.
        r_max: Maximum reach [m] the lengths are divided by for the scaled K.
        starts: Sampled configurations that start a search, after the design point.
        maxiter: Nelder-Mead iterations per start.
    """
    arm = engine.arm

    def largest_k(r_scale: float) -> KMaximum:
        k0 = engine.k_of(scale_jacobians(jacobians, r_scale), task)[0]
        candidates = [np.asarray(arm.design_q, dtype=float)]
        candidates += [qs[i] for i in np.argsort(k0)[::-1][:starts]]
        weights = scale_free_weights(r_scale)
        return maximize_k(arm, task, candidates, row_weights=weights, maxiter=maxiter)

    q_best, k_best = largest_k(1.0)
    if task == "position":
        q_scaled, k_scaled = q_best, k_best / r_max
    else:
        q_scaled, k_scaled = largest_k(r_max)
    return BestK(
        k_best, tuple(float(x) for x in q_best), k_scaled, tuple(float(x) for x in q_scaled)
    )
