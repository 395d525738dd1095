"""Benchmark: two failures of Robot 1, 21 pairs of joints x 49 angle pairs, 3-D task.

Every pair of Robot 1's 7 joints, each joint at 7 lock angles (its design
angle among them), at 20,000 samples, seed 0, 10 restarts, the positioning
task, as ``ftrobot failure robot1 --failures 2 --task position`` runs it on
defaults (target: at most 10 minutes on the 2-core machine). The one-failure
run on the same grid comes first (its locks prefilter the pairs' samples).
Prints the wall time of each part, the IK steps spent, the load average at the
start and at the end, the pair table, and writes the JSON with ``--json``.

    python benchmarks/bench_two_failures.py [--robot robot1] [--samples 20000]
        [--angles 7] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from threadpoolctl import threadpool_limits

from ftrobot import VolumeOptions, load_robot
from ftrobot.failure.pairs import PairOptions, two_failure_analysis


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--samples", type=int, default=20_000)
    parser.add_argument("--angles", type=int, default=7)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    arm = load_robot(args.robot)
    # compile the kernels first, so that the timing is of the work
    two_failure_analysis(
        arm,
        VolumeOptions(samples=64),
        PairOptions(pairs=((1, 2),), angle_count=1),
        reach_samples=2000,
    )
    load = _load()
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        result = two_failure_analysis(
            arm, VolumeOptions(samples=args.samples), PairOptions(angle_count=args.angles)
        )
    wall = time.perf_counter() - t0
    single = result.single
    steps = sum(int(np.sum(p.iterations)) for p in result.pairs)
    print(result.table())
    pre = single.pre.reach_seconds + single.pre.seconds
    print(
        f"\n{len(result.pairs)} pairs of locks ({len(result.joint_pairs)} pairs of joints) x "
        f"{args.samples:,} samples: {wall:.1f} s wall (pre-failure analysis {pre:.1f} s, "
        f"{len(single.locks)} single locks {single.seconds:.1f} s, pairs {result.seconds:.1f} s, "
        f"{result.seconds / max(len(result.pairs), 1):.3f} s per pair); IK steps of the pairs "
        f"{steps:,}; load average (1, 5, 15 min) at the start {load}, at the end {_load()}"
    )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result.to_json(), fh, indent=1)


if __name__ == "__main__":
    main()
