"""Artificial joint limits and the failure-tolerant workspace (ftrobot.failure.limits & co)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from ftrobot.arm.ik import solve_ik
from ftrobot.arm.model import ArmModel
from ftrobot.arm.robots import load_robot
from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.box import JointBox, box_from_sides, make_box, physical_box
from ftrobot.failure.box_search import (
    SideLattice,
    pattern_search,
    start_boxes,
    uniform_lattice,
)
from ftrobot.failure.grid import FailureOptions, failure_analysis
from ftrobot.failure.limits import tradeoff_box
from ftrobot.failure.loop_points import LoopPoints, trace_loop_points
from ftrobot.failure.loops import joint_pieces, loop_failure
from ftrobot.failure.pose_ftw import PoseFTW
from ftrobot.failure.position_ftw import PositionFTW, box_arm, into_box
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.classify import POS_ANY, POSE_ANY
from ftrobot.workspace.options import VolumeOptions

from conftest import loop_target, loops_of, near_theta

OPTIONS = VolumeOptions(samples=600, seed=3, restarts=2, self_motion=True)


@pytest.fixture(scope="module")
def pre1(robot1: ArmModel) -> Analysis:
    return analyze(robot1, OPTIONS, reach_samples=4000, exact_loop_k=False)


@pytest.fixture(scope="module")
def points1(robot1: ArmModel, pre1: Analysis) -> LoopPoints:
    return trace_loop_points(BatchEngine(robot1), pre1.r_max, pre1.options, pre1.results)


@pytest.fixture(scope="module")
def pose1(robot1: ArmModel, points1: LoopPoints) -> PoseFTW:
    return PoseFTW(robot1, points1)


@pytest.fixture(scope="module")
def best_box(robot1: ArmModel, pose1: PoseFTW) -> JointBox:
    """A box with a non-empty FTW on the test samples (a short search)."""
    lat = uniform_lattice(physical_box(robot1), math.radians(4.0))
    start = start_boxes(lat, robot1.design_q, 1, 0)[0]
    state, count, _ = pattern_search(pose1.ftw_count, lat, start, (16, 8, 4))
    assert count > 0
    return lat.box(state)


def test_loop_points_repeat_the_stage_intervals(points1: LoopPoints, pre1: Analysis) -> None:
    assert pre1.self_motion is not None
    loops = pre1.self_motion.loops
    lo, hi = points1.intervals(loops.lo.shape[1])
    assert np.array_equal(lo, loops.lo, equal_nan=True)
    assert np.array_equal(hi, loops.hi, equal_nan=True)
    assert np.array_equal(points1.traced(), (pre1.results.flags & POSE_ANY) != 0)
    assert np.all(points1.count >= 1) and np.all(points1.count <= points1.q.shape[1])


def test_physical_box_is_the_loops_guaranteed_workspace(
    robot1: ArmModel, pre1: Analysis, pose1: PoseFTW
) -> None:
    """B = physical limits: W is every 6-D sample, FTW the continuum's guaranteed workspace."""
    got = pose1.count_box(physical_box(robot1))
    before = (pre1.results.flags & POSE_ANY) != 0
    assert np.array_equal(got.w, before)
    # the reference: every lock angle where the covered set can change (the ends of
    # every interval and the middles between them), by loops.py's own cover test
    assert pre1.self_motion is not None
    loops = pre1.self_motion.loops
    ref = before.copy()
    for joint in range(1, robot1.n + 1):
        jp = joint_pieces(robot1, loops.lo, loops.hi, joint)
        ends = np.unique(np.r_[jp.lo[~np.isnan(jp.lo)], jp.hi[~np.isnan(jp.hi)], jp.lower])
        ends = ends[(ends >= jp.lower) & (ends <= jp.upper)]
        for theta in np.r_[ends, 0.5 * (ends[1:] + ends[:-1])]:
            ref &= jp.covered(float(theta))
    assert np.array_equal(got.ftw, ref)
    # and it lies inside the guaranteed workspace of `failure --method loops` on its grid
    result = loop_failure(robot1, pre1, FailureOptions(angle_count=6)).result
    grid = before.copy()
    for lk in result.locks:
        grid &= lk.reached["pose"]
    assert np.all(grid[got.ftw])
    assert got.ftw.sum() <= grid.sum()


