"""Candidate configurations at each waypoint: samples of the waypoint's self-motion.

6-D task: a 7-joint arm at a pose has a one-dimensional self-motion (one or
more closed loops, or arcs ended by joint limits). At each waypoint the IK is
solved from many starts (the last waypoint's candidates, the design point at
the first one, and uniform random configurations), each solution is brought
onto the waypoint by Newton corrections to the kernels' tolerance, and the
loop of every solution not already on a traced loop is traced
(:func:`ftrobot.kinematics.self_motion.trace_self_motion`, arc step =
the candidate spacing). The candidates are the traced points: on the loop to
the tracer's tolerance (``1e-12``), no more than one spacing apart along it.
A loop none of the starts lands on is missed (the sampled part).

3-D task: the self-motion is four-dimensional; the candidates are IK
solutions from random starts and the last waypoint's candidates moved along
random null-space directions (a sample, not a cover).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ftrobot.exceptions import InvalidOptionError, UnreachableWaypointError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import TraceOptions, trace_self_motion
from ftrobot.planning.continuation import FollowOptions, project_onto
from ftrobot.planning.near_kernel import nearest_distance
from ftrobot.planning.path import TaskPath

TWO_PI = 2.0 * math.pi
#: Least arc length between candidates [rad]: a loop of Robot 1 is about 30 rad long,
#: so this keeps a waypoint below about 10,000 candidates whatever the step bound.
MIN_SPACING = 0.01


@dataclass(frozen=True)
class CandidateOptions:
    """How many candidates to make.

    Attributes:
        spacing: Arc length between candidates along a loop [rad]
            (``None``: half the step bound, so that a motion along the loop
            always finds a next candidate within the bound; never below
            :data:`MIN_SPACING`).
        random_starts: Random IK starts at the first waypoint.
        later_starts: Random IK starts at each later waypoint.
        max_loops: Most loops traced per waypoint.
        max_per_waypoint: Most candidates kept per waypoint (3-D task).
        thin: Every how many of the last waypoint's candidates start an IK (6-D task).
        seed: Seed of the random starts.
    """

    spacing: float | None = None
    random_starts: int = 32
    later_starts: int = 4
    max_loops: int = 8
    max_per_waypoint: int = 200
    thin: int = 10
    seed: int = 0

    def __post_init__(self) -> None:
        if self.spacing is not None and not (math.isfinite(self.spacing) and self.spacing > 0):
            raise InvalidOptionError(f"candidate spacing must be above 0 rad, got {self.spacing}")
        for name in ("random_starts", "later_starts", "max_loops", "max_per_waypoint", "thin"):
            if int(getattr(self, name)) < (0 if name.endswith("starts") else 1):
                raise InvalidOptionError(f"candidate option {name} is out of range")

    def arc(self, step: float) -> float:
        """The spacing for a step bound ``step`` [rad], at least :data:`MIN_SPACING`."""
        return max(self.spacing if self.spacing is not None else step / 2, MIN_SPACING)


@dataclass(frozen=True)
class Layer:
    """The candidates at one waypoint.

    Attributes:
        waypoint: Its index.
        q: ``C x n`` configurations [rad], each on the waypoint.
        k: K (Eq. (3)) of each in the path's task.
        loop: Which traced loop each lies on (6-D), or -1 (3-D).
    """

    waypoint: int
    q: FloatArray
    k: FloatArray
    loop: np.ndarray


def wrapped_difference(a: FloatArray, b: FloatArray, wraps: np.ndarray) -> FloatArray:
    """``a - b`` with full-turn joints' differences taken into ``[-pi, pi)`` [rad]."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return np.where(wraps, (d + math.pi) % TWO_PI - math.pi, d)


def _unreachable(path: TaskPath, k: int) -> UnreachableWaypointError:
    row = path.rows()[k]
    shown = ", ".join(f"{v:.4g}" for v in row)
    return UnreachableWaypointError(
        k,
        row,
        f"waypoint {k} ({shown}) of the {path.task} path is out of reach: the IK found no "
        "configuration there from any start; move the path into the workspace",
    )


def _solutions(
    engine: BatchEngine,
    path: TaskPath,
    k: int,
    starts: FloatArray,
    follow: FollowOptions,
    close: bool,
) -> FloatArray:
    """Configurations on waypoint ``k`` from ``starts`` (close: Newton only; else IK first)."""
    if starts.shape[0] == 0:
        return starts
    if not close:
        count = starts.shape[0]
        tp = np.broadcast_to(path.positions[k], (count, 3))
        tr = np.broadcast_to(path.rotations[k], (count, 3, 3))
        res = engine.ik(tp, tr, starts, path.task)
        starts = res.q[res.success]
    q, ok = project_onto(engine, path, starts, k, follow)
    return q[ok]


