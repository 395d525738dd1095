"""The union of the two post-failure methods: per sample, retained by either.

The IK method (:func:`~ftrobot.failure.grid.failure_analysis`) and the
loop method (:func:`~ftrobot.failure.loops.loop_failure`) both
count a pre-failure sample as retained by a lock only when they hold a
configuration of the locked arm that reaches its pose (an FK-verified locked
IK solution; a point of a traced self-motion loop with ``q_f = theta``). Each
is therefore a lower bound of the true retained set, and so is their union,
the tightest of the three: with ``A_ik`` and ``A_loop`` the samples each
retains after the lock of joint ``f`` at ``theta``,

.. math:: A^{(f,\\theta)}_{\\cup} = A^{(f,\\theta)}_{ik} \\cup A^{(f,\\theta)}_{loop},
          \\qquad \\rho^{(f,\\theta)}_{\\cup} = \\frac{|A^{(f,\\theta)}_{\\cup}|}{|A|},

a binomial proportion of the same paired samples as either method's. Per lock
:class:`LockContribution` says how many samples only the loops, only the IK
and both retained. The continuum minima of the loop method are kept as they
are: they cover the loops only, not the union.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.grid import (
    FailureAnalysis,
    LockedWorkspace,
    Proportion,
    _volume,
)
from ftrobot.failure.loops import LoopFailure

#: Printed and written with the continuum minima of a union.
CONTINUUM_SCOPE = "the continuum minima cover the self-motion loops only, not the union"


@dataclass(frozen=True)
class LockContribution:
    """What each method contributes to the union at one lock (pose task).

    Attributes:
        joint: The failed joint, 1-based.
        joint_name: Its URDF name.
        angle: The lock angle [rad].
        only_loops: Samples of ``A`` retained by the loops and not by the IK.
        only_ik: Samples of ``A`` retained by the IK and not by the loops.
        both: Samples of ``A`` retained by both.
        of: ``|A|``, the samples reached in 6-D before the failure.
    """

    joint: int
    joint_name: str
    angle: float
    only_loops: int
    only_ik: int
    both: int
    of: int

    @property
    def loops(self) -> Proportion:
        """The loop method's retained fraction."""
        return Proportion(self.only_loops + self.both, self.of)

    @property
    def ik(self) -> Proportion:
        """The IK method's retained fraction."""
        return Proportion(self.only_ik + self.both, self.of)

    @property
    def union(self) -> Proportion:
        """The union's retained fraction."""
        return Proportion(self.only_loops + self.only_ik + self.both, self.of)

    @property
    def gain(self) -> Proportion:
        """The union's gain over the better single method at this lock.

        The per-sample difference is 0 or 1 (a sample the better method misses
        and the other retains), so the gain is itself a binomial proportion of
        the paired samples and its :attr:`Proportion.stderr` is the paired
        standard error of the difference.
        """
        return Proportion(min(self.only_loops, self.only_ik), self.of)

    def to_dict(self) -> dict[str, Any]:
        """``{"joint", "joint_name", "angle_rad", "loops", "ik", "union", "only_loops",
        "only_ik", "both", "gain"}``, the last seven proportions of ``|A|``."""
        share = {
            "only_loops": self.only_loops,
            "only_ik": self.only_ik,
            "both": self.both,
        }
        return {
            "joint": self.joint,
            "joint_name": self.joint_name,
            "angle_rad": self.angle,
            "loops": self.loops.to_dict(),
            "ik": self.ik.to_dict(),
            "union": self.union.to_dict(),
            **{k: Proportion(v, self.of).to_dict() for k, v in share.items()},
            "gain": self.gain.to_dict(),
        }


@dataclass(frozen=True)
class UnionFailure:
    """Result of :func:`union_failure` (and of ``ftrobot failure --method union``).

    Attributes:
        union: The union in the loop method's shape: its ``result`` holds the
            union's pose task (and the IK run's position task, if measured),
            its ``methods`` say ``{"pose": "union", ...}``, its continuum minima
            are the loops' (:data:`CONTINUUM_SCOPE`).
        contributions: Per lock, in the grid's order, what each method contributed.
    """

    union: LoopFailure
    contributions: tuple[LockContribution, ...]

    @property
    def result(self) -> FailureAnalysis:
        """The post-failure workspaces of the union."""
        return self.union.result

    def to_json(self, workspace_limit: int = 2000) -> dict[str, Any]:
        """:meth:`LoopFailure.to_json` plus ``contributions_6d`` and ``continuum_scope``."""
        return {
            **self.union.to_json(workspace_limit),
            "continuum_scope": CONTINUUM_SCOPE,
            "contributions_6d": [c.to_dict() for c in self.contributions],
        }

    def table(self) -> str:
        """:meth:`LoopFailure.table` and, per lock, the share only each method found."""
        lines = [self.union.table(), f"  ({CONTINUUM_SCOPE})"]
        lines.append(
            "V_6d per lock: retained by the union, and the share of the pre-failure "
            "samples only the loops / only the IK retained:"
        )
        lines.append(
            f"{'joint':>5} {'angle [deg]':>11} {'union':>15} {'loops':>7} {'IK':>7} "
            f"{'only loops':>10} {'only IK':>8}"
        )
        for c in self.contributions:
            u = c.union
            lines.append(
                f"{c.joint:>5} {math.degrees(c.angle):>11.1f} "
                f"{u.fraction:>7.3f} ± {u.stderr:.3f} {c.loops.fraction:>7.3f} "
                f"{c.ik.fraction:>7.3f} {c.only_loops / c.of if c.of else math.nan:>10.3f} "
                f"{c.only_ik / c.of if c.of else math.nan:>8.3f}"
            )
        return "\n".join(lines)