def test_box_test_agrees_with_numpy(robot1: ArmModel, pose1: PoseFTW, points1: LoopPoints) -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        a = rng.uniform(-math.pi, math.pi, 7)
        box = make_box(robot1, a, a + rng.uniform(0.5, 6.0, 7))
        inside = box.contains(points1.q.astype(float), tol=1e-6)
        keep = np.arange(points1.q.shape[1])[None, :] < points1.count[:, None]
        per_loop = np.any(inside & keep, axis=1)
        want = np.zeros(pose1.traced, bool)
        np.logical_or.at(want, pose1.loop_row, per_loop)
        assert np.array_equal(pose1.reached(box), want)


def test_ftw_samples_survive_random_locks(
    robot1: ArmModel, pre1: Analysis, pose1: PoseFTW, best_box: JointBox
) -> None:
    """Every sample counted in FTW(B) is reached by the locked arm's IK at random angles in B."""
    got = pose1.count_box(best_box)
    assert np.all(got.w[got.ftw])
    samples = np.flatnonzero(got.ftw)
    rng = np.random.default_rng(11)
    loops = {int(s): loops_of(robot1, pre1, int(s)) for s in samples}
    for k in range(200):
        s = int(samples[k % samples.size])
        f = int(rng.integers(robot1.n))
        theta = float(best_box.lower[f] + rng.uniform() * best_box.width[f])
        theta = float(robot1.lower[f] + (theta - robot1.lower[f]) % (2 * math.pi))
        target = loop_target(pre1, robot1, s)
        locked = robot1.locked(f + 1, theta)
        ok = False
        for points in loops[s]:
            q = near_theta(points, f, theta, True)
            if q is not None and solve_ik(locked, target, np.delete(q, f), "pose").success:
                ok = True
                break
        assert ok, f"sample {s} not reached with joint {f + 1} locked at {theta} rad"


def test_pose_ftw_shrinks_and_grows_as_sets_should(robot1: ArmModel, pose1: PoseFTW) -> None:
    """W grows with the box; a box's FTW needs its W and the cover of every side."""
    phys = physical_box(robot1)
    c = robot1.design_q
    small = make_box(robot1, c - 0.5, c + 0.5)
    big = make_box(robot1, c - 1.5, c + 1.5)
    ws, wb = pose1.count_box(small), pose1.count_box(big)
    assert np.all(wb.w[ws.w])
    assert np.all(pose1.count_box(phys).w[wb.w])
    for got in (ws, wb):
        assert np.all(got.w[got.ftw])
    assert pose1.ftw_count(big) == int(wb.ftw.sum())


def test_physical_box_is_the_grid_guaranteed_position_workspace(
    robot1: ArmModel, pre1: Analysis
) -> None:
    grid = failure_analysis(
        robot1,
        pre=pre1,
        failure=FailureOptions(tasks=("position",), angle_count=4),
        reach_samples=4000,
    )
    ftw = PositionFTW(robot1, pre1, grid)
    w, got = ftw.count_box(physical_box(robot1))
    assert np.array_equal(w, (pre1.results.flags & POS_ANY) != 0)
    want = w.copy()
    for lk in grid.locks:
        want &= lk.reached["position"]
    assert np.array_equal(got, want)
    assert got.sum() == grid.guaranteed("position")[0].count
    # a narrower box asks fewer locks and reaches less before the failure
    c = robot1.design_q
    box = make_box(robot1, c - 1.0, c + 1.0)
    w2, got2 = ftw.count_box(box)
    assert np.all(w[w2]) and np.all(w2[got2])
    assert np.all(ftw.survives(box)[got])
    assert ftw.ftw_count(box) == int(got2.sum())
    # every sample counted in W(B) has a known configuration in B that reaches it
    assert ftw.found is not None
    held = box.contains(ftw.found, tol=1e-9)  # samples x memory
    assert np.all(np.any(held, axis=1)[w2])
    rows, slots = np.nonzero(held & w2[:, None])
    q = ftw.found[rows, slots]
    err = np.linalg.norm(BatchEngine(robot1).positions(q) - ftw.positions[rows], axis=1)
    assert np.all(err <= 1e-6 * robot1.length_scale * 1.01)


