"""Post-failure 6-D workspaces from the self-motion loops: every lock angle at once.

A 7-joint arm at a 6-D pose ``x`` has a one-dimensional set of configurations
(its self-motion: closed loops, or arcs ended by joint limits). With joint
``f`` locked at ``theta`` the locked arm reaches ``x`` exactly when some
configuration on it has ``q_f = theta``. On one connected loop ``q_f`` takes
every value of an interval (modulo 2 pi for a full-turn joint; the whole circle
when the loop winds round that joint), so the 6-D reach of every lock of
every joint follows from the intervals the self-motion stage
(:mod:`ftrobot.workspace.self_motion_volumes`) records per traced loop
(:attr:`~ftrobot.workspace.self_motion_volumes.LoopArrays.lo`, ``hi``). With
``A`` the samples reached in 6-D before the failure and ``I_{s,f}`` the union
of the intervals of joint ``f`` over the traced loops of sample ``s``,

.. math:: A^{(f,\\theta)}_{loop} = \\{ s \\in A : \\theta \\in I_{s,f} \\},
          \\qquad \\rho^{(f,\\theta)} = \\frac{|A^{(f,\\theta)}_{loop}|}{|A|},

the retained fraction of :mod:`ftrobot.failure.grid` (a binomial
proportion of the same paired samples). Every configuration of a traced loop
reaches ``x`` to the tracer's tolerances, so ``A_loop`` is a lower bound of the
true post-failure set, as the IK method's is: the IK method misses locked
solutions its starts do not find, this one misses loops none of the
pre-failure attempts landed on.

Since ``rho(theta)`` is piecewise constant in ``theta``, with steps only at the
ends of the intervals, a sweep over those ends gives its least value over the
*continuum* of a joint's range and the angle where it is least
(:func:`continuum_minimum`), which no grid of lock angles gives. Its binomial
error is that of one angle; a least value over many angles is biased low
(the noise of the least of many estimates is not centred).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.grid import (
    FailureAnalysis,
    FailureOptions,
    LockedWorkspace,
    Proportion,
    _volume,
)
from ftrobot.workspace.analysis import Analysis
from ftrobot.workspace.classify import POSE_ANY

TWO_PI = 2.0 * math.pi

#: The methods of ``ftrobot failure --method``: the locked arm's IK per lock, the loops,
#: or their union (:mod:`ftrobot.failure.union`).
METHODS = ("ik", "loops", "union")

#: Printed and written with every continuum minimum.
CONTINUUM_CAVEAT = (
    "the least retained fraction over a joint's whole range is the least of many "
    "estimates, so it is biased low by up to a few standard errors"
)


@dataclass(frozen=True)
class JointPieces:
    """The covered angles of one joint per sample: closed intervals on the joint's domain.

    Attributes:
        joint: The joint, 1-based.
        wraps: The joint turns fully (its domain is the circle ``[lower, lower + 2 pi)``).
        lower: Start of the domain [rad].
        upper: End of the domain [rad] (``lower + 2 pi`` for a full-turn joint).
        lo: ``samples x pieces`` starts [rad] (NaN: no piece).
        hi: ``samples x pieces`` ends [rad] (NaN: no piece).
    """

    joint: int
    wraps: bool
    lower: float
    upper: float
    lo: np.ndarray
    hi: np.ndarray

    def on_domain(self, theta: float) -> float:
        """``theta`` [rad] as a point of the domain (full-turn joints modulo 2 pi)."""
        if not self.wraps:
            return float(theta)
        t = self.lower + math.fmod(theta - self.lower, TWO_PI)
        if t < self.lower:
            t += TWO_PI
        return t if t < self.upper else self.lower

    def covered(self, theta: float) -> np.ndarray:
        """Per sample: ``theta`` [rad] lies in one of its pieces (a loop has ``q_f = theta``)."""
        t = self.on_domain(theta)
        with np.errstate(invalid="ignore"):
            return np.any((self.lo <= t) & (t <= self.hi), axis=1)


def joint_pieces(arm: ArmModel, lo: np.ndarray, hi: np.ndarray, joint: int) -> JointPieces:
    """The pieces of ``joint`` from the loops' intervals ``lo``, ``hi`` (``samples x loops x n``).

    A limited joint's pieces are its intervals. A full-turn joint's interval
    ``[a, b]`` (unwrapped) starts at ``a' = lower + (a - lower) mod 2 pi`` and is cut in
    two where it passes ``lower + 2 pi``; a whole-circle interval (``-inf``)
    becomes the whole domain.
    """
    f = arm.check_joint(joint) - 1
    a, b = lo[:, :, f], hi[:, :, f]
    lower = float(arm.lower[f])
    if not arm.wraps[f]:
        return JointPieces(joint, False, lower, float(arm.upper[f]), a.copy(), b.copy())
    upper = lower + TWO_PI
    whole = np.isneginf(a)
    with np.errstate(invalid="ignore"):
        start = lower + np.mod(a - lower, TWO_PI)
        start = np.where(start >= upper, lower, start)
        end = start + (b - a)
        cut = end >= upper
        first_hi = np.where(cut, upper, end)
        second_lo = np.where(cut, lower, np.nan)
        second_hi = np.where(cut, end - TWO_PI, np.nan)
    first_lo = np.where(whole, lower, start)
    first_hi = np.where(whole, upper, first_hi)
    second_lo = np.where(whole, np.nan, second_lo)
    second_hi = np.where(whole, np.nan, second_hi)
    return JointPieces(
        joint,
        True,
        lower,
        upper,
        np.concatenate([first_lo, second_lo], axis=1),
        np.concatenate([first_hi, second_hi], axis=1),
    )


def merge_pieces(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the union of its closed pieces as disjoint pieces (NaN: none), in order."""
    order = np.argsort(np.where(np.isnan(lo), np.inf, lo), axis=1, kind="stable")
    a = np.take_along_axis(lo, order, axis=1)
    b = np.take_along_axis(hi, order, axis=1)
    rows = a.shape[0]
    out_lo = np.full_like(a, np.nan)
    out_hi = np.full_like(a, np.nan)
    cur_lo = np.full(rows, np.nan)
    cur_hi = np.full(rows, np.nan)
    slot = np.zeros(rows, np.int64)
    every = np.arange(rows)
    for k in range(a.shape[1]):
        ak, bk = a[:, k], b[:, k]
        have = ~np.isnan(ak)
        open_ = ~np.isnan(cur_lo)
        joins = have & open_ & (ak <= cur_hi)
        cur_hi = np.where(joins, np.maximum(cur_hi, bk), cur_hi)
        new = have & ~joins
        emit = new & open_  # the current piece ends before this one starts
        out_lo[every[emit], slot[emit]] = cur_lo[emit]
        out_hi[every[emit], slot[emit]] = cur_hi[emit]
        slot += emit
        cur_lo = np.where(new, ak, cur_lo)
        cur_hi = np.where(new, bk, cur_hi)
    last = ~np.isnan(cur_lo)
    out_lo[every[last], slot[last]] = cur_lo[last]
    out_hi[every[last], slot[last]] = cur_hi[last]
    return out_lo, out_hi


