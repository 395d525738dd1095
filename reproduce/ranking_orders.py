"""The orders of the partial ranking in docs/design_search.md, as an ``--orders`` file.

Reads an ``ftrobot sweep --measures rmax`` store of all n! orders of a Jacobian
and writes, one order per line and most important first (an interrupted run
has measured the first ones):

1. the orders of the paper's Robot 1 (1234567) and Robot 2 (7642315), and the
   reverse of each (for another Jacobian: the same orders, other robots);
2. the ``--top`` orders of largest R_max, interleaved with ``--random`` orders
   drawn uniformly without replacement from the rest (``--seed``), so that a
   run stopped early still holds both kinds in about equal numbers.

Usage::

    ftrobot sweep --measures rmax --workers 1 --store results/rmax_all.sqlite
    python reproduce/ranking_orders.py results/rmax_all.sqlite results/ranking_orders.txt
"""

from __future__ import annotations

import argparse
from itertools import zip_longest

import numpy as np

from ftrobot.jacobian.matrix import format_order
from ftrobot.sweep.store import SweepStore

NAMED = ("1234567", "7642315")


def ranking_orders(rmax: dict[str, float], top: int, random: int, seed: int) -> list[str]:
    """The orders, most important first (see the module docstring).

    Args:
        rmax: R_max [m] of every order of the sweep.
        top: Orders of largest R_max (ties: the smaller order).
        random: Orders drawn at random from the others.
        seed: Seed of the random draw (``numpy.random.default_rng``).
    """
    named = [o for o in NAMED if o in rmax]
    first = [x for o in named for x in (o, o[::-1])]
    by_reach = sorted(rmax, key=lambda o: (-rmax[o], o))
    best = [o for o in by_reach if o not in first][:top]
    rest = sorted(set(rmax) - set(first) - set(best))
    rng = np.random.default_rng(seed)
    drawn = [rest[i] for i in rng.choice(len(rest), size=min(random, len(rest)), replace=False)]
    mixed = [o for pair in zip_longest(best, drawn) for o in pair if o is not None]
    return first + mixed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("store", help="an `ftrobot sweep --measures rmax` store of all orders")
    ap.add_argument("out", help="the --orders file to write")
    ap.add_argument("--top", type=int, default=20, help="orders of largest R_max (default 20)")
    ap.add_argument("--random", type=int, default=20, help="random orders (default 20)")
    ap.add_argument("--seed", type=int, default=2026, help="seed of the draw (default 2026)")
    args = ap.parse_args()
    with SweepStore.read(args.store) as store:
        rows = store.designs()
    rmax = {format_order([int(c) for c in r["order"]]): float(r["r_max_m"]) for r in rows}
    orders = ranking_orders(rmax, args.top, args.random, args.seed)
    lines = [
        f"# {len(orders)} orders: 1234567, 7642315 (Robot 1, Robot 2 of Eq. 6) and their reverses; "
        f"top {args.top} by R_max interleaved with {args.random} random (seed {args.seed})"
    ]
    lines += [f"{o}  # R_max {rmax[o]:.4f} m" for o in orders]
    with open(args.out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {len(orders)} orders to {args.out}")


if __name__ == "__main__":
    main()
