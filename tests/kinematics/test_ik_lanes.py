"""The IK on lanes of SIMD: its FK against Pinocchio, its solves against one-at-a-time IK."""

from __future__ import annotations

from pathlib import Path

import numba as nb
import numpy as np
import pinocchio as pin
import pytest

from ftrobot import load_arm, load_robot
from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.chain import chain_from_arm
from ftrobot.kinematics.dispatch import LANE_TASK
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.fk import fk_jac
from ftrobot.kinematics.fk_lanes import fk_jac_lanes
from ftrobot.kinematics.ik_kernel import MAX_ITERATIONS, STAGNATED
from ftrobot.kinematics.ik_lanes import LANES

from conftest import random_rotation

ARMS = ["robot1", "panda", "xarm7", "mixed_axes"]


def load_test_arm(name: str) -> ArmModel:
    """A bundled robot, or the mixed-axes test arm of ``test_fk.py`` (every axis kind)."""
    if name == "mixed_axes":
        return load_arm(Path(__file__).with_name("mixed_axes.urdf"))
    return load_robot(name)


def lanes_fk(arm: ArmModel, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`fk_jac_lanes` of ``qs`` (k x n, as k lanes): rotations, positions, Jacobians."""
    k = qs.shape[0]
    fr, fp, jac = np.empty((9, k)), np.empty((3, k)), np.empty((6, arm.n, k))
    fk_jac_lanes(np.ascontiguousarray(qs.T), chain_from_arm(arm).arrays, fr, fp, jac, k)
    return fr.T.reshape(k, 3, 3), fp.T, np.moveaxis(jac, 2, 0)


@pytest.mark.parametrize("name", ARMS)
def test_lane_fk_matches_pinocchio_and_the_scalar_fk(name: str) -> None:
    """Every lane's tip pose and Jacobian: Pinocchio's to 1e-12, ``fk_jac``'s to rounding."""
    arm = load_test_arm(name)
    qs = arm.random_configurations(37, np.random.default_rng(1))  # not a multiple of 4
    rots, pos, jacs = lanes_fk(arm, qs)
    chain = chain_from_arm(arm).arrays
    r, p, jac = np.empty((3, 3)), np.empty(3), np.empty((6, arm.n))
    for i, q in enumerate(qs):
        m = arm.forward_kinematics(q)
        np.testing.assert_allclose(rots[i], m.rotation, atol=1e-12)
        np.testing.assert_allclose(pos[i], m.translation, atol=1e-12)
        np.testing.assert_allclose(jacs[i], arm.jacobian(q), atol=1e-12)
        fk_jac(q, chain, r, p, jac)
        np.testing.assert_allclose(rots[i], r, rtol=0, atol=1e-14)
        np.testing.assert_allclose(pos[i], p, rtol=0, atol=1e-14)
        np.testing.assert_allclose(jacs[i], jac, rtol=0, atol=1e-14)


def both_ways(
    arm: ArmModel, options: IKOptions, pos: np.ndarray, rots: np.ndarray, q0: np.ndarray, mode: str
):  # type: ignore[no-untyped-def]
    """The same solves on lanes and one at a time."""
    lanes = BatchEngine(arm, options, lanes=True).ik(pos, rots, q0=q0, mode=mode)  # type: ignore[arg-type]
    single = BatchEngine(arm, options, lanes=False).ik(pos, rots, q0=q0, mode=mode)  # type: ignore[arg-type]
    return lanes, single


@pytest.mark.parametrize("name", ["robot1", "mixed_axes"])
@pytest.mark.parametrize("mode", ["pose", "position"])
@pytest.mark.parametrize("adaptive", [False, True])
def test_lanes_follow_the_one_at_a_time_solves(name: str, mode: str, adaptive: bool) -> None:
    """The same statuses and step counts; the solutions to rounding; successes are genuine.

    The lanes do the operations of ``ik_solve`` in its order, so the iterates
    agree to a few units of rounding; a solve decided by a margin of rounding
    could end otherwise, so one in a hundred may differ (none does here).
    """
    arm = load_test_arm(name)
    rng = np.random.default_rng(5)
    count = 3 * LANES + 5
    qs = arm.random_configurations(count, rng)
    rots, pos, _ = BatchEngine(arm).fk_jacobian(qs)
    starts = arm.random_configurations(count, rng)
    options = IKOptions(adaptive=adaptive)
    lanes, single = both_ways(arm, options, pos, rots, starts, mode)
    assert np.mean(lanes.status == single.status) >= 0.99
    assert np.mean(lanes.iterations == single.iterations) >= 0.99
    same = (lanes.status == single.status) & (lanes.iterations == single.iterations)
    assert np.median(np.abs(lanes.q - single.q)[same]) < 1e-12
    assert 0.2 < lanes.success.mean()
    tol_p = options.tol_pos * BatchEngine(arm).length_scale
    for i in np.flatnonzero(lanes.success):
        m = arm.forward_kinematics(lanes.q[i])
        assert np.linalg.norm(m.translation - pos[i]) <= tol_p * (1 + 1e-6)
        assert lanes.position_error[i] <= tol_p
        if mode == "pose":
            assert np.linalg.norm(pin.log3(rots[i] @ m.rotation.T)) <= options.tol_rot * 1.01
        assert arm.within_limits(lanes.q[i])


def test_a_row_does_not_depend_on_its_lane_or_task() -> None:
    """Rows shuffled, over several tasks and threads: the same results, bit for bit.

    A lane's solve reads only its own target; which lane takes it, and when,
    does not matter.
    """
    arm = load_robot("robot1")
    engine = BatchEngine(arm, IKOptions(adaptive=True))
    rng = np.random.default_rng(6)
    count = LANE_TASK + 3 * LANES + 7
    qs = arm.random_configurations(count, rng)
    rots, pos, _ = engine.fk_jacobian(qs)
    starts = arm.random_configurations(count, rng)
    whole = engine.ik(pos, rots, q0=starts)
    order = rng.permutation(count)
    threads = nb.get_num_threads()
    try:
        nb.set_num_threads(1)
        shuffled = engine.ik(pos[order], rots[order], q0=starts[order])
    finally:
        nb.set_num_threads(threads)
    for field in ("q", "status", "iterations", "position_error", "orientation_error"):
        np.testing.assert_array_equal(getattr(shuffled, field), getattr(whole, field)[order])
    for part in (slice(0, 1), slice(0, LANES - 1), slice(5, 5 + LANES + 1)):
        alone = engine.ik(pos[part], rots[part], q0=starts[part])
        np.testing.assert_array_equal(alone.q, whole.q[part])
        np.testing.assert_array_equal(alone.status, whole.status[part])


def test_no_targets_and_the_step_limits() -> None:
    """Zero targets; one and two steps; unreachable targets fail, as one at a time."""
    arm = load_robot("robot1")
    none = BatchEngine(arm).ik(np.empty((0, 3)), mode="position")
    assert none.q.shape == (0, arm.n) and none.status.shape == (0,)
    rng = np.random.default_rng(7)
    far = rng.uniform(-40, 40, size=(LANES + 3, 3))
    rots = np.stack([random_rotation(rng) for _ in range(LANES + 3)])
    for options in (IKOptions(max_iter=1), IKOptions(max_iter=2), IKOptions()):
        for mode in ("position", "pose"):
            lanes, single = both_ways(arm, options, far, rots, arm.design_q, mode)
            np.testing.assert_array_equal(lanes.status, single.status)
            np.testing.assert_array_equal(lanes.iterations, single.iterations)
            if options.max_iter == 1:
                assert set(lanes.status.tolist()) <= {MAX_ITERATIONS, STAGNATED}
    assert not lanes.success.any()
