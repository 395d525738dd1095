"""The failure-tolerant 3-D workspace FTW(B) of a box: the locked arm's IK on a lock grid.

In the position task a 7-joint arm's self-motion at a point is 4-dimensional,
so there are no loops to trace. Two approximations take their place:

* **survival on a grid.** Joint ``f`` is locked at every angle of a grid
  ``Theta_f`` (:func:`~ftrobot.failure.grid.lock_angles`, the grid of
  ``ftrobot failure``, both limits and the design angle included) and the
  locked arm classified by the compiled kernel
  (:func:`~ftrobot.failure.grid.failure_analysis`); ``x`` survives the side
  ``[a_f, b_f]`` when it is reached after every lock of the grid inside it,

  .. math:: S_f(B) = \\{x : x \\in A^{(f,\\theta)} \\;\\forall \\theta \\in
            \\Theta_f \\cap [a_f, b_f]\\}.

  Between two grid angles this is **optimistic** (a lock between them is not
  asked); the optimiser only moves a side between grid angles, so its ends
  are asked. :mod:`ftrobot.failure.limits` measures the error by doubling
  the grid;
* **pre-failure reach in B.** ``x`` is in ``W(B)`` when a configuration in
  ``B`` reaching it is known: one the IK of an earlier box found for it (the
  search moves one side at a time, so most stay inside; the last ``MEMORY`` of
  them per sample), else the position IK
  of the arm with ``B`` as its limits (the IK clamps to them), started as the
  classification starts (the design point, pulled into ``B``, then the
  sample's restart configurations mapped affinely from the physical ranges
  onto ``B``), with the classification's IK options. Among samples the
  unlocked arm reached. An IK miss is **pessimistic** (the remembered
  configurations make it less so, and make ``W`` depend a little on the boxes
  asked before, never beyond what a converged IK showed); for ``B`` the
  physical limits the attempts are the classification's own, so ``W(B)`` is
  its ``V_r`` sample set (tested).

.. math:: FTW(B) = W(B) \\cap \\bigcap_f S_f(B), \\qquad
          V \\approx \\frac{|FTW(B)|}{N} \\frac{4}{3}\\pi R^3 \\quad \\text{(Eq. (11))}.

With ``B`` the physical limits this is the guaranteed position workspace of
``ftrobot failure`` on the same grid and samples (tested).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel
from ftrobot.failure.box import TWO_PI, JointBox
from ftrobot.failure.grid import FailureAnalysis
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import Analysis
from ftrobot.workspace.classify import POS_ANY
from ftrobot.workspace.estimate import VolumeEstimate
from ftrobot.workspace.sampling import workspace_samples

#: Configurations the box IK found that each sample remembers (the newest replace the oldest).
MEMORY = 8
#: Slack [rad] when a grid angle is asked whether it lies in a side.
ANGLE_SLACK = 1e-9


def box_arm(arm: ArmModel, box: JointBox) -> ArmModel:
    """``arm`` with the box as its joint limits (an arc of a full-turn joint becomes a range).

    A side of a full turn stays a full-turn joint. The design point is pulled
    into the box (each joint to the nearest point of its side, modulo 2 pi).
    """
    model = pin.Model(arm.model)
    whole = box.wraps & (box.width >= TWO_PI - 1e-9)
    lower = np.where(whole, arm.lower, box.lower)
    upper = np.where(whole, arm.upper, box.upper)
    model.lowerPositionLimit = lower
    model.upperPositionLimit = upper
    design = into_box(box, np.asarray(arm.design_q, float)[None, :])[0]
    return dataclasses.replace(arm, model=model, name=f"{arm.name}-box", design_q=design)


def into_box(box: JointBox, q: np.ndarray) -> np.ndarray:
    """Each configuration's nearest point of the box, joint by joint (full turns modulo 2 pi)."""
    arr = np.asarray(q, float)
    d = arr - box.lower
    d = np.where(box.wraps, np.mod(d, TWO_PI), d)
    # past the upper side: the nearer of the two sides round the circle
    past = box.wraps & (d > box.width)
    to_lower = TWO_PI - d
    d = np.where(past & (to_lower < d - box.width), 0.0, d)
    out = box.lower + np.clip(d, 0.0, box.width)
    return np.where(box.wraps & (box.width >= TWO_PI), arr, out)


