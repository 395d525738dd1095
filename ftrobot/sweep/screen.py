"""The screen of a sweep: which designs provably cannot reach the Pareto front.

The front (:mod:`ftrobot.sweep.pareto`) is over four objectives, all to be
maximised: R_max, V_6d, the fault-tolerant volume (V_FT_best(K>t) in a sweep
with ``--self-motion``, V_FT(K>t) in its place otherwise) and the least
retained fraction of the pre-failure poses over every joint and lock angle of
the grid. Every design first gets cheap **screen** measures (few samples, a
subset of the lock grid); designs get the **full** measures in rounds, the
most promising first; a screened design is **dropped** when some design with
full measures beats it on every objective with a margin.

**The rule.** For a screened design ``d`` let ``U_d`` be upper confidence
bounds of its objectives from the screen, and for a design ``f`` with full
measures let ``L_f`` be lower confidence bounds from the full stage. ``d`` is
dropped when some ``f`` has

.. math:: L_{f,i} > U_{d,i} \\quad \\text{for every objective } i .

R_max is computed identically in both stages (same samples, seed and ascents),
so it enters as its value, ``R_f > R_d``. The volumes, V_6d and the
fault-tolerant one (V_FT_best with ``--self-motion``: its loops are traced in
the screen stage too), are measured at the full stage's samples in both
stages, so each has one estimator whichever stage it comes from. For them, ``U`` and ``L`` are
one-sided Clopper-Pearson bounds of the binomial fraction at level
``1 - a``. For the least retained fraction ``min_s rho_s`` over the locks
``s``: ``L_f = min_s L_{f,s}`` over the full grid, each at level ``1 - a``
(``min_s L_{f,s} > min_s rho_{f,s}`` needs ``L_{f,s*} > rho_{f,s*}`` at the
least lock ``s*``, probability ``<= a``); ``U_d = min_s U_{d,s}`` over the
screen's locks, each at level ``1 - a / S`` with ``S`` their number (a union
bound: ``U_d < min_s rho_{d,s}`` needs some ``U_{d,s} < rho_{d,s}``). The
screen's locks are a subset of the full grid, so its least retained fraction
is at least the full grid's and ``U_d`` bounds the full grid's too.

**Refining stages** (``refine_samples``). A design the rule keeps after its
screen gets the screen measures again at each refining count in turn, and the
full measures only if it is still kept after the last; its upper bounds are
always those of its latest stage (:func:`latest_screen`). Every stage's
estimands are the full stage's (as for the screen, above), so the upper
bounds of any stage bound the true values of the full measures.

**What is proven.** Let ``E`` be the event that every bound of every design
holds (three upper bounds per screen-like stage of each design, its screen and
each refining stage, and three lower bounds per design with full measures, for
the ``M = n!`` possible designs). With ``a = alpha / (3 (S + 1) M)``, ``S``
the screen-like stages (1 without refining stages: ``alpha / (6 M)``), ``P(not
E) <= alpha`` by the union bound, whatever designs get refined or full
measures and in which order (the choice may depend on the data: ``E`` covers
every design and stage). On ``E`` a dropped design ``d`` is beaten by its
``f`` on every objective in truth, ``theta_f > U_d >= theta_d`` componentwise,
so it is strictly dominated and not on the true Pareto front of the ``n!``
designs. Hence, with probability at least ``1 - alpha``, the screen drops no
design of the true front: the true front lies among the designs it keeps.
"True" means the values the Monte Carlo estimates converge to with more
samples, everything else fixed: the same R_max estimate, restarts, IK and lock
grid. Not proven: that the front of the full-stage *estimates* of the kept
designs is the true front (it is an estimate, with the standard errors the
report prints).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftrobot.exceptions import InvalidOptionError

#: Column of the least retained fraction's counts in a lock row
#: ``[joint, angle_rad, count_r, of_r, count_6d, of_6d]``.
_COUNT_6D, _OF_6D = 4, 5
#: Bounds per design and stage: V_6d, the fault-tolerant volume, the least retained fraction.
BOUNDS_PER_DESIGN = 3


def upper_bound(count: int, n: int, a: float) -> float:
    """One-sided Clopper-Pearson upper bound of a binomial fraction: ``P(p > U) <= a``.

    Args:
        count: Successes.
        n: Trials (0: no information, bound 1).
        a: Error probability, in (0, 1).
    """
    from scipy.stats import beta

    if n <= 0 or count >= n:
        return 1.0
    return float(beta.ppf(1.0 - a, count + 1, n - count))


def lower_bound(count: int, n: int, a: float) -> float:
    """One-sided Clopper-Pearson lower bound of a binomial fraction: ``P(p < L) <= a``.

    Args:
        count: Successes.
        n: Trials (0: no information, bound 0).
        a: Error probability, in (0, 1).
    """
    from scipy.stats import beta

    if n <= 0 or count <= 0:
        return 0.0
    return float(beta.ppf(a, count, n - count + 1))


def interval_error(alpha: float, designs: int, levels: int = 1) -> float:
    """The error ``a = alpha / (3 (S + 1) M)`` of each one-sided bound (Bonferroni).

    Args:
        alpha: The family-wise error.
        designs: ``M``, the possible designs.
        levels: ``S``, the screen-like stages of a design (the screen and each
            refining stage; 1: ``a = alpha / (6 M)``).
    """
    if not 0.0 < alpha < 1.0:
        raise InvalidOptionError(f"alpha must lie in (0, 1), got {alpha}")
    if designs < 1:
        raise InvalidOptionError(f"the number of designs must be >= 1, got {designs}")
    if levels < 1:
        raise InvalidOptionError(f"a screened sweep has at least one stage, got {levels}")
    return alpha / ((levels + 1) * BOUNDS_PER_DESIGN * designs)


def store_levels(params: Mapping[str, Any]) -> int:
    """Screen-like stages of a sweep's parameters (``to_json``): 1 plus its refining stages."""
    return 1 + len(params.get("refine_samples") or ())


