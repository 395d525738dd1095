"""Benchmark: the pose task of ``ftrobot failure`` by the self-motion loops against the IK grid.

For each robot (default Robot 1 and Robot 2) at 20,000 samples, 2 restarts,
seed 0 and the default grid (every joint, 12 angles plus the design angle):
the pre-failure analysis once, then

* the loop method: the self-motion stage (:func:`self_motion_volumes`) and
  :func:`~ftrobot.failure.loops.loop_failure`;
* the IK method: :func:`~ftrobot.failure.grid.failure_analysis`, pose task only,
  on the same pre-failure run;

and prints, per lock, the retained 6-D fraction of both methods with their
standard errors, the samples only the loops retain and only the IK retains,
the continuum minima per joint and the CPU seconds (``time.process_time``) of
each method. Run it with one thread, once, on a machine as quiet as can be:

    NUMBA_NUM_THREADS=1 python benchmarks/bench_failure_loops.py [--samples 20000] [--json OUT]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import time
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from ftrobot import VolumeOptions, load_robot
from ftrobot.failure.grid import FailureOptions, failure_analysis
from ftrobot.failure.loops import loop_failure
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import analyze
from ftrobot.workspace.self_motion_volumes import self_motion_volumes


def measure(name: str, samples: int, restarts: int) -> dict[str, Any]:
    """Both methods on one robot; prints the table and returns the figures."""
    arm = load_robot(name)
    options = VolumeOptions(samples=samples, seed=0, restarts=restarts)
    # compile (or load) every kernel first, so that the CPU times are of the work
    small = VolumeOptions(samples=64, seed=0, restarts=restarts, self_motion=True)
    warm = analyze(arm, small, reach_samples=2000)
    loop_failure(arm, warm, FailureOptions(joints=(1,), angle_count=1))
    failure_analysis(arm, failure=FailureOptions(joints=(1,), angle_count=1), pre=warm)
    pre = analyze(arm, options)
    c0 = time.process_time()
    sm = self_motion_volumes(BatchEngine(arm), pre.r_max, options, pre.results, pre.thresholds)
    loop_pre = dataclasses.replace(pre, self_motion=sm)
    loops = loop_failure(arm, loop_pre, FailureOptions())
    loop_cpu = time.process_time() - c0
    c1 = time.process_time()
    ik = failure_analysis(arm, failure=FailureOptions(tasks=("pose",)), pre=pre)
    ik_cpu = time.process_time() - c1
    rows = []
    of = loops.result.locks[0].retained["pose"].of
    print(
        f"\n{name}: {samples:,} samples, seed 0, restarts {restarts}; "
        f"{of} samples reached in 6-D before the failure"
    )
    print(f"{'joint':>5} {'angle':>8} {'loops':>15} {'IK':>15} {'only loops':>10} {'only IK':>8}")
    for lp, li in zip(loops.result.locks, ik.locks, strict=True):
        a, b = lp.reached["pose"], li.reached["pose"]
        pa, pb = lp.retained["pose"], li.retained["pose"]
        only_loops, only_ik = int(np.sum(a & ~b)), int(np.sum(b & ~a))
        mark = "*" if lp.is_design_angle else " "
        print(
            f"{lp.lock.joint:>5} {math.degrees(lp.lock.angle):>7.1f}{mark} "
            f"{pa.fraction:.3f} ± {pa.stderr:.3f}  {pb.fraction:.3f} ± {pb.stderr:.3f} "
            f"{only_loops:>10} {only_ik:>8}"
        )
        rows.append(
            {
                "joint": lp.lock.joint,
                "angle_rad": lp.lock.angle,
                "loops": pa.to_dict(),
                "ik": pb.to_dict(),
                "only_loops": only_loops,
                "only_ik": only_ik,
            }
        )
    total_loops = sum(r["only_loops"] for r in rows)
    total_ik = sum(r["only_ik"] for r in rows)
    print(
        f"disagreements over {len(rows)} locks: {total_loops} retained only by the loops, "
        f"{total_ik} only by the IK (of {len(rows)} x {of} pairs)"
    )
    for task in ("pose",):
        least_l, least_i = loops.result.least_retained(task), ik.least_retained(task)
        print(
            f"least retained on the grid: loops {least_l.fraction:.3f} (worst joint "
            f"{loops.result.worst_joint(task)}), IK {least_i.fraction:.3f} (worst joint "
            f"{ik.worst_joint(task)}); guaranteed: loops "
            f"{loops.result.guaranteed(task)[1].fraction:.3f}, IK "
            f"{ik.guaranteed(task)[1].fraction:.3f}"
        )
    print("continuum minima (loops):")
    for c in loops.continuum:
        grid_min = min(r["loops"]["fraction"] for r in rows if r["joint"] == c.joint)
        print(
            f"  joint {c.joint}: {c.retained.fraction:.3f} ± {c.retained.stderr:.3f} at "
            f"{math.degrees(c.angle):.2f} deg (grid least {grid_min:.3f})"
        )
    print(
        f"CPU: loop method {loop_cpu:.1f} s (self-motion stage {sm.seconds:.1f} s wall), "
        f"IK grid's pose task {ik_cpu:.1f} s; ratio {ik_cpu / loop_cpu:.1f}"
    )
    return {
        "robot": name,
        "samples": samples,
        "restarts": restarts,
        "locks": rows,
        "only_loops": total_loops,
        "only_ik": total_ik,
        "continuum_6d": [c.to_dict() for c in loops.continuum],
        "cpu_loops_s": loop_cpu,
        "cpu_ik_pose_s": ik_cpu,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="robot1,robot2")
    parser.add_argument("--samples", type=int, default=20_000)
    parser.add_argument("--restarts", type=int, default=2)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    print(
        f"load average {os.getloadavg()[0]:.2f}; NUMBA_NUM_THREADS="
        f"{os.environ.get('NUMBA_NUM_THREADS', '(all cores)')}"
    )
    with threadpool_limits(limits=1, user_api="blas"):
        out = [measure(r, args.samples, args.restarts) for r in args.robots.split(",")]
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
