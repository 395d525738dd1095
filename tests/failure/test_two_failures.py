"""Two locked joints (ftrobot.failure.pairs) against what must hold for any arm and a known case."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numba
import numpy as np
import pytest

from ftrobot import DHTable, InvalidOptionError, VolumeOptions, dh_to_urdf, load_arm
from ftrobot.arm.model import ArmModel
from ftrobot.failure.grid import lock_angles_with_design
from ftrobot.failure.pairs import (
    PairOptions,
    least_matrix,
    locked_pair,
    pair_count,
    pair_full_configuration,
    two_failure_analysis,
)

D1, D3, D5 = 0.317, 0.45, 0.48


@pytest.fixture(autouse=True)
def _numba_threads() -> Iterator[None]:
    """One numba thread (the R_max ascents' one-configuration calls are faster so; the worker
    count changes no number, as the last test checks); the thread count is given back."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.fixture(scope="module")
def spherical_wrist(tmp_path_factory: pytest.TempPathFactory) -> ArmModel:
    """Spherical shoulder, elbow, spherical wrist, tool point at the wrist centre (joints 5-7
    turn about it), as in test_failure_grid."""
    deg = math.radians
    rows = [
        [deg(-90), 0, D1, 0.1],
        [deg(90), 0, 0, 0.4],
        [deg(-90), 0, D3, 0.2],
        [deg(90), 0, 0, 1.2],
        [deg(-90), 0, D5, 0.3],
        [deg(90), 0, 0, 0.9],
        [0, 0, 0, 0.2],
    ]
    path = tmp_path_factory.mktemp("sw2") / "spherical_wrist.urdf"
    path.write_text(dh_to_urdf(DHTable.from_array(rows), "spherical_wrist"))
    return load_arm(path)


def test_locked_pair_is_the_arm_with_both_joints_fixed(robot1: ArmModel) -> None:
    rng = np.random.default_rng(11)
    pairs = [(1, 2), (1, 7), (3, 5), (4, 6), (6, 7), (2, 6)]
    for f, g in pairs:
        a = float(rng.uniform(robot1.lower[f - 1], robot1.upper[f - 1]))
        b = float(rng.uniform(robot1.lower[g - 1], robot1.upper[g - 1]))
        both = locked_pair(robot1, (g, b), (f, a))  # either order
        assert both.n == robot1.n - 2
        np.testing.assert_array_equal(both.lower, np.delete(robot1.lower, [f - 1, g - 1]))
        np.testing.assert_array_equal(both.design_q, np.delete(robot1.design_q, [f - 1, g - 1]))
        first, second = robot1.locked(f, a).failure, robot1.locked(g, b).failure
        assert first is not None and second is not None
        for q in both.random_configurations(10, rng):
            full = pair_full_configuration(q, first, second)
            assert full[f - 1] == a and full[g - 1] == b
            np.testing.assert_allclose(
                both.forward_kinematics(q).homogeneous,
                robot1.forward_kinematics(full).homogeneous,
                atol=1e-12,
            )
            np.testing.assert_allclose(
                both.jacobian(q),
                np.delete(robot1.jacobian(full), [f - 1, g - 1], axis=1),
                atol=1e-12,
            )
    with pytest.raises(InvalidOptionError, match="given twice"):
        locked_pair(robot1, (3, 0.0), (3, 1.0))
    with pytest.raises(InvalidOptionError, match="out of range"):
        locked_pair(robot1, (3, 0.0), (8, 1.0))
    with pytest.raises(InvalidOptionError, match="already has joint"):
        locked_pair(robot1, (1, 0.0), (2, 0.0)).locked(1, 0.0)


def test_pair_grid_has_the_design_angle_among_its_angles(robot1: ArmModel, panda: ArmModel) -> None:
    for arm in (robot1, panda):
        for joint in range(1, arm.n + 1):
            for count in (1, 2, 7):
                angles, design = lock_angles_with_design(arm, joint, count)
                assert angles[design] == arm.design_q[joint - 1]
                assert list(angles) == sorted(angles)
                assert len(angles) == count or (len(angles) == count - 1 and count > 1)
    # Robot 1's 7 joints at 7 angles: the benchmark's 21 pairs x 49 angle pairs
    assert pair_count(robot1, PairOptions()) == 21 * 49
    with pytest.raises(InvalidOptionError, match="twice"):
        PairOptions(pairs=((4, 4),))
    with pytest.raises(InvalidOptionError, match="given twice"):
        PairOptions(pairs=((4, 6), (6, 4)))
    with pytest.raises(InvalidOptionError, match="at least two joints"):
        PairOptions(joints=(3,)).pair_list(robot1)