def latest_screen(design: Mapping[str, Any]) -> Mapping[str, Any] | None:
    """A design's latest screen-like measures: its last refining stage's, else its screen's."""
    refine = design.get("refine") or ()
    return refine[-1] if refine else design.get("screen") or None


def refine_level(design: Mapping[str, Any]) -> int:
    """How many refining stages a design has had."""
    return len(design.get("refine") or ())


def ft_measure(designs: Sequence[Mapping[str, Any]]) -> str:
    """The fault-tolerant objective, at the sweep's first threshold.

    ``V_FT_best(K>t)`` (the best K on each pose's self-motion loop) if every
    design has it, else ``V_FT(K>t)``: a sweep with ``self_motion`` measures
    it, in both stages (the screen's volumes are the full stage's), and
    without it the store holds it as ``None``.

    Raises:
        InvalidOptionError: No design has full or screen measures.
    """
    blocks = [d[key] for d in designs for key in ("measures", "screen") if d.get(key)]
    names = [n for b in blocks[:1] for n in b if n.startswith("V_FT(")]
    if not names:
        raise InvalidOptionError("no design has volume measures with a V_FT(K>t) threshold")
    best = "V_FT_best(" + names[0][len("V_FT(") :]
    if all(b.get(best) is not None for b in blocks):
        return best
    return names[0]


@dataclass(frozen=True)
class Objectives:
    """The front objectives of a sweep: R_max, V_6d, a fault-tolerant volume, least retained.

    Attributes:
        ft: Name of the fault-tolerant volume measure (``V_FT(K>0.2)`` or ``V_FT_best(K>0.2)``).
    """

    ft: str

    @property
    def names(self) -> tuple[str, ...]:
        """Keys of the objectives."""
        return ("r_max_m", "V_6d", self.ft, "least_retained_6d")

    @property
    def labels(self) -> tuple[str, ...]:
        """Axis labels (units in brackets)."""
        return ("R_max [m]", "V_6d [%]", f"{self.ft} [%]", "least retained 6-D [%]")

    @staticmethod
    def of(designs: Sequence[Mapping[str, Any]]) -> Objectives:
        """The objectives of a store's designs (:func:`ft_measure`)."""
        return Objectives(ft_measure(designs))


def _count(block: Mapping[str, Any], name: str) -> tuple[int, int]:
    m = block[name]
    return int(m["count"]), int(m["samples"])


def _locks(block: Mapping[str, Any]) -> list[tuple[int, int]]:
    return [(int(r[_COUNT_6D]), int(r[_OF_6D])) for r in block["failure"]["retained"]]


