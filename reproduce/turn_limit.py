"""What a larger tangent turn per step would save the tracer, and what it would break.

The tracer's steps are held by the tangent's turn (``TraceOptions.max_turn``,
0.1 rad), not by the largest step (docs/benchmarks.md, "Tried: a larger
step"). The turn limit is also what keeps a step from crossing the gap
between two branches of the self-motion (docs/self_motion.md, "Why the trace
does not jump onto another branch"). This script traces the loops through
``--loops`` seeded random configurations of a robot in the threshold mode the
sweep uses (bands 1e-6 and 0.2, largest K only), at the default and at larger
``(step, max_turn)`` pairs, on one thread, the pairs interleaved (best of
``--repeat``), and prints per pair the steps and time per loop and how many
loops differ from the default's: another stop, another band of the largest
K, or another length. A loop whose length differs by more than 1e-3 is traced
again at half the default's step and turn, the arbiter, which says which of
the two traced the start's own loop::

    NUMBA_NUM_THREADS=1 python reproduce/turn_limit.py [--robot robot1] [--loops 60]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_self_motion import _trace_all

from ftrobot import load_robot
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import TraceOptions

BANDS = (1e-6, 0.2)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--loops", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--pairs", default="0.2:0.2,0.3:0.3,0.2:0.3,0.4:0.4", help="step:max_turn pairs [rad]"
    )
    args = parser.parse_args(argv)
    arm = load_robot(args.robot)
    engine = BatchEngine(arm)
    chain = engine.chain.arrays
    qs = np.ascontiguousarray(
        arm.random_configurations(args.loops, np.random.default_rng(args.seed))
    )
    tb, kb = tk.new_trace_buffers(arm.n), k_kernel.new_track_buffers(arm.n)
    summary = np.zeros(tk.SUMMARY_SIZE)
    none = tk.new_trace_points(0, arm.n)
    default = TraceOptions()

    def params(step: float, turn: float) -> np.ndarray:
        p = TraceOptions(step=step, max_turn=turn).params(engine.length_scale)
        p = np.concatenate([p, BANDS])
        p[tk.P_K_COUNT] = len(BANDS)
        p[tk.P_WATCH_MIN] = 0.0
        return p

    pairs = [(default.step, default.max_turn)]
    pairs += [(float(a), float(b)) for a, b in (x.split(":") for x in args.pairs.split(","))]
    outs = {c: np.zeros((args.loops, tk.SUMMARY_SIZE)) for c in pairs}
    best = dict.fromkeys(pairs, np.inf)
    for c in pairs:
        _trace_all(qs[:2], chain, params(*c), tb, kb, none, summary, outs[c][:2])  # compile
    for _ in range(args.repeat):
        for c in pairs:
            p = params(*c)
            t0 = time.perf_counter()
            _trace_all(qs, chain, p, tb, kb, none, summary, outs[c])
            best[c] = min(best[c], time.perf_counter() - t0)
    ref = outs[pairs[0]]
    arbiter = params(default.step / 2, default.max_turn / 2)
    band = np.searchsorted(BANDS, ref[:, tk.S_K_MAX])
    print(
        f"{arm.name}: {args.loops} loops (seed {args.seed}), threshold mode, one thread, "
        f"best of {args.repeat}"
    )
    for c in pairs:
        o = outs[c]
        rel = np.abs(o[:, tk.S_LENGTH] - ref[:, tk.S_LENGTH]) / ref[:, tk.S_LENGTH]
        other = np.flatnonzero(rel > 1e-3)
        verdicts = []
        for i in other:
            one = np.zeros((1, tk.SUMMARY_SIZE))
            _trace_all(qs[i : i + 1], chain, arbiter, tb, kb, none, summary, one)
            length = one[0, tk.S_LENGTH]
            near = (
                "default"
                if abs(length - ref[i, tk.S_LENGTH]) < abs(length - o[i, tk.S_LENGTH])
                else "this"
            )
            verdicts.append(
                f"loop {i}: {ref[i, tk.S_LENGTH]:.2f} rad by default, "
                f"{o[i, tk.S_LENGTH]:.2f} here, "
                f"{length:.2f} at half the step and turn ({near} is right)"
            )
        print(
            f"  step {c[0]:.2f}, max turn {c[1]:.2f}: {o[:, tk.S_STEPS].mean():5.0f} steps a loop, "
            f"{best[c] / args.loops * 1e3:.3f} ms a loop ({best[c] / best[pairs[0]]:.3f} of the "
            f"default); another stop {int(np.sum(o[:, tk.S_STOP] != ref[:, tk.S_STOP]))}, "
            f"another band {int(np.sum(np.searchsorted(BANDS, o[:, tk.S_K_MAX]) != band))}, "
            f"another length {len(other)}"
        )
        for v in verdicts:
            print("    " + v)


if __name__ == "__main__":
    main()