def test_a_wrist_joint_that_does_not_move_the_tool_point_does_not_matter() -> None:
    """PA-10's joint 7 turns about an axis through the tool point: its side is free in 3-D."""
    pa10 = load_robot("pa10")
    q = pa10.design_q.copy()
    p0 = pa10.tool_position(q)
    q[6] += 1.0
    assert np.linalg.norm(pa10.tool_position(q) - p0) < 1e-12
    pre = analyze(pa10, VolumeOptions(samples=400, seed=2, restarts=2), reach_samples=4000)
    grid = failure_analysis(
        pa10,
        pre=pre,
        failure=FailureOptions(tasks=("position",), angle_count=3),
        reach_samples=4000,
    )
    ftw = PositionFTW(pa10, pre, grid)
    phys = physical_box(pa10)
    c = pa10.design_q
    lo, hi = np.maximum(c - 0.6, pa10.lower), np.minimum(c + 0.6, pa10.upper)
    # the locked arm's position IK is the same problem at every angle of joint 7
    rows = ftw.reach[6]
    assert all(np.array_equal(rows[0], r) for r in rows)
    free = make_box(pa10, np.r_[lo[:6], phys.lower[6]], np.r_[hi[:6], phys.upper[6]])
    w0, f0 = ftw.count_box(free)
    assert f0.any() and np.all(w0[f0])
    for a, b in ((-2.5, -1.5), (-0.1, 0.1), (0.3, 0.3)):
        box = make_box(pa10, np.r_[lo[:6], a], np.r_[hi[:6], b])
        w, f = ftw.count_box(box)
        assert np.array_equal(w, w0)  # the pre-failure reach ignores joint 7's side
        if ftw.inside(box, 6).any():  # (a side without a grid angle asks no lock of joint 7)
            assert np.array_equal(f, f0)


def test_make_box_refuses_bad_boxes(robot1: ArmModel) -> None:
    pa10 = load_robot("pa10")
    with pytest.raises(InvalidOptionError, match="leaves its physical limits"):
        make_box(pa10, pa10.lower - 0.1, pa10.upper)
    with pytest.raises(InvalidOptionError, match="below its lower side"):
        make_box(robot1, np.zeros(7), -np.ones(7))
    with pytest.raises(InvalidOptionError, match="at most 360 deg"):
        make_box(robot1, np.zeros(7), np.full(7, 7.0))
    with pytest.raises(InvalidOptionError, match="needs 7"):
        make_box(robot1, np.zeros(6), np.ones(6))
    with pytest.raises(InvalidOptionError, match=r"joints 1\.\.7"):
        box_from_sides(robot1, [{"joint": 1, "lower_rad": 0.0, "upper_rad": 1.0}])
    box = make_box(robot1, np.full(7, 3.0), np.full(7, 4.0))  # arcs round the seam
    again = box_from_sides(robot1, box.sides())
    assert np.allclose(again.lower, box.lower) and np.allclose(again.upper, box.upper)
    assert box.contains(np.full(7, -3.0)) and not box.contains(np.full(7, 0.0))


def test_box_arm_clamps_the_ik_into_the_box(robot1: ArmModel) -> None:
    c = robot1.design_q
    box = make_box(robot1, c - 0.4, c + 0.4)
    arm = box_arm(robot1, box)
    assert box.contains(arm.design_q)
    rng = np.random.default_rng(1)
    q = rng.uniform(box.lower, box.upper, (50, 7))
    p = BatchEngine(robot1).positions(q)
    res = BatchEngine(arm).ik(p, q0=arm.design_q, mode="position")
    assert res.success.mean() > 0.5
    assert np.all(box.contains(res.q, tol=1e-9))
    assert np.array_equal(into_box(physical_box(robot1), q), q)


def test_tradeoff_boxes_nest(robot1: ArmModel, best_box: JointBox) -> None:
    phys = physical_box(robot1)
    boxes = [tradeoff_box(best_box, phys, s) for s in np.linspace(0, 2, 9)]
    assert np.allclose(boxes[0].width, 0.0)
    assert np.allclose(boxes[4].lower, best_box.lower) and np.allclose(
        boxes[4].width, best_box.width
    )
    assert boxes[-1].is_physical()
    rng = np.random.default_rng(3)
    q = rng.uniform(-math.pi, math.pi, (4000, 7))
    for inner, outer in itertools.pairwise(boxes):
        assert np.all(outer.contains(q[inner.contains(q)], tol=1e-9))


def test_pattern_search_finds_a_known_box(robot1: ArmModel) -> None:
    """A separable objective with one best box: every start climbs to it."""
    lat = uniform_lattice(physical_box(robot1), math.radians(10.0))
    target = lat.nearest(make_box(robot1, np.full(7, -1.0), np.full(7, 0.5)))

    def objective(box: JointBox) -> int:
        s = lat.nearest(box)
        return -sum(abs(i - a) + abs(j - b) for (i, j), (a, b) in zip(s, target, strict=True))

    for start in [lat.full(), *start_boxes(lat, robot1.design_q, 3, 1)]:
        state, value, _ = pattern_search(objective, lat, start, (8, 4, 2, 1))
        assert value == 0 and state == target


