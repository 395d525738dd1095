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

#: Golden-section ratio ``(sqrt(5) - 1) / 2``.
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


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
            sign (K passes through 0 between two points), else the least recorded K.
        k_max: Largest recorded K.
        q_k_min: The recorded point of least K [rad].
        q_k_max: The recorded point of largest K [rad].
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


def _wrapped(delta: FloatArray, wraps: np.ndarray) -> FloatArray:
    """Joint differences with full-turn joints taken modulo 2 pi into [-pi, pi)."""
    return np.where(wraps, (delta + math.pi) % (2 * math.pi) - math.pi, delta)


def maximize_k(
    arm_or_engine: ArmModel | BatchEngine,
    q: ArrayLike,
    step: float | None = None,
    *,
    loop: SelfMotionLoop | None = None,
    options: TraceOptions | None = None,
    tol: float = 1e-9,
) -> KMaximum:
    """The configuration of largest K (Eq. (3)) on ``q``'s self-motion, with ``q``'s tool pose.

    A redundancy resolution: trace the loop (or take ``loop``), then refine
    the recorded point of largest K by golden-section search between its two
    neighbours, each trial point being the loop point that a predictor step of
    length ``h`` along the tangent at the first neighbour leads to after the
    Newton correction onto the pose. K is the minimum of smooth functions, so
    it is unimodal on so short a stretch even where it has a kink (the
    critical joint changes there). The result's K is at least every traced point's.

    Args:
        arm_or_engine: A 7-joint arm, or its :class:`BatchEngine`.
        q: A configuration on the loop [rad].
        step: Tracer step [rad] (when ``loop`` is not given).
        loop: The loop through ``q``, if already traced.
        options: Tracer options (also the corrector's tolerances).
        tol: Length of the final search interval [rad].

    Raises:
        InvalidOptionError: As :func:`trace_self_motion`.
    """
    engine = _engine(arm_or_engine)
    opts = _options(step, options)
    q0 = _start(engine, q)
    if loop is None:
        loop = trace_self_motion(engine, q0, options=opts)
    i = int(np.argmax(loop.k))
    best = KMaximum(loop.points[i].copy(), float(loop.k[i]))
    count = len(loop.k)
    if loop.stop_reason == "singular_start" or count < 3:
        return best
    if loop.closed:  # the last point is the start again
        period = count - 1
        before, after = (i - 1) % period, (i + 1) % period
    else:
        before, after = max(i - 1, 0), min(i + 1, count - 1)
    arm = engine.arm
    wraps = arm.wraps
    qa = loop.points[before].copy()
    chord = _wrapped(loop.points[after] - qa, wraps)
    _, _, jac = engine.fk_jacobian(qa)
    _, _, vt = np.linalg.svd(jac[0])
    tangent = np.ascontiguousarray(vt[-1])
    if tangent @ chord < 0:
        tangent = -tangent
    hi = float(tangent @ chord)
    n = engine.n
    params = opts.params(engine.length_scale)
    chain = engine.chain.arrays
    tb = tk.new_trace_buffers(n)
    kb = k_kernel.new_track_buffers(n)
    tk.set_target(loop.q, chain, tb)

    def k_at(h: float) -> float:
        ok, k = tk.point_on_loop(qa, tangent, h, chain, params, tb, kb)
        return float(k) if ok else -np.inf

    lo = 0.0
    x1, x2 = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
    f1, f2 = k_at(x1), k_at(x2)
    while hi - lo > tol:
        if f1 >= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _GOLDEN * (hi - lo)
            f1 = k_at(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _GOLDEN * (hi - lo)
            f2 = k_at(x2)
    h = 0.5 * (lo + hi)
    k = k_at(h)
    if k > best.k:
        return KMaximum(arm.clip_to_limits(tb.x.copy()), k)
    return best
