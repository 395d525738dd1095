"""What a locked joint leaves the arm: the self-motion in the null space of ``^j J``.

Pure numpy and Pinocchio, no meshcat: :func:`self_motion` integrates a path
along the null space of the post-failure Jacobian ``^j J`` (the Jacobian
without the locked joint's column), which keeps the tool still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, Task, task_rows
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray


@dataclass(frozen=True)
class SelfMotion:
    """Result of :func:`self_motion` (and :meth:`~ftrobot.viewer.ArmViewer.animate_self_motion`).

    Attributes:
        joint: The locked joint (1-based).
        task: ``"pose"`` (6-D) or ``"position"`` (3-D).
        null_space_dim: Dimension of the post-failure Jacobian's null space at the start.
        trajectory: Configurations visited, ``frames x n`` [rad]; row 0 is the start.
        step: Joint-space length of each step [rad].
        tool_drift: Distance of the tool point from its start, per frame [m].
        message: One line saying what was animated, or why nothing was.
    """

    joint: int
    task: Task
    null_space_dim: int
    trajectory: FloatArray
    step: float
    tool_drift: FloatArray
    message: str


def post_failure_null_space(jacobian: ArrayLike, joint: int, rel_tol: float = 1e-9) -> FloatArray:
    """Orthonormal basis of the null space of ``^j J`` (``J`` without column ``joint``).

    Args:
        jacobian: ``m x n`` Jacobian (task rows already selected).
        joint: Locked joint, 1-based.
        rel_tol: Singular values below ``rel_tol * sigma_1`` count as zero.

    Returns:
        ``(n - 1) x r`` matrix whose columns span the remaining self-motion.
    """
    post = np.delete(np.asarray(jacobian, dtype=float), joint - 1, axis=1)
    _, s, vt = np.linalg.svd(post, full_matrices=True)
    rank = int(np.sum(s > rel_tol * max(float(s[0]), 1e-300)))
    return np.asarray(vt[rank:].T, dtype=float)


def _task_error(arm: ArmModel, q: FloatArray, target: pin.SE3, task: Task) -> FloatArray:
    """Target minus current tool pose, ``[dp; dtheta]`` in the base-aligned frame."""
    cur = arm.forward_kinematics(q)
    err = np.concatenate(
        [
            target.translation - cur.translation,
            cur.rotation @ pin.log3(cur.rotation.T @ target.rotation),
        ]
    )
    return err[task_rows(task)]


def self_motion(
    arm: ArmModel,
    q: ArrayLike,
    joint: int,
    task: Task = "position",
    steps: int = 60,
    amplitude: float = 1.0,
    correct: bool = True,
) -> SelfMotion:
    """Integrate the self-motion left when ``joint`` is locked.

    Each step recomputes the Pinocchio Jacobian, takes the null space ``N`` of
    the post-failure Jacobian ``^j J`` (task rows only) and moves the other
    joints by ``h = amplitude / steps`` along the unit direction
    ``N N^T d_prev`` (the previous direction projected, so the path is smooth),

    .. math:: q_{k+1} = q_k + h\\, N_k N_k^T d_k / \\lVert N_k N_k^T d_k \\rVert,

    which keeps the tool still to second order (drift ``O(h^2)`` per step).
    With ``correct`` a Gauss-Newton step on the other joints then pulls the
    tool back onto its start, so the drift stays at round-off.

    Args:
        arm: The arm.
        q: Start configuration [rad].
        joint: Locked joint, 1-based.
        task: ``"position"`` (3 x (n-1) Jacobian) or ``"pose"`` (6 x (n-1)).
        steps: Number of steps.
        amplitude: Joint-space path length [rad].
        correct: Apply the Gauss-Newton correction after each step.

    Raises:
        InvalidOptionError: ``joint`` out of range, bad task, steps or amplitude.
    """
    arm.check_joint(joint)
    rows = task_rows(task)
    if steps < 1 or not (math.isfinite(amplitude) and amplitude > 0):
        raise InvalidOptionError("self-motion needs steps >= 1 and a positive finite amplitude")
    qk = arm.check_q(q).copy()
    free = np.delete(np.arange(arm.n), joint - 1)
    start = arm.forward_kinematics(qk)
    h = amplitude / steps
    traj = [qk.copy()]
    basis = post_failure_null_space(arm.jacobian(qk)[rows], joint)
    dim = basis.shape[1]
    m = rows.stop - rows.start
    label = f"joint {joint} locked, {task} task: {m} x {arm.n - 1} post-failure Jacobian"
    message = f"{label} has a {dim}-D null space; animating self-motion along it"
    if dim == 0:
        message = f"{label} has full rank: the other joints have no self-motion" + (
            " (the position task has one)" if task == "pose" and arm.n - 1 > 3 else ""
        )
    direction = basis[:, 0] if dim else np.zeros(arm.n - 1)
    for k in range(steps if dim else 0):
        basis = post_failure_null_space(arm.jacobian(qk)[rows], joint)
        if basis.shape[1] == 0:
            message += f"; stopped after {k} steps at a configuration with no self-motion"
            break
        projected = basis @ (basis.T @ direction)
        norm = float(np.linalg.norm(projected))
        direction = projected / norm if norm > 1e-9 else basis[:, 0]
        nxt = qk.copy()
        nxt[free] += h * direction
        if correct:
            for _ in range(2):
                post = np.delete(arm.jacobian(nxt)[rows], joint - 1, axis=1)
                nxt[free] += np.linalg.lstsq(post, _task_error(arm, nxt, start, task), rcond=None)[
                    0
                ]
        if not arm.within_limits(nxt):
            message += f"; stopped at a joint limit after {k} steps"
            break
        qk = nxt
        traj.append(qk.copy())
    trajectory = np.array(traj)
    drift = np.array([np.linalg.norm(arm.tool_position(x) - start.translation) for x in trajectory])
    return SelfMotion(joint, task, dim, trajectory, h, drift, message)