@dataclass(frozen=True)
class ContinuumMinimum:
    """The least retained 6-D fraction of one joint over every lock angle of its range.

    Attributes:
        joint: The joint, 1-based.
        joint_name: Its URDF name.
        retained: The retained fraction there (binomial; the caveat of the module docstring).
        angle: An angle where it is least [rad] (the lowest such point, or the middle
            of the lowest such open stretch between interval ends).
    """

    joint: int
    joint_name: str
    retained: Proportion
    angle: float

    def to_dict(self) -> dict[str, Any]:
        """``{"joint", "joint_name", "angle_rad", "retained_6d"}``."""
        return {
            "joint": self.joint,
            "joint_name": self.joint_name,
            "angle_rad": self.angle,
            "retained_6d": self.retained.to_dict(),
        }


def continuum_minimum(pieces: JointPieces) -> tuple[int, float]:
    """The least number of samples covering one angle of the domain, and that angle [rad].

    A sweep over the ends of the merged pieces: the count is constant on each
    open stretch between two consecutive ends and may differ at the ends
    themselves (the pieces are closed), so it is evaluated exactly at every end
    in the domain, at the domain's ends and on every open stretch. A full-turn
    joint's domain is half open, ``[lower, lower + 2 pi)``.
    """
    lo, hi = merge_pieces(pieces.lo, pieces.hi)
    starts = np.sort(lo[~np.isnan(lo)])
    ends = np.sort(hi[~np.isnan(hi)])
    d0, d1 = pieces.lower, pieces.upper
    inside = np.concatenate([starts, ends])
    inside = inside[(inside >= d0) & (inside <= d1)]
    marks = np.unique(np.concatenate([[d0, d1], inside]))
    points = marks[marks < d1] if pieces.wraps else marks
    at_point = np.searchsorted(starts, points, "right") - np.searchsorted(ends, points, "left")
    left = marks[:-1]  # open stretches (marks[k], marks[k + 1])
    on_gap = np.searchsorted(starts, left, "right") - np.searchsorted(ends, left, "right")
    values = np.concatenate([at_point, on_gap])
    angles = np.concatenate([points, 0.5 * (marks[:-1] + marks[1:])])
    order = np.lexsort((angles, values))
    return int(values[order[0]]), float(angles[order[0]])


