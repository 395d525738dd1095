"""Uniformity of the samplers, tested with real statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from ftrobot.workspace.sampling import (
    BLOCK,
    quaternion_to_matrix,
    quaternions_eq10,
    rotation_angle,
    rotation_angle_cdf,
    uniform_ball,
    workspace_positions,
    workspace_samples,
)


def test_quaternions_are_unit_with_nonnegative_scalar() -> None:
    q = quaternions_eq10(np.random.default_rng(0), 50_000)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert np.all(q[:, 0] >= 0)


def test_rotation_angle_has_haar_density() -> None:
    """KS test of the angle against the Haar CDF (t - sin t) / pi."""
    q = quaternions_eq10(np.random.default_rng(1), 40_000)
    result = stats.kstest(rotation_angle(q), rotation_angle_cdf)
    assert result.pvalue > 1e-3


def test_rotation_axis_is_isotropic() -> None:
    q = quaternions_eq10(np.random.default_rng(2), 40_000)
    axis = q[:, 1:] / np.linalg.norm(q[:, 1:], axis=1, keepdims=True)
    for i in range(3):  # each axis coordinate of a uniform direction is uniform on [-1, 1]
        assert stats.kstest(axis[:, i], stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_biased_sampler_is_rejected_by_the_same_test() -> None:
    """The test can fail: normalized uniform-cube quaternions are not uniform."""
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, size=(40_000, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    assert stats.kstest(rotation_angle(q), rotation_angle_cdf).pvalue < 1e-3


def test_ball_radii_follow_r_cubed() -> None:
    p = uniform_ball(np.random.default_rng(4), 40_000, 2.5)
    r = np.linalg.norm(p, axis=1)
    assert r.max() <= 2.5
    assert stats.kstest((r / 2.5) ** 3, "uniform").pvalue > 1e-3
    direction = p / r[:, None]
    assert stats.kstest(direction[:, 2], stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_matrix_is_rotation() -> None:
    q = quaternions_eq10(np.random.default_rng(5), 100)
    r = quaternion_to_matrix(q)
    np.testing.assert_allclose(
        r @ np.transpose(r, (0, 2, 1)), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
    )
    assert np.allclose(np.linalg.det(r), 1.0)
    angle = np.arccos(np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1, 1))
    np.testing.assert_allclose(angle, rotation_angle(q), atol=1e-6)


def test_samples_do_not_depend_on_the_split() -> None:
    lo, hi = np.full(7, -math.pi), np.full(7, math.pi)
    whole = workspace_samples(7, 0, 2 * BLOCK + 100, 3.0, lo, hi, 2)
    a = workspace_samples(7, 0, 1000, 3.0, lo, hi, 2)
    b = workspace_samples(7, 1000, 2 * BLOCK + 100, 3.0, lo, hi, 2)
    np.testing.assert_array_equal(np.concatenate([a.positions, b.positions]), whole.positions)
    np.testing.assert_array_equal(np.concatenate([a.restarts, b.restarts]), whole.restarts)
    other = workspace_samples(8, 0, 1000, 3.0, lo, hi, 2)
    assert not np.allclose(other.positions, a.positions)


@pytest.mark.parametrize(
    "start,stop",
    [(0, 1), (0, 500), (BLOCK - 3, BLOCK + 3), (100, 2 * BLOCK + 100), (3 * BLOCK, 3 * BLOCK + 1)],
)
@pytest.mark.parametrize("restarts,n", [(0, 7), (3, 6)])
def test_positions_alone_equal_the_samples_positions(
    start: int, stop: int, restarts: int, n: int
) -> None:
    """Whatever the restarts and joints the samples also draw, the positions are the same."""
    lo, hi = np.full(n, -1.0), np.full(n, 2.0)
    for seed, radius in ((0, 1.0), (11, 7.5)):
        want = workspace_samples(seed, start, stop, radius, lo, hi, restarts).positions
        got = workspace_positions(seed, start, stop, radius)
        np.testing.assert_array_equal(got, want)
        assert got.flags.c_contiguous and got.shape == (stop - start, 3)


def test_positions_of_an_empty_range() -> None:
    assert workspace_positions(0, 5, 5, 1.0).shape == (0, 3)
