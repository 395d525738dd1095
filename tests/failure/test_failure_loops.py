"""Post-failure 6-D workspaces from the self-motion loops (ftrobot.failure.loops)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.arm.robots import load_robot
from ftrobot.failure.grid import FailureOptions, failure_analysis
from ftrobot.failure.loops import (
    JointPieces,
    LoopFailure,
    continuum_minimum,
    joint_pieces,
    loop_failure,
    merge_pieces,
)
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.classify import POSE_ANY
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.self_motion_volumes import VOLUME_TRACE, on_loop, pose_solutions

from conftest import check_loop_certificate as _check_certificate
from conftest import loops_of as _loops_of
from conftest import run_cli, table_i_urdf

OPTIONS = VolumeOptions(samples=240, seed=4, restarts=2, self_motion=True)
GRID = FailureOptions(joints=(1, 4), angle_count=4)


def _pre(arm: ArmModel) -> Analysis:
    return analyze(arm, OPTIONS, reach_samples=2000)


@pytest.fixture(scope="module")
def run1(robot1: ArmModel) -> tuple[Analysis, LoopFailure]:
    pre = _pre(robot1)
    return pre, loop_failure(robot1, pre, GRID)


@pytest.fixture(scope="module")
def pa10() -> ArmModel:
    return load_robot("pa10")


@pytest.fixture(scope="module")
def run_pa10(pa10: ArmModel) -> tuple[Analysis, LoopFailure]:
    pre = _pre(pa10)
    return pre, loop_failure(pa10, pre, FailureOptions(joints=(2, 4, 6), angle_count=3))


# --- certificates: a configuration with q_f = theta on the pose ---------------------------


def _retained_pairs(result: LoopFailure) -> list[tuple[int, int, float]]:
    pairs = []
    for lk in result.result.locks:
        for s in np.flatnonzero(lk.reached["pose"]):
            pairs.append((int(s), lk.lock.joint, lk.lock.angle))
    return pairs


def test_certificates_of_retained_pairs(robot1: ArmModel, run1) -> None:  # type: ignore[no-untyped-def]
    """Every sampled (sample, lock) pair the loops retain has a configuration that proves it."""
    pre, result = run1
    pairs = _retained_pairs(result)
    assert len(pairs) > 100
    rng = np.random.default_rng(0)
    for i in rng.choice(len(pairs), 12, replace=False):
        _check_certificate(robot1, pre, *pairs[i])


# --- consistency with the IK method -------------------------------------------------------


def _locked_solutions(arm: ArmModel, pre: Analysis, s: int, joint: int, theta: float) -> Any:
    locked = arm.locked(joint, theta)
    q = pose_solutions(BatchEngine(locked), pre.r_max, pre.options, s)
    return [locked.full_configuration(x) for x in q]


def _on_traced_loop(arm: ArmModel, pre: Analysis, s: int, q: np.ndarray) -> bool:
    for points in _loops_of(arm, pre, s):
        pts = tk.TracePoints(points, *(np.empty(0) for _ in range(4)))
        if on_loop(q, pts, len(points), VOLUME_TRACE.step, arm.wraps):
            return True
    return False


@pytest.mark.parametrize("name", ["robot1", "robot2"])
def test_ik_method_retains_only_off_the_traced_loops(name: str, robot1, run1) -> None:  # type: ignore[no-untyped-def]
    """A sample the IK keeps and the loops do not has its locked solutions off every traced loop;
    one the loops keep and the IK does not has a configuration that proves it."""
    arm = robot1 if name == "robot1" else load_robot(name)
    pre = run1[0] if name == "robot1" else _pre(arm)
    fail = FailureOptions(joints=(2, 6), angles=(-1.0, 2.0), tasks=("pose",))
    loops = loop_failure(arm, pre, fail)
    ik = failure_analysis(arm, failure=fail, pre=pre)
    only_ik = only_loops = 0
    for lp, li in zip(loops.result.locks, ik.locks, strict=True):
        a, b = lp.reached["pose"], li.reached["pose"]
        for s in np.flatnonzero(a & ~b):  # what the loops add is real
            only_loops += 1
            _check_certificate(arm, pre, int(s), lp.lock.joint, lp.lock.angle)
        for s in np.flatnonzero(b & ~a):
            only_ik += 1
            solutions = _locked_solutions(arm, pre, int(s), lp.lock.joint, lp.lock.angle)
            assert solutions  # the IK method found one
            assert not any(_on_traced_loop(arm, pre, int(s), q) for q in solutions)
    print(f"{name}: {only_ik} pairs only the IK retains, {only_loops} only the loops")


# --- the sweep line ------------------------------------------------------------------------


def _brute_force(pieces: JointPieces, angles: np.ndarray) -> np.ndarray:
    return np.array([int(pieces.covered(t).sum()) for t in angles])


def test_sweep_line_against_brute_force(robot1: ArmModel, run1) -> None:  # type: ignore[no-untyped-def]
    """The sweep's minimum is the least count over every candidate angle and below a fine grid."""
    pre, result = run1
    before = (pre.results.flags & POSE_ANY) != 0
    loops = pre.self_motion.loops
    for joint in (1, 4):
        jp = joint_pieces(robot1, loops.lo, loops.hi, joint)
        jp = JointPieces(
            jp.joint, jp.wraps, jp.lower, jp.upper, np.where(before[:, None], jp.lo, np.nan), jp.hi
        )
        count, angle = continuum_minimum(jp)
        ends = np.unique(np.concatenate([jp.lo[~np.isnan(jp.lo)], jp.hi[~np.isnan(jp.hi)]]))
        ends = ends[(ends >= jp.lower) & (ends < jp.upper)]
        marks = np.unique(np.concatenate([[jp.lower], ends, [jp.upper]]))
        candidates = np.concatenate([marks[:-1], 0.5 * (marks[:-1] + marks[1:])])
        brute = _brute_force(jp, candidates)
        assert count == brute.min()
        assert int(jp.covered(angle).sum()) == count
        fine = _brute_force(jp, np.linspace(jp.lower, jp.upper, 3601)[:-1])
        assert fine.min() >= count
        mine = next(c for c in result.continuum if c.joint == joint)
        assert mine.retained.count == count and mine.retained.of == int(before.sum())


