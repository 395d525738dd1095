"""CPU seconds of one design in a screened full sweep, by failure method and stage.

For each order, the screen stage and the full stage of ``ftrobot sweep
--measures full --self-motion --screen-samples 1000`` at the ranking's counts
(20,000 samples, 2 restarts, 12 lock angles, 20,000 reach samples, seed 0),
with the IK method (``--screen-angles 2``) and with ``--failure-method loops``,
as each row's ``cost`` records it (``time.process_time`` of the worker). Run it
with one numba thread, as a sweep worker runs::

    NUMBA_NUM_THREADS=1 python benchmarks/bench_sweep_cost.py [--orders 1234567,7642315]

The kernels are compiled (or loaded) by a first tiny design before timing.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any

from ftrobot import PAPER_JACOBIAN
from ftrobot.sweep.run import SweepParams, evaluate_design, jacobian_digest


def sweep_params(loops: bool, samples: int = 20000) -> SweepParams:
    """The ranking's parameters, with the IK method or the loop method."""
    return SweepParams(
        jacobian_sha256=jacobian_digest(PAPER_JACOBIAN),
        measures="full",
        reach_samples=20000,
        ascent_starts=8,
        base_seed=0,
        samples=samples,
        k_min=(0.2, 0.0),
        restarts=2,
        failure_angles=12,
        screen_samples=1000 if samples > 1000 else 10,
        screen_angles=None if loops else 2,
        alpha=0.05,
        self_motion=True,
        failure_method="loops" if loops else None,
    )


def _cpu(row: dict[str, Any], key: str) -> float:
    return float(row[key]["cost"]["cpu_seconds"])


def main(argv: list[str] | None = None) -> None:
    """Time both stages of both methods per order and print them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--orders", default="1234567,7642315")
    args = parser.parse_args(argv)
    orders = [[int(c) for c in o] for o in args.orders.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for loops in (False, True):  # warm up the kernels
            p = sweep_params(loops, samples=50)
            evaluate_design(PAPER_JACOBIAN, orders[0], p, folder, "screen")
            evaluate_design(PAPER_JACOBIAN, orders[0], p, folder, "full")
        print("order    method  screen CPU s  full CPU s  least retained 6-D (full)")
        for order in orders:
            for loops in (False, True):
                p = sweep_params(loops)
                screen = evaluate_design(PAPER_JACOBIAN, order, p, folder, "screen")
                full = evaluate_design(PAPER_JACOBIAN, order, p, folder, "full")
                least = full["measures"]["failure"]["least_retained_6d"]
                print(
                    f"{''.join(map(str, order))}  {'loops' if loops else 'ik':6s}  "
                    f"{_cpu(screen, 'screen'):12.2f}  {_cpu(full, 'measures'):10.2f}  "
                    f"{least['fraction']:.4f} ± {least['stderr']:.4f}"
                )


if __name__ == "__main__":
    main()
