"""The search for a box of artificial limits: coordinate pattern search on a lattice of sides.

``|FTW(B)|`` on fixed samples is piecewise constant in the sides of ``B``
(it steps where a side crosses the end of a sample's joint interval, or a
sample's loop leaves the box), so gradients say nothing. The search moves one
side at a time on a lattice of angles per joint (:class:`SideLattice`: every
``resolution`` of the range in the 6-D task, the lock grid in the 3-D task),
by a step that halves when no move improves (a compass or pattern search):

.. math:: B_{k+1} = \\arg\\max_{B' \\in N_h(B_k)} |FTW(B')|, \\qquad
          h \\to h / 2 \\text{ when } |FTW(B_{k+1})| = |FTW(B_k)|

with ``N_h(B)`` the boxes that differ from ``B`` by one side moved ``h``
lattice steps in or out. A move that keeps the count and widens the box is
taken too (the larger pre-failure workspace at the same FTW; it cannot cycle,
the total width only grows at a fixed count). Several starts
(:func:`start_boxes`) show whether the search lands on one box.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ftrobot.failure.box import TWO_PI, JointBox

State = tuple[tuple[int, int], ...]


class SideLattice:
    """The angles a box's sides may take, per joint, and the moves between them.

    Args:
        physical: The box of the physical limits.
        grids: Per joint, the sorted angles of the lattice [rad]: for a limited
            joint, from its lower to its upper limit (both included); for a
            full-turn joint, angles of one turn from its lower limit.
    """

    def __init__(self, physical: JointBox, grids: Sequence[np.ndarray]) -> None:
        self.physical = physical
        self.grids = [np.asarray(g, float) for g in grids]
        self.wraps = physical.wraps

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.grids)

    def angle(self, f: int, k: int) -> float:
        """The ``k``-th lattice angle of joint ``f`` (0-based; a full turn further past its end)."""
        g = self.grids[f]
        if not self.wraps[f]:
            return float(g[k])
        turns, r = divmod(k, len(g))
        return float(g[r] + TWO_PI * turns)

    def box(self, state: State) -> JointBox:
        """The box of a lattice state."""
        lo = [self.angle(f, i) for f, (i, _) in enumerate(state)]
        hi = [self.angle(f, j) for f, (_, j) in enumerate(state)]
        return self.physical.with_sides(np.array(lo), np.array(hi))

    def full(self) -> State:
        """The state of the physical box."""
        return tuple(
            (0, len(g)) if self.wraps[f] else (0, len(g) - 1) for f, g in enumerate(self.grids)
        )

    def width(self, state: State) -> int:
        """Total width in lattice steps (the tie-break of the search)."""
        return sum(j - i for i, j in state)

    def move(self, state: State, f: int, side: int, step: int) -> State | None:
        """``state``, side ``side`` (0 lower, 1 upper) of joint ``f`` moved (None: invalid)."""
        i, j = state[f]
        if side == 0:
            i += step
        else:
            j += step
        g = len(self.grids[f])
        if self.wraps[f]:
            if i < 0:
                i, j = i + g, j + g
            elif i >= g:
                i, j = i - g, j - g
            if not i <= j <= i + g:
                return None
        elif not 0 <= i <= j <= g - 1:
            return None
        return (*state[:f], (i, j), *state[f + 1 :])

    def nearest(self, box: JointBox) -> State:
        """The lattice state nearest ``box`` (each side to its nearest lattice angle)."""
        out = []
        for f, g in enumerate(self.grids):
            a, b = float(box.lower[f]), float(box.upper[f])
            if self.wraps[f]:
                i = int(np.argmin(np.abs(np.angle(np.exp(1j * (g - a))))))
                steps = round((b - a) / TWO_PI * len(g))
                out.append((i, i + min(max(steps, 0), len(g))))
            else:
                i = int(np.argmin(np.abs(g - a)))
                j = int(np.argmin(np.abs(g - b)))
                out.append((i, max(i, j)))
        return tuple(out)

    def outward(self, box: JointBox) -> State:
        """The smallest lattice state holding ``box`` (each side out to a lattice angle)."""
        out = []
        for f, g in enumerate(self.grids):
            a, b = float(box.lower[f]), float(box.upper[f])
            if self.wraps[f]:
                lo = float(self.physical.domain_lower[f])
                a0 = lo + (a - lo) % TWO_PI
                end = a0 + (b - a)
                ka = _index(g, a0 + 1e-9)
                kb = ka
                while self.angle(f, kb) < end - 1e-9 and kb < ka + len(g):
                    kb += 1
                out.append((ka, kb))
            else:
                i = int(np.searchsorted(g, a + 1e-9, side="right")) - 1
                j = int(np.searchsorted(g, b - 1e-9, side="left"))
                out.append((max(i, 0), min(max(j, i), len(g) - 1)))
        return tuple(out)


def _index(g: np.ndarray, a: float) -> int:
    """The largest index of ``g`` whose angle is at most ``a`` (0 if none)."""
    return max(int(np.searchsorted(g, a, side="right")) - 1, 0)


def uniform_lattice(physical: JointBox, resolution: float) -> SideLattice:
    """A lattice every ``resolution`` [rad] (a full turn: ``round(2 pi / resolution)`` angles)."""
    grids = []
    for f in range(physical.n):
        lo, hi = float(physical.domain_lower[f]), float(physical.domain_upper[f])
        if physical.wraps[f]:
            count = max(round(TWO_PI / resolution), 4)
            grids.append(lo + TWO_PI * np.arange(count) / count)
        else:
            count = max(math.ceil((hi - lo) / resolution) + 1, 2)
            grids.append(np.linspace(lo, hi, count))
    return SideLattice(physical, grids)


@dataclass(frozen=True)
class SearchResult:
    """One start of the search.

    Attributes:
        start: The start box.
        box: The box it ended on.
        count: ``|FTW(box)|`` on the search's samples.
        evaluations: Boxes evaluated (distinct).
    """

    start: JointBox
    box: JointBox
    count: int
    evaluations: int


def pattern_search(
    objective: Callable[[JointBox], int],
    lattice: SideLattice,
    start: State,
    steps: Sequence[int],
    max_evaluations: int = 5000,
    symmetric: bool = False,
) -> tuple[State, int, int]:
    """The compass search of the module docstring from ``start``; (state, count, evaluations).

    ``symmetric``: move both sides of a joint together, one out and one in
    reversed (the box's centre stays where the start has it: ``--centre design``).
    """
    cache: dict[State, int] = {}

    def value(s: State) -> int:
        if s not in cache:
            cache[s] = objective(lattice.box(s))
        return cache[s]

    state = start
    best = value(state)
    width = lattice.width(state)
    for step in steps:
        while len(cache) < max_evaluations:
            moved = False
            for f in range(lattice.n):
                for side in (0,) if symmetric else (0, 1):
                    for d in (step, -step):
                        cand = lattice.move(state, f, side, d)
                        if symmetric and cand is not None:
                            cand = lattice.move(cand, f, 1, -d)
                        if cand is None:
                            continue
                        v = value(cand)
                        w = lattice.width(cand)
                        if v > best or (v == best and w > width):
                            state, best, width = cand, v, w
                            moved = True
            if not moved:
                break
    return state, best, len(cache)


def centred_state(lattice: SideLattice, centre: np.ndarray, half: Sequence[int]) -> State:
    """Sides ``half[f]`` lattice steps either side of the lattice angle nearest ``centre[f]``.

    The half widths are cut so that the box stays in the physical limits (a
    full-turn joint: at most half a turn).
    """
    out = []
    for f, g in enumerate(lattice.grids):
        c = float(centre[f])
        if lattice.wraps[f]:
            i0 = int(np.argmin(np.abs(np.angle(np.exp(1j * (g - c))))))
            k = min(int(half[f]), len(g) // 2)
            i, j = i0 - k, i0 + k
            if i < 0:
                i, j = i + len(g), j + len(g)
        else:
            i0 = int(np.argmin(np.abs(g - c)))
            k = min(int(half[f]), i0, len(g) - 1 - i0)
            i, j = i0 - k, i0 + k
        out.append((i, j))
    return tuple(out)


def centred_starts(lattice: SideLattice, centre: np.ndarray, count: int, seed: int) -> list[State]:
    """``count`` starts centred at ``centre``: the widest box, then random half widths.

    A random half width is uniform between 10% and 50% of the joint's lattice.
    """
    widest = [len(g) for g in lattice.grids]
    starts = [centred_state(lattice, centre, widest)]
    rng = np.random.default_rng([seed, 28])
    while len(starts) < count:
        half = [int(rng.uniform(0.1, 0.5) * len(g)) for g in lattice.grids]
        starts.append(centred_state(lattice, centre, half))
    return starts[:count]


def start_boxes(lattice: SideLattice, design_q: np.ndarray, count: int, seed: int) -> list[State]:
    """``count`` starts: the box of half the range about the design point, then random boxes.

    A random box has its centre uniform in the physical ranges and each half
    width uniform between 10% and 50% of the joint's range (one stream from ``seed``).
    """
    phys = lattice.physical
    span = phys.domain_upper - phys.domain_lower
    first = phys.with_sides(design_q - 0.25 * span, design_q + 0.25 * span)
    starts = [lattice.nearest(_clip(first))]
    rng = np.random.default_rng([seed, 27])
    while len(starts) < count:
        c = rng.uniform(phys.domain_lower, phys.domain_upper)
        h = rng.uniform(0.1, 0.5, phys.n) * span
        starts.append(lattice.nearest(_clip(phys.with_sides(c - h, c + h))))
    return starts[:count]


def _clip(box: JointBox) -> JointBox:
    """Limited joints' sides cut to the physical limits; arcs' starts into the domain."""
    lo = np.where(box.wraps, box.lower, np.maximum(box.lower, box.domain_lower))
    hi = np.where(box.wraps, box.upper, np.minimum(box.upper, box.domain_upper))
    return box.with_sides(lo, np.maximum(hi, lo)).normalised()


def search(
    objective: Callable[[JointBox], int],
    lattice: SideLattice,
    starts: Sequence[State],
    steps: Sequence[int],
    max_evaluations: int = 5000,
    symmetric: bool = False,
) -> list[SearchResult]:
    """:func:`pattern_search` from every start, best first (ties: wider box first)."""
    out = []
    for s in starts:
        state, count, evals = pattern_search(
            objective, lattice, s, steps, max_evaluations, symmetric
        )
        out.append(SearchResult(lattice.box(s), lattice.box(state), count, evals))
    return sorted(out, key=lambda r: (-r.count, -float(np.sum(r.box.width))))


__all__ = [
    "SearchResult",
    "SideLattice",
    "State",
    "centred_starts",
    "centred_state",
    "pattern_search",
    "search",
    "start_boxes",
    "uniform_lattice",
]
