"""Which front designs are proven on the true Pareto front, even while a sweep is unfinished.

The front of :mod:`ftrobot.sweep.pareto` compares estimates, over the designs
measured so far. A designer wants more: is this arm Pareto-optimal among all
``n!`` orders of the Jacobian, given the standard errors and the designs not
yet measured in full? The **certificate** answers that from the bounds the
screen already has, with no new sampling.

**The rule.** A design ``f`` with full measures is *certified* when every
other order ``e`` of the sweep is ruled out as a dominator of ``f``: some
objective ``i`` has

.. math:: U_{e,i} < L_{f,i},

with ``L_f`` the lower bounds of ``f``'s full measures and ``U_e`` the upper
bounds of ``e``'s best-measured stage (its full measures if it has them, else
its latest screen-like measures: its last refining stage's, else its
screen's), the bounds of :mod:`ftrobot.sweep.screen` (one-sided
Clopper-Pearson; for the least retained fraction, the union over the locks in
the upper bound). R_max is the same value in every stage and enters as itself:
``R_e < R_f`` rules ``e`` out. An order with no row in the store cannot be
ruled out, so no design is certified until every order has been at least
screened. The orders not ruled out are ``f``'s **rivals**: the designs to
measure next if ``f`` is to be certified.

**What is proven.** Let ``E`` be the event that every bound holds: for each of
the ``M = n!`` possible designs, three upper bounds of each of its ``S``
screen-like stages (the screen and each refining stage) and three upper and
three lower bounds of its full measures (V_6d, the fault-tolerant volume, the
least retained fraction), each at error ``a = alpha / (3 (S + 2) M)``
(:func:`certificate_error`; ``alpha / (9 M)`` without refining stages), so
``P(not E) <= alpha`` by the union bound whichever designs were measured and
in which order. On ``E``, for a certified ``f`` and any ``e``,
``theta_{e,i} <= U_{e,i} < L_{f,i} <= theta_{f,i}`` for some ``i``: ``e`` is worse on one
objective, so it does not dominate ``f``. Hence, with probability at least
``1 - alpha``, **every** certified design is on the true front of the ``n!``
designs at once. "True" has the meaning of :mod:`ftrobot.sweep.screen` (the
values the Monte Carlo estimates converge to, R_max, restarts, IK and lock
grid fixed). A design that is not certified may still be on the true front:
the certificate is sufficient, not necessary.

**Several Jacobians pooled.** The designs of sweeps of several Jacobians at
the same counts, their orders made unique (``paper:4312657``), are certified
together with ``space``: ``M`` is then the sum of their ``n!``, every bound is
at the smaller error that ``M`` sets, and a certified design is on the true
front of all of them at once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftrobot.exceptions import InvalidOptionError
from ftrobot.sweep.screen import (
    BOUNDS_PER_DESIGN,
    Objectives,
    bounds_matrix,
    latest_screen,
    store_levels,
)

#: Bound kinds of the full measures: upper and lower.
_FULL_KINDS = 2


def certificate_error(alpha: float, designs: int, levels: int = 1) -> float:
    """The error ``a = alpha / (3 (S + 2) M)`` of each one-sided bound of the certificate.

    Args:
        alpha: The probability that some certified design is not on the true front.
        designs: ``M``, the number of possible designs (``n!``).
        levels: ``S``, the screen-like stages of a design (1: ``alpha / (9 M)``).
    """
    if not 0.0 < alpha < 1.0:
        raise InvalidOptionError(f"alpha must lie in (0, 1), got {alpha}")
    if designs < 1:
        raise InvalidOptionError(f"the number of designs must be >= 1, got {designs}")
    if levels < 1:
        raise InvalidOptionError(f"a design has at least one screen-like stage, got {levels}")
    return alpha / ((levels + _FULL_KINDS) * BOUNDS_PER_DESIGN * designs)


@dataclass(frozen=True)
class Certificate:
    """Which designs with full measures are proven on the true Pareto front.

    Attributes:
        alpha: The family-wise error: every certified design is on the true
            front with probability at least ``1 - alpha``.
        error: The error of each bound (:func:`certificate_error`).
        designs: ``M``, the orders of the sweep (``n!``).
        unmeasured: Orders with no row in the store (they rule nothing out).
        rivals: Order of each design with full measures -> the orders in the
            store that may dominate it (not ruled out), sorted. Orders without
            a row are not listed (``unmeasured`` counts them).
    """

    alpha: float
    error: float
    designs: int
    unmeasured: int
    rivals: dict[str, list[str]]

    def certified(self, order: str) -> bool:
        """Whether ``order`` is proven on the true front (it has no rival)."""
        return self.unmeasured == 0 and not self.rivals[order]

    def rival_count(self, order: str) -> int:
        """Designs that may still dominate ``order``, the unmeasured orders included."""
        return len(self.rivals[order]) + self.unmeasured


def _best_block(design: Mapping[str, Any]) -> Mapping[str, Any] | None:
    if (design.get("measures") or {}).get("failure"):
        return design["measures"]
    return latest_screen(design)


def certify(
    designs: Sequence[Mapping[str, Any]],
    alpha: float,
    n_joints: int,
    objectives: Objectives | None = None,
    levels: int = 1,
    space: int | None = None,
) -> Certificate:
    """The certificate of every design with full measures (see the module docstring).

    Args:
        designs: The store's designs (screen measures, full measures or both).
        alpha: The family-wise error.
        n_joints: Joints per design (``M = n!`` possible designs).
        objectives: The front objectives (default: those of the designs).
        levels: Screen-like stages of the sweep (:func:`~ftrobot.sweep.screen.store_levels`).
        space: ``M``, when it is not ``n!``: the designs of several Jacobians' sweeps
            pooled, with orders made unique across them, span the sum of their ``n!``.
            A design certified then is on the true front of them all.

    Raises:
        InvalidOptionError: No design has full or screen measures, a bad ``alpha``,
            or a ``space`` smaller than the designs given.
    """
    m = math.factorial(n_joints) if space is None else int(space)
    distinct = len({str(d["order"]) for d in designs})
    if distinct > m:
        raise InvalidOptionError(
            f"{distinct} orders do not fit in a space of {m}: give the number of "
            "possible designs (n! for each Jacobian pooled) as space"
        )
    a = certificate_error(alpha, m, levels)
    if objectives is None:
        objectives = Objectives.of(designs)
    known = [d for d in designs if _best_block(d) is not None]
    full = [d for d in known if (d.get("measures") or {}).get("failure")]
    upper = bounds_matrix(
        [_best_block(d) for d in known],  # type: ignore[misc]
        [float(d["r_max_m"]) for d in known], objectives, a, upper=True,
    )  # fmt: skip
    lower = bounds_matrix(
        [d["measures"] for d in full], [float(d["r_max_m"]) for d in full], objectives, a,
        upper=False,
    )  # fmt: skip
    orders = np.array([str(d["order"]) for d in known], dtype=object)
    rivals: dict[str, list[str]] = {}
    for f, low in zip(full, lower, strict=True):
        # e may dominate f unless some objective of e is surely below f's: R_e < R_f, U < L
        ruled_out = (upper[:, 0] < low[0]) | np.any(upper[:, 1:] < low[None, 1:], axis=1)
        rivals[str(f["order"])] = sorted(str(o) for o in orders[~ruled_out] if o != f["order"])
    return Certificate(alpha, a, m, max(0, m - len({*orders})), rivals)


def store_certificate(designs: Sequence[Mapping[str, Any]], meta: Mapping[str, Any]) -> Certificate:
    """:func:`certify` at the store's ``alpha`` (its screen's; 0.05 for a sweep without one)
    and screen-like stages."""
    params = meta.get("params") or {}
    alpha = params.get("alpha")
    a = 0.05 if alpha is None else float(alpha)
    return certify(designs, a, len(designs[0]["dh"]), levels=store_levels(params))
