"""The self-motion tracer against the tracer of an older revision: speed and identical output.

Traces the loops through ``--loops`` seeded random configurations of a robot
with :func:`ftrobot.kinematics.trace_kernel.trace_loop` and with the
``trace_loop`` of ``ftrobot/kinematics/trace_kernel.py`` at git revision
``--old``, loaded from git into a temporary module (its callees are today's),
on one thread, the two interleaved repeat by repeat so that they share the
machine's load. For each mode of the tracer (K at every point; the threshold
mode following the least K; the threshold mode for the largest K only), with
no points recorded and with every point recorded, it prints the best CPU time
per accepted step of each, their ratio, and whether every summary (and every
recorded point: configuration, arc length, K, critical joint, determinant
signs) is identical, bit for bit.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_tracer_ab.py [--old REV] [--loops 100]

Both tracers are compiled in the run (about 3 minutes): the old one's module
is a temporary file.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numba as nb
import numpy as np
from old_source import module_at

from ftrobot import load_robot
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import TraceOptions


def old_tracer(rev: str, folder: Path) -> ModuleType:
    """``ftrobot/kinematics/trace_kernel.py`` at git revision ``rev``, imported from ``folder``."""
    return module_at(rev, "ftrobot/kinematics/trace_kernel.py", folder)


def tracing_loop(kernel: ModuleType):
    """A compiled loop of ``kernel.trace_loop`` over configurations, keeping each summary."""
    trace_loop = kernel.trace_loop

    @nb.njit(cache=False)
    def run(qs, chain, params, tb, kb, pts, summary, out):
        for i in range(qs.shape[0]):
            trace_loop(qs[i], chain, params, tb, kb, pts, summary)
            for j in range(summary.shape[0]):
                out[i, j] = summary[j]

    return run


def same_points(kernels, qs, chain, params, tb, kb, capacity) -> bool:
    """Whether both tracers record the same points, loop by loop (the rows each one wrote)."""
    for q in qs:
        got = []
        for kernel in kernels.values():
            pts = tk.new_trace_points(capacity, q.shape[0])
            summary = np.zeros(tk.SUMMARY_SIZE)
            count = kernel.trace_loop(q, chain, params, tb, kb, pts, summary)
            got.append([np.array(field[:count]) for field in pts])
        if not all(np.array_equal(a, b, equal_nan=True) for a, b in zip(*got, strict=True)):
            return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", default="d0ef63c", help="git revision of the old tracer")
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--loops", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--bands", default="1e-6,0.2", help="K thresholds of the threshold mode")
    args = parser.parse_args()

    print(
        f"machine: {os.cpu_count()} cores, NUMBA_NUM_THREADS="
        f"{os.environ.get('NUMBA_NUM_THREADS', 'unset')}, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    arm = load_robot(args.robot)
    engine = BatchEngine(arm)
    chain = engine.chain.arrays
    opts = TraceOptions()
    params = opts.params(engine.length_scale)
    bands = sorted(float(x) for x in args.bands.split(","))
    banded = np.concatenate([params, bands])
    banded[tk.P_K_COUNT] = len(bands)
    modes = {"K at every point": params}
    for watch, label in ((1.0, "bands, least K"), (0.0, "bands, largest K")):
        modes[label] = banded.copy()
        modes[label][tk.P_WATCH_MIN] = watch
    qs = np.ascontiguousarray(
        arm.random_configurations(args.loops, np.random.default_rng(args.seed))
    )
    tb, kb = tk.new_trace_buffers(arm.n), k_kernel.new_track_buffers(arm.n)
    with tempfile.TemporaryDirectory() as folder:
        kernels = {"old": old_tracer(args.old, Path(folder)), "new": tk}
        runs = {key: tracing_loop(kernel) for key, kernel in kernels.items()}
        t0 = time.perf_counter()
        for run in runs.values():
            small = np.zeros((2, tk.SUMMARY_SIZE))
            run(qs[:2], chain, params, tb, kb, tk.new_trace_points(0, arm.n), small[0], small)
        print(f"{args.robot}: {args.loops} loops (seed {args.seed}); compiled in "
              f"{time.perf_counter() - t0:.0f} s; old = {args.old}")  # fmt: skip
        print(f"{'points':<9} {'mode':<17} {'old us/step':>11} {'new us/step':>11} "
              f"{'ratio':>6}  identical")  # fmt: skip
        for capacity in (0, opts.max_steps + 1):
            for label, p in modes.items():
                best = dict.fromkeys(runs, np.inf)
                outs: dict[str, np.ndarray] = {}
                for _ in range(args.repeat):
                    for key, run in runs.items():
                        pts = tk.new_trace_points(capacity, arm.n)
                        out = np.zeros((args.loops, tk.SUMMARY_SIZE))
                        summary = np.zeros(tk.SUMMARY_SIZE)
                        t = time.process_time()
                        run(qs, chain, p, tb, kb, pts, summary, out)
                        best[key] = min(best[key], time.process_time() - t)
                        outs[key] = out
                steps = outs["old"][:, tk.S_STEPS].sum()
                same = np.array_equal(outs["old"], outs["new"], equal_nan=True)
                if capacity:
                    same = same and same_points(kernels, qs, chain, p, tb, kb, capacity)
                print(
                    f"{'recorded' if capacity else 'none':<9} {label:<17} "
                    f"{1e6 * best['old'] / steps:11.2f} {1e6 * best['new'] / steps:11.2f} "
                    f"{best['new'] / best['old']:6.3f}  {'yes' if same else 'NO'}"
                )
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
