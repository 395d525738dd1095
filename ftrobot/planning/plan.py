"""The failure-tolerant plan of a path, and the baselines beside it.

:func:`plan_path` makes the candidates of every waypoint
(:mod:`ftrobot.planning.candidates`), scores each candidate by which of its
failures the locked arm survives (:func:`~ftrobot.planning.continuation.survival_table`),
picks the best path through the layered graph
(:func:`~ftrobot.planning.graph.best_path`) and scores the two baselines
(:mod:`ftrobot.planning.baselines`) the same way. The result, :class:`Plan`,
holds every failure of each motion and writes the JSON of ``ftrobot plan``.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InfeasiblePathError, InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.planning.baselines import Motion, k_greedy, tracking
from ftrobot.planning.candidates import CandidateOptions, Layer, candidate_layers
from ftrobot.planning.continuation import (
    Failure,
    FollowOptions,
    failures_of,
    survival_table,
)
from ftrobot.planning.graph import best_path, layer_edges
from ftrobot.planning.path import TaskPath

#: The motions of a plan result, in the order they are shown.
MOTIONS = ("planned", "tracking", "k_greedy")


@dataclass(frozen=True)
class PlanResult:
    """One motion along the path and its failures.

    Attributes:
        name: ``"planned"``, ``"tracking"`` or ``"k_greedy"``.
        q: Configurations at waypoints ``0 .. len(q) - 1`` [rad].
        k: K (Eq. (3)) at each, in the path's task.
        failures: Every one of the ``n (N + 1)`` failures, waypoint by waypoint.
        completed: The motion reached every waypoint.
        stopped_at: The first waypoint it did not reach (``None`` when completed).
        reason: ``"completed"`` or why it stopped.
    """

    name: str
    q: FloatArray
    k: FloatArray
    failures: tuple[Failure, ...]
    completed: bool
    stopped_at: int | None
    reason: str

    @property
    def survived(self) -> int:
        """Failures survived."""
        return sum(f.survived for f in self.failures)

    @property
    def survival_rate(self) -> float:
        """The fraction of the failures survived."""
        return self.survived / len(self.failures) if self.failures else 0.0

    @property
    def failure_tolerant(self) -> bool:
        """Every failure is survived (and the motion completed)."""
        return self.completed and all(f.survived for f in self.failures)

    def survival_map(self, n: int) -> np.ndarray:
        """``n x (N + 1)`` booleans: joint ``f`` locking at waypoint ``k`` is survived."""
        waypoints = max(f.waypoint for f in self.failures) + 1
        out = np.zeros((n, waypoints), dtype=bool)
        for f in self.failures:
            out[f.joint - 1, f.waypoint] = f.survived
        return out

    def to_json(self) -> dict[str, Any]:
        """P of the ``ftrobot plan`` JSON."""
        return {
            "q": self.q.tolist(),
            "k": [float(v) for v in self.k],
            "survival_rate": self.survival_rate,
            "failure_tolerant": self.failure_tolerant,
            "completed": self.completed,
            "stopped_at": self.stopped_at,
            "reason": self.reason,
            "failures": [f.to_json() for f in self.failures],
        }


@dataclass(frozen=True)
class PlanOptions:
    """Options of :func:`plan_path`.

    Attributes:
        follow: Step bound and tolerances (before and after a failure).
        candidates: How the candidates are made.
        baselines: Also compute the two baselines.
    """

    follow: FollowOptions = field(default_factory=FollowOptions)
    candidates: CandidateOptions = field(default_factory=CandidateOptions)
    baselines: bool = True


@dataclass(frozen=True)
class Plan:
    """The plan of a path and the baselines.

    Attributes:
        robot: Robot name.
        path: The resampled task path.
        step: The step bound [rad].
        results: ``name -> PlanResult``, in :data:`MOTIONS` order.
        candidates: Candidates per waypoint.
        scored: Candidates whose failures were computed (the others were never needed).
        seconds: Wall time of each stage [s].
    """

    robot: str
    path: TaskPath
    step: float
    results: dict[str, PlanResult]
    candidates: tuple[int, ...]
    scored: int
    seconds: dict[str, float]

    def to_json(self) -> dict[str, Any]:
        """The stable JSON of ``ftrobot plan --json``."""
        return {
            "robot": self.robot,
            "task": self.path.task,
            "step_rad": self.step,
            "path": self.path.rows(),
            "plans": {name: r.to_json() for name, r in self.results.items()},
        }


def _k_of(engine: BatchEngine, q: FloatArray, task: str) -> FloatArray:
    if q.shape[0] == 0:
        return np.zeros(0)
    k, _ = engine.k(q, "pose" if task == "pose" else "position")
    return np.asarray(k, dtype=float)


def score_motion(
    engine: BatchEngine, path: TaskPath, name: str, motion: Motion, follow: FollowOptions
) -> PlanResult:
    """Every failure of a motion: lock each joint at each waypoint reached, follow the rest."""
    reached = motion.q.shape[0]
    status, stopped = survival_table(engine, path, motion.q, np.arange(reached), follow)
    failures = failures_of(status, stopped)
    for k in range(reached, len(path)):
        failures += [Failure(f + 1, k, False, k, "not_reached") for f in range(engine.n)]
    return PlanResult(
        name=name,
        q=motion.q,
        k=_k_of(engine, motion.q, path.task),
        failures=tuple(failures),
        completed=motion.completed,
        stopped_at=motion.stopped_at,
        reason=motion.reason,
    )


def _planned(
    engine: BatchEngine, path: TaskPath, layers: list[Layer], follow: FollowOptions
) -> tuple[PlanResult, int]:
    """The best plan over the candidates, and how many candidates were scored.

    Scores are computed lazily: a candidate not yet scored counts as
    surviving all ``n`` failures (an upper bound). The best path under these
    bounds is found, its unscored candidates (and their neighbours along the
    same layer, a ring that doubles every round) are scored, and so on until
    the best path has only scored candidates. Its score is then exact and at
    least the bound of every other path, so it is the best path of the
    fully scored graph, ties included (the first rounds rank by ``S`` and
    motion only, the last ones with the least-K tie-break too).
    """
    n = engine.n
    qs = np.vstack([layer.q for layer in layers])
    wps = np.concatenate([np.full(len(layer.q), layer.waypoint) for layer in layers])
    bounds = np.cumsum([0] + [len(layer.q) for layer in layers])
    status = np.zeros(qs.shape, dtype=np.int64)
    stopped = np.full(qs.shape, -1, dtype=np.int64)
    scored = np.zeros(len(qs), dtype=bool)
    wraps = engine.arm.wraps
    edges = [layer_edges(a.q, b.q, wraps, follow.step) for a, b in itertools.pairwise(layers)]
    ks = [layer.k for layer in layers]
    layer_of = np.repeat(np.arange(len(layers)), np.diff(bounds))
    ring = 1
    least_k = False
    while True:
        survived = np.where(scored, (status == 0).sum(axis=1), n)
        scores = [survived[a:b] for a, b in itertools.pairwise(bounds)]
        found = best_path(scores, ks, edges, least_k=least_k)
        if isinstance(found, int):
            raise InfeasiblePathError(
                follow.step,
                found,
                f"no motion along the path keeps every joint step within --step {follow.step:g} "
                f"rad: none of the candidates reaches waypoint {found} from the one before; give "
                "a larger --step or a finer --spacing",
            )
        rows = np.array([bounds[k] + node for k, node in enumerate(found.nodes)])
        todo = rows[~scored[rows]]
        if todo.size == 0:
            if least_k:
                break
            least_k = True
            continue
        near = (todo[:, None] + np.arange(-ring, ring + 1)[None, :]).ravel()
        lay = np.repeat(layer_of[todo], 2 * ring + 1)
        near = np.clip(near, bounds[lay], bounds[lay + 1] - 1)
        batch = np.unique(near[~scored[near]])
        status[batch], stopped[batch] = survival_table(engine, path, qs[batch], wps[batch], follow)
        scored[batch] = True
        ring *= 2
    result = PlanResult(
        name="planned",
        q=qs[rows].copy(),
        k=np.array([layers[k].k[node] for k, node in enumerate(found.nodes)], dtype=float),
        failures=tuple(failures_of(status[rows], stopped[rows])),
        completed=True,
        stopped_at=None,
        reason="completed",
    )
    return result, int(scored.sum())


def plan_path(
    arm_or_engine: ArmModel | BatchEngine, path: TaskPath, options: PlanOptions | None = None
) -> Plan:
    """Plan the motion along ``path`` that survives the most single locked-joint failures.

    Args:
        arm_or_engine: A 7-joint arm or its engine.
        path: The task path, already resampled.
        options: Step bound, candidates, baselines.

    Raises:
        UnreachableWaypointError: A waypoint no IK start reaches (by index).
        InfeasiblePathError: No candidate motion keeps within the step bound.
        InvalidOptionError: An arm without 7 joints.
    """
    engine = arm_or_engine if isinstance(arm_or_engine, BatchEngine) else BatchEngine(arm_or_engine)
    if engine.n != 7:
        raise InvalidOptionError(
            f"{engine.arm.name} has {engine.n} joints; ftrobot plan needs a 7-joint arm"
        )
    opts = options or PlanOptions()
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    layers = candidate_layers(engine, path, opts.follow, opts.candidates)
    seconds["candidates"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    planned, scored = _planned(engine, path, layers, opts.follow)
    results = {"planned": planned}
    seconds["planned"] = time.perf_counter() - t0
    if opts.baselines:
        t0 = time.perf_counter()
        for name, make in (("tracking", tracking), ("k_greedy", k_greedy)):
            results[name] = score_motion(
                engine, path, name, make(engine, path, opts.follow), opts.follow
            )
        seconds["baselines"] = time.perf_counter() - t0
    return Plan(
        robot=engine.arm.name,
        path=path,
        step=opts.follow.step,
        results=results,
        candidates=tuple(len(layer.q) for layer in layers),
        scored=scored,
        seconds=seconds,
    )
