"""Jacobians: validation, the paper's Eq. (5) and Eq. (6), column orders.

A manipulator Jacobian here is an ``m x n`` array whose columns ``j_i``
(Eq. (1)) are the end-effector velocities due to unit velocity of joint ``i``.
For a spatial arm, ``m = 6`` and each column is ``[v_i; w_i]``: linear velocity
of the tool point on top, angular velocity below (Pinocchio's ordering).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from itertools import permutations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftrobot.exceptions import InvalidJacobianError, InvalidOrderError

FloatArray = NDArray[np.float64]

#: Eq. (6) of the paper with its printed (two-decimal) digits: a physically
#: realizable, locally optimally fault-tolerant 6 x 7 Jacobian. Its K from
#: these digits is 0.518; the paper quotes 0.5196 from unrounded values.
PAPER_JACOBIAN: FloatArray = np.array(
    [
        [1.00, 0.43, 0.75, -0.54, 0.14, 0.33, -0.38],
        [0.00, -0.60, 0.65, 0.46, -0.79, -0.19, -0.81],
        [0.00, -0.67, -0.14, -0.70, 0.60, -0.93, -0.46],
        [0.00, 0.77, 0.15, 0.84, 0.58, -0.69, -0.43],
        [1.00, -0.15, -0.36, 0.33, -0.42, -0.72, 0.59],
        [0.00, 0.62, -0.92, -0.43, -0.69, -0.10, -0.68],
    ]
)
PAPER_JACOBIAN.setflags(write=False)

#: Column order of Robot 2 in the paper (Section IV): [j7 j6 j4 j2 j3 j1 j5].
ROBOT2_ORDER: tuple[int, ...] = (7, 6, 4, 2, 3, 1, 5)
#: Column order of Robot 1: Eq. (6) as printed.
ROBOT1_ORDER: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7)


#: Largest magnitude of a Jacobian entry accepted: 10^6 (m per rad for the
#: linear rows, a million times any arm). Squares of larger entries, summed in
#: norms and singular values, would head towards overflow.
MAX_ENTRY = 1e6


def as_jacobian(jacobian: ArrayLike, *, require_redundant: bool = True) -> FloatArray:
    """Validate a Jacobian and return it as a float array.

    Args:
        jacobian: An ``m x n`` array-like of real numbers.
        require_redundant: Require ``m < n`` (needed for fault tolerance).

    Raises:
        InvalidJacobianError: Not a two-dimensional real matrix, empty,
            complex, non-finite, an entry beyond :data:`MAX_ENTRY` in
            magnitude, or ``m >= n`` when redundancy is required.
    """
    if np.iscomplexobj(jacobian):
        raise InvalidJacobianError(
            "Jacobian has complex entries; a Jacobian is a real matrix (give its real part "
            "explicitly if that is what you mean)"
        )
    try:
        array = np.array(jacobian, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidJacobianError(f"Jacobian is not a numeric matrix: {e}") from e
    if array.ndim != 2 or array.size == 0:
        raise InvalidJacobianError(
            f"Jacobian must be a non-empty m x n matrix, got an array of shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise InvalidJacobianError(
            f"Jacobian has a non-finite entry (NaN or inf) at row {bad[0] + 1}, column {bad[1] + 1}"
        )
    if np.any(np.abs(array) > MAX_ENTRY):
        bad = np.argwhere(np.abs(array) > MAX_ENTRY)[0]
        raise InvalidJacobianError(
            f"Jacobian entry {array[bad[0], bad[1]]:g} at row {bad[0] + 1}, column {bad[1] + 1} "
            f"is beyond {MAX_ENTRY:g} in magnitude; give lengths in metres"
        )
    m, n = array.shape
    if require_redundant and m >= n:
        if m == 6 and 3 < n <= 6:  # a spatial Jacobian of too few joints for the 6-D task
            why = (
                f"{n} joints have no redundancy in the 6-D task: for the 3-D positioning task "
                "give only the 3 linear rows (the first three, v)"
            )
        elif m > n:
            why = "did you pass its transpose? (rows are task coordinates, columns joints)"
        else:
            why = "give a Jacobian with more columns (joints) than rows (task coordinates)"
        raise InvalidJacobianError(
            f"Jacobian is {m} x {n}: fault tolerance needs more joints than task "
            f"dimensions (m < n); {why}"
        )
    return array


def as_spatial_jacobian(jacobian: ArrayLike) -> FloatArray:
    """Validate a 6 x n spatial Jacobian ([v; w] columns, n > 6)."""
    array = as_jacobian(jacobian)
    if array.shape[0] != 6:
        raise InvalidJacobianError(
            f"a spatial Jacobian has 6 rows ([v; w] per column), got {array.shape[0]}"
        )
    return array


def canonical_jacobian(m: int, n: int) -> FloatArray:
    """Canonical optimally fault-tolerant ``m x n`` Jacobian (Eq. (5) for 6 x 7).

    The rows are orthonormal (isotropic, all singular values 1) and every
    column has the same norm ``sqrt(m/n)``, so every post-failure minimum
    singular value equals the Eq. (4) bound ``sqrt((n-m)/n)``: removing column
    ``f`` leaves ``J J^T - j_f j_f^T = I - j_f j_f^T`` whose least eigenvalue
    is ``1 - m/n``.

    * One degree of redundancy (``n = m + 1``): the Helmert construction of
      Eq. (5). Row ``i`` has zeros before column ``i``, ``-sqrt((n-i-1)/(n-i))``
      at column ``i`` and ``1/sqrt((n-i)(n-i-1))`` after it (0-based ``i``);
      the rows span the orthogonal complement of ``[1 ... 1]``, so each joint
      contributes equally to the null space.
    * More redundancy (``n > m + 1``): a real harmonic tight frame, rows
      ``sqrt(2/n) cos(2 pi k j / n)`` and ``sqrt(2/n) sin(2 pi k j / n)`` for
      ``k = 1 .. floor(m/2)``, plus the row ``1/sqrt(n)`` when ``m`` is odd.
      It exists for every ``m < n``.

    Args:
        m: Task-space dimension (rows), at least 1.
        n: Number of joints (columns), more than ``m``.

    Raises:
        InvalidJacobianError: ``m < 1`` or ``m >= n``.
    """
    if m < 1 or n <= m:
        raise InvalidJacobianError(f"canonical_jacobian needs 1 <= m < n, got m = {m}, n = {n}")
    if n == m + 1:
        out = np.zeros((m, n))
        for i in range(m):
            out[i, i] = -math.sqrt((n - i - 1) / (n - i))
            out[i, i + 1 :] = 1.0 / math.sqrt((n - i) * (n - i - 1))
        return out
    j = np.arange(n)
    rows: list[FloatArray] = []
    if m % 2 == 1:
        rows.append(np.full(n, 1.0 / math.sqrt(n)))
    for k in range(1, m // 2 + 1):
        rows.append(math.sqrt(2.0 / n) * np.cos(2.0 * math.pi * k * j / n))
        rows.append(math.sqrt(2.0 / n) * np.sin(2.0 * math.pi * k * j / n))
    return np.array(rows)


def parse_order(order: str | Sequence[int] | Iterable[int], n: int) -> tuple[int, ...]:
    """Parse and validate a column order, a permutation of ``1..n``.

    Args:
        order: A string of digits such as ``"7642315"`` (n <= 9), a
            comma-separated string ``"7,6,4,2,3,1,5"``, or a sequence of ints.
        n: Number of columns.

    Returns:
        The order as a tuple of 1-based column indices.

    Raises:
        InvalidOrderError: Not a permutation of ``1..n``.
    """
    if isinstance(order, str):
        text = order.strip().strip("[]()")
        try:
            if "," in text or " " in text.strip():
                values = [int(t) for t in text.replace(",", " ").split()]
            else:
                values = [int(c) for c in text]
        except ValueError as e:
            raise InvalidOrderError(
                f"column order {order!r} is not a list of integers; write it like "
                f"{''.join(str(i) for i in range(n, 0, -1))} or "
                f"{','.join(str(i) for i in range(1, n + 1))}"
            ) from e
    else:
        try:
            values = [int(v) for v in order]
        except (TypeError, ValueError) as e:
            raise InvalidOrderError(f"column order {order!r} is not a list of integers") from e
    if sorted(values) != list(range(1, n + 1)):
        raise InvalidOrderError(
            f"column order {format_order(values)} is not a permutation of 1..{n}: "
            f"each of the {n} columns must appear exactly once"
        )
    return tuple(values)


def format_order(order: Sequence[int]) -> str:
    """Order as a string: ``"7642315"`` when every index is one digit, else comma separated."""
    if all(0 <= o <= 9 for o in order):
        return "".join(str(o) for o in order)
    return ",".join(str(o) for o in order)


def permute_columns(jacobian: ArrayLike, order: str | Sequence[int]) -> FloatArray:
    """Reorder the columns: ``order = (7, 6, 4, ...)`` gives ``[j7 j6 j4 ...]``."""
    array = as_jacobian(jacobian, require_redundant=False)
    perm = parse_order(order, array.shape[1])
    return array[:, [p - 1 for p in perm]]


def all_orders(n: int = 7) -> list[tuple[int, ...]]:
    """All ``n!`` column orders in lexicographic order (identity first)."""
    return [tuple(p) for p in permutations(range(1, n + 1))]
