"""The locked-arm continuation: does the arm finish the path when joint f locks at waypoint k?

A failure ``(f, k)`` of a plan ``q_0 .. q_N`` locks joint ``f`` at
``q_{k,f}`` while the arm is at ``x_k``. It is **survived** when there are
post-failure configurations ``p_k = q_k, p_{k+1}, .., p_N`` with

.. math:: FK(p_j) = x_j, \\quad p_{j,f} = q_{k,f}, \\quad
          \\lvert p_{j+1} - p_j \\rvert_\\infty \\le \\delta,

every other joint within its physical range. :func:`survival_table` decides
it for many ``(candidate, joint)`` pairs at once with the compiled
:func:`ftrobot.planning.locked_kernel.follow` (one Newton-corrected step per
waypoint, see there for the step bound and what happens at a singular point),
and :func:`follow_path` is the same for one start, with the configurations.

In the 6-D task the locked 6-joint arm is not redundant: from ``q_k`` its
motion follows one IK branch, so a stop is the end of the only continuous
motion (up to the discretisation of the path). In the 3-D task the locked
arm keeps three redundant joints and the minimum-norm step picks one motion
among many: survival is then proven, a stop is not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.planning import locked_kernel as lk
from ftrobot.planning.path import TaskPath

#: Default step bound ``delta`` between consecutive waypoints [rad].
DEFAULT_STEP = 0.2


@dataclass(frozen=True)
class FollowOptions:
    """Options of the path following (before and after a failure).

    Attributes:
        step: The step bound ``delta``: the largest change of any joint
            between consecutive waypoints [rad].
        tol_pos: Position tolerance on each waypoint, a fraction of the length scale.
        tol_rot: Orientation tolerance on each waypoint [rad].
        max_newton: Most Newton corrections per waypoint.
        singular: Smallest ``(sigma_min / sigma_max)^2`` proxy of the moving
            joints' Jacobian before the corrector stops as singular.
    """

    step: float = DEFAULT_STEP
    tol_pos: float = 1e-12
    tol_rot: float = 1e-12
    max_newton: int = 12
    singular: float = 1e-10

    def __post_init__(self) -> None:
        for name in ("step", "tol_pos", "tol_rot", "singular"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidOptionError(f"{name} must be a finite number above 0, got {value!r}")
        if not self.step <= math.pi:
            raise InvalidOptionError(f"the step bound must be at most pi rad, got {self.step}")
        if not (isinstance(self.max_newton, int) and self.max_newton >= 1):
            raise InvalidOptionError("max_newton must be an integer >= 1")

    def params(self, length_scale: float) -> FloatArray:
        """The parameter vector of the kernels."""
        return lk.params(
            self.step, length_scale, self.tol_pos, self.tol_rot, self.max_newton, self.singular
        )


@dataclass(frozen=True)
class Failure:
    """One failure ``(joint, waypoint)`` of a plan and whether the locked arm finishes.

    Attributes:
        joint: The locked joint, 1-based.
        waypoint: The waypoint ``k`` where it locks.
        survived: The locked arm reached every waypoint after ``k``.
        stopped_at: The first waypoint it did not reach (``None`` when survived).
        reason: ``"completed"``, ``"step_bound"``, ``"joint_limit"``,
            ``"singular"``, ``"not_converged"``, or ``"not_reached"`` (the plan
            itself never reached waypoint ``k``).
    """

    joint: int
    waypoint: int
    survived: bool
    stopped_at: int | None
    reason: str

    def to_json(self) -> dict[str, object]:
        """The failure as the plan JSON lists it."""
        return {
            "joint": self.joint,
            "waypoint": self.waypoint,
            "survived": self.survived,
            "stopped_at": self.stopped_at,
            "reason": self.reason,
        }


def task_arrays(path: TaskPath) -> tuple[FloatArray, FloatArray, int]:
    """Positions, rotations and row count (6 or 3) of a path, as the kernels take them."""
    return (
        np.ascontiguousarray(path.positions, dtype=float),
        np.ascontiguousarray(path.rotations, dtype=float),
        6 if path.task == "pose" else 3,
    )


def survival_table(
    engine: BatchEngine,
    path: TaskPath,
    qs: ArrayLike,
    waypoints: ArrayLike,
    options: FollowOptions,
) -> tuple[np.ndarray, np.ndarray]:
    """Lock each joint of each configuration and follow the rest of the path.

    Args:
        engine: The arm's engine (its chain and length scale).
        path: The task.
        qs: ``C x n`` configurations, row ``c`` on waypoint ``waypoints[c]`` [rad].
        waypoints: ``C`` waypoint indices.
        options: Step bound and tolerances.

    Returns:
        ``(status, stopped)``, both ``C x n``: the kernel's status
        (:data:`~ftrobot.planning.locked_kernel.REASONS`) and the first
        waypoint not reached (``-1`` when survived) with joint ``f`` locked.
    """
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(qs, dtype=float)))
    wp = np.ascontiguousarray(np.asarray(waypoints, dtype=np.int64).reshape(-1))
    if q.shape != (wp.shape[0], engine.n):
        raise InvalidOptionError(f"configurations must be C x {engine.n} with C waypoints")
    tps, trs, m = task_arrays(path)
    status = np.empty(q.shape, dtype=np.int64)
    stopped = np.empty(q.shape, dtype=np.int64)
    if q.shape[0]:
        prm = options.params(engine.length_scale)
        lk.survival(q, wp, tps, trs, m, engine.chain.arrays, prm, status, stopped)
    return status, stopped


def failures_of(status: np.ndarray, stopped: np.ndarray, first: int = 0) -> list[Failure]:
    """:class:`Failure` values of the rows of :func:`survival_table` (row ``i``: ``first + i``)."""
    out = []
    for i in range(status.shape[0]):
        for f in range(status.shape[1]):
            s = int(status[i, f])
            out.append(
                Failure(
                    joint=f + 1,
                    waypoint=first + i,
                    survived=s == lk.COMPLETED,
                    stopped_at=None if s == lk.COMPLETED else int(stopped[i, f]),
                    reason=lk.REASONS[s],
                )
            )
    return out


@dataclass(frozen=True)
class FollowResult:
    """:func:`follow_path` from one start.

    Attributes:
        q: ``(reached) x n`` configurations at waypoints ``start .. stopped_at - 1`` [rad].
        start: The waypoint of the start.
        completed: Every later waypoint was reached.
        stopped_at: The first waypoint not reached (``None`` when completed).
        reason: One of :data:`~ftrobot.planning.locked_kernel.REASONS`.
    """

    q: FloatArray
    start: int
    completed: bool
    stopped_at: int | None
    reason: str


def follow_path(
    engine: BatchEngine,
    path: TaskPath,
    q: ArrayLike,
    start: int,
    options: FollowOptions,
    joint: int | None = None,
) -> FollowResult:
    """Follow the path from ``q`` at waypoint ``start``, with joint ``joint`` (1-based) locked.

    ``joint=None``: no joint locked (the minimum-norm tracking of the 7-joint arm).
    """
    q0 = np.array(q, dtype=float).reshape(engine.n)
    tps, trs, m = task_arrays(path)
    if not 0 <= start < len(path):
        raise InvalidOptionError(f"start waypoint {start} out of range 0..{len(path) - 1}")
    f = -1 if joint is None else int(joint) - 1
    rec = np.zeros((len(path), engine.n))
    bufs = lk.new_buffers(engine.n)
    prm = options.params(engine.length_scale)
    status, stopped = lk.follow(q0, f, start, tps, trs, m, engine.chain.arrays, prm, bufs, rec)
    end = len(path) if status == lk.COMPLETED else int(stopped)
    return FollowResult(
        q=rec[start:end].copy(),
        start=start,
        completed=status == lk.COMPLETED,
        stopped_at=None if status == lk.COMPLETED else int(stopped),
        reason=lk.REASONS[int(status)],
    )


def project_onto(
    engine: BatchEngine,
    path: TaskPath,
    qs: ArrayLike,
    waypoint: int,
    options: FollowOptions,
) -> tuple[FloatArray, np.ndarray]:
    """Newton-correct configurations onto one waypoint; ``(q, converged)``."""
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(qs, dtype=float)))
    tps, trs, m = task_arrays(path)
    out = np.empty_like(q)
    status = np.empty(q.shape[0], dtype=np.int64)
    if q.shape[0]:
        prm = options.params(engine.length_scale)
        run = lk.project if q.shape[0] > 64 else lk.project_serial
        run(q, int(waypoint), tps, trs, m, engine.chain.arrays, prm, out, status)
    return out, status == lk.COMPLETED
