"""The batched engine against Pinocchio."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ftrobot import fault_tolerance, load_robot
from ftrobot.kinematics.engine import BatchEngine


@pytest.fixture(scope="module", params=["robot1", "robot2", "panda", "xarm7"])
def engine(request) -> BatchEngine:  # type: ignore[no-untyped-def]
    return BatchEngine(load_robot(request.param))


def test_fk_and_jacobian_match_pinocchio(engine: BatchEngine) -> None:
    arm = engine.arm
    qs = arm.random_configurations(500, np.random.default_rng(1))
    rots, pos, jac = engine.fk_jacobian(qs)
    for i in range(0, 500, 5):
        m = arm.forward_kinematics(qs[i])
        np.testing.assert_allclose(rots[i], m.rotation, atol=1e-9)
        np.testing.assert_allclose(pos[i], m.translation, atol=1e-9)
        np.testing.assert_allclose(jac[i], arm.jacobian(qs[i]), atol=1e-9)
    np.testing.assert_allclose(engine.positions(qs), pos, atol=1e-12)


@pytest.mark.parametrize("task,rows", [("pose", slice(0, 6)), ("position", slice(0, 3))])
def test_k_matches_svd(engine: BatchEngine, task: str, rows: slice) -> None:
    qs = engine.arm.random_configurations(200, np.random.default_rng(2))
    k, worst, sig = engine.fault_tolerance(qs, task)  # type: ignore[arg-type]
    for i in range(0, 200, 4):
        ref = fault_tolerance(engine.arm.jacobian(qs[i])[rows])
        np.testing.assert_allclose(sig[i], ref.sigma_after_failure, atol=1e-8)
        assert k[i] == pytest.approx(ref.k, abs=1e-8)
        if ref.k > 1e-6:
            assert worst[i] == ref.worst_joint


@pytest.mark.parametrize("mode", ["position", "pose"])
def test_ik_successes_are_genuine(engine: BatchEngine, mode: str) -> None:
    arm = engine.arm
    qs = arm.random_configurations(300, np.random.default_rng(3))
    rots, pos, _ = engine.fk_jacobian(qs)
    if arm.wraps.all():  # the paper's arms: full-turn joints, start from the design point
        res = engine.ik(pos, rots, mode=mode)  # type: ignore[arg-type]
        assert res.success.mean() > 0.6
    else:  # tight joint limits: start near the target (0.3 rad noise)
        starts = arm.clip_to_limits(qs + np.random.default_rng(4).normal(0, 0.3, qs.shape))
        res = engine.ik(pos, rots, q0=starts, mode=mode)  # type: ignore[arg-type]
        assert res.success.mean() > 0.9
    tol_p = engine.options.tol_pos * engine.length_scale
    for i in np.flatnonzero(res.success):
        m = arm.forward_kinematics(res.q[i])
        assert np.linalg.norm(m.translation - pos[i]) <= tol_p * (1 + 1e-6)
        if mode == "pose":
            assert np.linalg.norm(pin.log3(rots[i] @ m.rotation.T)) <= engine.options.tol_rot * 1.01
        assert arm.within_limits(res.q[i])


def test_ik_never_leaves_joint_limits() -> None:
    engine = BatchEngine(load_robot("panda"))
    rng = np.random.default_rng(4)
    targets = rng.uniform(-1.2, 1.2, size=(400, 3))  # many unreachable
    quats = rng.normal(size=(400, 4))
    rots = np.stack([pin.Quaternion(*(q / np.linalg.norm(q))).matrix() for q in quats])
    for mode in ("position", "pose"):
        res = engine.ik(targets, rots, mode=mode)  # type: ignore[arg-type]
        assert np.all(res.q >= engine.arm.lower - 1e-12)
        assert np.all(res.q <= engine.arm.upper + 1e-12)


def test_bad_shapes() -> None:
    from ftrobot import InvalidOptionError

    engine = BatchEngine(load_robot("robot1"))
    with pytest.raises(InvalidOptionError):
        engine.fk_jacobian(np.zeros((3, 6)))
    with pytest.raises(InvalidOptionError):
        engine.ik(np.zeros((2, 2)), mode="position")
    with pytest.raises(InvalidOptionError):
        engine.ik(np.zeros((2, 3)), None, mode="pose")
    assert math.isfinite(float(engine.fault_tolerance(np.zeros((1, 7)))[0][0]))


def test_sincos_matches_libm() -> None:
    import numba as nb

    from ftrobot.kinematics.kernels import sincos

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
