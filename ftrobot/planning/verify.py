"""Independent checks of a plan on Pinocchio: waypoints, steps and every survived failure.

Nothing here uses the compiled kernels. :func:`check_result` checks that

* every configuration of the motion puts the tool on its waypoint to
  ``tol`` (position [m] and angle [rad], Pinocchio's FK of the
  :class:`~ftrobot.arm.model.ArmModel`),
* every step between waypoints is within the step bound (full-turn joints
  modulo ``2 pi``),
* every failure the kernels call survived is survived again by
  :func:`fine_continuation`: the arm of
  :meth:`~ftrobot.arm.model.ArmModel.locked` (Pinocchio's reduced model)
  follows the path with ``substeps`` Newton-corrected steps per segment
  (poses interpolated along the segment), and meets the same conditions at
  every waypoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ftrobot.arm.model import ArmModel
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.planning.path import TaskPath

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class ResultCheck:
    """The checks of one motion.

    Attributes:
        name: The motion's name.
        position_error: Largest distance of the tool from its waypoint [m].
        orientation_error: Largest angle from its waypoint's rotation [rad] (0 in 3-D).
        largest_step: Largest joint change between consecutive waypoints [rad].
        survived: Failures the kernels call survived.
        confirmed: Of those, the ones :func:`fine_continuation` survives too.
        unconfirmed: ``(joint, waypoint)`` of the others.
    """

    name: str
    position_error: float
    orientation_error: float
    largest_step: float
    survived: int
    confirmed: int
    unconfirmed: tuple[tuple[int, int], ...]

    def ok(self, step: float, tol: float = 1e-9) -> bool:
        """Every check holds for the step bound ``step`` [rad] and tolerance ``tol``."""
        return (
            self.position_error <= tol
            and self.orientation_error <= tol
            and self.largest_step <= step + 1e-12
            and not self.unconfirmed
        )


def _pose_error(
    arm: ArmModel, q: FloatArray, p: FloatArray, r: FloatArray, pose: bool
) -> tuple[float, float]:
    m = arm.forward_kinematics(q)
    pos = float(np.linalg.norm(m.translation - p))
    angle = float(np.linalg.norm(pin.log3(r @ m.rotation.T))) if pose else 0.0
    return pos, angle


def waypoint_errors(arm: ArmModel, path: TaskPath, q: FloatArray) -> tuple[float, float]:
    """Largest position [m] and orientation [rad] errors of ``q[k]`` against waypoint ``k``."""
    worst = (0.0, 0.0)
    for k, qk in enumerate(q):
        e = _pose_error(arm, qk, path.positions[k], path.rotations[k], path.task == "pose")
        worst = (max(worst[0], e[0]), max(worst[1], e[1]))
    return worst


def joint_steps(arm: ArmModel, q: FloatArray) -> FloatArray:
    """``|q_{k+1} - q_k|_inf`` per step [rad] (full-turn joints modulo ``2 pi``)."""
    if len(q) < 2:
        return np.zeros(0)
    d = np.diff(q, axis=0)
    d = np.where(arm.wraps, (d + math.pi) % TWO_PI - math.pi, d)
    return np.abs(d).max(axis=1)


def _newton(
    arm: ArmModel, q: FloatArray, p: FloatArray, r: FloatArray, pose: bool, step: float
) -> tuple[FloatArray, bool]:
    """Minimum-norm Newton corrections onto ``(p, r)`` on Pinocchio; ``(q, converged)``."""
    length = arm.length_scale
    rows = 6 if pose else 3
    for _ in range(30):
        m = arm.forward_kinematics(q)
        e = np.empty(rows)
        e[:3] = (p - m.translation) / length
        if pose:
            e[3:] = pin.log3(r @ m.rotation.T)
        if np.linalg.norm(e[:3]) * length <= 1e-12 * length and (
            not pose or np.linalg.norm(e[3:]) <= 1e-12
        ):
            return q, True
        jac = arm.jacobian(q)[:rows].copy()
        jac[:3] /= length
        dq = np.linalg.lstsq(jac, e, rcond=None)[0]
        big = float(np.abs(dq).max())
        q = q + (dq * (step / big) if big > step else dq)
        if arm.n > rows:  # redundant: clamp into the limits, as the kernels do
            q = np.where(arm.wraps, q, np.clip(q, arm.lower, arm.upper))
    return q, False


def fine_continuation(
    arm: ArmModel,
    path: TaskPath,
    q: FloatArray,
    waypoint: int,
    joint: int,
    step: float,
    substeps: int = 4,
    tol: float = 1e-9,
) -> tuple[bool, int | None]:
    """Lock ``joint`` (1-based) at ``q``'s value on waypoint ``waypoint`` and follow on Pinocchio.

    Returns:
        ``(survived, stopped_at)``: the first waypoint where a check fails
        (``None`` when every later waypoint passed them).
    """
    locked = arm.locked(joint, float(q[joint - 1]))
    pose = path.task == "pose"
    p = np.delete(np.asarray(q, dtype=float), joint - 1)
    for j in range(waypoint + 1, len(path)):
        prev = p.copy()
        ra, rb = path.rotations[j - 1], path.rotations[j]
        w = pin.log3(ra.T @ rb)
        for s in range(1, substeps + 1):
            t = s / substeps
            target_p = path.positions[j - 1] + t * (path.positions[j] - path.positions[j - 1])
            target_r = rb if s == substeps else ra @ pin.exp3(t * w)
            p, ok = _newton(locked, p, target_p, target_r, pose, step)
            if not ok:
                return False, j
        p = np.where(locked.wraps, locked.clip_to_limits(p), p)
        if not locked.within_limits(p, tol=1e-12):
            return False, j
        pos, angle = _pose_error(locked, p, path.positions[j], path.rotations[j], pose)
        d = p - prev
        d = np.where(locked.wraps, (d + math.pi) % TWO_PI - math.pi, d)
        if pos > tol or angle > tol or float(np.abs(d).max()) > step + 1e-12:
            return False, j
    return True, None


def check_result(
    arm: ArmModel,
    path: TaskPath,
    name: str,
    q: FloatArray,
    survived: list[tuple[int, int]],
    step: float,
    substeps: int = 4,
    tol: float = 1e-9,
) -> ResultCheck:
    """The checks of the module docstring for one motion.

    Args:
        arm: The arm (before any failure).
        path: The task path.
        name: The motion's name.
        q: Its configurations at waypoints ``0 .. len(q) - 1`` [rad].
        survived: ``(joint, waypoint)`` of the failures called survived.
        step: The step bound [rad].
        substeps: Newton-corrected steps per segment after a failure.
        tol: Waypoint tolerance [m] and [rad].
    """
    pos, angle = waypoint_errors(arm, path, q)
    steps = joint_steps(arm, q)
    missed = tuple(
        (f, k)
        for f, k in survived
        if not fine_continuation(arm, path, q[k], k, f, step, substeps, tol)[0]
    )
    return ResultCheck(
        name=name,
        position_error=pos,
        orientation_error=angle,
        largest_step=float(steps.max()) if steps.size else 0.0,
        survived=len(survived),
        confirmed=len(survived) - len(missed),
        unconfirmed=missed,
    )
