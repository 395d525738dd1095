"""The self-motion of a 7-joint arm at a 6-D pose, and the configuration of largest K on it.

An arm with one degree of redundancy (``n = m + 1 = 7`` joints, 6-D task) has,
at a fixed tool pose, a one-dimensional set of configurations: a closed loop
in joint space (sometimes several separate loops), or an arc ended by joint
limits. Along it the tool stays still while K (Eq. (3)) changes a great deal.
:func:`trace_self_motion` follows the loop through a configuration with the
compiled tracer of :mod:`ftrobot.kinematics.trace_kernel`; :func:`maximize_k`
is the redundancy resolution that picks the configuration of largest K on it.

The method, its step control and why it does not jump onto another branch:
``docs/self_motion.md``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine


@dataclass(frozen=True)
class TraceOptions:
    """Options of the self-motion tracer.

    Attributes:
        step: Initial and largest arc-length step in joint space [rad].
        min_step: Smallest step; a direction stops when the step control
            needs a shorter one [rad].
        max_length: Most arc length over both directions [rad].
        max_steps: Most accepted steps over both directions.
        max_turn: Largest angle between the tangents at the two ends of a step [rad].
        tol_pos: Corrector position tolerance as a fraction of the arm's length scale.
        tol_rot: Corrector orientation tolerance [rad].
        max_newton: Most Newton corrections per step.
        rank_tol: ``sigma_6 / sigma_1`` of ``J`` below which ``J`` has lost rank
            (taken from the eigenvalues of ``J J^T``, which resolve the ratio
            down to about ``1e-8``, so smaller values never trigger).
        close_tol: Distance to the start that closes the loop [rad].
        refine: Refine the largest and least K between the recorded points
            (the tracer's peak refinement, ``docs/self_motion.md``); False
            gives the recorded points' extremes, as before it existed.
    """

    step: float = 0.1
    min_step: float = 1e-7
    max_length: float = 1000.0
    max_steps: int = 50_000
    max_turn: float = 0.1
    tol_pos: float = 1e-12
    tol_rot: float = 1e-12
    max_newton: int = 6
    rank_tol: float = 1e-6
    close_tol: float = 1e-9
    refine: bool = True

    def __post_init__(self) -> None:
        names = ("step", "min_step", "max_length", "max_turn", "tol_pos", "tol_rot")
        for name in (*names, "rank_tol", "close_tol"):
            value = getattr(self, name)
            real = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not (real and math.isfinite(float(value)) and float(value) > 0):
                raise InvalidOptionError(
                    f"self-motion option {name} must be a positive number, got {value!r}"
                )
        for name in ("max_steps", "max_newton"):
            value = getattr(self, name)
            if not (isinstance(value, numbers.Integral) and int(value) >= 1):
                raise InvalidOptionError(f"self-motion option {name} must be an integer >= 1")
        if not isinstance(self.refine, bool):
            raise InvalidOptionError(
                f"self-motion option refine must be True or False, got {self.refine!r}"
            )
        if not self.min_step < self.step:
            raise InvalidOptionError(
                f"the step ({self.step} rad) must exceed min_step ({self.min_step} rad)"
            )
        if self.max_turn > 1.0 or self.rank_tol >= 1.0 or self.close_tol >= self.step:
            raise InvalidOptionError(
                "self-motion options need max_turn <= 1 rad, rank_tol < 1 and close_tol < step"
            )

    def params(self, length_scale: float) -> FloatArray:
        """The parameter vector of :func:`ftrobot.kinematics.trace_kernel.trace_loop`."""
        p = np.empty(tk.N_PARAMS)
        p[tk.P_STEP] = self.step
        p[tk.P_MIN_STEP] = self.min_step
        p[tk.P_MAX_LENGTH] = self.max_length
        p[tk.P_MAX_STEPS] = self.max_steps
        p[tk.P_TOL_POS] = self.tol_pos * length_scale
        p[tk.P_TOL_ROT] = self.tol_rot
        p[tk.P_MAX_NEWTON] = self.max_newton
        p[tk.P_MAX_TURN] = self.max_turn
        p[tk.P_RANK_TOL] = self.rank_tol
        p[tk.P_CLOSE_TOL] = self.close_tol
        p[tk.P_LENGTH] = length_scale
        p[tk.P_K_COUNT] = 0  # K at every accepted point
        p[tk.P_WATCH_MIN] = 0.0
        p[tk.P_K_KNOWN] = -np.inf
        p[tk.P_REFINE] = 1.0 if self.refine else 0.0
        return p


@dataclass(frozen=True)
class SelfMotionLoop:
    """The self-motion through one configuration (:func:`trace_self_motion`).

    Attributes:
        robot: Robot name.
        q: The start configuration, within the joint limits [rad].
        closed: The trace came back to ``q`` (full-turn joints modulo 2 pi).
        stop_reason: ``"closed"``; ``"joint_limit"`` (both directions ended at
            a joint limit); ``"singular"`` (``J`` lost rank, or the step control
            could not go on: a bifurcation or close to one); ``"max_length"`` or
            ``"max_steps"`` (a budget ran out); ``"singular_start"`` (``J`` has
            lost rank at ``q``: nothing was traced).
        ends: Stop reason of each traced direction (forward, then backward if traced).
        length: Arc length in joint space [rad].
        k_start: K (Eq. (3)) at ``q``.
        k_min: Least K on the loop: 0 when a post-failure determinant changes
            sign (K passes through 0 between two points), else the least K,
            refined between the recorded points (as ``k_max``).
        k_max: Largest K on the loop: the largest recorded K, or larger where
            the tracer's search between two recorded points found more (it
            searches beside each local maximum that could hold the largest K).
        q_k_min: The configuration of least K the trace found, on the loop
            (a recorded point or one a search found; K there is ``k_min``
            unless a crossing made ``k_min`` 0) [rad].
        q_k_max: The configuration of ``k_max``, on the loop (a recorded point
            or one the search found) [rad].
        k_zero_crossings: Sign changes of the post-failure determinants
            ``det(^f J)`` along the trace (the loop passes through K = 0 there).
        joint_ranges: The range each joint sweeps [rad] (``2 pi`` for a joint
            that turns fully around a closed loop).
        size: ``sum(joint_ranges) / (n 2 pi)`` in [0, 1] (Almarkhi, Maciejewski
            and Chong 2020).
        s: Arc length of each point from ``q`` [rad] (negative before it).
        points: Configurations along the trace, ``count x n`` [rad], in order.
        k: K at each point.
        critical_joint: The joint (1-based) whose failure gives K at each point.
        det_signs: Signs of the ``n`` post-failure determinants at each point.
        start_index: Row of ``q`` in ``points``.
        steps: Accepted steps.
        rejected_steps: Steps the step control rejected (and retried shorter).
    """

    robot: str
    q: FloatArray
    closed: bool
    stop_reason: str
    ends: tuple[str, ...]
    length: float
    k_start: float
    k_min: float
    k_max: float
    q_k_min: FloatArray
    q_k_max: FloatArray
    k_zero_crossings: int
    joint_ranges: FloatArray
    size: float
    s: FloatArray
    points: FloatArray
    k: FloatArray
    critical_joint: np.ndarray
    det_signs: np.ndarray
    start_index: int
    steps: int
    rejected_steps: int

    def to_json(self) -> dict[str, Any]:
        """The loop as JSON: the keys of the self-motion issue, one object per point."""
        return {
            "robot": self.robot,
            "q": self.q.tolist(),
            "closed": self.closed,
            "stop_reason": self.stop_reason,
            "length_rad": self.length,
            "k_start": self.k_start,
            "k_min": self.k_min,
            "k_max": self.k_max,
            "q_k_min": self.q_k_min.tolist(),
            "q_k_max": self.q_k_max.tolist(),
            "k_zero_crossings": self.k_zero_crossings,
            "joint_ranges_rad": self.joint_ranges.tolist(),
            "size": self.size,
            "points": [
                {
                    "s_rad": float(self.s[i]),
                    "q": self.points[i].tolist(),
                    "k": float(self.k[i]),
                    "critical_joint": int(self.critical_joint[i]),
                    "det_signs": self.det_signs[i].tolist(),
                }
                for i in range(len(self.s))
            ],
        }


class KMaximum(NamedTuple):
    """Result of :func:`maximize_k`: the configuration of largest K on a loop and K there."""

    q: FloatArray
    k: float


def _engine(arm_or_engine: ArmModel | BatchEngine) -> BatchEngine:
    engine = arm_or_engine if isinstance(arm_or_engine, BatchEngine) else BatchEngine(arm_or_engine)
    if engine.n != 7:
        raise InvalidOptionError(
            f"{engine.arm.name} has {engine.n} joints; self-motion tracing needs an arm with "
            "one degree of redundancy in the 6-D task (n = m + 1 = 7 joints)"
        )
    return engine


def _start(engine: BatchEngine, q: ArrayLike) -> FloatArray:
    arm = engine.arm
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidOptionError(
            f"a configuration of {arm.name} is {arm.n} joint angles in radians; got {q!r}"
        ) from e
    q0 = arm.check_q(arr)
    wraps = arm.wraps
    outside = ~wraps & ((q0 < arm.lower) | (q0 > arm.upper))
    if np.any(outside):
        j = int(np.flatnonzero(outside)[0])
        raise InvalidOptionError(
            f"joint {j + 1} of {arm.name} at {q0[j]:.6g} rad is outside its limits "
            f"[{arm.lower[j]:.6g}, {arm.upper[j]:.6g}] rad"
        )
    return np.ascontiguousarray(q0)


def _options(step: float | None, options: TraceOptions | None) -> TraceOptions:
    opts = options or TraceOptions()
    return opts if step is None else replace(opts, step=step)


def trace_self_motion(
    arm_or_engine: ArmModel | BatchEngine,
    q: ArrayLike,
    step: float | None = None,
    *,
    options: TraceOptions | None = None,
) -> SelfMotionLoop:
    """Trace the self-motion through ``q``: the loop of configurations with ``q``'s tool pose.

    Predictor-corrector continuation along the unit null vector of the 6 x 7
    Jacobian, with minimum-norm Newton corrections onto the pose (the IK's
    error: position and ``log3`` orientation) and a step control on the
    corrector's contraction and the tangent's turn
    (:mod:`ftrobot.kinematics.trace_kernel`). The tool pose stays fixed to the
    corrector tolerances (``1e-12`` of the length scale and ``1e-12`` rad by
    default). A singular start is a result (``stop_reason`` ``"singular_start"``),
    not an error.

    Args:
        arm_or_engine: A 7-joint arm, or its :class:`BatchEngine`.
        q: Start configuration [rad].
        step: Largest arc-length step [rad] (default ``options.step``).
        options: Tracer options.

    Raises:
        InvalidOptionError: ``q`` not 7 finite numbers or outside the limits
            of a joint that does not turn fully, a non-positive step, or an arm
            without exactly one degree of redundancy.
    """
    engine = _engine(arm_or_engine)
    opts = _options(step, options)
    q0 = _start(engine, q)
    n = engine.n
    params = opts.params(engine.length_scale)
    tb = tk.new_trace_buffers(n)
    kb = k_kernel.new_track_buffers(n)
    pts = tk.new_trace_points(opts.max_steps + 1, n)
    summary = np.zeros(tk.SUMMARY_SIZE)
    count = tk.trace_loop(q0, engine.chain.arrays, params, tb, kb, pts, summary)
    stop = int(summary[tk.S_STOP])
    ends = [tk.STOP_REASONS[int(summary[tk.S_FORWARD])]]
    if int(summary[tk.S_BACKWARD]) != tk.NOT_TRACED:
        ends.append(tk.STOP_REASONS[int(summary[tk.S_BACKWARD])])
    return SelfMotionLoop(
        robot=engine.arm.name,
        q=engine.arm.clip_to_limits(q0),
        closed=stop == tk.CLOSED,
        stop_reason=tk.STOP_REASONS[stop],
        ends=tuple(ends),
        length=float(summary[tk.S_LENGTH]),
        k_start=float(summary[tk.S_K_START]),
        k_min=float(summary[tk.S_K_MIN]),
        k_max=float(summary[tk.S_K_MAX]),
        q_k_min=tb.q_kmin.copy(),
        q_k_max=tb.q_kmax.copy(),
        k_zero_crossings=int(summary[tk.S_CROSSINGS]),
        joint_ranges=tb.ranges.copy(),
        size=float(summary[tk.S_SIZE]),
        s=pts.s[:count].copy(),
        points=pts.q[:count].copy(),
        k=pts.k[:count].copy(),
        critical_joint=pts.worst[:count] + 1,
        det_signs=pts.signs[:count].copy(),
        start_index=int(summary[tk.S_START_INDEX]),
        steps=int(summary[tk.S_STEPS]),
        rejected_steps=int(summary[tk.S_REJECTED]),
    )


def maximize_k(
    arm_or_engine: ArmModel | BatchEngine,
    q: ArrayLike,
    step: float | None = None,
    *,
    loop: SelfMotionLoop | None = None,
    options: TraceOptions | None = None,
) -> KMaximum:
    """The configuration of largest K (Eq. (3)) on ``q``'s self-motion, with ``q``'s tool pose.

    A redundancy resolution: trace the loop (or take ``loop``) and return its
    refined maximum (``q_k_max``, ``k_max``). The tracer refines every local
    maximum of K along the loop that could hold the largest K by a
    one-dimensional search on the loop between its neighbours
    (:mod:`ftrobot.kinematics.trace_kernel`, ``docs/self_motion.md``): K is
    the minimum of smooth functions, so its peaks are kinks between the
    recorded points. The result's K is at least every traced point's.

    Args:
        arm_or_engine: A 7-joint arm, or its :class:`BatchEngine`.
        q: A configuration on the loop [rad].
        step: Tracer step [rad] (when ``loop`` is not given).
        loop: The loop through ``q``, if already traced.
        options: Tracer options (also the corrector's tolerances).

    Raises:
        InvalidOptionError: As :func:`trace_self_motion`.
    """
    engine = _engine(arm_or_engine)
    opts = _options(step, options)
    q0 = _start(engine, q)
    if loop is None:
        loop = trace_self_motion(engine, q0, options=opts)
    return KMaximum(loop.q_k_max.copy(), loop.k_max)
