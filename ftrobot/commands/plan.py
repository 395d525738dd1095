"""``ftrobot plan``: a path's joint motion chosen to survive the most locked-joint failures."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot import validate
from ftrobot.exceptions import OptionValueError

from .common import add_options, add_robot_options

#: Defaults shown in the help; a test checks them against the planning modules'.
_DEFAULT_STEP_TEXT = "0.2"
_DEFAULT_SPACING_TEXT = "0.01,2"


def step_bound(value: object, name: str = "--step") -> float:
    """A step bound [rad]: a finite number in (0, pi].

    Raises:
        OptionValueError: Not a number in (0, pi].
    """
    import math

    want = "must be a finite number of radians in (0, pi]"
    try:
        step = validate.finite_float(value, name)
    except OptionValueError:
        raise OptionValueError(name, value, want) from None
    if not 0.0 < step <= math.pi:
        raise OptionValueError(name, value, want)
    return step


def spacing(value: object, name: str = "--spacing") -> tuple[float, float]:
    """``M,DEG``: the largest translation [m] and rotation [deg] between waypoints, both > 0.

    Raises:
        OptionValueError: Not two finite numbers above 0.
    """
    values = validate.number_list(value, name, count=2, what="number")
    if not (values[0] > 0 and values[1] > 0):
        raise OptionValueError(name, value, "must be two numbers above 0: metres,degrees")
    return values[0], values[1]


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a path's joint motion to survive the most locked-joint failures",
        description=(
            "Follow a task path with a 7-joint arm so that when any joint locks at any "
            "waypoint, the locked arm can still finish the path within the step bound. The "
            "candidates at each waypoint are samples of its self-motion; a dynamic programme "
            "picks the motion that survives the most failures (then the largest least K, then "
            "the least joint motion). DLS tracking and a K-greedy gradient projection are shown "
            "beside it. docs/planning.md"
        ),
    )
    p.add_argument("robot", help="robot1, robot2, pa10, panda, xarm7, ... or a URDF path")
    add_robot_options(p)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument(
        "--path",
        default=None,
        metavar="PATH.csv",
        help="waypoints, one a line: x,y,z[,qw,qx,qy,qz] (metres, a unit quaternion), an "
        "optional header line",
    )
    source.add_argument(
        "--line",
        default=None,
        metavar="X1,Y1,Z1,X2,Y2,Z2",
        help="the straight segment between two points [m] (at --orientation)",
    )
    source.add_argument(
        "--circle",
        default=None,
        metavar="CX,CY,CZ,R[,NX,NY,NZ]",
        help="the full circle of radius R [m] about the centre, in the plane normal to N "
        "(default 0,0,1), from the point nearest the centre + R x (at --orientation)",
    )
    p.add_argument(
        "--orientation",
        default=None,
        metavar="QW,QX,QY,QZ",
        help="tool orientation of --line and --circle in the pose task, a unit quaternion "
        "(default: the tool's orientation at the design point)",
    )
    add_options(p, task="the pose task (6-D, default) or the position task (3-D)")
    p.add_argument(
        "--spacing",
        type=validate.as_argtype(spacing, "spacing"),
        default=None,
        metavar="M,DEG",
        help="largest translation [m] and rotation [deg] between consecutive waypoints after "
        f"resampling (default {_DEFAULT_SPACING_TEXT})",
    )
    p.add_argument(
        "--step",
        type=validate.as_argtype(step_bound, "step"),
        default=None,
        metavar="RAD",
        help="step bound: the largest change of any joint between consecutive waypoints, "
        f"before and after a failure [rad] (default {_DEFAULT_STEP_TEXT})",
    )
    p.add_argument(
        "--verify",
        action="store_true",
        help="check every motion again on Pinocchio: waypoints to 1e-9, steps, and every "
        "survived failure by a fine-step continuation of the locked arm (slow)",
    )
    add_options(
        p,
        seed=(0, "seed of the random IK starts (default 0)"),
        json="write the plan and the baselines as JSON ('-': standard output)",
        plot="write DIR/ROBOT_plan.png: the survival maps and K along the path",
    )
    p.set_defaults(run=run)


def _path(args: argparse.Namespace, arm: Any) -> Any:
    """The task path the options give, before resampling."""
    import numpy as np

    from ftrobot.planning.path import (
        UNIT_TOL,
        circle_path,
        line_path,
        quaternion_of,
        read_path_csv,
        rotation_of,
    )

    task = args.task
    if args.path is not None:
        return read_path_csv(args.path, task)
    if args.orientation is not None:
        quat = np.array(validate.number_list(args.orientation, "--orientation", count=4))
        norm = float(np.linalg.norm(quat))
        if abs(norm - 1.0) > UNIT_TOL:
            raise OptionValueError(
                "--orientation",
                args.orientation,
                f"must be a unit quaternion qw,qx,qy,qz; its norm is {norm:.6g}",
            )
        rotation = rotation_of(quat / norm)
    else:
        rotation = arm.forward_kinematics(arm.design_q).rotation
        rotation = rotation_of(quaternion_of(rotation))
    if args.line is not None:
        v = validate.number_list(args.line, "--line", count=6, what="coordinate [m]")
        return line_path(task, v[:3], v[3:], rotation)
    text = args.circle
    v = validate.csv_list(text, "--circle", lambda s: validate.finite_float(s, "--circle"))
    if len(v) not in (4, 7):
        raise OptionValueError("--circle", text, "must be CX,CY,CZ,R or CX,CY,CZ,R,NX,NY,NZ")
    if not v[3] > 0 or (len(v) == 7 and not any(v[4:])):
        raise OptionValueError("--circle", text, "needs a radius above 0 and a normal not zero")
    normal = v[4:] if len(v) == 7 else (0.0, 0.0, 1.0)
    return circle_path(task, v[:3], v[3], normal, rotation, pieces=64)


def table(plan: Any) -> str:
    """The printed comparison of the plan and the baselines."""
    lines = [
        "motion     survived     rate  failure tolerant  least K  completed",
    ]
    for name, r in plan.results.items():
        least = f"{float(r.k.min()):.4f}" if len(r.k) else "-"
        done = "yes" if r.completed else f"no ({r.reason} at waypoint {r.stopped_at})"
        lines.append(
            f"{name:<9} {r.survived:>5}/{len(r.failures):<5} {r.survival_rate:>7.3f}  "
            f"{'yes' if r.failure_tolerant else 'no':<16}  {least:>7}  {done}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ftrobot.planning.candidates import CandidateOptions
    from ftrobot.planning.continuation import FollowOptions
    from ftrobot.planning.path import DEFAULT_SPACING, resample
    from ftrobot.planning.plan import PlanOptions, plan_path

    from .common import announce, check_paths, load_robots, robot_file, write_json, wrote

    urdf = robot_file(args.robot)
    inputs: dict[str, Any] = {"ROBOT": urdf}
    if args.path is not None:
        inputs["--path"] = validate.input_file(args.path, "--path", "path file")
    (arm,) = load_robots([args.robot], args=args)
    check_paths(
        {"--json": args.json}, inputs, folders={"--plot": (args.plot, [f"{arm.name}_plan.png"])}
    )
    if arm.n != 7:
        raise OptionValueError("ROBOT", args.robot, f"must be a 7-joint arm; it has {arm.n} joints")
    m, deg = args.spacing or DEFAULT_SPACING
    path = resample(_path(args, arm), m, deg)
    follow = FollowOptions() if args.step is None else FollowOptions(step=args.step)
    announce(arm, args.task)
    print(
        f"{arm.name}: {args.task} path of {len(path)} waypoints (at most {m:g} m and {deg:g} deg "
        f"apart), step bound {follow.step:g} rad"
    )
    options = PlanOptions(follow=follow, candidates=CandidateOptions(seed=args.seed))
    plan = plan_path(arm, path, options)
    seconds = sum(plan.seconds.values())
    print(
        f"candidates: {sum(plan.candidates)} on {len(path)} waypoints, {plan.scored} of them "
        f"scored (the lazy scoring needs no more), {seconds:.1f} s"
    )
    print(table(plan))
    data = plan.to_json()
    if args.verify:
        from ftrobot.planning.verify import check_result

        checks = {}
        for name, r in plan.results.items():
            survived = [(f.joint, f.waypoint) for f in r.failures if f.survived]
            c = check_result(arm, path, name, r.q, survived, follow.step)
            checks[name] = c
            print(
                f"verify {name}: waypoints within {max(c.position_error, c.orientation_error):.1e} "
                f"(m, rad), largest step {c.largest_step:.4f} rad, {c.confirmed}/{c.survived} "
                "survived failures confirmed on Pinocchio"
            )
        data["checks"] = {
            name: {
                "position_error_m": c.position_error,
                "orientation_error_rad": c.orientation_error,
                "largest_step_rad": c.largest_step,
                "survived": c.survived,
                "confirmed": c.confirmed,
                "unconfirmed": [list(x) for x in c.unconfirmed],
            }
            for name, c in checks.items()
        }
    if args.plot:
        from ftrobot.plots.plan import plot_plan

        out = plot_plan(plan, Path(args.plot) / f"{arm.name}_plan.png")
        print(f"wrote {out}")
    if args.json:
        write_json(args.json, data)
        wrote(args.json)
    return 0
