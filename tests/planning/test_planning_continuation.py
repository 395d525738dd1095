"""The compiled locked-arm continuation against Pinocchio (ftrobot.planning.continuation)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import trace_self_motion
from ftrobot.planning import locked_kernel as lk
from ftrobot.planning.continuation import (
    FollowOptions,
    follow_path,
    project_onto,
    survival_table,
)
from ftrobot.planning.path import TaskPath, line_path, make_path, resample
from ftrobot.planning.verify import fine_continuation, joint_steps, waypoint_errors


@pytest.fixture(scope="module")
def engine(robot1: ArmModel) -> BatchEngine:
    return BatchEngine(robot1)


def _line(arm: ArmModel, task: str, delta: tuple[float, float, float], metres: float) -> TaskPath:
    tool = arm.forward_kinematics(arm.design_q)
    start = tool.translation
    return resample(
        line_path(task, start, start + np.array(delta), tool.rotation),  # type: ignore[arg-type]
        metres,
        2.0,
    )


@pytest.mark.parametrize("task", ["pose", "position"])
def test_locked_continuation_is_on_the_path_by_pinocchio(
    robot1: ArmModel, engine: BatchEngine, task: str
) -> None:
    path = _line(robot1, task, (0.25, -0.1, 0.15), 0.025)
    options = FollowOptions(step=0.2)
    completed = 0
    for joint in range(1, 8):
        res = follow_path(engine, path, robot1.design_q, 0, options, joint=joint)
        reached = res.q
        assert reached.shape[0] == (len(path) if res.completed else res.stopped_at)
        # the locked joint never moves, the others stay within the bound
        assert np.all(reached[:, joint - 1] == robot1.design_q[joint - 1])
        assert joint_steps(robot1, reached).max(initial=0.0) <= options.step
        pos, angle = waypoint_errors(robot1, path, reached)
        assert pos <= 1e-9 and angle <= 1e-9
        # the same motion on the locked arm of Pinocchio's reduced model
        locked = robot1.locked(joint, float(robot1.design_q[joint - 1]))
        pos, angle = waypoint_errors(locked, path, np.delete(reached, joint - 1, axis=1))
        assert pos <= 1e-9 and angle <= 1e-9
        fine, stopped = fine_continuation(robot1, path, robot1.design_q, 0, joint, options.step)
        if res.completed:
            completed += 1
            assert fine and stopped is None
        elif task == "pose":  # one branch in 6-D: the fine continuation stops too
            assert not fine
    assert completed >= 4  # a path near the design point: most locks finish it


def test_survival_table_equals_one_continuation_at_a_time(
    robot1: ArmModel, engine: BatchEngine
) -> None:
    path = _line(robot1, "pose", (0.0, 0.3, -0.2), 0.03)
    loop = trace_self_motion(engine, robot1.design_q, 0.3)
    qs = loop.points[:: max(1, len(loop.points) // 12)]
    options = FollowOptions(step=0.15)
    status, stopped = survival_table(engine, path, qs, np.zeros(len(qs), int), options)
    for c, q in enumerate(qs):
        for f in range(7):
            res = follow_path(engine, path, q, 0, options, joint=f + 1)
            assert lk.REASONS[status[c, f]] == res.reason
            assert (stopped[c, f] == -1) == res.completed
            if not res.completed:
                assert stopped[c, f] == res.stopped_at
    assert 0 < (status == lk.COMPLETED).sum() < status.size  # both outcomes occur


def test_a_step_bound_too_small_stops_at_the_first_step(
    robot1: ArmModel, engine: BatchEngine
) -> None:
    path = _line(robot1, "pose", (0.2, 0.0, 0.0), 0.02)
    tight = FollowOptions(step=1e-4)
    res = follow_path(engine, path, robot1.design_q, 0, tight, joint=3)
    assert not res.completed and res.stopped_at == 1 and res.reason == "step_bound"
    fine, stopped = fine_continuation(robot1, path, robot1.design_q, 0, 3, tight.step)
    assert not fine and stopped == 1


def test_a_path_out_of_reach_stops_the_locked_arm_before_the_edge(
    robot1: ArmModel, engine: BatchEngine
) -> None:
    tool = robot1.forward_kinematics(robot1.design_q)
    start = tool.translation
    outward = start / np.linalg.norm(start)
    reach = 20.0  # farther than the sum of robot1's link lengths
    assert (
        float(
            np.sum(
                [np.linalg.norm(robot1.model.jointPlacements[i].translation) for i in range(1, 8)]
            )
        )
        + 3.0
        < reach
    )
    path = resample(line_path("position", start, outward * reach), 0.25, 2.0)
    beyond = int(np.argmax(np.linalg.norm(path.positions, axis=1) > 15.0))
    res = follow_path(engine, path, robot1.design_q, 0, FollowOptions(step=0.5), joint=2)
    assert not res.completed
    assert res.stopped_at is not None and res.stopped_at <= beyond
    assert res.reason in ("step_bound", "singular", "not_converged")
    assert math.isfinite(float(res.q.sum()))


def test_at_a_singular_point_of_the_locked_arm_the_continuation_stops(
    robot1: ArmModel, engine: BatchEngine
) -> None:
    """Lock a joint where the locked arm is singular (a det(^f J) sign change on the loop).

    Along the smallest singular direction of the locked Jacobian the locked arm
    cannot move to first order one way (a fold: no solution nearby) and meets
    two branches the other way: the kernel stops as singular both ways rather
    than choose, and Pinocchio's fine continuation fails one way too.
    """
    loop = trace_self_motion(engine, robot1.design_q, 0.05)
    flips = np.flatnonzero(np.any(np.diff(loop.det_signs, axis=0) != 0, axis=1))
    i = int(flips[0])
    f = int(np.flatnonzero(loop.det_signs[i] != loop.det_signs[i + 1])[0])
    tool = robot1.forward_kinematics(loop.points[i])
    here = make_path("pose", [tool.translation], [tool.rotation])

    def det(q: np.ndarray) -> float:
        return float(np.linalg.det(np.delete(robot1.jacobian(q), f, axis=1)))

    a, b = loop.points[i].copy(), loop.points[i + 1].copy()
    for _ in range(40):  # bisect on the loop to the sign change
        mid, ok = project_onto(engine, here, (0.5 * (a + b))[None, :], 0, FollowOptions())
        assert ok[0]
        a, b = (mid[0], b) if np.sign(det(mid[0])) == np.sign(det(a)) else (a, mid[0])
    q = a
    jac = np.delete(robot1.jacobian(q), f, axis=1)
    jac[:3] /= robot1.length_scale
    u, s, _ = np.linalg.svd(jac)
    assert s[-1] / s[0] < 1e-8  # singular
    outcomes = []
    for sign in (1.0, -1.0):
        direction = sign * u[:, -1]
        t = np.linspace(0.0, 1.0, 6)[:, None]
        positions = tool.translation + 0.05 * t * direction[:3] * robot1.length_scale
        rotations = [pin.exp3(0.05 * float(x) * direction[3:]) @ tool.rotation for x in t.ravel()]
        path = make_path("pose", positions, rotations)
        res = follow_path(engine, path, q, 0, FollowOptions(), joint=f + 1)
        assert not res.completed and res.stopped_at == 1 and res.reason == "singular"
        outcomes.append(fine_continuation(robot1, path, q, 0, f + 1, 0.2)[0])
    assert not all(outcomes)
