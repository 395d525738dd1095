"""The compiled FK, Jacobian and orientation error against Pinocchio and numpy."""

from __future__ import annotations

from pathlib import Path

import numba as nb
import numpy as np
import pinocchio as pin
import pytest

from ftrobot import load_arm, load_robot
from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.chain import chain_from_arm
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.fk import fk_jac, fk_position, log3_error, sincos

from conftest import random_rotation

#: A 7-joint arm with x, y, z, general and unaligned (-y) axes and some joint limits.
MIXED_AXES = Path(__file__).with_name("mixed_axes.urdf")


def load_test_arm(name: str) -> ArmModel:
    """A bundled robot, or the mixed-axes test arm."""
    return load_arm(MIXED_AXES) if name == "mixed_axes" else load_robot(name)


@pytest.fixture(scope="module", params=["robot1", "panda", "xarm7", "mixed_axes"])
def arm(request) -> ArmModel:  # type: ignore[no-untyped-def]
    return load_test_arm(request.param)


def test_the_test_arm_has_every_axis_kind() -> None:
    chain = chain_from_arm(load_arm(MIXED_AXES))
    assert set(chain.kinds.tolist()) == {0, 1, 2, 3}
    assert 0 < chain.wraps.sum() < chain.n


def test_fk_and_jacobian_match_pinocchio(arm: ArmModel) -> None:
    """Tip pose and ``LOCAL_WORLD_ALIGNED`` Jacobian, one configuration at a time."""
    chain = chain_from_arm(arm).arrays
    qs = arm.random_configurations(100, np.random.default_rng(1))
    r, p, jac = np.empty((3, 3)), np.empty(3), np.empty((6, arm.n))
    p_only = np.empty(3)
    for q in qs:
        fk_jac(q, chain, r, p, jac)
        fk_position(q, chain, p_only)
        m = arm.forward_kinematics(q)
        np.testing.assert_allclose(r, m.rotation, atol=1e-12)
        np.testing.assert_allclose(p, m.translation, atol=1e-12)
        np.testing.assert_allclose(jac, arm.jacobian(q), atol=1e-12)
        np.testing.assert_allclose(p_only, p, atol=1e-14)


def test_batched_fk_matches_pinocchio(arm: ArmModel) -> None:
    """The threaded batch (more rows than one task) gives every row its own FK."""
    engine = BatchEngine(arm)
    qs = arm.random_configurations(500, np.random.default_rng(2))
    rots, pos, jac = engine.fk_jacobian(qs)
    for i in range(0, 500, 7):
        m = arm.forward_kinematics(qs[i])
        np.testing.assert_allclose(rots[i], m.rotation, atol=1e-12)
        np.testing.assert_allclose(pos[i], m.translation, atol=1e-12)
        np.testing.assert_allclose(jac[i], arm.jacobian(qs[i]), atol=1e-12)
    np.testing.assert_allclose(engine.positions(qs), pos, atol=1e-14)


def test_sincos_matches_libm() -> None:
    @nb.njit(cache=False)
    def both(x, c, s):  # type: ignore[no-untyped-def]
        for i in range(x.shape[0]):
            c[i], s[i] = sincos(x[i])

    rng = np.random.default_rng(3)
    x = np.concatenate(
        [
            rng.uniform(-4 * np.pi, 4 * np.pi, 200_000),
            rng.uniform(-1e5, 1e5, 1000),
            np.arange(-16, 17) * np.pi / 4,  # quadrant edges
        ]
    )
    c, s = np.empty_like(x), np.empty_like(x)
    both(x, c, s)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=5e-16)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=5e-16)


def _rotations_of_every_regime(rng: np.random.Generator) -> list[np.ndarray]:
    """Random rotations, tiny ones (series branch), and ones at and near pi (axis branch)."""
    out = [random_rotation(rng) for _ in range(200)]
    for angle in (0.0, 1e-9, 1e-7, 3e-6, np.pi - 1e-3, np.pi - 5e-5, np.pi - 1e-8, np.pi):
        for _ in range(10):
            axis = rng.normal(size=3)
            out.append(pin.exp3(angle * axis / np.linalg.norm(axis)))
    for k in range(3):  # half turns about the coordinate axes (exact entries)
        axis = np.zeros(3)
        axis[k] = 1.0
        out.append(2 * np.outer(axis, axis) - np.eye(3))
    return out


def test_log3_error_matches_pinocchio() -> None:
    """``log3(rt @ r.T)`` and its angle, in every branch.

    Elsewhere the rotation vector is ``theta / (2 sin theta)`` times the skew
    part of ``M``: each of its entries carries a few eps of round-off from the
    three-term products of ``M`` (in both implementations), which that factor
    multiplies.
    Within 1e-4 rad of a half turn the axis comes from the diagonal of
    ``M = rt r^T``, where ``(M_kk + 1) / 2 = u_k^2 + (1 - u_k^2) d^2 / 4`` at the
    angle ``pi - d``: a component is off by at most ``d / 2`` (plus the square
    root of round-off), and at ``d = 0`` the sign of the axis is free.
    """
    rng = np.random.default_rng(4)
    out = np.full(6, np.nan)
    for rel in _rotations_of_every_regime(rng):
        r = random_rotation(rng)
        rt = rel @ r
        theta = log3_error(rt, r, out, 3)
        ref = pin.log3(rt @ r.T)
        assert theta == pytest.approx(np.linalg.norm(ref), abs=1e-12)
        d = np.pi - theta
        eps = np.finfo(float).eps
        tol = 32 * eps * (1 + theta / max(np.sin(theta), eps)) if d > 1e-4 else d / 2 + 1e-7
        err = np.abs(out[3:] - ref).max()
        if d < 1e-6:  # v and -v are (nearly) the same half turn
            err = min(err, np.abs(out[3:] + ref).max())
        assert err <= tol, (theta, out[3:], ref)
    assert np.all(np.isnan(out[:3]))  # only out[offset:offset+3] is written
