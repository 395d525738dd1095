"""The batched engine: FK, Jacobians, K and IK over many configurations at once.

Built from a Pinocchio model's joint placements and axes
(:func:`ftrobot.kinematics.chain.chain_from_arm`), it runs the compiled kernels of
:mod:`ftrobot.kinematics.dispatch` on all cores (numba threads). Results agree with
Pinocchio to round-off (``tests/kinematics``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel, Task, task_rows
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.chain import Chain, chain_from_arm
from ftrobot.kinematics.dispatch import (
    FKBatch,
    IKBatch,
    KBatch,
    batch_fk_jac,
    batch_fk_position,
    batch_ik,
    batch_ik_lanes,
    batch_k,
)
from ftrobot.kinematics.ik_kernel import (
    CONVERGED,
    MAX_ITERATIONS,
    POSE,
    POSITION,
    STAGNATED,
    IKTarget,
)
from ftrobot.kinematics.k_kernel import TaskRows

_REASONS = {
    CONVERGED: "converged",
    MAX_ITERATIONS: "max_iterations",
    STAGNATED: "stagnated",
}


@dataclass(frozen=True)
class BatchIKResult:
    """Results of a batch of IK solves (one row per target).

    Attributes:
        q: ``count x n`` final configurations [rad].
        success: Converged to the tolerances.
        iterations: Steps taken per solve.
        position_error: Final position errors [m].
        orientation_error: Final orientation errors [rad].
        status: 0 converged, 1 max iterations, 2 stagnated.
    """

    q: FloatArray
    success: np.ndarray
    iterations: np.ndarray
    position_error: FloatArray
    orientation_error: FloatArray
    status: np.ndarray

    def reason(self, i: int) -> str:
        """Why solve ``i`` stopped."""
        return _REASONS[int(self.status[i])]


def task_rows_of(task: Task) -> TaskRows:
    """The rows of a task (:func:`ftrobot.arm.model.task_rows`) as the kernels take them."""
    rows = task_rows(task)
    return TaskRows(rows.start, rows.stop - rows.start)


class BatchEngine:
    """Batched kinematics of one arm.

    Args:
        arm: The arm (its chain, limits and design point are used).
        options: IK options.
        length_scale: Length [m] weighing position against orientation in IK.
        lanes: Solve :meth:`ik` on lanes of SIMD
            (:func:`~ftrobot.kinematics.dispatch.batch_ik_lanes`, about twice as
            fast); ``False``: one target at a time
            (:func:`~ftrobot.kinematics.dispatch.batch_ik`). The two follow the
            same iterates to a few units of rounding.
    """

    def __init__(
        self,
        arm: ArmModel,
        options: IKOptions | None = None,
        length_scale: float | None = None,
        lanes: bool = True,
    ) -> None:
        self.arm = arm
        self.chain: Chain = chain_from_arm(arm)
        self.options = options or IKOptions()
        self.length_scale = float(length_scale or self.chain.length_scale)
        self.lanes = lanes

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.chain.n

    def truncated(self, k: int) -> BatchEngine:
        """The same engine on :meth:`Chain.truncated` ``(k)`` (FK, Jacobians and reach only)."""
        sub = copy.copy(self)
        sub.chain = self.chain.truncated(k)
        return sub

    def _qs(self, qs: ArrayLike) -> FloatArray:
        arr = np.ascontiguousarray(np.atleast_2d(np.asarray(qs, dtype=float)))
        if arr.ndim != 2 or arr.shape[1] != self.n:
            raise InvalidOptionError(
                f"configurations must be k x {self.n}, got shape {np.shape(qs)}"
            )
        return arr

    def fk_jacobian(self, qs: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Tip rotations ``k x 3 x 3``, positions ``k x 3`` [m] and Jacobians ``k x 6 x n``."""
        q = self._qs(qs)
        out = FKBatch(
            np.empty((q.shape[0], 3, 3)),
            np.empty((q.shape[0], 3)),
            np.empty((q.shape[0], 6, self.n)),
        )
        batch_fk_jac(q, self.chain.arrays, out)
        return out.r, out.p, out.jac

    def positions(self, qs: ArrayLike) -> FloatArray:
        """Tip positions ``k x 3`` [m]."""
        q = self._qs(qs)
        pos = np.empty((q.shape[0], 3))
        batch_fk_position(q, self.chain.arrays, pos)
        return pos

    def fault_tolerance(
        self, qs: ArrayLike, task: Task = "pose"
    ) -> tuple[FloatArray, np.ndarray, FloatArray]:
        """K (Eq. (3)), the worst joint (1-based) and every ``^f sigma_m`` per configuration."""
        _, _, jac = self.fk_jacobian(qs)
        return self.fault_tolerance_of(jac, task)

    def fault_tolerance_of(
        self, jacobians: FloatArray, task: Task = "pose"
    ) -> tuple[FloatArray, np.ndarray, FloatArray]:
        """K, worst joint (1-based) and sigmas of given ``k x 6 x n`` Jacobians."""
        rows = task_rows_of(task)
        count = jacobians.shape[0]
        out = KBatch(np.empty(count), np.empty(count, dtype=np.int64), np.empty((count, self.n)))
        batch_k(np.ascontiguousarray(jacobians), rows, out)
        return out.k, out.worst + 1, out.sig

    def k(self, qs: ArrayLike, task: Task = "pose") -> tuple[FloatArray, np.ndarray]:
        """K (Eq. (3)) and the worst joint (1-based) per configuration, without the sigmas.

        The same bits as :meth:`fault_tolerance`'s first two, faster for the
        pose task (:func:`~ftrobot.kinematics.k_lanes.k_lanes_least`).
        """
        _, _, jac = self.fk_jacobian(qs)
        return self.k_of(jac, task)

    def k_of(self, jacobians: FloatArray, task: Task = "pose") -> tuple[FloatArray, np.ndarray]:
        """K and the worst joint (1-based) of given ``k x 6 x n`` Jacobians (see :meth:`k`)."""
        rows = task_rows_of(task)
        count = jacobians.shape[0]
        sig = np.empty((count, self.n))  # written for the tasks other than the pose
        out = KBatch(np.empty(count), np.empty(count, dtype=np.int64), sig)
        batch_k(np.ascontiguousarray(jacobians), rows, out, False)
        return out.k, out.worst + 1

    def ik(
        self,
        targets_p: ArrayLike,
        targets_r: ArrayLike | None = None,
        q0: ArrayLike | None = None,
        mode: Task = "pose",
    ) -> BatchIKResult:
        """IK for many targets at once.

        Args:
            targets_p: ``k x 3`` target positions [m].
            targets_r: ``k x 3 x 3`` target rotations (pose mode).
            q0: Start configuration(s): one ``n``-vector or ``k x n`` (default: design point).
            mode: ``"pose"`` or ``"position"``.
        """
        # copies throughout: a view may be read-only (a broadcast one is), another type for
        # the kernels and another compile
        tp = np.array(np.atleast_2d(np.asarray(targets_p, dtype=float)), order="C")
        count = tp.shape[0]
        if tp.shape != (count, 3):
            raise InvalidOptionError(f"target positions must be k x 3, got {tp.shape}")
        if mode == "pose":
            if targets_r is None:
                raise InvalidOptionError("pose IK needs target rotations")
            tr = np.array(np.asarray(targets_r, dtype=float).reshape(count, 3, 3), order="C")
        elif mode == "position":
            tr = np.broadcast_to(np.eye(3), (count, 3, 3)).copy()
        else:
            raise InvalidOptionError(f"mode must be 'pose' or 'position', got {mode!r}")
        start = self.arm.design_q if q0 is None else np.asarray(q0, dtype=float)
        starts = np.array(np.broadcast_to(start, (count, self.n)), dtype=float, order="C")
        targets = IKTarget(tp, tr, POSE if mode == "pose" else POSITION)
        out = IKBatch(
            q=np.empty((count, self.n)),
            status=np.empty(count, dtype=np.int64),
            iterations=np.empty(count, dtype=np.int64),
            position_error=np.empty(count),
            orientation_error=np.empty(count),
        )
        solve = batch_ik_lanes if self.lanes else batch_ik
        solve(starts, targets, self.chain.arrays, self.options.params(self.length_scale), out)
        return BatchIKResult(
            out.q,
            out.status == CONVERGED,
            out.iterations,
            out.position_error,
            out.orientation_error,
            out.status,
        )