def test_lattice_moves_stay_valid(robot1: ArmModel) -> None:
    pa10 = load_robot("pa10")
    for arm in (robot1, pa10):
        lat: SideLattice = uniform_lattice(physical_box(arm), math.radians(15.0))
        rng = np.random.default_rng(2)
        state = lat.full()
        for _ in range(300):
            cand = lat.move(
                state, int(rng.integers(arm.n)), int(rng.integers(2)), int(rng.integers(-5, 6))
            )
            if cand is None:
                continue
            state = cand
            box = lat.box(state)
            make_box(arm, box.lower, box.upper)  # inside the physical limits
            assert np.all(box.width >= -1e-12)


def test_region_files_are_read_and_checked(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from ftrobot.exceptions import FileFormatError
    from ftrobot.failure.region import check_region, read_region

    good = tmp_path / "r.csv"
    good.write_text("x,y,z,qw,qx,qy,qz\n# a comment\n\n1,0,0,2,0,0,0\n0,1,0.5,0,0,0,1\n")
    region = read_region(good)
    assert region.size == 2 and region.rotations is not None
    assert np.allclose(region.rotations[0], np.eye(3))  # the quaternion is normalised
    check_region(region, 2.0, "pose")
    with pytest.raises(InvalidOptionError, match="beyond R_max"):
        check_region(region, 1.0, "position")
    positions = tmp_path / "p.csv"
    positions.write_text("0.1,0.2,0.3\n")
    with pytest.raises(InvalidOptionError, match="needs poses"):
        check_region(read_region(positions), 2.0, "pose")
    for text, message in (
        ("# nothing\n", "no points"),
        ("1,2\n", "2 columns"),
        ("1,2,3\n1,2,3,1,0,0,0\n", "not both"),
        ("1,2,3,0,0,0,0\n", "quaternion is zero"),
        ("1,2,nan\n", "not finite"),
        ("1,2,3\nx,y,z\n", "not numbers"),
    ):
        bad = tmp_path / "bad.csv"
        bad.write_text(text)
        with pytest.raises(FileFormatError, match=message):
            read_region(bad)
    with pytest.raises(FileFormatError, match="cannot read"):
        read_region(tmp_path / "missing.csv")


def test_region_of_ftw_samples_is_failure_tolerant(
    robot1: ArmModel, pre1: Analysis, pose1: PoseFTW, best_box: JointBox
) -> None:
    """The poses of FTW(B) samples, as a region, are in its FTW(B) (their loops traced again)."""
    from ftrobot.failure.region import Region, region_pose_ftw
    from ftrobot.workspace.sampling import workspace_samples

    got = pose1.count_box(best_box)
    idx = np.flatnonzero(got.ftw)[:10]
    opts = pre1.options
    block = workspace_samples(
        opts.seed, 0, opts.samples, opts.radius_factor * pre1.r_max, robot1.lower, robot1.upper, 0
    )
    region = Region(Path("ftw.csv"), block.positions[idx], block.rotations[idx])
    ftw = region_pose_ftw(robot1, region, restarts=4, seed=0, points=256)
    # the region's attempts share the design-point start and IK with the run's but not
    # the restarts, so they may land on other loops in general; at these seeds they
    # find every pose's FTW loops again (a check of the region's plumbing)
    assert ftw.ftw_count(best_box) == idx.size


def test_design_centred_search_keeps_the_centre(robot1: ArmModel, pose1: PoseFTW) -> None:
    from ftrobot.failure.box_search import centred_starts

    lat = uniform_lattice(physical_box(robot1), math.radians(6.0))
    for start in centred_starts(lat, robot1.design_q, 2, 0):
        state, count, _ = pattern_search(pose1.ftw_count, lat, start, (8, 4), symmetric=True)
        assert count == pose1.ftw_count(lat.box(state))
        mid = [i + j for i, j in state]
        assert mid == [i + j for i, j in start]  # both sides moved together
        box = lat.box(state)
        d = np.angle(np.exp(1j * (box.centre - robot1.design_q)))
        assert np.all(np.abs(d) <= math.radians(3.0) + 1e-9)  # within half a lattice step


def test_loop_points_do_not_depend_on_the_thread_count(
    robot1: ArmModel, pre1: Analysis, points1: LoopPoints
) -> None:
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = trace_loop_points(BatchEngine(robot1), pre1.r_max, pre1.options, pre1.results)
    finally:
        numba.set_num_threads(before)
    for name in ("sample", "q", "count", "recorded", "lo", "hi", "stop"):
        assert np.array_equal(getattr(one, name), getattr(points1, name), equal_nan=True), name
