"""The tracer's peak refinement: K max (and the least K) between the recorded points of a loop.

K (Eq. (3)) is the least of seven smooth functions, so its peaks are kinks that
fall between the recorded points; the tracer searches the loop beside each
local maximum that could hold the largest K. These tests compare the default
step (0.1 rad) with a trace ten times finer, check the refined configuration
with Pinocchio, and check the threshold mode counts a peak that lies above a
threshold between two points below it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ftrobot import fault_tolerance
from ftrobot.arm.model import ArmModel
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import SelfMotionLoop, TraceOptions, trace_self_motion

#: The step of the reference traces [rad]: a tenth of the default.
FINE = 0.01
#: How close K max at the default step must be to the fine trace's (the issue's bound).
TOL = 1e-4


@pytest.fixture(scope="module")
def robot1_pairs(robot1: ArmModel) -> list[tuple[SelfMotionLoop, SelfMotionLoop]]:
    """Robot 1's design loop and four seeded random loops, at the default step and at 0.01 rad."""
    starts = [robot1.design_q, *robot1.random_configurations(4, np.random.default_rng(2024))]
    return [(trace_self_motion(robot1, q), trace_self_motion(robot1, q, FINE)) for q in starts]


def test_k_max_converged_at_the_default_step(
    robot1_pairs: list[tuple[SelfMotionLoop, SelfMotionLoop]],
) -> None:
    """K max at 0.1 rad equals the 0.01 rad trace's within 1e-4, and beats all its points."""
    assert TraceOptions().step == 0.1
    for coarse, fine in robot1_pairs:
        assert coarse.closed and fine.closed
        assert abs(coarse.k_max - fine.k_max) < TOL
        # every recorded point of the fine trace is a configuration of the loop
        assert coarse.k_max >= fine.k.max() - 1e-9
        assert coarse.k_max >= coarse.k.max()


def test_refinement_moves_k_max_off_the_recorded_points(
    robot1_pairs: list[tuple[SelfMotionLoop, SelfMotionLoop]],
) -> None:
    """On these loops the largest recorded K is low by more than 10 x the tolerance."""
    gaps = [fine.k_max - coarse.k.max() for coarse, fine in robot1_pairs]
    assert max(gaps) > 10 * TOL


def test_refined_maximum_is_a_point_of_the_loop(
    robot1: ArmModel, robot1_pairs: list[tuple[SelfMotionLoop, SelfMotionLoop]]
) -> None:
    """Pinocchio's FK at q_k_max is the loop's pose; K there (numpy SVD) is k_max."""
    for coarse, _fine in robot1_pairs:
        start = robot1.forward_kinematics(coarse.q)
        pose = robot1.forward_kinematics(coarse.q_k_max)
        assert np.linalg.norm(pose.translation - start.translation) < 1e-9
        assert np.linalg.norm(pin.log3(start.rotation.T @ pose.rotation)) < 1e-9
        k = fault_tolerance(robot1.jacobian(coarse.q_k_max)).k
        assert k == pytest.approx(coarse.k_max, abs=1e-8)
        assert np.all(coarse.q_k_max >= robot1.lower) and np.all(coarse.q_k_max <= robot1.upper)


def test_least_k_converged_on_arcs(panda: ArmModel) -> None:
    """Where the least K is reported (no crossing: Panda's arcs), it agrees with a finer trace."""
    checked = 0
    for q in panda.random_configurations(40, np.random.default_rng(31)):
        coarse = trace_self_motion(panda, q)
        if coarse.k_zero_crossings or coarse.stop_reason != "joint_limit":
            continue
        fine = trace_self_motion(panda, q, FINE)
        assert fine.k_zero_crossings == 0
        assert abs(coarse.k_min - fine.k_min) < TOL
        # each trace ends within 2 min_step of the limit, not at the same point
        assert coarse.k_min <= fine.k.min() + 1e-6
        assert abs(coarse.k_max - fine.k_max) < TOL
        k = fault_tolerance(panda.jacobian(coarse.q_k_min)).k
        assert k == pytest.approx(coarse.k_min, abs=1e-8)
        checked += 1
    assert checked >= 2