def _pieces(lo: list[list[float]], hi: list[list[float]], wraps: bool = False) -> JointPieces:
    d0, d1 = (-math.pi, math.pi) if wraps else (0.0, 2.0)
    return JointPieces(1, wraps, d0, d1, np.array(lo, float), np.array(hi, float))


def test_sweep_line_known_answers() -> None:
    """Closed ends count, open gaps between pieces count less, overlapping loops count once."""
    nan = math.nan
    # two samples touching at 1: count 1 everywhere but 2 at 1; least 1, first at 0
    assert continuum_minimum(_pieces([[0.0], [1.0]], [[1.0], [2.0]])) == (1, 0.0)
    # a gap (1, 1.5) covered by no sample
    assert continuum_minimum(_pieces([[0.0], [1.5]], [[1.0], [2.0]])) == (0, 1.25)
    # one sample, two overlapping loops [0, 1.2] and [1, 2]: it covers the whole range once
    lo, hi = merge_pieces(np.array([[1.0, 0.0]]), np.array([[2.0, 1.2]]))
    np.testing.assert_array_equal(lo, [[0.0, nan]])
    np.testing.assert_array_equal(hi, [[2.0, nan]])
    assert continuum_minimum(_pieces([[1.0, 0.0]], [[2.0, 1.2]])) == (1, 0.0)
    # the circle: [-pi, 0] and [0.5, pi] leave the open gap (0, 0.5)
    assert continuum_minimum(_pieces([[-math.pi, 0.5]], [[0.0, math.pi]], wraps=True)) == (
        0,
        0.25,
    )


