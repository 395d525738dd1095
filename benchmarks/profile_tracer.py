"""A workload for ``perf``: the tracer's loops in one mode, then a perf map of the kernels.

Traces the loops through ``--loops`` seeded random configurations of a robot,
``--passes`` times, on one thread, in the mode the volume measures use (the
threshold mode, bands 1e-6 and 0.2; ``--watch`` follows the least K too) or
with K at every point (``--every``), prints the time per accepted step, and
writes ``/tmp/perf-<pid>.map`` (:mod:`perf_map`) so that ``perf report`` names
numba's functions::

    NUMBA_NUM_THREADS=1 perf record -F 4000 -o /tmp/perf.data python benchmarks/profile_tracer.py
    perf report -i /tmp/perf.data --no-children --sort symbol

Samples in ``NRT_incref`` and ``NRT_decref`` (numba's reference counts) show
as two addresses of a small anonymous page: ``lock incq`` and ``lock decq``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_self_motion import _trace_all
from perf_map import write_perf_map  # before the kernels load: it keeps their object code

from ftrobot import load_robot
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import TraceOptions


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="robot1")
    ap.add_argument("--loops", type=int, default=60)
    ap.add_argument("--passes", type=int, default=8)
    ap.add_argument("--watch", action="store_true", help="follow the least K too")
    ap.add_argument("--every", action="store_true", help="K at every point, no threshold mode")
    args = ap.parse_args()

    arm = load_robot(args.robot)
    engine = BatchEngine(arm)
    chain = engine.chain.arrays
    params = TraceOptions().params(engine.length_scale)
    if not args.every:
        params = np.concatenate([params, [1e-6, 0.2]])
        params[tk.P_K_COUNT] = 2
        params[tk.P_WATCH_MIN] = 1.0 if args.watch else 0.0
    qs = np.ascontiguousarray(arm.random_configurations(args.loops, np.random.default_rng(0)))
    tb, kb = tk.new_trace_buffers(arm.n), k_kernel.new_track_buffers(arm.n)
    summary = np.zeros(tk.SUMMARY_SIZE)
    out = np.zeros((args.loops, tk.SUMMARY_SIZE))
    none = tk.new_trace_points(0, arm.n)
    _trace_all(qs[:2], chain, params, tb, kb, none, summary, out[:2])  # compile or load
    t0 = time.process_time()
    for _ in range(args.passes):
        _trace_all(qs, chain, params, tb, kb, none, summary, out)
    cpu = time.process_time() - t0
    steps = out[:, tk.S_STEPS].sum() * args.passes
    print(f"{steps:.0f} accepted steps, {cpu / steps * 1e6:.2f} us CPU each")
    print(f"perf map: {write_perf_map()}")


if __name__ == "__main__":
    main()
