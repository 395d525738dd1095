"""The compiled per-sample kernel: what it decides without IK, and the wrist test."""

from __future__ import annotations

import numpy as np
import pytest

from ftrobot import load_robot
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.workspace import classify as vk
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.sampling import workspace_samples
from ftrobot.workspace.volumes import classify_samples, run_volumes, wrist_cuts


def _plan(engine: BatchEngine, options: VolumeOptions) -> vk.Plan:
    return vk.Plan(
        chain=engine.chain.arrays,
        q_design=engine.arm.design_q,
        design_ik=engine.options.params(engine.length_scale),
        restart_ik=options.restart_ik.params(engine.length_scale),
        task=task_rows_of(options.task),
        track=int(options.track_path),
    )


def test_kernel_decides_what_it_can_without_ik(robot1) -> None:  # type: ignore[no-untyped-def]
    """Beyond the reach cut: flags 0 and no IK; within it: INSIDE, NaN K where not reached."""
    engine = BatchEngine(robot1)
    options = VolumeOptions(samples=400, seed=1, restarts=2)
    c = engine.chain
    block = workspace_samples(1, 0, 400, 10.0, c.lower, c.upper, options.restarts)
    out = SampleResults.empty(400)
    reach = 6.0
    samples = vk.Samples(
        block.positions,
        block.rotations,
        block.restarts,
        np.full(len(block.positions), vk.ASK_ALL, np.int8),
    )
    vk.volume_samples(samples, vk.Cuts(reach, np.inf, np.inf), _plan(engine, options), out.arrays)
    beyond = np.linalg.norm(block.positions, axis=1) > reach
    assert 0 < beyond.sum() < 400
    assert np.all(out.flags[beyond] == 0) and np.all(out.iterations[beyond] == 0)
    assert np.all(out.flags[~beyond] & vk.INSIDE)
    assert not np.any(out.flags & vk.WRIST_CUT)  # no wrist cuts given
    no_pose = (out.flags & vk.POSE_ANY) == 0
    assert np.all(np.isnan(out.k_any[no_pose])) and np.all(out.crossed[no_pose] == -1)
    design = (out.flags & vk.POSE_DESIGN) != 0
    np.testing.assert_array_equal(out.k_any[design], out.k_design[design])
    assert np.all(out.kmin_path[design] <= out.k_design[design])
    # a pose reached means its position was reached
    assert np.all(out.flags[~no_pose] & vk.POS_ANY)


def test_driver_runs_the_same_kernel(robot1) -> None:  # type: ignore[no-untyped-def]
    """:func:`classify_samples` is the kernel on the block of samples with the run's cuts."""
    engine = BatchEngine(robot1)
    options = VolumeOptions(samples=300, seed=2, restarts=3)
    c = engine.chain
    r_max = 9.4075
    block = workspace_samples(2, 0, 300, 1.1 * r_max, c.lower, c.upper, options.restarts)
    out = SampleResults.empty(300)
    samples = vk.Samples(
        block.positions,
        block.rotations,
        block.restarts,
        np.full(len(block.positions), vk.ASK_ALL, np.int8),
    )
    cuts = vk.Cuts(r_max * (1 + 1e-9), *wrist_cuts(None))
    vk.volume_samples(samples, cuts, _plan(engine, options), out.arrays)
    ref = classify_samples(engine, r_max, options, 0, 300)
    for field in vk.SampleArrays._fields:
        np.testing.assert_array_equal(getattr(out, field), getattr(ref, field))


@pytest.mark.parametrize("name", ["robot1", "robot2", "pa10", "panda", "xarm7"])
def test_wrist_test_is_a_necessary_condition(name: str) -> None:
    """Poses of random configurations pass the wrist test, with the exact wrist reach.

    Pinocchio's joint origins check the geometry: joint n's origin is where the
    tip pose puts it, and joint n - 1's lies on the circle the test uses.
    """
    import pinocchio as pin

    from ftrobot.workspace.reach import wrist_reach

    arm = load_robot(name)
    engine = BatchEngine(arm)
    w = wrist_reach(engine, samples=20_000)
    qs = arm.random_configurations(300, np.random.default_rng(6))
    rots, pos, _ = engine.fk_jacobian(qs)
    c = engine.chain
    n = c.n
    for i in range(300):
        pin.forwardKinematics(arm.model, arm.data, arm.clip_to_limits(qs[i]))
        o_last = arm.data.oMi[n].translation
        o_second = arm.data.oMi[n - 1].translation
        q_frame = rots[i] @ c.rotations[n].T
        np.testing.assert_allclose(o_last, pos[i] - q_frame @ c.translations[n], atol=1e-9)
        assert np.linalg.norm(o_last) <= w.last * (1 + 1e-9)
        assert np.linalg.norm(o_second) <= w.second_last * (1 + 1e-9)
        # the circle of joint n - 1's origin comes no farther than the origin itself
        cuts = vk.Cuts(np.inf, np.inf, np.linalg.norm(o_second) * (1 + 1e-9) + 1e-12)
        assert not vk.wrist_unreachable(pos[i], rots[i], c.arrays, cuts)
        # the exact reaches as cuts: a reached pose is never cut
        exact = vk.Cuts(np.inf, w.last * (1 + 1e-9), w.second_last * (1 + 1e-9))
        assert not vk.wrist_unreachable(pos[i], rots[i], c.arrays, exact)
    # and the test does cut: a pose whose wrist is beyond reach
    far = pos[0] / np.linalg.norm(pos[0]) * (w.last + 2 * np.linalg.norm(c.translations[n]) + 1)
    assert vk.wrist_unreachable(far, rots[0], c.arrays, vk.Cuts(np.inf, w.last, w.second_last))


@pytest.mark.parametrize("name", ["robot1", "robot2", "panda"])
def test_wrist_test_changes_no_number(name: str) -> None:
    """Same flags with and without the test, also with joint limits (panda)."""
    engine = BatchEngine(load_robot(name))
    r_max = {"robot1": 9.4075, "robot2": 7.9224, "panda": 1.2799}[name]
    on = run_volumes(engine, r_max, VolumeOptions(samples=2500, seed=8))
    off = run_volumes(engine, r_max, VolumeOptions(samples=2500, seed=8, wrist_test=False))
    cut = (on.flags & vk.WRIST_CUT) != 0
    assert np.count_nonzero(cut) > 50  # it does skip work
    np.testing.assert_array_equal(on.flags & ~vk.WRIST_CUT, off.flags)
    for field in ("k_design", "k_any", "kmin_path", "crossed"):
        np.testing.assert_array_equal(getattr(on, field), getattr(off, field))
    assert on.iterations.sum() < off.iterations.sum()
