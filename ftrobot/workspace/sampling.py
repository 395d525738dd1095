"""Sampling: positions uniform in a ball, unit quaternions by Eq. (10).

Samples are generated in fixed blocks of :data:`BLOCK` samples, block ``b``
from its own counter-based stream ``Philox(SeedSequence(seed, spawn_key=(b,)))``,
so sample ``i`` is the same whatever the chunk size or worker count that asks
for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ftrobot.jacobian.matrix import FloatArray

#: Samples per generation block (part of the sampling scheme: changing it
#: changes which samples a seed gives).
BLOCK = 4096


def block_rng(seed: int, block: int, stream: int = 0) -> np.random.Generator:
    """The generator of one block (``stream`` separates independent uses)."""
    return np.random.Generator(
        np.random.Philox(np.random.SeedSequence(seed, spawn_key=(stream, block)))
    )


def uniform_ball(rng: np.random.Generator, count: int, radius: float) -> FloatArray:
    """``count`` points uniform in the ball of ``radius`` [m] about the origin."""
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    r = radius * np.cbrt(rng.uniform(size=count))
    return direction * r[:, None]


def _disk(rng: np.random.Generator, count: int, x_low: float) -> tuple[FloatArray, FloatArray]:
    """Rejection sampling of (x, y) uniform on ``[x_low, 1] x [-1, 1]`` with ``x^2 + y^2 < 1``."""
    xs = np.empty(count)
    ys = np.empty(count)
    filled = 0
    while filled < count:
        need = count - filled
        m = int(need * 1.4) + 16
        x = rng.uniform(x_low, 1.0, size=m)
        y = rng.uniform(-1.0, 1.0, size=m)
        keep = (x * x + y * y) < 1.0
        take = min(int(keep.sum()), need)
        xs[filled : filled + take] = x[keep][:take]
        ys[filled : filled + take] = y[keep][:take]
        filled += take
    return xs, ys


def quaternions_eq10(rng: np.random.Generator, count: int) -> FloatArray:
    """Unit quaternions ``[s, vx, vy, vz]`` with ``s >= 0``, uniform on the half 3-sphere.

    Eq. (10): ``s`` and ``v_x`` uniform on ``[0, 1] x [-1, 1]`` with
    ``S1 = s^2 + v_x^2 < 1``; ``v'_y, v'_z`` uniform on ``[-1, 1]^2`` with
    ``S2 = v'_y^2 + v'_z^2 < 1``; then ``q = [s, v_x, sqrt((1 - S1)/S2) v'_y,
    sqrt((1 - S1)/S2) v'_z]`` (Marsaglia's method restricted to ``s >= 0``).
    """
    s, vx = _disk(rng, count, 0.0)
    vy, vz = _disk(rng, count, -1.0)
    s1 = s * s + vx * vx
    s2 = vy * vy + vz * vz
    f = np.sqrt((1.0 - s1) / s2)
    return np.stack([s, vx, f * vy, f * vz], axis=1)


def quaternion_to_matrix(quat: FloatArray) -> FloatArray:
    """Rotation matrices of unit quaternions ``[s, vx, vy, vz]`` (``k x 3 x 3``)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    out = np.empty((quat.shape[0], 3, 3))
    out[:, 0, 0] = 1 - 2 * (y * y + z * z)
    out[:, 0, 1] = 2 * (x * y - z * w)
    out[:, 0, 2] = 2 * (x * z + y * w)
    out[:, 1, 0] = 2 * (x * y + z * w)
    out[:, 1, 1] = 1 - 2 * (x * x + z * z)
    out[:, 1, 2] = 2 * (y * z - x * w)
    out[:, 2, 0] = 2 * (x * z - y * w)
    out[:, 2, 1] = 2 * (y * z + x * w)
    out[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def rotation_angle(quat: FloatArray) -> FloatArray:
    """Rotation angle ``2 acos(s)`` in [0, pi] of quaternions with ``s >= 0``."""
    return 2.0 * np.arccos(np.clip(quat[:, 0], -1.0, 1.0))


def rotation_angle_cdf(angle: FloatArray) -> FloatArray:
    """CDF of the angle of a uniform random rotation: ``(t - sin t) / pi``."""
    return (angle - np.sin(angle)) / math.pi


@dataclass(frozen=True)
class SampleBlock:
    """Samples ``start .. start + count - 1`` of a workspace sampling run.

    Attributes:
        positions: ``count x 3`` target positions [m].
        quaternions: ``count x 4`` target orientations ``[s, vx, vy, vz]``.
        rotations: ``count x 3 x 3`` the same as matrices.
        restarts: ``count x R x n`` random restart configurations [rad].
    """

    positions: FloatArray
    quaternions: FloatArray
    rotations: FloatArray
    restarts: FloatArray


def _span(start: int, stop: int) -> tuple[range, slice]:
    """The blocks that hold samples ``start <= i < stop``, and where those samples sit in them."""
    first, last = start // BLOCK, (stop - 1) // BLOCK
    lo = start - first * BLOCK
    return range(first, last + 1), slice(lo, lo + (stop - start))


def workspace_positions(seed: int, start: int, stop: int, radius: float) -> FloatArray:
    """The target positions [m] of samples ``start <= i < stop`` (``(stop - start) x 3``).

    The same as ``workspace_samples(seed, start, stop, radius, ...).positions``
    without drawing the orientations and restarts: the positions are the first
    draws of each block.
    """
    if not 0 <= start < stop:
        return np.empty((0, 3))
    blocks, part = _span(start, stop)
    pos = [uniform_ball(block_rng(seed, b), BLOCK, radius) for b in blocks]
    return np.ascontiguousarray(np.concatenate(pos)[part])


def workspace_samples(
    seed: int,
    start: int,
    stop: int,
    radius: float,
    lower: FloatArray,
    upper: FloatArray,
    restarts: int,
) -> SampleBlock:
    """Samples ``start <= i < stop``, identical for any way of splitting the range.

    Per block: the positions (:func:`uniform_ball`), then the orientations
    (:func:`quaternions_eq10`), then the restart configurations.
    """
    n = lower.shape[0]
    blocks, part = _span(start, stop)
    pos, quat, rest = [], [], []
    for b in blocks:
        rng = block_rng(seed, b)
        pos.append(uniform_ball(rng, BLOCK, radius))
        quat.append(quaternions_eq10(rng, BLOCK))
        rest.append(rng.uniform(lower, upper, size=(BLOCK, max(restarts, 0), n)))
    p = np.concatenate(pos)[part]
    q = np.concatenate(quat)[part]
    r = np.concatenate(rest)[part]
    return SampleBlock(
        positions=np.ascontiguousarray(p),
        quaternions=np.ascontiguousarray(q),
        rotations=quaternion_to_matrix(q),
        restarts=np.ascontiguousarray(r),
    )