def _grid(result: FailureAnalysis) -> list[tuple[int, float]]:
    return [(lk.lock.joint, lk.lock.angle) for lk in result.locks]


def check_same_run(loops: LoopFailure, ik: FailureAnalysis) -> None:
    """Raise unless ``loops`` and ``ik`` measured the pose task on the same locks and samples.

    Raises:
        InvalidOptionError: Another grid of locks, other pre-failure samples (sample
            count, seed, restarts, sampling radius or 6-D flags), no pose task in
            ``ik``, or ``loops`` not from the loop method.
    """
    if loops.methods.get("pose") != "loops":
        raise InvalidOptionError(
            f"the union needs the loop method's pose task, got {loops.methods.get('pose')!r}: "
            "pass the result of loop_failure"
        )
    if "pose" not in ik.tasks:
        raise InvalidOptionError(
            "the union needs the IK method's pose task: run failure_analysis with 'pose' "
            "in FailureOptions.tasks"
        )
    if _grid(loops.result) != _grid(ik):
        raise InvalidOptionError(
            "the two runs locked different joints or angles: give both the same FailureOptions"
        )
    a, b = loops.result.pre, ik.pre
    same = (
        a.options.samples == b.options.samples
        and a.options.seed == b.options.seed
        and a.options.restarts == b.options.restarts
        and a.options.radius_factor == b.options.radius_factor
        and a.r_max == b.r_max
        and np.array_equal(loops.result.pre_reached("pose"), ik.pre_reached("pose"))
    )
    if not same:
        raise InvalidOptionError(
            "the two runs have different pre-failure samples: give failure_analysis the "
            "analysis the loops came from (pre=...)"
        )


def union_failure(loops: LoopFailure, ik: FailureAnalysis) -> UnionFailure:
    """The union, lock by lock, of the loop method's and the IK method's pose flags.

    Args:
        loops: :func:`~ftrobot.failure.loops.loop_failure` of the run.
        ik: :func:`~ftrobot.failure.grid.failure_analysis` on the same grid
            with ``pre`` the analysis ``loops`` came from; its position task, if
            measured, is the union's.

    Raises:
        InvalidOptionError: The runs differ (:func:`check_same_run`).
    """
    check_same_run(loops, ik)
    pre = loops.result.pre
    before = loops.result.pre_reached("pose")
    of = int(before.sum())
    has_position = "position" in ik.tasks
    locks = []
    contributions = []
    for lp, li in zip(loops.result.locks, ik.locks, strict=True):
        a, b = lp.reached["pose"], li.reached["pose"]
        reached = a | b
        reached_position = {"position": li.reached["position"]} if has_position else {}
        measures_position = {"position": li.measures["position"]} if has_position else {}
        retained_position = {"position": li.retained["position"]} if has_position else {}
        locks.append(
            LockedWorkspace(
                lp.lock,
                lp.is_design_angle,
                {**reached_position, "pose": reached},
                {**measures_position, "pose": _volume("V_6d", reached, pre, "pose")},
                {**retained_position, "pose": Proportion(int(np.sum(reached & before)), of)},
                li.iterations,
                lp.seconds + li.seconds,
            )
        )
        contributions.append(
            LockContribution(
                lp.lock.joint,
                lp.lock.name,
                lp.lock.angle,
                int(np.sum(a & ~b & before)),
                int(np.sum(b & ~a & before)),
                int(np.sum(a & b & before)),
                of,
            )
        )
    tasks: tuple[Any, ...] = ("position", "pose") if has_position else ("pose",)
    result = replace(
        loops.result,
        options=replace(loops.result.options, tasks=tasks),
        locks=tuple(locks),
        seconds=loops.result.seconds + ik.seconds,
    )
    methods = {"position": "ik", "pose": "union"} if has_position else {"pose": "union"}
    union = replace(loops, result=result, methods=methods)
    return UnionFailure(union, tuple(contributions))


__all__ = [
    "CONTINUUM_SCOPE",
    "LockContribution",
    "UnionFailure",
    "check_same_run",
    "union_failure",
]
