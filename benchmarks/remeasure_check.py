"""Measure stored designs of a sweep again with this code and compare every cell but the cost.

For each order, :func:`~ftrobot.sweep.run.evaluate_design` at the store's own
parameters (read only, so it can run while the sweep does) for one stage
(``full``, ``screen`` or ``refine``, the first refining stage), then the new
block against the stored one, every key except ``cost`` and ``seconds``.
It checks that a change meant to keep the numbers (such as the tracer's
threshold mode) keeps them, on real designs::

    NUMBA_NUM_THREADS=1 python benchmarks/remeasure_check.py results/ranking_paper.sqlite \
        full 1345267,1432576 [--jacobian J.csv]

Prints one line per design (SAME or DIFFERENT, with the CPU time of the new
measurement and the stored one) and the count that differ; exits 1 if any do.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time

from ftrobot import PAPER_JACOBIAN
from ftrobot.jacobian.files import load_jacobian
from ftrobot.sweep.measures import without_cost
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
            same = without_cost(new) == without_cost(stored)
            different += not same
            cpu, before = time.process_time() - t0, stored["cost"]["cpu_seconds"]
            verdict = "SAME" if same else "DIFFERENT"
            line = f"{order} {args.stage}: {verdict}, {cpu:.1f} CPU-s (stored {before:.1f})"
            print(line, flush=True)
    print(f"different: {different}")
    sys.exit(1 if different else 0)


if __name__ == "__main__":
    main()
