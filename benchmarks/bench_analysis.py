"""Benchmarks of the global analysis, run side by side in one process.

(a) the full analysis of Robot 1 (R_max from 1,000,000 joint vectors, then all four
    volumes from --samples workspace samples, 10 restarts), wall time, as
    ``ftrobot analyze robot1`` runs it and with the path reading (--track-path) too;
(b) IK on the same reachable pose targets (FK of random joint vectors, started from the
    design point, one search and with restarts): the batched engine, the per-sample
    Pinocchio loop in Python (ftrobot.arm.ik.solve_ik) and Robotics Toolbox for Python's
    C++ ``ETS.ik_LM`` on an ETS built from the same chain, in microseconds per solve and
    success rate, every success verified with Pinocchio FK (``bench_ik.py``);
(c) FK + Jacobian evaluations per second: the batched kernel against Pinocchio.

    python benchmarks/bench_analysis.py [--samples 1000000] [--targets 2000] [--skip-a]

Machines here are shared: compare the ratios printed in one run.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np
import pinocchio as pin
from bench_ik import bench_ik, print_rows

from ftrobot import load_robot
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import analyze
from ftrobot.workspace.options import VolumeOptions


def bench_fk(count: int) -> list[tuple[str, float]]:
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    qs = arm.random_configurations(count, np.random.default_rng(0))
    numba.set_num_threads(1)
    engine.fk_jacobian(qs[:10])
    t = time.perf_counter()
    engine.fk_jacobian(qs)
    batched = count / (time.perf_counter() - t)
    model, data, fid = arm.model, arm.data, arm.tip_id
    n = min(count, 50_000)
    t = time.perf_counter()
    for q in qs[:n]:
        pin.framesForwardKinematics(model, data, q)
        pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    loop = n / (time.perf_counter() - t)
    return [
        ("ftrobot batched kernel, 1 thread", batched),
        ("Pinocchio from Python (FK + frame Jacobian per call)", loop),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--skip-a", action="store_true")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    if not args.skip_a:
        numba.set_num_threads(os.cpu_count() or 1)
        arm = load_robot("robot1")
        analyze(arm, VolumeOptions(samples=2000), reach_samples=2000)  # compile
        # As `ftrobot analyze robot1 --samples N` runs it, then with the path reading too.
        for track, label in ((False, "as the CLI runs it"), (True, "with --track-path")):
            t = time.perf_counter()
            res = analyze(arm, VolumeOptions(samples=args.samples, track_path=track))
            wall = time.perf_counter() - t
            print(
                f"\n(a) full analysis of robot1 {label}, {args.samples:,} samples, restarts "
                f"{res.options.restarts}, {os.cpu_count()} threads: {wall:.1f} s wall "
                f"(R_max and wrist reach {res.reach_seconds:.1f} s, volumes {res.seconds:.1f} s, "
                f"{res.report.counts['ik_iterations']:,} IK steps)"
            )
        print(res.table())
    print(f"\n(b) IK on {args.targets} reachable pose targets of robot1 from the design point")
    print_rows(bench_ik(args.targets, 7))
    print("\n(c) FK + Jacobian evaluations per second")
    fk = bench_fk(200_000)
    for name, rate in fk:
        print(f"{name:<62} {rate:>12,.0f}/s")
    print(f"ratio: {fk[0][1] / fk[1][1]:.1f}x")


if __name__ == "__main__":
    main()
