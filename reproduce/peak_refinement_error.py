"""K max of self-motion loops at the default step against a trace ten times finer, refined or not.

For Robot 1's design loop and ``--loops`` seeded random loops, traces at
``--step`` (0.1 rad) with the refinement (the default) and without it
(``TraceOptions(refine=False)``: the largest recorded K), and the reference at
``--step / 10`` with it; prints each loop's K max and the errors::

    python reproduce/peak_refinement_error.py [--robot robot1] [--loops 8] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

from ftrobot import load_robot
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.self_motion import TraceOptions, trace_self_motion


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="robot1")
    ap.add_argument("--loops", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--step", type=float, default=TraceOptions().step)
    args = ap.parse_args()
    arm = load_robot(args.robot)
    engine = BatchEngine(arm)
    starts = [
        arm.design_q,
        *arm.random_configurations(args.loops, np.random.default_rng(args.seed)),
    ]
    before, after = [], []
    print(f"{arm.name}: K max at {args.step} rad against {args.step / 10:g} rad (refined)")
    print("loop        reference   recorded only      error   refined        error")
    for i, q in enumerate(starts):
        ref = trace_self_motion(engine, q, options=TraceOptions(step=args.step / 10)).k_max
        old = trace_self_motion(engine, q, options=TraceOptions(step=args.step, refine=False))
        new = trace_self_motion(engine, q, options=TraceOptions(step=args.step))
        before.append(ref - old.k_max)
        after.append(ref - new.k_max)
        name = "design" if i == 0 else f"random {i}"
        print(
            f"{name:<10} {ref:10.6f} {old.k_max:15.6f} {before[-1]:10.2e} "
            f"{new.k_max:9.6f} {after[-1]:12.2e}"
        )
    print(
        f"largest |error|: {max(map(abs, before)):.2e} recorded only, "
        f"{max(map(abs, after)):.2e} refined"
    )


if __name__ == "__main__":
    main()
