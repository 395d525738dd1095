"""``ftrobot self-motion``: trace the self-motion loop through a configuration of a 7-joint arm."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot import validate
from ftrobot.exceptions import InvalidOptionError, OptionValueError

from .common import add_robot_options

#: The tracer's default largest step [rad], shown in the help; a test checks
#: that it equals ``TraceOptions().step`` (not imported here: it loads numba).
_DEFAULT_STEP_TEXT = "0.1"


def positive_step(value: object, name: str = "--step") -> float:
    """A largest tracer step [rad]: a finite number above 0.

    Raises:
        OptionValueError: Not a finite number, or not above 0.
    """
    want = "must be a finite number of radians above 0"
    try:
        step = validate.finite_float(value, name)
    except OptionValueError:
        raise OptionValueError(name, value, want) from None
    if not step > 0.0:
        raise OptionValueError(name, value, want)
    return step


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "self-motion",
        help="trace the self-motion loop through a configuration (K along it)",
        description=(
            "Hold the tool pose of ROBOT at --q and follow the one-dimensional self-motion "
            "of a 7-joint arm (n = m + 1) by predictor-corrector continuation until the loop "
            "closes, both directions end at joint limits, or J loses rank. Print K (Eq. 3) "
            "at the start, its least and largest values, the K = 0 crossings, the range each "
            "joint sweeps and the loop's size (sum of the ranges / (n 2 pi))."
        ),
    )
    p.add_argument("robot", help="robot1, robot2, pa10, panda, xarm7, ... or a URDF path")
    add_robot_options(p)
    p.add_argument(
        "--q",
        default="design",
        metavar="design|J1,...,J7",
        help="'design' or the joint angles in radians, comma separated; write --q=-1.2,... "
        "when the first is negative (default: design)",
    )
    p.add_argument(
        "--step",
        type=validate.as_argtype(positive_step, "step"),
        default=None,
        metavar="RAD",
        help=f"largest arc-length step in joint space [rad] (default {_DEFAULT_STEP_TEXT})",
    )
    p.add_argument("--json", default=None, metavar="OUT", help="write the loop as JSON ('-')")
    p.add_argument("--plot", default=None, metavar="DIR", help="write DIR/ROBOT_self_motion.png")
    p.set_defaults(run=run)


def _vector(values: Any) -> str:
    return "(" + ", ".join(f"{v:.4f}" for v in values) + ")"


def summary_table(loop: Any, best_k: float) -> str:
    """The printed summary of a :class:`~ftrobot.kinematics.self_motion.SelfMotionLoop`."""
    n = len(loop.q)
    state = "closed loop" if loop.closed else f"not closed ({', '.join(loop.ends)})"
    k_min = (
        f"0 (K passes through 0 at {loop.k_zero_crossings} sign changes of a det(^f J))"
        if loop.k_zero_crossings
        else f"{loop.k_min:.4f} (no K = 0 crossing)"
    )
    lines = [
        f"{loop.robot}: self-motion through q = {_vector(loop.q)} rad",
        f"{state}, stop reason {loop.stop_reason}: length {loop.length:.4f} rad in "
        f"{loop.steps} steps ({loop.rejected_steps} rejected and retried shorter)",
        f"K (Eq. 3): start {loop.k_start:.4f}, least {k_min}",
        f"           largest {best_k:.4f} (refined between the traced points; "
        f"{float(loop.k.max()):.4f} at a traced one)",
        f"size {loop.size:.4f} (sum of the joint ranges / ({n} x 2 pi))",
        "",
        "joint  range [rad]  q at least K [rad]  q at largest K [rad]",
    ]
    for f in range(n):
        lines.append(
            f"{f + 1:>5}  {loop.joint_ranges[f]:>11.4f}  {loop.q_k_min[f]:>18.4f}  "
            f"{loop.q_k_max[f]:>20.4f}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.kinematics.self_motion import maximize_k, trace_self_motion

    from .common import announce, check_paths, load_robots, robot_file, write_json, wrote
    from .view import parse_q

    urdf = robot_file(args.robot)
    (arm,) = load_robots([args.robot], args=args)
    plots = {"--plot": (args.plot, [f"{arm.name}_self_motion.png"])}
    check_paths({"--json": args.json}, {"ROBOT": urdf}, folders=plots)
    values = parse_q(args.q, arm.n, arm.name)
    q = arm.design_q if values is None else values
    engine = BatchEngine(arm)
    loop = trace_self_motion(engine, q, args.step)
    if loop.stop_reason == "singular_start":
        raise InvalidOptionError(
            f"{arm.name} is singular at q = {_vector(loop.q)} (J has lost rank): its "
            "self-motion is not one curve there; start from a nearby configuration "
            f"(--q J1,..,J{arm.n}, or --design-q)"
        )
    announce(arm, "pose" if values is None else None)  # after every check, the start's too
    best = maximize_k(engine, loop.q, args.step, loop=loop)
    print(summary_table(loop, best.k))
    from ftrobot.arm.scale import characteristic_length, scale_free_k

    print(
        f"scale-free K_s (lengths over L = {characteristic_length(arm):.4g} m, the chain's "
        f"length): start {scale_free_k(arm, loop.q):.4g}, at the refined best "
        f"{scale_free_k(arm, best.q):.4g}"
    )
    if args.plot:
        from ftrobot.plots.self_motion import plot_self_motion

        path = plot_self_motion(loop, Path(args.plot) / f"{arm.name}_self_motion.png")
        print(f"wrote {path}")
    if args.json:
        write_json(args.json, loop.to_json())
        wrote(args.json)
    return 0
