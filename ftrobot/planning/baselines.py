"""The two baselines a plan is compared with: what a controller does without planning.

* :func:`tracking`: damped-least-squares tracking from the design point. The
  first waypoint is solved by the IK from the design point (from random
  starts when that fails: :func:`start_configuration`), each later one by
  minimum-norm Newton corrections from the last configuration (the compiled
  :func:`~ftrobot.planning.locked_kernel.follow` with no joint locked): the
  motion a standard resolved-rate controller makes.
* :func:`k_greedy`: the same start, then at every waypoint a gradient
  projection step along the self-motion towards larger K before the
  correction onto the next waypoint,

  .. math:: q' = q + \\alpha (I - J^+ J) \\nabla K(q),

  its largest joint change cut to half the step bound (the fault-tolerant
  redundancy resolutions of the literature; ``nabla K`` by central
  differences, K being a minimum of smooth functions).

Each stops at the first waypoint it cannot reach within the step bound; the
failures at the waypoints after that are not survived.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ftrobot.arm.model import Task
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.planning.candidates import wrapped_difference
from ftrobot.planning.continuation import FollowOptions, follow_path, project_onto
from ftrobot.planning.path import TaskPath


@dataclass(frozen=True)
class Motion:
    """A pre-failure motion along (part of) a path.

    Attributes:
        q: Configurations at waypoints ``0 .. len(q) - 1`` [rad].
        completed: It reached every waypoint.
        stopped_at: The first waypoint it did not reach (``None`` when completed).
        reason: ``"completed"`` or why it stopped.
    """

    q: FloatArray
    completed: bool
    stopped_at: int | None
    reason: str


def start_configuration(
    engine: BatchEngine, path: TaskPath, follow: FollowOptions, restarts: int = 16
) -> FloatArray | None:
    """The IK solution of the first waypoint from the design point (``None``: not found).

    When the IK from the design point does not converge, the first
    converging start of ``restarts`` uniform random ones (seed 0), as a user
    would place the arm at the start of the path some other way.
    """
    arm = engine.arm
    starts = np.vstack(
        [arm.design_q[None, :], arm.random_configurations(restarts, np.random.default_rng(0))]
    )
    count = len(starts)
    res = engine.ik(
        np.broadcast_to(path.positions[0], (count, 3)),
        np.broadcast_to(path.rotations[0], (count, 3, 3)),
        starts,
        path.task,
    )
    q, ok = project_onto(engine, path, res.q, 0, follow)
    good = np.flatnonzero(ok & res.success)
    return q[good[0]] if good.size else None


def tracking(engine: BatchEngine, path: TaskPath, follow: FollowOptions) -> Motion:
    """DLS tracking from the design point (module docstring)."""
    q0 = start_configuration(engine, path, follow)
    if q0 is None:
        return Motion(np.empty((0, engine.n)), False, 0, "not_converged")
    res = follow_path(engine, path, q0, 0, follow)
    return Motion(res.q, res.completed, res.stopped_at, res.reason)


def _k_gradient(engine: BatchEngine, q: FloatArray, task: Task, h: float = 1e-6) -> FloatArray:
    arm = engine.arm
    n = engine.n
    grad = np.empty(n)
    for i in range(n):
        dq = np.zeros(n)
        dq[i] = h
        grad[i] = (arm.k(q + dq, task) - arm.k(q - dq, task)) / (2 * h)
    return grad


def _null_step(engine: BatchEngine, q: FloatArray, task: Task, limit: float) -> FloatArray:
    """``alpha (I - J^+ J) grad K`` with its largest entry cut to ``limit`` [rad]."""
    rows = 6 if task == "pose" else 3
    j = engine.arm.jacobian(q)[:rows].copy()
    j[:3] /= engine.length_scale
    grad = _k_gradient(engine, q, task)
    step = grad - np.linalg.pinv(j) @ (j @ grad)
    big = float(np.abs(step).max())
    return step * (limit / big) if big > limit else step


def k_greedy(engine: BatchEngine, path: TaskPath, follow: FollowOptions) -> Motion:
    """Gradient projection towards larger K from the tracking start (module docstring)."""
    arm = engine.arm
    q0 = start_configuration(engine, path, follow)
    if q0 is None:
        return Motion(np.empty((0, engine.n)), False, 0, "not_converged")
    rows = [q0]
    q = q0
    for j in range(1, len(path)):
        reached = None
        reason = "step_bound"
        for move in (_null_step(engine, q, path.task, follow.step / 2), np.zeros(engine.n)):
            nxt, ok = project_onto(engine, path, (q + move)[None, :], j, follow)
            if not bool(ok[0]):
                reason = "not_converged"
                continue
            if np.abs(wrapped_difference(nxt[0], q, arm.wraps)).max() <= follow.step:
                reached = nxt[0]
                break
        if reached is None:
            return Motion(np.array(rows), False, j, reason)
        rows.append(reached)
        q = reached
    return Motion(np.array(rows), True, None, "completed")
