"""Measure stored designs of a sweep again with this code and compare every cell but the cost.

For each order, :func:`~ftrobot.sweep.run.evaluate_design` at the store's own
parameters (read only, so it can run while the sweep does) for one stage
(``full``, ``screen`` or ``refine``, the first refining stage), then the new
block against the stored one, every key except ``cost`` and ``seconds``.
It checks that a change meant to keep the numbers (such as the tracer's
threshold mode) keeps them, on real designs::

    NUMBA_NUM_THREADS=1 python reproduce/remeasure_check.py results/ranking_paper.sqlite \
        full 1345267,1432576 [--jacobian J.csv]

Prints one line per design, with the CPU time of the new measurement and the
stored one, and the count that differ; exits 1 if any do. Under a design
that differs, one line per measure that moved (stored and new percent). A design is SAME
when every cell is equal. A design stored on another platform (its ``cost``
records the CPU, BLAS kernels and libraries,
:func:`~ftrobot.sweep.measures.platform_fingerprint`; rows from before it did
record none) is expected to differ in the last bits: it is ROUNDING when every
integer (each count and sample total) is equal and every other number agrees
to 1e-9 relative, and DIFFERENT otherwise, as is any inexact design of this
platform.

Stores ranked before the tracer's peak refinement (``docs/self_motion.md``;
the archived rankings in ``docs/data/stores``) hold the largest K of each
loop at its recorded points only. This code refines K's peaks between them,
so those stores' ``V_FT_best`` cells (and a ``V_FT_loop`` cell, where a least
K dips below a threshold between two points) can differ, and the check then
says DIFFERENT. That is the refinement, not a regression. This check is for
changes meant to keep the numbers, and the refinement is not one. To check
such a change against an old store, run it with the code of the store's
time (a ``git worktree`` at the ranking's commit), or against a store
ranked after the refinement.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time

from ftrobot import PAPER_JACOBIAN
from ftrobot.jacobian.files import load_jacobian
from ftrobot.sweep.measures import platform_fingerprint, rounding_only, without_cost
from ftrobot.sweep.run import evaluate_design, jacobian_digest, params_from_json
from ftrobot.sweep.store import SweepStore

COLUMN = {"full": "measures", "screen": "screen", "refine": "refine"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store")
    parser.add_argument("stage", choices=sorted(COLUMN))
    parser.add_argument("orders", help="orders separated by commas")
    parser.add_argument("--jacobian", default=None, help="the sweep's Jacobian CSV (default Eq. 6)")
    args = parser.parse_args()
    jacobian = load_jacobian(args.jacobian) if args.jacobian else PAPER_JACOBIAN
    with SweepStore.read(args.store) as store:
        params = params_from_json(store.meta["params"])
        rows = {d["order"]: d for d in store.designs()}
    if params.jacobian_sha256 != jacobian_digest(jacobian):
        sys.exit(f"{args.store} is a sweep of another Jacobian; pass it with --jacobian")
    different = 0
    with tempfile.TemporaryDirectory() as tmp:
        for order in args.orders.split(","):
            stored = rows[order].get(COLUMN[args.stage])
            if stored is None:
                print(f"{order} {args.stage}: not in the store")
                continue
            if args.stage == "refine":
                stored = stored[0]
            t0 = time.process_time()
            row = evaluate_design(jacobian, [int(c) for c in order], params, tmp, args.stage)
            new = row.get("measures") or row.get("screen") or row.get("refine")
            assert new is not None, f"{order} {args.stage}: the row has no measures"
            same = without_cost(new) == without_cost(stored)
            here = stored["cost"].get("platform") == platform_fingerprint()
            verdict = "SAME"
            if not same:
                exact, worst = rounding_only(without_cost(new), without_cost(stored))
                rounding = not here and exact and worst <= 1e-9
                verdict = (
                    f"ROUNDING (largest relative difference {worst:.1e})"
                    if rounding
                    else (f"DIFFERENT (integers {'equal' if exact else 'differ'}, {worst:.1e})")
                )
                different += not rounding
            where = "this platform" if here else "another platform"
            cpu, before = time.process_time() - t0, stored["cost"]["cpu_seconds"]
            line = (
                f"{order} {args.stage}: {verdict}, {cpu:.1f} CPU-s (stored {before:.1f}, "
                f"on {where})"
            )
            print(line, flush=True)
            if not same:  # the measures that moved, as percent where they have one
                for key in sorted(set(new) & set(stored)):
                    a, b = stored[key], new[key]
                    if key != "cost" and without_cost({key: a}) != without_cost({key: b}):
                        if isinstance(a, dict) and "percent" in a and "percent" in b:
                            print(f"  {key}: {a['percent']:.2f}% stored, {b['percent']:.2f}% now")
                        else:
                            print(f"  {key}: differs")
    print(f"different: {different}")
    sys.exit(1 if different else 0)


if __name__ == "__main__":
    main()