def map_into_box(box: JointBox, q: np.ndarray) -> np.ndarray:
    """Configurations uniform in the physical ranges mapped affinely onto the box's sides."""
    span = box.domain_upper - box.domain_lower
    return box.lower + (np.asarray(q, float) - box.domain_lower) / span * box.width


class PositionFTW:
    """``W(B)`` and ``FTW(B)`` in the 3-D task for boxes on the lock grid of ``grid``.

    Args:
        arm: The arm before any failure.
        pre: Its analysis (position flags of every sample; ``grid.pre``).
        grid: ``failure_analysis`` of the position task on the same samples.
        ik: The IK options of the run (the design-point attempt's).
    """

    def __init__(
        self, arm: ArmModel, pre: Analysis, grid: FailureAnalysis, ik: IKOptions | None = None
    ) -> None:
        if "position" not in grid.tasks:
            raise ValueError("the lock grid must hold the position task")
        self.arm = arm
        self.pre = pre
        self.ik = ik or IKOptions()
        self.before = (pre.results.flags & POS_ANY) != 0
        self.samples = len(self.before)
        self.angles: list[np.ndarray] = []
        self.reach: list[np.ndarray] = []
        for joint in range(1, arm.n + 1):
            locks = [lk for lk in grid.locks if lk.lock.joint == joint]
            order = np.argsort([lk.lock.angle for lk in locks])
            self.angles.append(np.array([locks[k].lock.angle for k in order]))
            self.reach.append(np.array([locks[k].reached["position"] for k in order]))
        opts = pre.options
        block = workspace_samples(
            opts.seed,
            0,
            opts.samples,
            opts.radius_factor * pre.r_max,
            arm.lower,
            arm.upper,
            opts.restarts,
        )
        self.positions = block.positions
        self.restarts = block.restarts
        self.restart_ik = opts.restart_ik
        self.length_scale = BatchEngine(arm, self.ik).length_scale
        self.found: np.ndarray | None = None

    @classmethod
    def of_points(
        cls,
        arm: ArmModel,
        before: np.ndarray,
        angles: list[np.ndarray],
        reach: list[np.ndarray],
        positions: np.ndarray,
        restarts: np.ndarray,
        ik: IKOptions,
        restart_ik: IKOptions,
    ) -> PositionFTW:
        """The evaluator of given points (a region): reach before, per joint its grid and reach.

        Args:
            arm: The arm before any failure.
            before: Per point, reached before any failure.
            angles: Per joint, its sorted lock angles [rad].
            reach: Per joint, ``angles x points``: reached after that lock.
            positions: ``points x 3`` [m].
            restarts: ``points x R x n`` restart configurations in the physical ranges [rad].
            ik: IK options of the design-point attempt; ``restart_ik`` of the others.
        """
        self = cls.__new__(cls)
        self.arm = arm
        self.ik = ik
        self.before = np.asarray(before, bool)
        self.samples = len(self.before)
        self.angles = angles
        self.reach = reach
        self.positions = positions
        self.restarts = restarts
        self.restart_ik = restart_ik
        self.length_scale = BatchEngine(arm, ik).length_scale
        self.found = None
        return self

    def grid_of(self, joint: int) -> np.ndarray:
        """The sorted lock angles of ``joint`` (1-based) [rad]."""
        return self.angles[joint - 1]

    def inside(self, box: JointBox, f: int) -> np.ndarray:
        """Which grid angles of joint ``f`` (0-based) lie in its side (full turns modulo 2 pi)."""
        d = self.angles[f] - box.lower[f]
        if box.wraps[f]:
            if box.width[f] >= TWO_PI - ANGLE_SLACK:
                return np.ones(d.shape, bool)
            d = np.mod(d + ANGLE_SLACK, TWO_PI) - ANGLE_SLACK
        return (d >= -ANGLE_SLACK) & (d <= box.width[f] + ANGLE_SLACK)

    def survives(self, box: JointBox) -> np.ndarray:
        """Per sample: reached before and after every lock of the grid inside the box."""
        ok = self.before.copy()
        for f in range(self.arm.n):
            rows = self.reach[f][self.inside(box, f)]
            if rows.size:
                ok &= np.all(rows, axis=0)
        return ok

    def partial_score(self, box: JointBox) -> int:
        """The tie-break of a 0 count (:meth:`PoseFTW.partial_score`): per sample reached in
        ``B``, 1 plus the joints whose grid locks in ``B`` it survives."""
        from ftrobot.failure.pose_ftw import near_score

        w = self.reached(box)
        total = np.ones(self.samples, np.int64)
        for f in range(self.arm.n):
            rows = self.reach[f][self.inside(box, f)]
            total += np.all(rows, axis=0) if rows.size else 1
        return near_score(np.where(w, total, 0), self.samples)

    def reached(self, box: JointBox, among: np.ndarray | None = None) -> np.ndarray:
        """Per sample: the position IK finds a configuration in the box (module docstring).

        ``among``: ask only these samples (default: every sample reached before).
        """
        ask = self.before if among is None else among & self.before
        out = np.zeros(self.samples, bool)
        idx = np.flatnonzero(ask)
        if idx.size == 0:
            return out
        found = self._found()
        # a configuration an earlier box's IK found (NaN rows: none), inside this box
        inside = box.contains(found[idx], tol=1e-9)  # idx x MEMORY
        out[idx[np.any(inside, axis=1)]] = True
        todo = idx[~out[idx]]
        if todo.size == 0:
            return out
        arm = box_arm(self.arm, box)
        design = BatchEngine(arm, self.ik, self.length_scale)
        restart = BatchEngine(arm, self.restart_ik, self.length_scale)
        res = design.ik(self.positions[todo], q0=arm.design_q, mode="position")
        out[todo[res.success]] = True
        self._remember(todo[res.success], res.q[res.success])
        todo = todo[~res.success]
        for k in range(self.restarts.shape[1]):
            if todo.size == 0:
                break
            starts = map_into_box(box, self.restarts[todo, k])
            res = restart.ik(self.positions[todo], q0=starts, mode="position")
            out[todo[res.success]] = True
            self._remember(todo[res.success], res.q[res.success])
            todo = todo[~res.success]
        return out

    def _remember(self, rows: np.ndarray, q: np.ndarray) -> None:
        """Keep ``q`` as the newest of the last :data:`MEMORY` configurations of each row."""
        found = self._found()
        slot = self._slot[rows]
        found[rows, slot] = q
        self._slot[rows] = (slot + 1) % MEMORY

    def _found(self) -> np.ndarray:
        """Per sample, the last :data:`MEMORY` configurations the box IK found (NaN: none)."""
        if self.found is None:
            self.found = np.full((self.samples, MEMORY, self.arm.n), np.nan)
            self._slot = np.zeros(self.samples, np.int64)
        return self.found

    def count_box(self, box: JointBox, with_w: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """``W(B)`` (``with_w`` False: only where the grid survives) and ``FTW(B)``, per sample."""
        surv = self.survives(box)
        w = self.reached(box, None if with_w else surv)
        return w, w & surv

    def ftw_count(self, box: JointBox) -> int:
        """``|FTW(B)|``, the optimiser's objective."""
        surv = self.survives(box)
        if not surv.any():
            return 0
        return int(np.count_nonzero(self.reached(box, surv) & surv))


def position_volume(
    name: str, mask: np.ndarray, r_max: float, radius_factor: float
) -> VolumeEstimate:
    """Eq. (11) of the samples in ``mask`` (m^3, percent of the R_max sphere)."""
    radius = radius_factor * r_max
    v3 = 4.0 / 3.0 * math.pi * radius**3
    return VolumeEstimate(
        name, int(np.count_nonzero(mask)), len(mask), v3, "m^3", 100.0 * radius_factor**3
    )


__all__ = ["PositionFTW", "box_arm", "into_box", "map_into_box", "position_volume"]
