"""Where a ranked design's CPU time goes, stage by stage: the tracer, the volume run, the rest.

Runs the stages of archived designs (``--orders``, default Robot 1's order
and the optimised ranking's recommended arm) as the ranking ran them (screen,
refine, full, with the loop cache), each under :mod:`cProfile`, after a warm
run that loads the compiled kernels, and prints per stage the CPU seconds and
the share of the time spent inside

* ``trace_sample_loops`` (the self-motion tracer, over every sample's loops),
* ``run_volumes`` (the volume run: IK of every sample, K, the wrist test),
* ``loop_failure`` (the post-failure workspaces read off the loops),

the rest being the bookkeeping around them (URDF, model, measures, JSON).
The compiled kernels are opaque to the profiler, so each share is the time of
the Python function that calls them, inclusive::

    NUMBA_NUM_THREADS=1 python benchmarks/profile_design.py \\
        [--archive docs/data/stores/ranking_optimized] \\
        [--jacobian docs/data/jacobian_optimized.csv] [--orders 1234567,3417625]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
from pathlib import Path

from bench_ranking_cost import load_ranking

from ftrobot.sweep.run import Stage, evaluate_design

STAGES: tuple[Stage, ...] = ("screen", "refine", "full")
#: The functions whose inclusive time is reported, by the name the profiler gives them.
PARTS = {
    "tracer": "trace_sample_loops",
    "volume run": "run_volumes",
    "loop failure": "loop_failure",
}


def inclusive(stats: pstats.Stats, name: str) -> float:
    """Inclusive time [s] of the functions called ``name`` (their outermost calls)."""
    total = 0.0
    for (_file, _line, func), row in stats.stats.items():  # type: ignore[attr-defined]
        if func == name:
            total += row[3]  # cumulative time
    return total


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--archive", default="docs/data/stores/ranking_optimized")
    parser.add_argument("--jacobian", default="docs/data/jacobian_optimized.csv")
    parser.add_argument("--orders", default="1234567,3417625")
    args = parser.parse_args(argv)
    params, _rows, jacobian = load_ranking(args.archive, args.jacobian)
    print(
        f"machine: {os.cpu_count()} cores, NUMBA_NUM_THREADS="
        f"{os.environ.get('NUMBA_NUM_THREADS', 'unset')}, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    head = f"{'order':<8} {'stage':<7} {'CPU-s':>6}"
    print(head + "".join(f" {name:>12}" for name in PARTS) + f" {'rest':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"
        warm.mkdir()
        for stage in ("screen", "full"):
            evaluate_design(jacobian, list(range(1, 8)), params, warm, stage, loop_cache=warm)
        for order in args.orders.split(","):
            folder = Path(tmp) / order
            folder.mkdir()
            for stage in STAGES:
                profile = cProfile.Profile(time.process_time)
                profile.enable()
                evaluate_design(
                    jacobian, [int(c) for c in order], params, folder, stage, loop_cache=folder
                )
                profile.disable()
                stats = pstats.Stats(profile)
                total = float(stats.total_tt)  # type: ignore[attr-defined]
                shares = {name: inclusive(stats, func) / total for name, func in PARTS.items()}
                rest = 1.0 - sum(shares.values())
                print(
                    f"{order:<8} {stage:<7} {total:6.2f}"
                    + "".join(f" {100 * v:11.1f}%" for v in shares.values())
                    + f" {100 * rest:5.1f}%"
                )
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
