"""The documented task paths of docs/planning.md: survival of the plan and of both baselines.

For each robot and each of three configurations (the design point and two
fixed others), the tool pose there starts two paths: a 0.5 m line along a
fixed direction and a circle of radius 0.2 m through the tool point (its
centre 0.2 m along x from it, normal z), both at the tool's orientation there;
each in the pose task (6-D) and the position task (3-D). Every path is planned
as ``ftrobot plan`` plans it; the table gives the survived failures of each
motion and the command that reproduces the row.

    python reproduce/plan_paths.py [--robots robot1,robot2,urdf/recommended_4312657.urdf]
                                    [--tasks pose,position] [--spacing 0.02,2] [--step 0.2]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterable
from typing import Any, Literal

import numpy as np

from ftrobot import load_robot
from ftrobot.exceptions import FtrobotError
from ftrobot.planning.continuation import FollowOptions
from ftrobot.planning.path import (
    TaskPath,
    circle_path,
    line_path,
    quaternion_of,
    resample,
    rotation_of,
)
from ftrobot.planning.plan import PlanOptions, plan_path

#: The two configurations besides the design point [rad].
CONFIGURATIONS = {
    "A": (-1.2, -1.4, -1.5, -0.3, 0.0, 0.3, 3.1),
    "B": (0.8, 2.5, 1.7, -1.7, -1.3, 2.3, -3.1),
}
DIRECTION = np.array([-0.2, -0.81, -0.55]) / np.linalg.norm([-0.2, -0.81, -0.55])


def _fmt(values: Iterable[float]) -> str:
    return ",".join(f"{float(v):.6f}" for v in values)


def paths_of(arm: Any, task: Literal["pose", "position"]) -> list[tuple[str, TaskPath, str]]:
    """``(name, path before resampling, CLI path options)`` of the documented set."""
    out = []
    starts = {"design": arm.design_q, **{k: np.array(v) for k, v in CONFIGURATIONS.items()}}
    for label, q in starts.items():
        tool = arm.forward_kinematics(q)
        p = np.round(tool.translation, 3)
        printed = _fmt(quaternion_of(tool.rotation))  # the command's --orientation
        quat = np.array([float(v) for v in printed.split(",")])
        rot = rotation_of(quat / np.linalg.norm(quat))
        orient = f" --orientation {printed}" if task == "pose" else ""
        end = np.round(p + 0.5 * DIRECTION, 3)
        out.append(
            (f"line@{label}", line_path(task, p, end, rot), f"--line {_fmt([*p, *end])}{orient}")
        )
        centre = np.round(p + np.array([0.2, 0.0, 0.0]), 3)
        out.append(
            (
                f"circle@{label}",
                circle_path(task, centre, 0.2, (0, 0, 1), rot, pieces=64),
                f"--circle {_fmt([*centre, 0.2])}{orient}",
            )
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="robot1")
    parser.add_argument("--tasks", default="pose,position")
    parser.add_argument("--spacing", default="0.02,2")
    parser.add_argument("--step", type=float, default=0.2)
    args = parser.parse_args()
    metres, degrees = (float(v) for v in args.spacing.split(","))
    options = PlanOptions(follow=FollowOptions(step=args.step))
    print("| robot | task | path | waypoints | planned | tracking | k_greedy | seconds |")
    print("|---|---|---|---:|---:|---:|---:|---:|")
    commands = []
    for robot in args.robots.split(","):
        arm = load_robot(robot)
        for task in args.tasks.split(","):
            for name, raw, cli in paths_of(arm, task):
                path = resample(raw, metres, degrees)
                t0 = time.perf_counter()
                try:
                    plan = plan_path(arm, path, options)
                except FtrobotError as e:
                    print(f"| {arm.name} | {task} | {name} | {len(path)} | {e} | | | |")
                    continue
                seconds = time.perf_counter() - t0
                cells = []
                for r in plan.results.values():
                    mark = " (FT)" if r.failure_tolerant else ""
                    stop = "" if r.completed else f", stops at {r.stopped_at}"
                    cells.append(f"{r.survived}/{len(r.failures)}{mark}{stop}")
                print(
                    f"| {arm.name} | {task} | {name} | {len(path)} | {' | '.join(cells)} "
                    f"| {seconds:.1f} |",
                    flush=True,
                )
                commands.append(
                    f"ftrobot plan {robot} {cli} --task {task} --spacing {args.spacing} "
                    f"--step {args.step:g}"
                )
    print()
    for c in commands:
        print(c)


if __name__ == "__main__":
    main()