@dataclass(frozen=True)
class LoopFailure:
    """Result of :func:`loop_failure` (and of ``ftrobot failure --method loops``).

    Attributes:
        result: The post-failure workspaces in :class:`FailureAnalysis`'s shape;
            the pose task from the loops, the position task (if measured) by the
            locked arm's IK (:func:`with_position`).
        methods: Task -> ``"loops"`` or ``"ik"`` (``"union"``: both,
            :func:`~ftrobot.failure.union.union_failure`): which method gave it.
        continuum: Per failed joint, the least retained 6-D fraction over its range.
        seconds: Wall time [s] of the self-motion stage plus the counting.
    """

    result: FailureAnalysis
    methods: dict[str, str]
    continuum: tuple[ContinuumMinimum, ...]
    seconds: float

    def to_json(self, workspace_limit: int = 2000) -> dict[str, Any]:
        """:meth:`FailureAnalysis.to_json` plus ``methods``, ``continuum_6d`` and its caveat."""
        return {
            **self.result.to_json(workspace_limit),
            "methods": dict(self.methods),
            "continuum_6d": [c.to_dict() for c in self.continuum],
            "continuum_caveat": CONTINUUM_CAVEAT,
            "loop_seconds": self.seconds,
        }

    def table(self) -> str:
        """:meth:`FailureAnalysis.table`, the method of each task and the continuum minima."""
        lines = [self.result.table()]
        lines.append("methods: " + ", ".join(f"{task} by {m}" for task, m in self.methods.items()))
        lines.append("V_6d: least retained over each joint's whole range (self-motion loops):")
        for c in self.continuum:
            p = c.retained
            lines.append(
                f"  joint {c.joint}: {p.fraction:.3f} ± {p.stderr:.3f} ({p.count}/{p.of}) "
                f"at {math.degrees(c.angle):.2f} deg"
            )
        lines.append(f"  ({CONTINUUM_CAVEAT})")
        return "\n".join(lines)


def check_loop_arm(arm: ArmModel) -> None:
    """Raise unless ``arm`` has 7 joints (one self-motion loop per pose to trace).

    Raises:
        InvalidOptionError: Not 7 joints.
    """
    if arm.n != 7:
        raise InvalidOptionError(
            f"the loop method (--method loops) needs an arm with 7 joints (one degree of "
            f"redundancy in the 6-D task); {arm.name} has {arm.n}: use --method ik"
        )


def check_loops(arm: ArmModel, pre: Analysis) -> None:
    """Raise unless ``pre`` is a run of a 7-joint arm with its self-motion loops.

    Raises:
        InvalidOptionError: Not 7 joints, or no self-motion stage in ``pre``.
    """
    check_loop_arm(arm)
    if pre.self_motion is None:
        raise InvalidOptionError(
            "the loop method needs the pre-failure analysis with its self-motion stage "
            "(VolumeOptions(self_motion=True), ftrobot analyze --self-motion)"
        )


