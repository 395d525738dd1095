"""CPU seconds of each stage of a design with and without the sweep's loop cache.

The ranking's loop-method sweep (20,000 samples, 2 restarts, 12 lock angles,
20,000 reach samples, screen at 1,000, refining stages ``--refine``): each
order goes through the screen, every refining stage and the full stage,
once tracing every loop in every stage and once with the loop cache
(:mod:`ftrobot.sweep.loop_cache`), where each stage reuses the loops of the
previous one. Prints each stage's CPU time as its row's ``cost`` records it,
and checks that both runs give the same rows (every key but the cost)::

    NUMBA_NUM_THREADS=1 python benchmarks/bench_loop_cache.py [--orders 1234567,7642315] \
        [--refine 4000]

The kernels are compiled (or loaded) by a first tiny design before timing.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from bench_sweep_cost import sweep_params

from ftrobot import PAPER_JACOBIAN
from ftrobot.sweep.measures import without_cost
from ftrobot.sweep.run import evaluate_design


def stages(order: list[int], params: Any, folder: Path, cache: Path | None) -> list[Any]:
    """``(stage name, row, CPU s)`` of the screen, each refining stage and the full stage."""
    out = []
    row = evaluate_design(PAPER_JACOBIAN, order, params, folder, "screen", 0, cache)
    out.append(("screen", row, row["screen"]["cost"]["cpu_seconds"]))
    for level, count in enumerate(params.refine_samples or ()):
        row = evaluate_design(PAPER_JACOBIAN, order, params, folder, "refine", level, cache)
        out.append((f"refine {count}", row, row["refine"]["cost"]["cpu_seconds"]))
    row = evaluate_design(PAPER_JACOBIAN, order, params, folder, "full", 0, cache)
    out.append(("full", row, row["measures"]["cost"]["cpu_seconds"]))
    return out


def main(argv: list[str] | None = None) -> None:
    """Time every stage of each order with and without the cache, and print them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--orders", default="1234567,7642315")
    parser.add_argument("--refine", default="4000", help="refining sample counts, N[,N...]")
    args = parser.parse_args(argv)
    orders = [[int(c) for c in o] for o in args.orders.split(",")]
    refine = tuple(int(x) for x in args.refine.split(","))
    params = replace(sweep_params(True), refine_samples=refine)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        tiny = replace(sweep_params(True, samples=50), refine_samples=None)
        evaluate_design(PAPER_JACOBIAN, orders[0], tiny, folder, "screen", 0, folder / "w")
        evaluate_design(PAPER_JACOBIAN, orders[0], tiny, folder, "full", 0, folder / "w")
        print(f"refining stages {refine}; CPU s per stage: traced all / with the cache (ratio)")
        totals = [0.0, 0.0]
        for order in orders:
            plain = stages(order, params, folder, None)
            cached = stages(order, params, folder, folder / "cache")
            name = "".join(map(str, order))
            for (stage, a, ta), (_s, b, tb) in zip(plain, cached, strict=True):
                assert without_cost(a) == without_cost(b), f"{name} {stage}: the rows differ"
                totals[0] += ta
                totals[1] += tb
                print(f"{name}  {stage:12s} {ta:7.2f} / {tb:7.2f}  ({tb / ta:.2f})")
        print(f"all stages   {totals[0]:7.2f} / {totals[1]:7.2f}  ({totals[1] / totals[0]:.2f})")


if __name__ == "__main__":
    main()