def test_two_locks_reach_no_more_than_each_single_lock(robot1: ArmModel) -> None:
    """A doubly locked configuration is one of each singly locked arm: sample by sample, reached
    with (f, a) and (g, b) locked implies reached with (f, a) alone and with (g, b) alone. Run
    with the pair prefilter off, so that the doubly locked arm is asked every pre-failure
    sample and the implication is measured, not built in; with it on, the flags are the same.

    The implication is exact; the IK is not: a single lock's IK can miss a target its doubly
    locked arm reaches (with 3 restarts, 2 of about 2,500 reached pair samples here, seed 3;
    none with the default 10 restarts, as run here)."""
    options = VolumeOptions(samples=400, seed=3, restarts=10)
    pairs = PairOptions(pairs=((2, 4), (4, 6)), angle_count=2, prefilter=False)
    free = two_failure_analysis(robot1, options, pairs, reach_samples=20_000)
    before = free.single.pre_reached("position")
    assert len(free.pairs) == 2 * 4
    for p in free.pairs:
        one, two = (free.single_lock(lk).reached["position"] for lk in p.locks)
        assert p.reached.sum() > 20
        assert not np.any(p.reached & ~one), p.locks
        assert not np.any(p.reached & ~two), p.locks
        assert np.all(p.iterations[~before] == 0)  # nothing asked beyond the pre-failure samples
        assert p.retained.of == int(before.sum())
    # locking a second joint loses something somewhere
    assert any(
        p.reached.sum() < free.single_lock(p.locks[0]).reached["position"].sum() for p in free.pairs
    )
    kept = two_failure_analysis(
        robot1,
        options,
        PairOptions(pairs=((2, 4), (4, 6)), angle_count=2),
        reach_samples=20_000,
        single=free.single,
    )
    for a, b in zip(free.pairs, kept.pairs, strict=True):
        np.testing.assert_array_equal(a.reached, b.reached)
    with pytest.raises(InvalidOptionError, match="not on the grid"):
        two_failure_analysis(robot1, options, PairOptions(pairs=((2, 4),)), single=free.single)
    vol, frac = kept.guaranteed_two()
    mask = np.logical_and.reduce([p.reached for p in kept.pairs])
    assert frac.count == int(mask.sum()) == vol.count


def test_two_wrist_joints_through_the_tool_point_keep_every_position(
    spherical_wrist: ArmModel,
) -> None:
    """Joints 5-7 turn about the wrist centre, the tool point: any two of them locked at any
    angles leave joints 1-4 and one wrist joint, and the first four place the wrist centre
    where the unlocked arm could. Every position survives; a pair with the elbow does not."""
    options = VolumeOptions(samples=1500, seed=1, restarts=3)
    pairs = PairOptions(pairs=((5, 6), (5, 7), (6, 7), (3, 4)), angle_count=2)
    result = two_failure_analysis(spherical_wrist, options, pairs, reach_samples=20_000)
    for p in result.pairs:
        assert p.retained.of > 300
        if p.joints == (3, 4):
            continue
        assert p.retained.fraction == 1.0, p.locks
    elbow = [p.retained for p in result.pairs if p.joints == (3, 4)]
    assert max(r.fraction + 4 * r.stderr for r in elbow) < 1.0
    least = least_matrix(result)
    assert least[4, 5] == least[5, 4] == least[5, 6] == 1.0
    assert math.isnan(least[0, 0]) and result.worst_pair() == (3, 4)


def test_numbers_do_not_depend_on_the_worker_count(robot1: ArmModel) -> None:
    options = VolumeOptions(samples=300, seed=5, restarts=2, chunk=64)
    pairs = PairOptions(pairs=((3, 6),), angle_count=2)
    before = numba.get_num_threads()
    try:
        runs = []
        for workers in (1, min(2, numba.config.NUMBA_NUM_THREADS)):  # type: ignore[attr-defined]
            numba.set_num_threads(workers)
            runs.append(two_failure_analysis(robot1, options, pairs, reach_samples=10_000))
    finally:
        numba.set_num_threads(before)
    a, b = runs
    for x, y in zip(a.pairs, b.pairs, strict=True):
        np.testing.assert_array_equal(x.reached, y.reached)
        np.testing.assert_array_equal(x.iterations, y.iterations)


def test_pa10_elbow_and_wrist_pitch_locked_straight_keep_no_position() -> None:
    """PA-10-like arm: joints 1-3 meet at the shoulder S, joint 5's axis passes through the wrist
    centre W and the tool point lies on joint 7's axis. With the elbow (4) locked, |W - S| is
    fixed; with the wrist pitch (6) locked at 0 the tool point lies on joint 5's axis, and with
    the elbow at 0 joint 5's axis passes through S: either way the tool point keeps a fixed
    distance from S, a sphere, of measure zero among the sampled positions. Both at 90 deg keep
    some (the control)."""
    from ftrobot import load_robot

    pa10 = load_robot("pa10")
    options = VolumeOptions(samples=1200, seed=2, restarts=4)
    pairs = PairOptions(pairs=((4, 6),), angles=(0.0, math.pi / 2))
    result = two_failure_analysis(pa10, options, pairs, reach_samples=20_000)
    assert len(result.pairs) == 4
    for p in result.pairs:
        a, b = (lk.angle for lk in p.locks)
        assert p.retained.of > 150
        if a == 0.0 or b == 0.0:
            assert p.retained.count == 0, p.locks
        else:
            assert p.retained.count > 4 * max(p.retained.stderr * p.retained.of, 1.0), p.retained
