"""Rankings of several Jacobians pooled: one front, one certificate, the better arm.

Which Jacobian gives the better arm is a question about the orders of every
Jacobian at once. :func:`pool_rankings` takes sweep stores of different
Jacobians at the same counts and schedule (:data:`COMPARABLE`), labels each
design ``NAME:ORDER`` so that the orders are unique across the stores, and
certifies them together with :func:`ftrobot.sweep.certificate.certify` over
``space = k n!`` designs. Every design of any store is then a possible rival,
each bound is at the error that ``k n!`` designs set (``alpha / (3 L k n!)``),
and a design certified in the pool is on the true Pareto front of all the
Jacobians' orders together, with probability at least ``1 - alpha``.

A design certified in the pool is certified in its own store (it has more
rivals there and wider bounds), not the other way round. A store's own
recommended arm can lose its certificate in the pool to a better design of
another Jacobian, or only to the wider bounds: :class:`Pool` keeps each
store's recommended arm and its rivals in the pool, so the two cases can be
told apart.

``ftrobot sweep --report A --pool B --pareto`` prints the pool
(:func:`pool_lines`, :func:`arms_side_by_side` and
:func:`ftrobot.sweep.pareto.front_table` on the labelled designs);
``--plot DIR`` draws it
(:func:`ftrobot.plots.pareto.plot_pooled_pareto`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftrobot.exceptions import InvalidOptionError, StoreError
from ftrobot.sweep.certificate import Certificate, certify, store_certificate
from ftrobot.sweep.pareto import Picks, front_picks, pareto_front
from ftrobot.sweep.screen import Objectives, store_levels

#: Sweep parameters (``SweepParams.to_json``) that must agree for rankings to be pooled:
#: the counts of every stage, the schedule, the methods and the family-wise error.
COMPARABLE = (
    "measures", "samples", "screen_samples", "refine_samples", "restarts", "failure_angles",
    "reach_samples", "ascent_starts", "self_motion", "failure_method", "k_min", "alpha",
)  # fmt: skip


@dataclass(frozen=True)
class Ranking:
    """One store of a pool: its label, designs and parameters (``store.params``)."""

    name: str
    designs: Sequence[Mapping[str, Any]]
    params: Mapping[str, Any]


@dataclass(frozen=True)
class Pool:
    """Several rankings pooled (:func:`pool_rankings`).

    Attributes:
        names: The stores' labels, in the order given.
        designs: Every design of every store, ``order`` relabelled ``NAME:ORDER``.
        certificate: The pooled certificate over ``len(names) * n!`` designs.
        objectives: The front objectives (their labels name the table rows and plot axes).
        values: The objectives of the pooled designs with full measures.
        mask: Which of them are on the pooled front (of the estimates).
        orders: Their labelled orders.
        picks: The pool's recommended arm, maximin pick and best certified design.
        own: Each store's own recommended arm (labelled), by its own certificate.
        own_certificates: Each store's own certificate (its orders unlabelled).
    """

    names: tuple[str, ...]
    designs: list[dict[str, Any]]
    certificate: Certificate
    objectives: Objectives
    values: np.ndarray
    mask: np.ndarray
    orders: list[str]
    picks: Picks
    own: dict[str, str]
    own_certificates: dict[str, Certificate]

    def index(self, order: str) -> int:
        """Index of a labelled order among the designs with full measures."""
        return self.orders.index(order)


def _check(rankings: Sequence[Ranking]) -> None:
    if len(rankings) < 2:
        raise InvalidOptionError("a pool needs at least two rankings (stores of two Jacobians)")
    names = [r.name for r in rankings]
    for name in names:
        if not name or ":" in name:
            raise InvalidOptionError(
                f"ranking name {name!r}: give a non-empty name without ':' (it labels the "
                "orders NAME:ORDER)"
            )
    if len(set(names)) < len(names):
        raise InvalidOptionError(
            f"ranking names {names} repeat: give each store a name of its own (a store's "
            "name is its file name without the extension)"
        )
    first = rankings[0]
    for r in rankings:
        if not r.designs:
            raise StoreError(f"{r.name} has no designs: run its sweep before pooling it")
    if len({len(r.designs[0]["dh"]) for r in rankings}) > 1:
        raise StoreError(
            "the pooled rankings have arms of different numbers of joints: pool rankings of "
            "Jacobians with as many columns"
        )
    digests = [r.params.get("jacobian_sha256") for r in rankings]
    if len(set(digests)) < len(digests):
        raise StoreError(
            "two of the pooled stores sweep the same Jacobian: a pool compares the orders of "
            "different Jacobians, each store of its own"
        )
    for r in rankings[1:]:
        differ = [k for k in COMPARABLE if r.params.get(k) != first.params.get(k)]
        if differ:
            raise StoreError(
                f"{r.name} and {first.name} differ in {', '.join(differ)}: only rankings at "
                "the same counts and schedule can be pooled (run the sweeps with the same "
                "options)"
            )


def pool_rankings(rankings: Sequence[Ranking]) -> Pool:
    """Pool the rankings of several Jacobians: the front and certificate of all their orders.

    Raises:
        InvalidOptionError: Fewer than two rankings, or names empty, repeated or with ``:``.
        StoreError: Stores of the same Jacobian, of other joint counts or other
            parameters (:data:`COMPARABLE`), or a store with no full measures.
    """
    _check(rankings)
    designs = [{**d, "order": f"{r.name}:{d['order']}"} for r in rankings for d in r.designs]
    params = rankings[0].params
    alpha = params.get("alpha")
    n_joints = len(designs[0]["dh"])
    certificate = certify(
        designs, 0.05 if alpha is None else float(alpha), n_joints, levels=store_levels(params),
        space=len(rankings) * math.factorial(n_joints),
    )  # fmt: skip
    own, own_certificates = {}, {}
    for r in rankings:
        _, done, values, mask = pareto_front(r.designs, r.name)  # none in full: StoreError
        orders = [str(d["order"]) for d in done]
        cert = own_certificates[r.name] = store_certificate(r.designs, {"params": r.params})
        own[r.name] = f"{r.name}:{orders[front_picks(values, mask, orders, cert).recommended]}"
    objectives, done, values, mask = pareto_front(designs, "the pool")
    orders = [str(d["order"]) for d in done]
    picks = front_picks(values, mask, orders, certificate)
    names = tuple(r.name for r in rankings)
    return Pool(
        names, designs, certificate, objectives, values, mask, orders, picks, own,
        own_certificates,
    )  # fmt: skip


def pool_lines(pool: Pool) -> list[str]:
    """What the pool says per store: front designs and certified ones, and each store's own
    recommended arm with its rivals in the pool (named when few, counted by store)."""
    cert = pool.certificate
    lines = []
    for name in pool.names:
        on = [
            o for o, m in zip(pool.orders, pool.mask, strict=True) if m and o.startswith(name + ":")
        ]
        proven = [o.split(":", 1)[1] for o in on if cert.certified(o)]
        lines.append(
            f"{name}: {len(on)} designs on the pooled front, {len(proven)} certified on the "
            f"true front of the pool ({', '.join(proven) or 'none'})"
        )
    how = "best certified" if pool.picks.best_certified is not None else "maximin pick"
    lines.append(
        f"pooled recommended arm: {pool.orders[pool.picks.recommended]} ({how}); maximin pick "
        f"{pool.orders[pool.picks.maximin]}"
    )
    for name in pool.names:
        order = pool.own[name]
        rivals = cert.rivals[order]
        split = ", ".join(
            f"{sum(r.startswith(n + ':') for r in rivals)} of {n}" for n in pool.names
        )
        unswept = f" and {cert.unmeasured} unswept orders" if cert.unmeasured else ""
        lines.append(
            f"{name}'s own recommended arm: {order}; in the pool "
            + (
                "certified"
                if cert.certified(order)
                else f"{len(rivals)} rivals ({split}){unswept}"
                + (f": {', '.join(rivals)}" if 0 < len(rivals) <= 5 else "")
            )
        )
    return lines


def arms_side_by_side(pool: Pool) -> list[str]:
    """The rankings' own recommended arms side by side, objective by objective, each with
    its standard error; for two rankings also the difference (second minus first), its
    standard error and z (the two designs' samples are independent; R_max is a search, not
    a sample: its difference is exact).
    """
    from ftrobot.sweep.report import stderr_of

    done = {str(d["order"]): d for d in pool.designs}
    ft, labels = pool.objectives.ft, pool.objectives.labels
    arms = [pool.own[n] for n in pool.names]
    rows = [pool.values[pool.index(o)] for o in arms]
    errors = [
        [stderr_of(done[o], m) for m in ("r_max_m", "V_6d", ft, "least_retained_6d")] for o in arms
    ]
    two = len(arms) == 2
    head = f"{'objective':28s}" + "".join(f" {o:>26s}" for o in arms)
    lines = [head + (f" {'second - first':>18s} {'z':>7s}" if two else "")]
    for i, label in enumerate(labels):
        line = f"{label:28s}" + "".join(
            f" {v[i]:17.3f} ± {e[i]:6.2f}" for v, e in zip(rows, errors, strict=True)
        )
        if two:
            diff, se = rows[1][i] - rows[0][i], math.hypot(errors[0][i], errors[1][i])
            z = f"{diff / se:+7.1f}" if se > 0 else f"{'exact':>7s}"
            line += f" {diff:+10.3f} ± {se:5.2f} {z}"
        lines.append(line)
    return lines
