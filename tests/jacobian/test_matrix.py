from __future__ import annotations

import math

import numpy as np
import pytest

from ftrobot import (
    PAPER_JACOBIAN,
    InvalidJacobianError,
    InvalidOrderError,
    all_orders,
    as_jacobian,
    canonical_jacobian,
    fault_tolerance,
    is_optimally_fault_tolerant,
    parse_order,
    permute_columns,
)


def eq5_as_printed() -> np.ndarray:
    """Eq. (5) typed from the paper entry by entry."""
    s = math.sqrt
    return np.array(
        [
            [-s(6 / 7)] + [s(1 / 42)] * 6,
            [0, -s(5 / 6)] + [s(1 / 30)] * 5,
            [0, 0, -s(4 / 5)] + [s(1 / 20)] * 4,
            [0, 0, 0, -s(3 / 4)] + [s(1 / 12)] * 3,
            [0, 0, 0, 0, -s(2 / 3)] + [s(1 / 6)] * 2,
            [0, 0, 0, 0, 0, -s(1 / 2), s(1 / 2)],
        ]
    )


def test_canonical_6x7_is_eq5_entry_by_entry() -> None:
    np.testing.assert_allclose(canonical_jacobian(6, 7), eq5_as_printed(), atol=1e-15)


@pytest.mark.parametrize("m,n", [(1, 2), (2, 3), (3, 4), (6, 7), (2, 5), (3, 7), (6, 9), (5, 12)])
def test_canonical_is_optimally_fault_tolerant(m: int, n: int) -> None:
    j = canonical_jacobian(m, n)
    assert j.shape == (m, n)
    np.testing.assert_allclose(j @ j.T, np.eye(m), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(j, axis=0), math.sqrt(m / n), atol=1e-12)
    assert is_optimally_fault_tolerant(j)
    ft = fault_tolerance(j)
    assert ft.k == pytest.approx(math.sqrt((n - m) / n), abs=1e-12)


def test_one_redundancy_null_space_is_uniform() -> None:
    j = canonical_jacobian(6, 7)
    np.testing.assert_allclose(j @ np.ones(7), 0, atol=1e-12)


def test_paper_k_from_printed_digits() -> None:
    ft = fault_tolerance(PAPER_JACOBIAN)
    assert round(ft.k, 3) == 0.518
    assert not is_optimally_fault_tolerant(PAPER_JACOBIAN)


def test_canonical_scaled_to_revolute_column_norm() -> None:
    # Columns of norm sqrt(2), as a revolute column with |w| = 1 and |v| = 1 (Eq. (6)).
    j = canonical_jacobian(6, 7) * math.sqrt(2) / math.sqrt(6 / 7)
    assert fault_tolerance(j).k == pytest.approx(1 / math.sqrt(3), abs=1e-12)
    assert round(fault_tolerance(j).k, 4) == 0.5774


@pytest.mark.parametrize(
    "bad,match",
    [
        (np.ones((7, 6)), "m < n"),
        (np.ones(7), "m x n"),
        (np.full((6, 7), np.nan), "non-finite"),
        ([[1, "a"]], "numeric"),
        (np.zeros((0, 3)), "non-empty"),
    ],
)
def test_bad_jacobians(bad: object, match: str) -> None:
    with pytest.raises(InvalidJacobianError, match=match):
        as_jacobian(bad)  # type: ignore[arg-type]


def test_inf_entry_is_located() -> None:
    j = PAPER_JACOBIAN.copy()
    j[2, 4] = np.inf
    with pytest.raises(InvalidJacobianError, match="row 3, column 5"):
        fault_tolerance(j)


def test_canonical_rejects_m_ge_n() -> None:
    with pytest.raises(InvalidJacobianError):
        canonical_jacobian(7, 7)


def test_parse_order_forms() -> None:
    assert parse_order("7642315", 7) == (7, 6, 4, 2, 3, 1, 5)
    assert parse_order("7,6,4,2,3,1,5", 7) == (7, 6, 4, 2, 3, 1, 5)
    assert parse_order([7, 6, 4, 2, 3, 1, 5], 7) == (7, 6, 4, 2, 3, 1, 5)


@pytest.mark.parametrize("bad", ["7642314", "764231", "76423158", "abc", [0, 1, 2, 3, 4, 5, 6]])
def test_parse_order_rejects(bad: object) -> None:
    with pytest.raises(InvalidOrderError):
        parse_order(bad, 7)  # type: ignore[arg-type]


def test_permute_columns_and_all_orders() -> None:
    p = permute_columns(PAPER_JACOBIAN, "7642315")
    np.testing.assert_array_equal(p[:, 0], PAPER_JACOBIAN[:, 6])
    np.testing.assert_array_equal(p[:, 5], PAPER_JACOBIAN[:, 0])
    orders = all_orders(7)
    assert len(orders) == 5040 == len(set(orders))
    assert orders[0] == (1, 2, 3, 4, 5, 6, 7)