def test_full_turn_intervals_modulo_two_pi(robot1: ArmModel) -> None:
    """An unwrapped interval past pi covers the wrapped angles; -inf covers the whole circle."""
    lo = np.full((3, 1, 7), np.nan)
    hi = np.full((3, 1, 7), np.nan)
    lo[0, 0, 0], hi[0, 0, 0] = 3.0, 4.0  # [3, pi) and [-pi, 4 - 2 pi]
    lo[1, 0, 0], hi[1, 0, 0] = -np.inf, np.inf
    lo[2, 0, 0], hi[2, 0, 0] = -9.0, -8.5  # -9 + 4 pi = 3.566..., -8.5 + 4 pi = 4.066...
    jp = joint_pieces(robot1, lo, hi, 1)
    for theta, want in ((3.7, [1, 1, 1]), (-2.5, [1, 1, 1]), (0.0, [0, 1, 0]), (3.5, [1, 1, 0])):
        np.testing.assert_array_equal(jp.covered(theta), np.array(want, bool), err_msg=str(theta))
    np.testing.assert_array_equal(jp.covered(3.7 + 4 * math.pi), [1, 1, 1])


# --- limited joints: a lock at a limit ------------------------------------------------------


def test_lock_at_a_joint_limit_counts(pa10: ArmModel, run_pa10) -> None:  # type: ignore[no-untyped-def]
    """Loops that end at a limit count the lock at that limit; a configuration proves it."""
    pre, result = run_pa10
    at_limit = [
        lk
        for lk in result.result.locks
        if lk.lock.angle
        in (float(pa10.lower[lk.lock.joint - 1]), float(pa10.upper[lk.lock.joint - 1]))
    ]
    assert len(at_limit) == 6
    counted = [
        (int(s), lk.lock.joint, lk.lock.angle)
        for lk in at_limit
        for s in np.flatnonzero(lk.reached["pose"])
    ]
    assert counted  # without the limit bits every one of these would be missed
    engine = BatchEngine(pa10)
    params = VOLUME_TRACE.params(engine.length_scale)
    short = 0  # pairs only the limit bits count: the accepted points stop short of the limit
    for s, joint, theta in counted[:8]:
        _check_certificate(pa10, pre, s, joint, theta)
        f = joint - 1
        bit = tk.AT_LOWER if theta == pa10.lower[f] else tk.AT_UPPER
        for q in pose_solutions(engine, pre.r_max, pre.options, s):
            tb, kb = tk.new_trace_buffers(7), k_kernel.new_track_buffers(7)
            pts = tk.new_trace_points(0, 7)
            tk.trace_loop(q, engine.chain.arrays, params, tb, kb, pts, np.zeros(tk.SUMMARY_SIZE))
            if tb.limit[f] & bit and not tb.lo[f] <= theta <= tb.hi[f]:
                short += 1
                break
    assert short > 0


# --- the command ---------------------------------------------------------------------------


def test_cli_loops_json_and_bad_input(tmp_path: Path) -> None:
    """--method loops writes the methods and continuum minima; bad input: one line, exit 2."""
    store = tmp_path / "st"
    out = tmp_path / "f.json"
    small = ["--samples", "60", "--reach-samples", "200", "--restarts", "1", "--joints", "4"]
    loops = ["failure", "robot1", "--method", "loops", "--angles", "2", *small]
    code, stdout, _ = run_cli([*loops, "--store", str(store), "--json", str(out), "--no-progress"])
    assert code == 0, stdout
    data = json.loads(out.read_text())
    assert data["methods"] == {"position": "ik", "pose": "loops"}
    assert [c["joint"] for c in data["continuum_6d"]] == [4]
    assert "least retained over each joint's whole range" in stdout
    before = sorted(p.relative_to(store) for p in store.rglob("*"))
    code, _, err = run_cli(["failure", "robot1", *small, "--store", str(store), "--no-progress"])
    assert code == 2 and "--method loops" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.relative_to(store) for p in store.rglob("*")) == before
    six = table_i_urdf(tmp_path, "six", joints=6)
    code, _, err = run_cli(["failure", str(six), "--method", "loops", *small, "--no-progress"])
    assert code == 2 and "7 joints" in err and len(err.strip().splitlines()) == 1
    code, _, err = run_cli(["failure", "robot1", "--method", "loops", "--task", "position"])
    assert code == 2 and "--method ik" in err and len(err.strip().splitlines()) == 1
    code, _, err = run_cli(["failure", "robot1", "--method", "bogus"])
    assert code == 2 and "--method" in err and len(err.strip().splitlines()) == 1
