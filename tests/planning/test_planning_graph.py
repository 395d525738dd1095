"""The layered graph's dynamic programme against brute force (ftrobot.planning.graph)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ftrobot.planning.graph import Edges, best_path, brute_force_path, layer_edges


def _random_graph(
    rng: np.random.Generator, layers: int, most: int, density: float, k_levels: int
) -> tuple[list[np.ndarray], list[np.ndarray], list[Edges]]:
    sizes = rng.integers(1, most + 1, size=layers)
    scores = [rng.integers(0, 8, size=s) for s in sizes]
    # few K levels and few costs: many ties, the hard part of the tie-breaks
    ks = [rng.integers(0, k_levels, size=s) / k_levels for s in sizes]
    edges = []
    for a, b in itertools.pairwise(sizes):
        mask = rng.random((a, b)) < density
        cost = rng.integers(1, 4, size=(a, b)) * 0.125
        dst, src = np.nonzero(mask.T)
        edges.append(Edges(src, dst, cost[src, dst]))
    return scores, ks, edges


@pytest.mark.parametrize("seed", range(300))
def test_dp_equals_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    layers = int(rng.integers(1, 6))
    scores, ks, edges = _random_graph(rng, layers, 4, float(rng.uniform(0.3, 0.9)), 3)
    dp = best_path(scores, ks, edges)
    brute = brute_force_path(scores, ks, edges)
    if brute is None:
        assert isinstance(dp, int)
        return
    assert not isinstance(dp, int)
    assert (dp.score, dp.least_k) == (brute.score, brute.least_k)
    assert dp.motion == pytest.approx(brute.motion, abs=1e-12)
    # the path returned is a path of the graph and has the values it claims
    for i, e in enumerate(edges):
        hits = (e.src == dp.nodes[i]) & (e.dst == dp.nodes[i + 1])
        assert hits.any()
    assert sum(int(s[n]) for s, n in zip(scores, dp.nodes, strict=True)) == dp.score
    assert min(float(k[n]) for k, n in zip(ks, dp.nodes, strict=True)) == dp.least_k


def test_the_first_unreachable_layer_is_reported() -> None:
    scores = [np.array([1, 2]), np.array([3]), np.array([1, 1])]
    ks = [np.zeros(2), np.zeros(1), np.zeros(2)]
    edges = [
        Edges(np.array([1]), np.array([0]), np.array([0.1])),
        Edges(np.zeros(0, int), np.zeros(0, int), np.zeros(0)),
    ]
    assert best_path(scores, ks, edges) == 2


def test_layer_edges_wrap_full_turn_joints() -> None:
    a = np.array([[math.pi - 0.05, 0.0], [0.0, 0.0]])
    b = np.array([[-math.pi + 0.05, 0.0], [0.3, 0.0]])
    wraps = np.array([True, False])
    e = layer_edges(a, b, wraps, 0.2)
    assert list(zip(e.src, e.dst, strict=True)) == [(0, 0)]
    assert e.cost[0] == pytest.approx(0.1, abs=1e-12)
    e2 = layer_edges(a, b, np.array([False, False]), 0.31)
    assert list(zip(e2.src, e2.dst, strict=True)) == [(1, 1)]