def upper_bounds(
    r_max: float, screen: Mapping[str, Any], objectives: Objectives, a: float
) -> np.ndarray:
    """``U_d`` of a screened design: R_max and the three upper bounds (fractions).

    Args:
        r_max: The design's R_max [m].
        screen: Its screen measures.
        objectives: The front objectives.
        a: Error of each bound (:func:`interval_error`).
    """
    locks = _locks(screen)
    if not locks:
        raise InvalidOptionError("a screened design needs at least one lock")
    least = min(upper_bound(c, n, a / len(locks)) for c, n in locks)
    return np.array(
        [
            r_max,
            upper_bound(*_count(screen, "V_6d"), a),
            upper_bound(*_count(screen, objectives.ft), a),
            least,
        ]
    )


def lower_bounds(
    r_max: float, measures: Mapping[str, Any], objectives: Objectives, a: float
) -> np.ndarray:
    """``L_f`` of a design with full measures: R_max and the three lower bounds (fractions)."""
    least = min(lower_bound(c, n, a) for c, n in _locks(measures))
    return np.array(
        [
            r_max,
            lower_bound(*_count(measures, "V_6d"), a),
            lower_bound(*_count(measures, objectives.ft), a),
            least,
        ]
    )


def upper_bound_array(c: np.ndarray, n: np.ndarray, a: np.ndarray) -> np.ndarray:
    """:func:`upper_bound` of arrays, elementwise (one ``beta.ppf`` call, the same values)."""
    from scipy.stats import beta

    out = np.ones(c.shape)
    ok = (n > 0) & (c < n)
    out[ok] = beta.ppf(1.0 - a[ok], c[ok] + 1, n[ok] - c[ok])
    return out


def lower_bound_array(c: np.ndarray, n: np.ndarray, a: np.ndarray) -> np.ndarray:
    """:func:`lower_bound` of arrays, elementwise."""
    from scipy.stats import beta

    out = np.zeros(c.shape)
    ok = (n > 0) & (c > 0)
    out[ok] = beta.ppf(a[ok], c[ok], n[ok] - c[ok] + 1)
    return out


def bounds_matrix(
    blocks: Sequence[Mapping[str, Any]],
    r_max: Sequence[float],
    objectives: Objectives,
    a: float,
    upper: bool,
) -> np.ndarray:
    """``(len(blocks), 4)``: :func:`upper_bounds` (``upper``) or :func:`lower_bounds` of
    each block (screen or full measures), vectorised: the same values, much faster.

    Raises:
        InvalidOptionError: A block has no lock.
    """
    out = np.empty((len(blocks), 4))
    if not blocks:
        return out
    out[:, 0] = r_max
    bound = upper_bound_array if upper else lower_bound_array
    for col, name in ((1, "V_6d"), (2, objectives.ft)):
        c = np.array([b[name]["count"] for b in blocks], dtype=float)
        n = np.array([b[name]["samples"] for b in blocks], dtype=float)
        out[:, col] = bound(c, n, np.full(c.shape, a))
    rows = [b["failure"]["retained"] for b in blocks]
    sizes = np.array([len(r) for r in rows])
    if np.any(sizes == 0):
        raise InvalidOptionError("a design's measures have no lock")
    # columns [count_6d, of_6d] of every lock row, block after block
    flat = np.concatenate([np.asarray(rs, dtype=float)[:, _COUNT_6D : _OF_6D + 1] for rs in rows])
    # the least over the locks: the upper bound at a / S per lock (a union bound)
    each = np.repeat(a / sizes if upper else np.full(len(blocks), a), sizes)
    lock = bound(flat[:, 0], flat[:, 1], each)
    out[:, 3] = np.minimum.reduceat(lock, np.concatenate(([0], np.cumsum(sizes)[:-1])))
    return out


def point_estimates(r_max: float, block: Mapping[str, Any], objectives: Objectives) -> np.ndarray:
    """R_max and the three fractions as estimated (the least over the block's locks)."""

    def fraction(name: str) -> float:
        c, n = _count(block, name)
        return c / n

    fr = [c / n for c, n in _locks(block) if n > 0]
    return np.array([r_max, fraction("V_6d"), fraction(objectives.ft), min(fr) if fr else math.nan])


