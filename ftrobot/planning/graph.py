"""The layered graph of candidates and the dynamic programme that picks the plan.

Layer ``k`` holds the candidates at waypoint ``k``; an edge joins a candidate
``u`` of layer ``k`` to ``v`` of layer ``k + 1`` when
``|q_v - q_u|_inf <= delta`` (full-turn joints modulo ``2 pi``). Each node
carries a score ``s`` (how many of the 7 failures at it are survived) and K.
A path through every layer is a plan; the best plan is, in this order,

1. the largest total score ``S = sum_k s_k`` (the survived failures),
2. then the largest least K along it, ``min_k K_k``,
3. then the least joint motion ``sum_k |q_{k+1} - q_k|_2`` [rad].

(1) and (3) add up along a path, so one forward pass that keeps, per node,
the best ``(S, -motion)`` of the paths ending there (lexicographically) is
exact. (2) does not add up; it is found by a bisection over the distinct K
values of the nodes: the largest threshold ``t`` for which the graph
restricted to nodes with ``K >= t`` still reaches ``S*``. The result is exact
for the graph (:func:`brute_force_path` is the check); what is sampled is the
graph itself.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ftrobot.jacobian.matrix import FloatArray
from ftrobot.planning.near_kernel import edges_within

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class GraphPath:
    """The best path through the layers.

    Attributes:
        nodes: The node index chosen in each layer.
        score: Its total score ``S``.
        least_k: Its least K.
        motion: Its joint motion [rad].
    """

    nodes: tuple[int, ...]
    score: int
    least_k: float
    motion: float


@dataclass(frozen=True)
class Edges:
    """The edges from one layer to the next, sorted by ``dst`` then ``src``.

    Attributes:
        src: Node of layer ``k`` of each edge.
        dst: Node of layer ``k + 1`` of each edge.
        cost: Joint motion ``|q_dst - q_src|_2`` of each edge [rad].
    """

    src: np.ndarray
    dst: np.ndarray
    cost: FloatArray


def layer_edges(a: FloatArray, b: FloatArray, wraps: np.ndarray, step: float) -> Edges:
    """The edges from configurations ``a`` (``C_a x n``) to ``b`` (``C_b x n``) [rad].

    An edge where ``|q_b - q_a|_inf <= step`` (full-turn joints modulo ``2 pi``).
    """
    src, dst, cost = edges_within(
        np.ascontiguousarray(a, dtype=float),
        np.ascontiguousarray(b, dtype=float),
        np.ascontiguousarray(wraps, dtype=np.bool_),
        float(step),
    )
    return Edges(src, dst, cost)


def _forward(
    scores: list[np.ndarray], edges: list[Edges], alive: list[np.ndarray]
) -> tuple[FloatArray, FloatArray, list[np.ndarray], int]:
    """Best ``(S, motion)`` per node of the last layer, the predecessors, and the dead layer.

    The dead layer is the first layer no path reaches (``-1``: none).
    """
    total = np.where(alive[0], np.asarray(scores[0], dtype=float), -np.inf)
    motion = np.zeros(len(total))
    preds: list[np.ndarray] = []
    for k, e in enumerate(edges):
        size = len(scores[k + 1])
        ok = np.isfinite(total[e.src]) & alive[k + 1][e.dst]
        src, dst = e.src[ok], e.dst[ok]
        s_in = total[src]
        c_in = motion[src] + e.cost[ok]
        # per dst: the largest S, then the least motion, then the first src
        order = np.lexsort((src, c_in, -s_in, dst))
        dst_sorted = dst[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = dst_sorted[1:] != dst_sorted[:-1]
        pick = order[first]
        pred = np.full(size, -1, dtype=np.int64)
        best = np.full(size, -np.inf)
        new_motion = np.full(size, np.inf)
        pred[dst[pick]] = src[pick]
        best[dst[pick]] = s_in[pick]
        new_motion[dst[pick]] = c_in[pick]
        total = np.where(np.isfinite(best), best + scores[k + 1], -np.inf)
        motion = new_motion
        preds.append(pred)
        if not np.any(np.isfinite(total)):
            return total, motion, preds, k + 1
    return total, motion, preds, -1


def _best(
    scores: list[np.ndarray], edges: list[Edges], alive: list[np.ndarray]
) -> tuple[tuple[int, ...], int, float] | int:
    """The best ``(nodes, S, motion)`` among nodes alive, or the first dead layer."""
    if not np.any(alive[0]):
        return 0
    total, motion, preds, dead = _forward(scores, edges, alive)
    if dead >= 0:
        return dead
    top = total.max()
    last = int(np.argmin(np.where(total == top, motion, np.inf)))
    nodes = [last]
    for pred in reversed(preds):
        nodes.append(int(pred[nodes[-1]]))
    return tuple(reversed(nodes)), int(top), float(motion[last])


def best_path(
    scores: list[np.ndarray], ks: list[FloatArray], edges: list[Edges], least_k: bool = True
) -> GraphPath | int:
    """The best path (module docstring), or the first layer no path reaches.

    Args:
        scores: Per layer, the integer score of each node.
        ks: Per layer, K of each node.
        edges: ``len(scores) - 1`` :class:`Edges`.
        least_k: Break ties in ``S`` by the least K (else by the motion only).
    """
    everyone = [np.ones(len(s), dtype=bool) for s in scores]
    found = _best(scores, edges, everyone)
    if isinstance(found, int):
        return found
    if not least_k:
        nodes, score, motion = found
        least = min(float(ks[i][n]) for i, n in enumerate(nodes))
        return GraphPath(nodes, score, least, motion)
    target = found[1]
    values = np.unique(np.concatenate([np.asarray(k, dtype=float) for k in ks]))
    lo, hi = 0, len(values) - 1  # values[lo] keeps S*; find the largest such index
    while lo < hi:
        mid = (lo + hi + 1) // 2
        alive = [np.asarray(k) >= values[mid] for k in ks]
        got = _best(scores, edges, alive)
        if not isinstance(got, int) and got[1] == target:
            lo = mid
        else:
            hi = mid - 1
    alive = [np.asarray(k) >= values[lo] for k in ks]
    got = _best(scores, edges, alive)
    assert not isinstance(got, int)
    nodes, score, motion = got
    least = min(float(ks[i][n]) for i, n in enumerate(nodes))
    return GraphPath(nodes, score, least, motion)


def brute_force_path(
    scores: list[np.ndarray], ks: list[FloatArray], edges: list[Edges]
) -> GraphPath | None:
    """The best path by enumerating every path: the check of :func:`best_path` (small graphs)."""
    costs = [
        {(int(u), int(v)): float(c) for u, v, c in zip(e.src, e.dst, e.cost, strict=True)}
        for e in edges
    ]
    best: tuple[int, float, float] | None = None
    chosen: tuple[int, ...] = ()
    for nodes in itertools.product(*(range(len(s)) for s in scores)):
        steps = list(itertools.pairwise(nodes))
        if not all(pair in costs[i] for i, pair in enumerate(steps)):
            continue
        s = sum(int(scores[i][n]) for i, n in enumerate(nodes))
        least = min(float(ks[i][n]) for i, n in enumerate(nodes))
        motion = 0.0
        for i, pair in enumerate(steps):
            motion += costs[i][pair]
        key = (s, least, -motion)
        if best is None or key > (best[0], best[1], -best[2]):
            best, chosen = (s, least, motion), nodes
    if best is None:
        return None
    return GraphPath(chosen, best[0], best[1], best[2])
