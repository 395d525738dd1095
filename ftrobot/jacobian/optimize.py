"""Realizable Jacobians of largest K: maximise Eq. (3) over revolute columns.

The problem: over 6 x n Jacobians whose every column is a revolute joint's
(``|w_i| = 1``, ``w_i . v_i = 0``, ``|v_i| = L``, the length scale [m]),
find the largest

.. math:: \\mathcal{K}(J) = \\min_{f=1}^{n} {}^f\\sigma_m(J)  \\qquad (3)

and compare it with the Eq. (4) bound for columns of norm
``c = sqrt(1 + L^2)``: an isotropic J with such columns has
``sigma^2 = n c^2 / m``, so

.. math:: \\mathcal{K} \\le \\sigma \\sqrt{\\frac{n-m}{n}} = c \\sqrt{\\frac{n-m}{m}}
          \\qquad (4)

(0.5774 for ``n = 7``, ``L = 1`` m). The method, in three steps:

1. **Realizability by construction.** Column 1 is fixed to ``[L e_x; e_y]``
   (Eq. (6)'s first column at ``L = 1``): K and realizability are unchanged
   when the task frame turns (``J -> diag(R, R) J``), and a rotation takes any
   revolute column there, so this loses nothing and removes the three
   directions along which K is flat. Columns ``2..n`` are three angles each
   (:mod:`~ftrobot.jacobian.columns`), so every iterate is exactly realizable
   and its residuals are round-off.
2. **A smooth warm start.** K is a minimum over ``f``, not differentiable
   where two ``^f sigma_m`` are equal, which is where its maximum lies (all
   ``n`` of them tie there). From a seeded random start, L-BFGS-B first
   maximises the log-sum-exp soft-min
   ``-tau log sum_f exp(-^f sigma_m / tau)``, which is smooth, lies within
   ``tau log n`` below K, and makes it rarer that a start ends on a lower
   local maximum (``tau`` is :data:`SOFTMIN_TEMPERATURE` times the Eq. (4) bound).
3. **The epigraph.** SLSQP then solves the equivalent smooth problem
   *maximise t subject to* ``^f sigma_m(x) >= t`` *for every f*, with exact
   gradients. Each ``^f sigma_m`` is ``sqrt(lambda_min(A_f))`` with
   ``A_f = J J^T - j_f j_f^T = {}^fJ {}^fJ^T`` (6 x 6 for any n), and its
   derivative by column ``k != f`` is ``(u . j_k) u / ^f sigma_m`` with ``u``
   the unit eigenvector of ``lambda_min``. That is smooth wherever the least
   eigenvalue of each ``A_f`` is simple; :attr:`JacobianOptimization.sigma_gap`
   reports how far from a tie the solution is, so the claim is checked, not
   assumed.

Each start draws from its own stream (``SeedSequence(seed).spawn``), so
start ``i`` gives the same result whatever the number of starts.

The matrices are 6 x 6, so a multi-threaded BLAS only slows the optimisers
down; run it under ``threadpoolctl.threadpool_limits(limits=1, user_api="blas")``
as ``ftrobot optimize-jacobian`` does.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np

from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.columns import (
    RevoluteResiduals,
    check_length,
    revolute_columns_and_derivatives,
    revolute_residuals,
)
from ftrobot.jacobian.fault_tolerance import optimal_k
from ftrobot.jacobian.matrix import FloatArray

#: Task dimension: the spatial (6-D) task.
TASK_DIMENSION = 6
#: Default number of joints.
DEFAULT_JOINTS = 7
#: Most joints accepted. From n = 8 on the optimum meets the Eq. (4) bound
#: (docs/design_search.md), so more joints add only variables (3 per joint).
MAX_JOINTS = 24
#: Default number of seeded starts.
DEFAULT_STARTS = 8
#: Most starts accepted.
MAX_STARTS = 10_000
#: Default length scale ``|v_i|`` [m], the scale of Eq. (5)-(6).
DEFAULT_LENGTH = 1.0
#: Soft-min temperature of the warm start, as a fraction of the Eq. (4) bound.
SOFTMIN_TEMPERATURE = 0.1
#: Iteration limit of each phase (L-BFGS-B, then SLSQP).
MAX_ITERATIONS = 500
#: SLSQP's tolerance on the change of the objective ``t``.
EPIGRAPH_FTOL = 1e-12

_MAX_SEED = 2**63 - 1
_SIGMA_FLOOR = 1e-12  # divides the gradient of a singular ^fJ (a start of measure zero)


@dataclass(frozen=True)
class StartResult:
    """One start of :func:`optimize_jacobian`.

    Attributes:
        index: 0-based index of the start (its stream is the seed's child ``index``).
        k_start: K of the random starting Jacobian.
        k_warm: K after the soft-min warm start.
        k: K at the end.
        history: K at the start and after every iteration, warm start first.
        warm_iterations: Iterations of the warm start (L-BFGS-B); the epigraph's
            follow from ``history[warm_iterations + 1:]``.
        iterations: Iterations of the epigraph phase (SLSQP).
        success: Whether SLSQP reported convergence.
        message: SLSQP's message.
        jacobian: The 6 x n Jacobian reached.
    """

    index: int
    k_start: float
    k_warm: float
    k: float
    history: FloatArray
    warm_iterations: int
    iterations: int
    success: bool
    message: str
    jacobian: FloatArray


@dataclass(frozen=True)
class JacobianOptimization:
    """Result of :func:`optimize_jacobian`: the best start and every start.

    Attributes:
        jacobian: The best 6 x n Jacobian ``[v; w]`` found, every column revolute.
        k: Its K (Eq. (3)).
        bound: The Eq. (4) bound ``c sqrt((n-m)/m)`` at column norm ``c = sqrt(1 + L^2)``.
        sigma_after_failure: ``^f sigma_m`` for ``f = 1..n`` (Eq. (2)).
        sigma_gap: Least relative gap ``(^f sigma_{m-1} - ^f sigma_m) / ^f sigma_m``
            over ``f``: > 0 means every constraint of the epigraph is smooth at
            the solution (see the module docstring).
        residuals: The realizability residuals of :attr:`jacobian`.
        length: The length scale ``L`` [m].
        seed: The seed of the starts.
        best_start: Index of the start that gave :attr:`jacobian`.
        starts: Every start, in index order.
    """

    jacobian: FloatArray
    k: float
    bound: float
    sigma_after_failure: FloatArray
    sigma_gap: float
    residuals: RevoluteResiduals
    length: float
    seed: int
    best_start: int
    starts: tuple[StartResult, ...]

    @property
    def joints(self) -> int:
        """Number of joints n."""
        return int(self.jacobian.shape[1])

    @property
    def gap(self) -> float:
        """``bound - k``: what the realizability conditions cost."""
        return self.bound - self.k

    @property
    def fraction_of_bound(self) -> float:
        """``k / bound``."""
        return self.k / self.bound

    @property
    def column_norm(self) -> float:
        """``c = sqrt(1 + L^2)``, the norm of every column."""
        return math.sqrt(1.0 + self.length**2)


def eq4_bound(joints: int, length: float = DEFAULT_LENGTH, m: int = TASK_DIMENSION) -> float:
    """The Eq. (4) bound for n columns of norm ``c = sqrt(1 + L^2)``: ``c sqrt((n-m)/m)``.

    An isotropic m x n J whose columns have norm c has ``sigma^2 = n c^2 / m``
    (the trace of ``J J^T``), and Eq. (4) is ``sigma sqrt((n-m)/n)``. It bounds
    K of every J whose columns are no longer than c, isotropic or not: with
    ``G = J J^T`` invertible and the leverages ``a_f = j_f^T G^{-1} j_f`` (they
    sum to m), the unit vector along ``G^{-1} j_f`` and Cauchy-Schwarz give
    ``^f sigma_m^2 <= |j_f|^2 (1 - a_f) / a_f``, and the largest ``a_f`` is at
    least ``m / n``.

    Args:
        joints: Number of columns n.
        length: Length scale ``L = |v_i|`` [m].
        m: Task dimension.
    """
    c2 = 1.0 + check_length(length) ** 2
    return optimal_k(m, joints, sigma=math.sqrt(joints * c2 / m))


def first_column(length: float = DEFAULT_LENGTH) -> FloatArray:
    """The fixed first column ``[L, 0, 0, 0, 1, 0]``: tool velocity along x about the y axis."""
    return np.array([check_length(length), 0.0, 0.0, 0.0, 1.0, 0.0])


def post_failure_sigmas_with_gradient(
    jacobian: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``^f sigma_m`` of Eq. (2), the next singular value, and ``d ^f sigma_m / d J``.

    Args:
        jacobian: An m x n Jacobian (unchecked: the optimiser's inner loop).

    Returns:
        ``(sigma, second, grad)``: ``sigma[f]`` the least singular value of
        ``^fJ`` (J without column f), ``second[f]`` the next one up, and
        ``grad[f]`` (``m x n``) its derivative by each entry of J (column f
        zero), valid where the least eigenvalue of ``A_f`` is simple.
    """
    m, n = jacobian.shape
    gram = jacobian @ jacobian.T
    sigma = np.empty(n)
    second = np.empty(n)
    grad = np.empty((n, m, n))
    for f in range(n):
        col = jacobian[:, f]
        lam, vec = np.linalg.eigh(gram - np.outer(col, col))
        u = vec[:, 0]
        s = math.sqrt(max(float(lam[0]), 0.0))
        sigma[f] = s
        second[f] = math.sqrt(max(float(lam[1]), 0.0))
        g = np.outer(u, u @ jacobian) / max(s, _SIGMA_FLOOR)
        g[:, f] = 0.0
        grad[f] = g
    return sigma, second, grad


class _Problem:
    """K and ``^f sigma_m`` as functions of the free angles, cached per point."""

    def __init__(self, joints: int, length: float) -> None:
        self.joints = joints
        self.length = length
        self.first = first_column(length)
        self._key: bytes | None = None
        self._value: tuple[FloatArray, FloatArray, FloatArray] = (np.empty(0),) * 3

    def jacobian(self, z: FloatArray) -> FloatArray:
        cols = revolute_columns_and_derivatives(z.reshape(-1, 3), self.length)[0]
        return np.column_stack([self.first, cols])

    def evaluate(self, z: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(J, sigma, d sigma / d z)`` at the free angles ``z`` (``3 (n-1)``)."""
        key = z.tobytes()
        if key != self._key:
            cols, dcols = revolute_columns_and_derivatives(z.reshape(-1, 3), self.length)
            jac = np.column_stack([self.first, cols])
            sigma, _, grad = post_failure_sigmas_with_gradient(jac)
            # d sigma_f / d z[k, p] = sum_r grad[f, r, k + 1] dcols[k, p, r]
            dz = np.einsum("frk,kpr->fkp", grad[:, :, 1:], dcols).reshape(self.joints, -1)
            self._key, self._value = key, (jac, sigma, dz)
        return self._value

    def k(self, z: FloatArray) -> float:
        return float(self.evaluate(z)[1].min())


def _check_int(value: object, name: str, low: int, high: int, why: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidOptionError(f"{name} must be a whole number in {low}..{high}; got {value!r}")
    if not low <= int(value) <= high:
        raise InvalidOptionError(f"{name} must be in {low}..{high}{why}; got {value!r}")
    return int(value)


def _random_angles(rng: np.random.Generator, count: int) -> FloatArray:
    """``count`` columns with w uniform on the sphere and a uniform angle a."""
    theta = np.arccos(rng.uniform(-1.0, 1.0, count))
    phi = rng.uniform(-math.pi, math.pi, count)
    a = rng.uniform(-math.pi, math.pi, count)
    return np.column_stack([theta, phi, a]).ravel()


def _run_start(problem: _Problem, index: int, rng: np.random.Generator) -> StartResult:
    from scipy.optimize import minimize

    z0 = _random_angles(rng, problem.joints - 1)
    history = [problem.k(z0)]
    tau = SOFTMIN_TEMPERATURE * eq4_bound(problem.joints, problem.length)

    def soft_min(z: FloatArray) -> tuple[float, FloatArray]:
        _, sigma, dz = problem.evaluate(z)
        low = float(sigma.min())
        weights = np.exp(-(sigma - low) / tau)
        total = float(weights.sum())
        return -(low - tau * math.log(total)), -(weights / total) @ dz

    warm = minimize(
        soft_min,
        z0,
        jac=True,
        method="L-BFGS-B",
        callback=lambda z: history.append(problem.k(z)),
        options={"maxiter": MAX_ITERATIONS},
    )
    z_warm = np.asarray(warm.x, dtype=float)
    warm_iterations = len(history) - 1
    k_warm = problem.k(z_warm)
    nz = z_warm.size

    def objective(y: FloatArray) -> tuple[float, FloatArray]:
        grad = np.zeros_like(y)
        grad[-1] = -1.0
        return -float(y[-1]), grad

    def constraints(y: FloatArray) -> FloatArray:
        return problem.evaluate(y[:nz])[1] - y[-1]

    def constraints_jacobian(y: FloatArray) -> FloatArray:
        dz = problem.evaluate(y[:nz])[2]
        return np.hstack([dz, -np.ones((problem.joints, 1))])

    epi = minimize(
        objective,
        np.append(z_warm, k_warm),
        jac=True,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": constraints, "jac": constraints_jacobian}],
        callback=lambda y: history.append(problem.k(y[:nz])),
        options={"maxiter": MAX_ITERATIONS, "ftol": EPIGRAPH_FTOL},
    )
    z_end = np.asarray(epi.x[:nz], dtype=float)
    # SLSQP may stop on a point a little worse than the warm start: keep the better one.
    if problem.k(z_end) < k_warm:
        z_end = z_warm
    return StartResult(
        index=index,
        k_start=history[0],
        k_warm=k_warm,
        k=problem.k(z_end),
        history=np.array(history),
        warm_iterations=warm_iterations,
        iterations=int(epi.nit),
        success=bool(epi.success),
        message=str(epi.message),
        jacobian=problem.jacobian(z_end),
    )


def optimize_jacobian(
    joints: int = DEFAULT_JOINTS,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    length: float = DEFAULT_LENGTH,
) -> JacobianOptimization:
    """Maximise K (Eq. (3)) over 6 x n Jacobians of revolute columns at length ``L``.

    The method (fixed first column, angle parametrisation, soft-min warm
    start, epigraph with SLSQP) is in the module docstring.

    Args:
        joints: Number of joints n, ``7..``:data:`MAX_JOINTS`.
        starts: Number of seeded random starts, ``1..``:data:`MAX_STARTS`.
        seed: Seed of the starts, ``0..2**63 - 1``.
        length: Length scale ``L = |v_i|`` [m], > 0.

    Returns:
        The best Jacobian over the starts with its K, the Eq. (4) bound,
        residuals and every start's convergence history.

    Raises:
        InvalidOptionError: An argument out of range (the message gives the range).
    """
    m = TASK_DIMENSION
    n = _check_int(
        joints,
        "the number of joints",
        m + 1,
        MAX_JOINTS,
        f" (fault tolerance in the {m}-D task needs more than {m} joints)",
    )
    count = _check_int(starts, "the number of starts", 1, MAX_STARTS, "")
    seed_value = _check_int(seed, "the seed", 0, _MAX_SEED, "")
    scale = check_length(length)
    problem = _Problem(n, scale)
    children = np.random.SeedSequence(seed_value).spawn(count)
    # scipy's optimisers bring a BLAS of their own: import them first, then run every
    # start on one BLAS thread (6 x 6 matrices; and the last digits then do not depend
    # on the thread count), whatever the caller's limits.
    import scipy.optimize  # noqa: F401
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        results = tuple(
            _run_start(problem, i, np.random.default_rng(child)) for i, child in enumerate(children)
        )
    best = max(results, key=lambda r: r.k)  # the first of equal K
    sigma, second, _ = post_failure_sigmas_with_gradient(best.jacobian)
    return JacobianOptimization(
        jacobian=best.jacobian,
        k=float(sigma.min()),
        bound=eq4_bound(n, scale, m),
        sigma_after_failure=sigma,
        sigma_gap=float(((second - sigma) / np.maximum(sigma, _SIGMA_FLOOR)).min()),
        residuals=revolute_residuals(best.jacobian, scale),
        length=scale,
        seed=seed_value,
        best_start=best.index,
        starts=results,
    )


def jacobian_csv(jacobian: FloatArray) -> str:
    """A Jacobian as the CSV that :func:`~ftrobot.jacobian.files.load_jacobian` reads.

    Comma separated, no header, 17 significant digits: it reads back bit for bit.
    """
    buffer = io.StringIO()
    np.savetxt(buffer, np.asarray(jacobian, dtype=float), delimiter=",", fmt="%.17g")
    return buffer.getvalue()
