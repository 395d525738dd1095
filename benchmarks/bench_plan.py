"""Time ``plan_path`` on a 100-waypoint 6-D path of Robot 1 (target: 60 s on 2 cores).

The path is the line of docs/planning.md from configuration A's tool pose,
0.99 m long at 1 cm spacing (100 waypoints), the tool orientation fixed. One
warm-up plan of a 3-waypoint path first, so that the figures exclude numba's
compile and cache loading; then the stages of one plan, wall time.

    python benchmarks/bench_plan.py [--waypoints 100] [--step 0.2] [--verify]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ftrobot import load_robot
from ftrobot.planning.continuation import FollowOptions
from ftrobot.planning.path import line_path, resample
from ftrobot.planning.plan import PlanOptions, plan_path

Q_A = np.array([-1.2, -1.4, -1.5, -0.3, 0.0, 0.3, 3.1])
DIRECTION = np.array([-0.2, -0.81, -0.55]) / np.linalg.norm([-0.2, -0.81, -0.55])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--waypoints", type=int, default=100)
    parser.add_argument("--step", type=float, default=0.2)
    parser.add_argument("--verify", action="store_true")
    args = parser.parse_args()
    arm = load_robot("robot1")
    tool = arm.forward_kinematics(Q_A)
    length = 0.01 * (args.waypoints - 1)
    end = tool.translation + length * DIRECTION
    path = resample(line_path("pose", tool.translation, end, tool.rotation), 0.01, 2.0)
    options = PlanOptions(follow=FollowOptions(step=args.step))
    warm = resample(line_path("pose", tool.translation, tool.translation + 0.02 * DIRECTION,
                              tool.rotation), 0.01, 2.0)  # fmt: skip
    plan_path(arm, warm, options)
    t0 = time.perf_counter()
    plan = plan_path(arm, path, options)
    total = time.perf_counter() - t0
    print(f"robot1, pose path of {len(path)} waypoints, step bound {args.step} rad, "
          f"{os.cpu_count()} cores")  # fmt: skip
    print(f"candidates {sum(plan.candidates)} ({min(plan.candidates)}..{max(plan.candidates)} "
          f"per waypoint), scored {plan.scored}")  # fmt: skip
    for stage, seconds in plan.seconds.items():
        print(f"  {stage:<11} {seconds:7.2f} s")
    print(f"  total       {total:7.2f} s")
    for name, r in plan.results.items():
        print(f"{name:<9} {r.survived}/{len(r.failures)} survived ({100 * r.survival_rate:.1f}%)"
              f"{', failure tolerant' if r.failure_tolerant else ''}")  # fmt: skip
    if args.verify:
        from ftrobot.planning.verify import check_result

        t0 = time.perf_counter()
        r = plan.results["planned"]
        survived = [(f.joint, f.waypoint) for f in r.failures if f.survived]
        c = check_result(arm, path, "planned", r.q, survived, args.step)
        error = max(c.position_error, c.orientation_error)
        seconds = time.perf_counter() - t0
        print(f"verify planned: {c.confirmed}/{c.survived} confirmed, waypoints within "
              f"{error:.1e}, {seconds:.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
