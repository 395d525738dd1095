from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from ftrobot import (
    PAPER_JACOBIAN,
    ROBOT2_ORDER,
    InvalidOrderError,
    NotRealizableError,
    dh_forward_kinematics,
    dh_jacobian,
    synthesize,
)

from conftest import TABLE_I, random_realizable_jacobian, seeds


def _in_task_frame(syn, jac_base: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    r = syn.base_in_task[:3, :3]
    return np.vstack([r @ jac_base[:3], r @ jac_base[3:]])


def test_table_i_reproduced() -> None:
    syn = synthesize(PAPER_JACOBIAN)
    got = syn.dh.array
    for i, row in enumerate(TABLE_I):
        alpha, a, d, theta = row
        assert abs(math.remainder(math.degrees(got[i, 0]) - alpha, 360)) <= 1.0, (i, "alpha")
        assert abs(got[i, 1] - a) <= 0.015, (i, "a")
        assert abs(got[i, 2] - d) <= 0.015, (i, "d")
        assert abs(math.remainder(math.degrees(got[i, 3]) - theta, 360)) <= 1.0, (i, "theta")


def test_table_i_conventions() -> None:
    for order in (None, ROBOT2_ORDER):
        dh = synthesize(PAPER_JACOBIAN, order).dh
        assert dh.rows[0].d == pytest.approx(0, abs=1e-12)
        assert dh.rows[0].theta == pytest.approx(0, abs=1e-12)
        assert dh.rows[-1].alpha == pytest.approx(0, abs=1e-12)
        assert all(r.a >= 0 for r in dh.rows)


def test_tool_distance_is_last_a() -> None:
    syn = synthesize(PAPER_JACOBIAN)
    v_last = syn.jacobian[:3, -1]
    assert syn.dh.rows[-1].a == pytest.approx(np.linalg.norm(v_last), abs=1e-12)
    assert np.allclose(syn.frames[-1][:3, 3], 0)


def test_robot2_is_the_reordered_jacobian() -> None:
    syn = synthesize(PAPER_JACOBIAN, "7642315")
    assert syn.order == ROBOT2_ORDER
    np.testing.assert_array_equal(syn.jacobian_requested[:, 0], PAPER_JACOBIAN[:, 6])
    jac = _in_task_frame(syn, dh_jacobian(syn.dh))
    np.testing.assert_allclose(jac, syn.jacobian, atol=1e-9)


@settings(max_examples=80, deadline=None)
@given(seed=seeds)
def test_round_trip_random_realizable(seed: int) -> None:
    rng = np.random.default_rng(seed)
    j = random_realizable_jacobian(rng, n=7, scale=float(rng.uniform(0.2, 3.0)))
    j[3:] *= 1.0  # w already unit
    order = rng.permutation(7) + 1
    syn = synthesize(j, order, realize="check")
    expected = j[:, order - 1]
    jac = _in_task_frame(syn, dh_jacobian(syn.dh))
    np.testing.assert_allclose(jac, expected, atol=1e-9)
    # The tool frame is at the tool point, expressed in the Jacobian's frame.
    tool_in_task = syn.base_in_task @ dh_forward_kinematics(syn.dh)
    np.testing.assert_allclose(tool_in_task[:3, 3], 0, atol=1e-9)


def _line_jacobian(points: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    return np.vstack([np.cross(points, dirs).T, dirs.T])


def test_parallel_intersecting_coincident_axes_round_trip() -> None:
    z = np.array([0.0, 0.0, 1.0])
    x = np.array([1.0, 0.0, 0.0])
    y = np.array([0.0, 1.0, 0.0])
    points = np.array(
        [[1, 1, 0], [2, 1, 0], [2, 1, 0], [2, 1, 5], [0, 0, 0], [0, 0, 0], [0, 0, 0]], dtype=float
    )
    dirs = np.array([z, z, z, x, y, z, z])  # parallel, coincident, intersecting, tool on axis
    j = _line_jacobian(points, dirs)
    syn = synthesize(j, realize="check")
    jac = _in_task_frame(syn, dh_jacobian(syn.dh))
    np.testing.assert_allclose(jac, j, atol=1e-9)
    rows = syn.dh.rows
    assert rows[1].a == pytest.approx(0, abs=1e-12)  # coincident axes 2 and 3
    assert rows[-1].a == pytest.approx(0, abs=1e-12)  # tool point on axis 7
    assert all(np.isfinite(syn.dh.array).all() for _ in [0])


def test_bad_input() -> None:
    with pytest.raises(InvalidOrderError):
        synthesize(PAPER_JACOBIAN, "1234566")
    j = PAPER_JACOBIAN.copy()
    j[3:, 2] *= 2
    with pytest.raises(NotRealizableError, match="column 3"):
        synthesize(j)
    with pytest.raises(NotRealizableError):
        synthesize(PAPER_JACOBIAN, realize="check")