def dominated_by(upper: np.ndarray, lower: np.ndarray, chunk: int = 512) -> np.ndarray:
    """For each row of ``upper``, the first row of ``lower`` above it in every column (-1: none).

    Args:
        upper: ``(D, k)`` upper bounds of the candidates to drop.
        lower: ``(F, k)`` lower bounds of the designs with full measures.
        chunk: Candidates compared at a time (memory ``chunk * F * k``).
    """
    out = np.full(upper.shape[0], -1, dtype=np.int64)
    if lower.shape[0] == 0:
        return out
    for i in range(0, upper.shape[0], chunk):
        beats = np.all(lower[None, :, :] > upper[i : i + chunk, None, :], axis=2)
        out[i : i + chunk] = np.where(np.any(beats, axis=1), np.argmax(beats, axis=1), -1)
    return out


def dominance_counts(points: np.ndarray, chunk: int = 512) -> np.ndarray:
    """For each row, how many rows dominate it (>= in every column, > in one; NaN never wins)."""
    p = np.where(np.isnan(points), -np.inf, points)
    out = np.zeros(p.shape[0], dtype=np.int64)
    for i in range(0, p.shape[0], chunk):
        block = p[i : i + chunk, None, :]
        geq = (p[None, :, :] >= block).all(axis=2)
        gt = (p[None, :, :] > block).any(axis=2)
        out[i : i + chunk] = (geq & gt).sum(axis=1)
    return out


@dataclass(frozen=True)
class ScreenState:
    """Where every design of a screened store stands.

    Attributes:
        objectives: The front objectives.
        error: The error ``a`` of each bound.
        status: Order -> ``"full"`` (has full measures), ``"dropped"`` or ``"pending"``.
        dropped_by: Order of a dropped design -> the design with full measures that beats it.
        pending: Orders still to measure, most promising first: fewest designs
            dominating them on the estimates of their latest screen-like stages,
            then by seed (a hash of the order, so that ties do not favour
            similar orders), then by order.
    """

    objectives: Objectives
    error: float
    status: dict[str, str]
    dropped_by: dict[str, str]
    pending: list[str]

    def counts(self) -> dict[str, int]:
        """How many designs are full, dropped and pending."""
        out = {"full": 0, "dropped": 0, "pending": 0}
        for s in self.status.values():
            out[s] += 1
        return out


def screen_state(
    designs: Sequence[Mapping[str, Any]], alpha: float, n_joints: int, levels: int = 1
) -> ScreenState:
    """Apply the rule to the designs of a screened store.

    A design's upper bounds are those of its latest screen-like stage
    (:func:`latest_screen`).

    Args:
        designs: The store's designs (each with ``screen``, some with ``measures``).
        alpha: The family-wise error of the screen.
        n_joints: Joints per design (``M = n!`` possible designs).
        levels: Screen-like stages of the sweep (:func:`store_levels`).
    """
    objectives = Objectives.of(designs)
    a = interval_error(alpha, math.factorial(n_joints), levels)
    full = [d for d in designs if d.get("measures")]
    rest = [d for d in designs if not d.get("measures") and d.get("screen")]
    lower = bounds_matrix(
        [d["measures"] for d in full], [d["r_max_m"] for d in full], objectives, a, upper=False
    )
    upper = bounds_matrix(
        [latest_screen(d) for d in rest],  # type: ignore[misc]
        [d["r_max_m"] for d in rest], objectives, a, upper=True,
    )  # fmt: skip
    status = {d["order"]: "full" for d in full}
    dropped: dict[str, str] = {}
    by = dominated_by(upper.reshape(len(rest), 4), lower.reshape(len(full), 4))
    alive = []
    for d, j in zip(rest, by, strict=True):
        if j >= 0:
            status[d["order"]] = "dropped"
            dropped[d["order"]] = full[int(j)]["order"]
        else:
            status[d["order"]] = "pending"
            alive.append(d)
    pending: list[str] = []
    if alive:
        screened = [d for d in designs if d.get("screen")]
        points = np.array(
            [point_estimates(d["r_max_m"], latest_screen(d), objectives) for d in screened]  # type: ignore[arg-type]
        )
        counts = dict(
            zip((d["order"] for d in screened), dominance_counts(points).tolist(), strict=True)
        )
        seeds = {d["order"]: d.get("seed", 0) for d in alive}
        pending = sorted((d["order"] for d in alive), key=lambda o: (counts[o], seeds[o], o))
    return ScreenState(objectives, a, status, dropped, pending)