def loop_failure(
    arm: ArmModel, pre: Analysis, failure: FailureOptions | None = None
) -> LoopFailure:
    """The post-failure 6-D workspaces of ``failure``'s grid from ``pre``'s loops.

    Args:
        arm: The arm before any failure (7 joints), the one ``pre`` analysed.
        pre: Its analysis with the self-motion stage (``VolumeOptions.self_motion``).
        failure: Joints and lock angles (:meth:`FailureOptions.grid`); its tasks
            are ignored, this gives the pose task (:func:`with_position` adds
            the position task).

    Raises:
        InvalidOptionError: Bad joints or angles, not 7 joints, no loops in ``pre``.
    """
    check_loops(arm, pre)
    assert pre.self_motion is not None
    fail = replace(failure or FailureOptions(), tasks=("pose",))
    grid = fail.grid(arm)
    t0 = time.perf_counter()
    loops = pre.self_motion.loops
    before = (pre.results.flags & POSE_ANY) != 0
    of = int(before.sum())
    pieces: dict[int, JointPieces] = {}
    for lock, _ in grid:
        if lock.joint not in pieces:
            pieces[lock.joint] = joint_pieces(arm, loops.lo, loops.hi, lock.joint)
    locks = []
    for lock, is_design in grid:
        t1 = time.perf_counter()
        after = pieces[lock.joint].covered(lock.angle) & before
        locks.append(
            LockedWorkspace(
                lock,
                is_design,
                {"pose": after},
                {"pose": _volume("V_6d", after, pre, "pose")},
                {"pose": Proportion(int(after.sum()), of)},
                np.zeros(len(before), np.int64),
                time.perf_counter() - t1,
            )
        )
    continuum = []
    for joint, jp in pieces.items():
        masked = replace(jp, lo=np.where(before[:, None], jp.lo, np.nan))
        count, angle = continuum_minimum(masked)
        name = arm.joint_names[joint - 1]
        continuum.append(ContinuumMinimum(joint, name, Proportion(count, of), angle))
    seconds = time.perf_counter() - t0
    result = FailureAnalysis(pre, fail, tuple(locks), seconds, tuple(bool(w) for w in arm.wraps))
    return LoopFailure(
        result, {"pose": "loops"}, tuple(continuum), seconds + pre.self_motion.seconds
    )


def with_position(loops: LoopFailure, position: FailureAnalysis) -> LoopFailure:
    """``loops`` with the position task of ``position`` (the IK method, same grid and samples).

    Raises:
        InvalidOptionError: ``position`` has no position task or another grid.
    """
    grid = [(lk.lock.joint, lk.lock.angle) for lk in loops.result.locks]
    if (
        "position" not in position.tasks
        or [(lk.lock.joint, lk.lock.angle) for lk in position.locks] != grid
    ):
        raise InvalidOptionError(
            "the position task to add must be measured on the same grid of locks"
        )
    locks = tuple(
        LockedWorkspace(
            lp.lock,
            lp.is_design_angle,
            {"position": ik.reached["position"], **lp.reached},
            {"position": ik.measures["position"], **lp.measures},
            {"position": ik.retained["position"], **lp.retained},
            ik.iterations,
            ik.seconds + lp.seconds,
        )
        for lp, ik in zip(loops.result.locks, position.locks, strict=True)
    )
    fail = replace(loops.result.options, tasks=("position", "pose"))
    result = replace(
        loops.result, options=fail, locks=locks, seconds=loops.result.seconds + position.seconds
    )
    return replace(loops, result=result, methods={"position": "ik", "pose": "loops"})


__all__ = [
    "CONTINUUM_CAVEAT",
    "METHODS",
    "ContinuumMinimum",
    "JointPieces",
    "LoopFailure",
    "check_loop_arm",
    "check_loops",
    "continuum_minimum",
    "joint_pieces",
    "loop_failure",
    "merge_pieces",
    "with_position",
]
