"""The Python API of the batched kernels (:class:`BatchEngine`): shapes, tasks and errors.

The kernels themselves are checked against Pinocchio and numpy in
``test_fk.py``, ``test_k_kernel.py`` and ``test_ik_kernel.py``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from ftrobot import InvalidOptionError, load_robot
from ftrobot.kinematics.dispatch import TASK
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.kinematics.k_kernel import TaskRows


def test_bad_shapes() -> None:
    engine = BatchEngine(load_robot("robot1"))
    with pytest.raises(InvalidOptionError, match="k x 7"):
        engine.fk_jacobian(np.zeros((3, 6)))
    with pytest.raises(InvalidOptionError, match="k x 3"):
        engine.ik(np.zeros((2, 2)), mode="position")
    with pytest.raises(InvalidOptionError, match="rotations"):
        engine.ik(np.zeros((2, 3)), None, mode="pose")
    with pytest.raises(InvalidOptionError, match="mode"):
        engine.ik(np.zeros((2, 3)), mode="orientation")  # type: ignore[arg-type]
    assert math.isfinite(float(engine.fault_tolerance(np.zeros((1, 7)))[0][0]))


def test_task_rows() -> None:
    assert task_rows_of("pose") == TaskRows(0, 6)
    assert task_rows_of("position") == TaskRows(0, 3)
    with pytest.raises(InvalidOptionError, match="'pose' or 'position'"):
        task_rows_of("orientation")  # type: ignore[arg-type]


def test_results_do_not_depend_on_threads() -> None:
    """Rows split into tasks of TASK rows: one thread and all give the same bits."""
    engine = BatchEngine(load_robot("robot2"))
    qs = engine.arm.random_configurations(3 * TASK + 5, np.random.default_rng(1))
    rots, pos, _ = engine.fk_jacobian(qs)
    many = engine.fk_jacobian(qs), engine.fault_tolerance(qs), engine.ik(pos, rots)
    previous = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = engine.fk_jacobian(qs), engine.fault_tolerance(qs), engine.ik(pos, rots)
    finally:
        numba.set_num_threads(previous)
    for a, b in zip(many[0] + many[1], one[0] + one[1], strict=True):
        np.testing.assert_array_equal(a, b)
    for field in ("q", "status", "iterations", "position_error", "orientation_error"):
        np.testing.assert_array_equal(getattr(many[2], field), getattr(one[2], field))


def test_one_start_or_one_per_target() -> None:
    engine = BatchEngine(load_robot("panda"))
    qs = engine.arm.random_configurations(5, np.random.default_rng(2))
    _, pos, _ = engine.fk_jacobian(qs)
    each = engine.ik(pos, q0=qs, mode="position")
    assert each.success.all() and np.all(each.iterations == 0)  # started at the solutions
    shared = engine.ik(pos, q0=engine.arm.design_q, mode="position")
    np.testing.assert_array_equal(shared.q, engine.ik(pos, mode="position").q)
