"""The planner end to end on Robot 1 (ftrobot.planning.plan), checked on Pinocchio.

The path is a 0.5 m line with a fixed tool orientation from the tool pose of
a configuration chosen away from the design point, 11 waypoints.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.planning.candidates import candidate_layers
from ftrobot.planning.continuation import survival_table
from ftrobot.planning.graph import best_path, layer_edges
from ftrobot.planning.path import TaskPath, line_path, resample
from ftrobot.planning.plan import MOTIONS, Plan, PlanOptions, plan_path
from ftrobot.planning.verify import check_result, joint_steps

Q_START = np.array([-1.2, -1.4, -1.5, -0.3, 0.0, 0.3, 3.1])
DIRECTION = np.array([-0.2, -0.81, -0.55])


@pytest.fixture(scope="module")
def path(robot1: ArmModel) -> TaskPath:
    tool = robot1.forward_kinematics(Q_START)
    d = DIRECTION / np.linalg.norm(DIRECTION)
    line = line_path("pose", tool.translation, tool.translation + 0.5 * d, tool.rotation)
    return resample(line, 0.05, 5.0)


@pytest.fixture(scope="module")
def plan(robot1: ArmModel, path: TaskPath) -> Plan:
    return plan_path(robot1, path)


def test_every_motion_passes_the_pinocchio_checks(
    robot1: ArmModel, path: TaskPath, plan: Plan
) -> None:
    assert list(plan.results) == list(MOTIONS)
    for name, result in plan.results.items():
        survived = [(f.joint, f.waypoint) for f in result.failures if f.survived]
        check = check_result(robot1, path, name, result.q, survived, plan.step, substeps=2)
        assert check.position_error <= 1e-9 and check.orientation_error <= 1e-9, name
        assert check.largest_step <= plan.step, name
        assert check.unconfirmed == (), name
        assert check.ok(plan.step)
    assert plan.results["planned"].completed
    assert len(plan.results["planned"].q) == len(path)
    for result in plan.results.values():  # K of the JSON is Eq. (3) on Pinocchio
        k = np.array([robot1.k(q, "pose") for q in result.q])
        np.testing.assert_allclose(result.k, k, rtol=1e-9, atol=1e-12)


def test_every_failure_is_listed_once(plan: Plan, path: TaskPath) -> None:
    for result in plan.results.values():
        keys = [(f.joint, f.waypoint) for f in result.failures]
        assert sorted(keys) == sorted(itertools.product(range(1, 8), range(len(path))))
        for f in result.failures:
            assert f.survived == (f.reason == "completed") == (f.stopped_at is None)
            if not f.survived:
                assert f.stopped_at is not None and f.waypoint <= f.stopped_at < len(path)


def test_the_plan_survives_at_least_as_much_as_each_baseline(plan: Plan) -> None:
    planned = plan.results["planned"].survived
    for name in ("tracking", "k_greedy"):
        assert planned >= plan.results[name].survived, name


def test_lazy_scoring_finds_the_best_path_of_the_fully_scored_graph(
    robot1: ArmModel, path: TaskPath, plan: Plan
) -> None:
    """Score every candidate and run the DP once: the same optimum as the lazy planner."""
    engine = BatchEngine(robot1)
    options = PlanOptions()
    layers = candidate_layers(engine, path, options.follow, options.candidates)
    assert tuple(len(layer.q) for layer in layers) == plan.candidates
    scores = []
    for layer in layers:
        status, _ = survival_table(
            engine, path, layer.q, np.full(len(layer.q), layer.waypoint), options.follow
        )
        scores.append((status == 0).sum(axis=1))
    edges = [
        layer_edges(a.q, b.q, robot1.wraps, options.follow.step)
        for a, b in itertools.pairwise(layers)
    ]
    best = best_path(scores, [layer.k for layer in layers], edges)
    assert not isinstance(best, int)
    result = plan.results["planned"]
    assert result.survived == best.score
    assert float(result.k.min()) == best.least_k
    motion = float(np.linalg.norm(_wrapped_steps(robot1, result.q), axis=1).sum())
    assert motion == pytest.approx(best.motion, rel=1e-12, abs=1e-12)
    # a failure-tolerant plan exists within the discretisation exactly when one is found
    assert result.failure_tolerant == (best.score == 7 * len(path))
    assert plan.scored < sum(plan.candidates)  # the lazy scoring skipped some


def _wrapped_steps(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    d = np.diff(q, axis=0)
    return np.where(arm.wraps, (d + np.pi) % (2 * np.pi) - np.pi, d)


def test_steps_and_json(plan: Plan, path: TaskPath, robot1: ArmModel) -> None:
    data = plan.to_json()
    assert set(data) == {"robot", "task", "step_rad", "path", "plans"}
    assert data["robot"] == "robot1" and data["task"] == "pose"
    assert len(data["path"]) == len(path) and len(data["path"][0]) == 7
    for name, p in data["plans"].items():
        result = plan.results[name]
        assert len(p["failures"]) == 7 * len(path)
        assert p["survival_rate"] == pytest.approx(
            sum(f["survived"] for f in p["failures"]) / len(p["failures"])
        )
        assert p["failure_tolerant"] == (p["survival_rate"] == 1.0 and p["completed"])
        assert len(p["q"]) == len(p["k"]) == len(result.q)
    assert joint_steps(robot1, plan.results["planned"].q).max() <= plan.step


def test_a_position_path_passes_the_checks(robot1: ArmModel) -> None:
    """3-D: the candidates sample the 4-D self-motion; survived failures are still proven."""
    tool = robot1.forward_kinematics(Q_START)
    d = DIRECTION / np.linalg.norm(DIRECTION)
    path = resample(line_path("position", tool.translation, tool.translation + 0.2 * d), 0.03, 5)
    plan = plan_path(robot1, path)
    planned = plan.results["planned"]
    assert planned.completed and len(planned.q) == len(path)
    for name, result in plan.results.items():
        assert planned.survived >= result.survived
        survived = [(f.joint, f.waypoint) for f in result.failures if f.survived]
        check = check_result(robot1, path, name, result.q, survived, plan.step, substeps=2)
        assert check.ok(plan.step), (name, check)
    # K is the 3-D task's
    k = np.array([robot1.k(q, "position") for q in planned.q])
    np.testing.assert_allclose(planned.k, k, rtol=1e-9, atol=1e-12)


def test_the_checks_catch_a_wrong_plan(robot1: ArmModel, path: TaskPath, plan: Plan) -> None:
    """The Pinocchio checks fail on a motion off the path, too fast, or a false survival."""
    result = plan.results["planned"]
    survived = [(f.joint, f.waypoint) for f in result.failures if f.survived]
    off = result.q.copy()
    off[3, 2] += 1e-7
    check = check_result(robot1, path, "off", off, [], plan.step)
    assert check.position_error > 1e-9 and not check.ok(plan.step)
    # the same configurations with half the step bound: some step is too large
    assert not check_result(robot1, path, "fast", result.q, [], 0.5 * check.largest_step).ok(
        0.5 * check.largest_step
    )
    # a failure of tracking that its locked arm does not survive, claimed as survived
    lost = next(f for f in plan.results["tracking"].failures if not f.survived)
    tracked = plan.results["tracking"].q
    claimed = check_result(
        robot1, path, "tracking", tracked, [(lost.joint, lost.waypoint)], plan.step
    )
    assert claimed.unconfirmed == ((lost.joint, lost.waypoint),)
    assert survived  # and the plan's own claims were confirmed in the first test


def test_an_arm_with_joint_limits(panda: ArmModel) -> None:
    """Panda: joints that do not turn fully; every motion stays within their limits."""
    tool = panda.forward_kinematics(panda.design_q)
    end = tool.translation + np.array([0.0, 0.1, 0.0])
    path = resample(line_path("pose", tool.translation, end, tool.rotation), 0.02, 2.0)
    plan = plan_path(panda, path)
    planned = plan.results["planned"]
    for name, result in plan.results.items():
        assert planned.survived >= result.survived, name
        assert all(panda.within_limits(q, tol=1e-12) for q in result.q), name
        survived = [(f.joint, f.waypoint) for f in result.failures if f.survived]
        check = check_result(panda, path, name, result.q, survived, plan.step, substeps=2)
        assert check.ok(plan.step), (name, check)
    reasons = {f.reason for r in plan.results.values() for f in r.failures}
    assert "joint_limit" in reasons  # the limits do stop locked arms here