def pose_layer(
    engine: BatchEngine,
    path: TaskPath,
    k: int,
    previous: Layer | None,
    follow: FollowOptions,
    options: CandidateOptions,
    rng: np.random.Generator,
) -> Layer:
    """The candidates at waypoint ``k`` of a 6-D path (the module docstring).

    Raises:
        UnreachableWaypointError: No start reaches the waypoint.
    """
    arm = engine.arm
    arc = options.arc(follow.step)
    # a few of the last waypoint's candidates per loop find this waypoint's loops
    near = previous.q[:: options.thin] if previous is not None else np.empty((0, engine.n))
    extra = options.later_starts if previous is not None else options.random_starts
    far = arm.random_configurations(extra, rng)
    if previous is None:
        far = np.vstack([arm.design_q[None, :], far])
    sols = np.vstack(
        [
            _solutions(engine, path, k, near, follow, close=True),
            _solutions(engine, path, k, far, follow, close=False),
        ]
    )
    if sols.shape[0] == 0:
        raise _unreachable(path, k)
    trace = TraceOptions(step=arc)
    wraps = arm.wraps
    loops: list[FloatArray] = []
    ks: list[FloatArray] = []
    covered = np.zeros(len(sols), dtype=bool)
    for i, q in enumerate(sols):
        if len(loops) >= options.max_loops:
            break
        if covered[i]:
            continue
        covered[i] = True
        loop = trace_self_motion(engine, q, options=trace)
        if loop.stop_reason == "singular_start":
            continue
        pts, kk = loop.points, loop.k
        if loop.closed and pts.shape[0] > 1:
            last = np.abs(wrapped_difference(pts[-1], pts[0], wraps)).max()
            if last < 1e-9:
                pts, kk = pts[:-1], kk[:-1]
        loops.append(pts)
        ks.append(kk)
        rest = np.flatnonzero(~covered)
        if rest.size:
            d = nearest_distance(np.ascontiguousarray(pts), np.ascontiguousarray(sols[rest]), wraps)
            covered[rest[d <= arc]] = True
    if not loops:
        raise _unreachable(path, k)
    return Layer(
        waypoint=k,
        q=np.ascontiguousarray(np.vstack(loops)),
        k=np.concatenate(ks),
        loop=np.concatenate([np.full(len(p), i) for i, p in enumerate(loops)]),
    )


def position_layer(
    engine: BatchEngine,
    path: TaskPath,
    k: int,
    previous: Layer | None,
    follow: FollowOptions,
    options: CandidateOptions,
    rng: np.random.Generator,
) -> Layer:
    """The candidates at waypoint ``k`` of a 3-D path: a sample of the 4-D self-motion.

    The last layer's candidates, corrected onto waypoint ``k`` (so that
    motions along the path stay possible), then as many again moved by up
    to one spacing along random directions before the correction, and IK
    solutions from random starts; thinned to ``max_per_waypoint`` by
    farthest-point sampling.

    Raises:
        UnreachableWaypointError: No start reaches the waypoint.
    """
    arm = engine.arm
    arc = options.arc(follow.step)
    cap = options.max_per_waypoint
    parts = []
    if previous is not None:
        parts.append(_solutions(engine, path, k, previous.q, follow, close=True))
        moved = previous.q + rng.uniform(-arc, arc, size=previous.q.shape)
        parts.append(_solutions(engine, path, k, moved, follow, close=True))
        extra = options.later_starts
    else:
        extra = max(options.random_starts, cap)
    far = arm.random_configurations(extra, rng)
    if previous is None:
        far = np.vstack([arm.design_q[None, :], far])
    parts.append(_solutions(engine, path, k, far, follow, close=False))
    sols = np.vstack(parts)
    if sols.shape[0] == 0:
        raise _unreachable(path, k)
    keep = _farthest_points(sols, cap, arm.wraps)
    q = np.ascontiguousarray(sols[keep])
    kk, _ = engine.k(q, "position")
    return Layer(waypoint=k, q=q, k=kk, loop=np.full(q.shape[0], -1))


def _farthest_points(q: FloatArray, count: int, wraps: np.ndarray) -> np.ndarray:
    """Indices of up to ``count`` rows of ``q`` chosen far apart (greedy, first row first)."""
    if q.shape[0] <= count:
        return np.arange(q.shape[0])
    chosen = [0]
    dist = np.linalg.norm(wrapped_difference(q, q[0][None, :], wraps), axis=1)
    while len(chosen) < count:
        i = int(np.argmax(dist))
        chosen.append(i)
        dist = np.minimum(dist, np.linalg.norm(wrapped_difference(q, q[i][None, :], wraps), axis=1))
    return np.array(sorted(chosen))


def candidate_layers(
    engine: BatchEngine,
    path: TaskPath,
    follow: FollowOptions,
    options: CandidateOptions | None = None,
) -> list[Layer]:
    """The candidates at every waypoint, first to last.

    Raises:
        UnreachableWaypointError: A waypoint out of reach (by index).
        InvalidOptionError: A pose path for an arm without exactly 7 joints.
    """
    opts = options or CandidateOptions()
    rng = np.random.default_rng(opts.seed)
    make = pose_layer if path.task == "pose" else position_layer
    layers: list[Layer] = []
    previous = None
    for k in range(len(path)):
        previous = make(engine, path, k, previous, follow, opts, rng)
        layers.append(previous)
    return layers
