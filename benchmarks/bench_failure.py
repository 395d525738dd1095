"""Benchmark: the post-failure workspaces of Robot 1, every joint at 13 lock angles.

All 7 joints x (12 angles evenly over the range + the design angle) of Robot 1
at 20,000 samples, both tasks (V_r and V_6d), as ``ftrobot failure robot1``
runs it on defaults. Prints the wall time of the pre-failure analysis and of
the 91 locks, the IK steps spent, the machine's load average, and the JSON
of the run with ``--json``.

    python benchmarks/bench_failure.py [--samples 20000] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from threadpoolctl import threadpool_limits

from ftrobot import VolumeOptions, load_robot
from ftrobot.failure.grid import FailureOptions, failure_analysis


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--samples", type=int, default=20_000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    arm = load_robot(args.robot)
    # compile the kernels first, so that the timing is of the work
    failure_analysis(
        arm,
        VolumeOptions(samples=64),
        FailureOptions(joints=(1,), angle_count=1),
        reach_samples=2000,
    )
    load = os.getloadavg()
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        result = failure_analysis(arm, VolumeOptions(samples=args.samples), FailureOptions())
    wall = time.perf_counter() - t0
    steps = sum(int(np.sum(lk.iterations)) for lk in result.locks)
    print(result.table())
    print(
        f"\n{len(result.locks)} locks x {args.samples:,} samples: {wall:.1f} s wall "
        f"(pre-failure analysis {result.pre.reach_seconds + result.pre.seconds:.1f} s, locks "
        f"{result.seconds:.1f} s, {result.seconds / len(result.locks):.2f} s per lock); "
        f"post-failure IK steps {steps:,}; load average before {load[0]:.2f} {load[1]:.2f} "
        f"{load[2]:.2f}, after {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result.to_json(), fh, indent=1)


if __name__ == "__main__":
    main()
