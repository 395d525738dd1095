from __future__ import annotations

import numpy as np
import pytest

from ftrobot import (
    PAPER_JACOBIAN,
    NotRealizableError,
    check_realizable,
    fault_tolerance,
    project_realizable,
    realizability,
)

from conftest import random_realizable_jacobian


def test_paper_digits_are_realizable_to_about_001() -> None:
    res = realizability(PAPER_JACOBIAN)
    assert 1e-4 < res.max_residual < 0.02
    assert res.norm_residual[0] == 0 and res.orthogonality_residual[0] == 0


def test_projection_makes_columns_realizable_and_moves_k_to_0516() -> None:
    built = project_realizable(PAPER_JACOBIAN)
    assert realizability(built).max_residual < 1e-12
    assert np.abs(built - PAPER_JACOBIAN).max() < 0.01
    assert round(fault_tolerance(built).k, 3) == 0.516


def test_realizable_columns_pass_unchanged() -> None:
    j = random_realizable_jacobian(np.random.default_rng(4))
    np.testing.assert_allclose(check_realizable(j), j)
    np.testing.assert_allclose(project_realizable(j), j, atol=1e-12)


def test_bad_column_is_named_with_residuals() -> None:
    j = random_realizable_jacobian(np.random.default_rng(5))
    j[3:, 4] *= 1.5
    with pytest.raises(NotRealizableError, match="column 5") as info:
        check_realizable(j)
    assert info.value.column == 5
    assert info.value.norm_residual == pytest.approx(0.5)


def test_prismatic_column_cannot_be_projected() -> None:
    j = random_realizable_jacobian(np.random.default_rng(6))
    j[3:, 2] = 0
    with pytest.raises(NotRealizableError, match="column 3"):
        project_realizable(j)
