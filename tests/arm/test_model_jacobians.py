"""Tests of ArmModel.jacobians: many Pinocchio Jacobians at once."""

from __future__ import annotations

import numpy as np
import pytest

from ftrobot import load_robot
from ftrobot.arm.model import TASKS
from ftrobot.exceptions import InvalidOptionError

from conftest import finite_difference_jacobian


@pytest.mark.parametrize("name", ["robot1", "pa10", "panda"])
def test_jacobians_equal_one_call_per_configuration(name: str) -> None:
    arm = load_robot(name)
    qs = arm.random_configurations(6, np.random.default_rng(0))
    jac = arm.jacobians(qs)
    assert jac.shape == (6, 6, arm.n)
    for q, j in zip(qs, jac, strict=True):
        assert np.array_equal(j, arm.jacobian(q))
    np.testing.assert_allclose(jac[0], finite_difference_jacobian(arm, qs[0]), atol=1e-6)


def test_jacobians_refuse_bad_configurations() -> None:
    arm = load_robot("robot1")
    with pytest.raises(InvalidOptionError, match="k x 7"):
        arm.jacobians(np.zeros(7))
    with pytest.raises(InvalidOptionError, match="k x 7"):
        arm.jacobians(np.zeros((2, 6)))
    with pytest.raises(InvalidOptionError, match="NaN or inf"):
        arm.jacobians(np.full((1, 7), np.nan))
    assert arm.jacobians(np.zeros((0, 7))).shape == (0, 6, 7)


def test_tasks() -> None:
    assert TASKS == ("pose", "position")