def _before_first_crossing(
    arm: ArmModel, count: int
) -> list[tuple[np.ndarray, TraceOptions, SelfMotionLoop, SelfMotionLoop]]:
    """Stretches of seeded loops before their first crossing whose least K lies inside them.

    A budget (``max_length``) stops each trace before the first crossing, so
    the least K is reported (no crossing). The fine trace's budget ends it
    within the coarse one's stretch (which overshoots its budget by up to a
    step); kept are the stretches whose least K lies inside both (below K at
    the ends of both traces), the only ones where it can lie between points.
    """
    out = []
    for q in arm.random_configurations(count, np.random.default_rng(2024)):
        whole = trace_self_motion(arm, q, FINE)
        changes = np.flatnonzero(np.any(np.diff(whole.det_signs, axis=0) != 0, axis=1))
        first = whole.s[changes[0]] if changes.size else whole.length
        if first < 0.5:
            continue
        coarse = trace_self_motion(arm, q, options=TraceOptions(max_length=first - 0.2))
        opts = TraceOptions(step=FINE, max_length=coarse.length - 1.5 * FINE)
        fine = trace_self_motion(arm, q, options=opts)
        ends = min(coarse.k[0], coarse.k[-1], fine.k[0], fine.k[-1])
        if coarse.k_min < ends - 2 * TOL:
            out.append((q, TraceOptions(max_length=first - 0.2), coarse, fine))
    return out


@pytest.mark.parametrize("name", ["robot1", "robot2"])
def test_least_k_converged_before_the_first_crossing(
    name: str, request: pytest.FixtureRequest
) -> None:
    """The least K of a stretch without crossings: 0.1 rad and 0.01 rad agree within 1e-4."""
    arm = request.getfixturevalue(name)
    stretches = _before_first_crossing(arm, 60)
    assert len(stretches) >= 1
    for _q, _opts, coarse, fine in stretches:
        assert coarse.stop_reason == fine.stop_reason == "max_length"
        assert coarse.k_zero_crossings == fine.k_zero_crossings == 0
        assert abs(coarse.k_min - fine.k_min) < TOL
        assert coarse.k_min <= fine.k.min() + 1e-9  # the coarse stretch covers the fine one
        k = fault_tolerance(arm.jacobian(coarse.q_k_min)).k
        assert k == pytest.approx(coarse.k_min, abs=1e-8)


def _banded(
    engine: BatchEngine, q: np.ndarray, bands: list[float], watch: bool, opts: TraceOptions
) -> np.ndarray:
    """The summary of the threshold-mode trace through ``q`` at ``bands``."""
    params = opts.params(engine.length_scale)
    params = np.concatenate([params, np.asarray(bands, float)])
    params[tk.P_K_COUNT] = len(bands)
    params[tk.P_WATCH_MIN] = 1.0 if watch else 0.0
    tb, kb = tk.new_trace_buffers(7), k_kernel.new_track_buffers(7)
    summary = np.zeros(tk.SUMMARY_SIZE)
    q = np.ascontiguousarray(q, dtype=float)
    tk.trace_loop(q, engine.chain.arrays, params, tb, kb, tk.new_trace_points(0, 7), summary)
    return summary


def test_threshold_mode_counts_a_peak_between_points(
    robot1: ArmModel, robot1_pairs: list[tuple[SelfMotionLoop, SelfMotionLoop]]
) -> None:
    """A threshold between the largest recorded K and the refined K max: the loop is above it."""
    engine = BatchEngine(robot1)
    tried = 0
    for coarse, _fine in robot1_pairs:
        recorded = coarse.k.max()
        if coarse.k_max - recorded < 2 * TOL:
            continue
        threshold = 0.5 * (recorded + coarse.k_max)
        for watch in (False, True):
            summary = _banded(engine, coarse.q, [1e-6, threshold], watch, TraceOptions())
            assert summary[tk.S_K_MAX] > threshold
            assert summary[tk.S_STEPS] == coarse.steps  # the same path
        tried += 1
    assert tried >= 2


def test_threshold_mode_least_k_between_points(robot2: ArmModel) -> None:
    """With the least K followed, a dip below a threshold between two points is seen."""
    engine = BatchEngine(robot2)
    tried = 0
    for q, opts, coarse, _fine in _before_first_crossing(robot2, 60):
        if coarse.k.min() - coarse.k_min < 1e-5:
            continue
        threshold = 0.5 * (coarse.k.min() + coarse.k_min)
        summary = _banded(engine, q, [1e-6, threshold], True, opts)
        assert summary[tk.S_K_MIN] < threshold
        assert summary[tk.S_STEPS] == coarse.steps
        tried += 1
    assert tried >= 1
