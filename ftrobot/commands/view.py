"""``ftrobot view``: show a robot in meshcat, optionally with a locked joint and a workspace."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from typing import Any

from ftrobot.exceptions import InvalidOptionError, OptionValueError
from ftrobot.validate import MAX_ANGLE, integer_arg, number_list, port_arg

from .common import add_options, add_robot_options


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "view",
        help="show a robot in a meshcat browser viewer",
        description=(
            "Start a meshcat server (no internet needed), show ROBOT at its design pose or "
            "at --q, and keep serving until Ctrl-C. With --html, --screenshot or --no-serve, "
            "exit once the files are written. The page is served on 127.0.0.1 (this machine "
            "only) unless --host says otherwise. A busy --port moves to the next free one."
        ),
    )
    p.add_argument("robot", help="robot1, robot2, panda, xarm7, ... or a URDF path")
    add_robot_options(p)
    p.add_argument(
        "--package-dir",
        action="append",
        default=None,
        metavar="DIR",
        help="folder holding the packages of package://NAME/... mesh paths, repeatable; "
        "searched before ROS_PACKAGE_PATH and the URDF's own folder and its parents "
        "(a mesh found in none: a warning and the kinematic skeleton is drawn)",
    )
    p.add_argument(
        "--q",
        default=None,
        metavar="design|J1,J2,...",
        help="'design' or the joint angles in radians, comma separated (default: design; "
        "with --limits, the centre of the box)",
    )
    p.add_argument(
        "--lock",
        type=integer_arg(),
        default=None,
        metavar="J",
        help="mark joint J (1-based) as locked",
    )
    add_options(
        p,
        task="task for --lock: sigma after failure and self-motion (default: pose); for "
        "--limits: the task's box (default: pose if the file holds it)",
    )
    p.set_defaults(task=None)  # None: not given (--limits then takes the task the file holds)
    p.add_argument(
        "--self-motion",
        action="store_true",
        help="animate the self-motion loop through --q (tool fixed; 7-joint arms), coloured "
        "by K, with the configuration of largest K on it in magenta",
    )
    p.add_argument(
        "--best",
        action="store_true",
        help="show the configuration of largest K on the self-motion loop through --q "
        "(same tool pose; 7-joint arms)",
    )
    p.add_argument(
        "--workspace",
        default=None,
        metavar="RESULT.json",
        help="draw a workspace result (--json of analyze or failure; with --lock J and a failure "
        "result, the points still reached after joint J locks at its design angle)",
    )
    p.add_argument(
        "--plan",
        default=None,
        metavar="PLAN.json",
        help="animate a planned motion (--json of ftrobot plan), one frame a waypoint, the "
        "path drawn as a line (docs/planning.md)",
    )
    p.add_argument(
        "--plan-name",
        choices=("planned", "tracking", "k_greedy"),
        default=None,
        help="the motion of --plan to show (default: planned)",
    )
    p.add_argument(
        "--fail",
        default=None,
        metavar="J@K",
        help="with --plan: joint J (1-based) locks at waypoint K (0-based); the motion up to K, "
        "then the locked arm's continuation (the planner's) with joint J red, to where it stops",
    )
    p.add_argument(
        "--limits",
        default=None,
        metavar="LIMITS.json",
        help="show a box of artificial joint limits (--json of ftrobot limits; the --task "
        "one, default pose, else the one it holds): the arm at the box's centre, each joint's "
        "physical range (grey) and box side (green) on its axis, and the FTW points of the box "
        "on the run's fresh samples (docs/limits.md)",
    )
    add_options(
        p,
        reach_samples=(
            1_000_000,
            "with --limits: random joint vectors for R_max, as the limits run had "
            "(default 1000000)",
        ),
    )
    p.add_argument(
        "--no-points",
        action="store_true",
        help="with --limits: draw the box only, not the FTW points (which run the pre-failure "
        "analysis of the fresh samples again)",
    )
    p.add_argument("--html", default=None, metavar="OUT.html", help="write a standalone page")
    p.add_argument(
        "--screenshot", default=None, metavar="OUT.png", help="save a PNG (headless Chromium)"
    )
    p.add_argument(
        "--port", type=port_arg(), default=None, help="first web port to try (default 7000)"
    )
    p.add_argument(
        "--host",
        default=None,
        metavar="ADDRESS",
        help="address the page listens on (default 127.0.0.1, this machine only; "
        "0.0.0.0 lets anyone on the network open it)",
    )
    p.add_argument("--no-serve", action="store_true", help="exit instead of serving")
    p.add_argument("--open", action="store_true", help="open the page in a web browser")
    p.set_defaults(run=run)


def parse_q(text: str, n: int, name: str) -> list[float] | None:
    """``--q``: ``None`` for ``design``, else ``n`` comma-separated angles [rad].

    Negative angles may follow ``--q`` after a space (``--q -1.2,0.3,...``).

    Raises:
        OptionValueError: Not ``design`` nor ``n`` finite angles within
            ±:data:`~ftrobot.validate.MAX_ANGLE`, or an empty item (``1,,2``).
    """
    if text.strip().lower() == "design":
        return None
    try:
        values = number_list(text, "--q", minimum=-MAX_ANGLE, maximum=MAX_ANGLE, what="angle")
    except OptionValueError as e:
        if "empty" in e.requirement:
            raise
        raise OptionValueError(
            "--q",
            text,
            f"must be 'design' or {n} comma-separated angles in radians, each finite "
            f"and within ±{MAX_ANGLE:g}",
        ) from e
    if len(values) != n:
        raise OptionValueError(
            "--q",
            text,
            f"needs {n} joint angles for {name} (comma separated, radians), not {len(values)}",
        )
    return values


def self_motion_start(args: argparse.Namespace, arm: Any, q: Any) -> tuple[Any, Any, str | None]:
    """``--self-motion`` and ``--best``: the loop to animate (or ``None``), the q to show, and
    the line that says where ``--best`` moved it (printed once every check has passed).

    Raises:
        InvalidOptionError: Both ``--self-motion`` and ``--lock``, not a 7-joint
            arm, ``q`` outside the joint limits, or ``J`` singular at ``q``.
    """
    if not (args.self_motion or args.best):
        return None, q, None
    from ftrobot.kinematics.self_motion import maximize_k
    from ftrobot.viewer.loop_animation import trace_loop

    if args.self_motion and args.lock is not None:
        raise InvalidOptionError(
            "--self-motion moves every joint, so it cannot show a locked one; "
            "give --self-motion or --lock, not both"
        )
    loop: Any = trace_loop(arm, q)
    if not args.best:
        return loop, q, None
    best = maximize_k(arm, loop.q, loop=loop)
    line = (
        f"largest K on the self-motion loop through --q: {best.k:.4f} "
        f"(K at --q {loop.k_start:.4f}); shown at that configuration, same tool pose"
    )
    return (trace_loop(arm, best.q) if args.self_motion else None), best.q, line


def run(args: argparse.Namespace) -> int:
    from ftrobot.exceptions import ViewerError
    from ftrobot.validate import input_file
    from ftrobot.viewer import load_workspace
    from ftrobot.viewer.plan_view import parse_fail
    from ftrobot.viewer.server import check_host

    from .common import announce, check_paths, load_robots, robot_file

    urdf = robot_file(args.robot)
    inputs = {"--workspace": args.workspace, "--plan": args.plan, "--limits": args.limits}
    for option, what in (
        ("--workspace", "workspace result file"),
        ("--plan", "plan file"),
        ("--limits", "limits result file"),
    ):
        if inputs[option] is not None:
            input_file(inputs[option], option, what)
    check_exclusive(args)
    task_given, args.task = args.task is not None, args.task or "pose"
    fail = parse_fail(args.fail) if args.fail is not None else None
    outputs = {"--html": args.html, "--screenshot": args.screenshot}
    check_paths(outputs, {**inputs, "ROBOT": urdf})
    host = check_host(args.host)
    (arm,) = load_robots([args.robot], args=args)
    values = parse_q(args.q or "design", arm.n, arm.name)
    q = arm.design_q if values is None else arm.check_q(values)
    if args.lock is not None:
        arm.check_joint(args.lock)
    loop, q, moved = self_motion_start(args, arm, q)
    plan = None
    if args.plan is not None:
        from ftrobot.viewer.plan_view import load_plan, plan_frames

        plan = load_plan(args.plan, arm)
        plan_frames(arm, plan, args.plan_name or "planned", fail)  # every check, before serving
    limits = None
    if args.limits is not None:
        from ftrobot.viewer.limits_view import load_limits

        limits = load_limits(args.limits, arm, args.task if task_given else None)
        if values is None and args.q is None:
            q = limits.centre_q
    workspace = None
    if args.workspace:
        workspace = load_workspace(args.workspace, lock=args.lock)
        if workspace.robot != arm.name:
            raise ViewerError(
                f"workspace result {args.workspace} is for robot {workspace.robot!r}, "
                f"not {arm.name!r}"
            )
    announce(arm, args.task if values is None else None)  # after every check
    if moved is not None:
        print(moved)
    points = None
    if limits is not None and not args.no_points:
        from ftrobot.viewer.limits_view import ftw_points

        print(
            f"ftrobot view: measuring FTW(B*) again on the run's {limits.samples:,} fresh samples "
            f"(seed {limits.validation_seed}, {limits.task} task)",
            file=sys.stderr,
            flush=True,
        )
        points = ftw_points(arm, limits, reach_samples=args.reach_samples)
    # SIGTERM unwinds like Ctrl-C does, so the server is stopped on the way out.
    previous = signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        extras = {"plan": plan, "fail": fail, "limits": limits, "points": points}
        return _serve(args, arm, q, host, workspace, loop, extras)
    finally:
        signal.signal(signal.SIGTERM, previous)


def check_exclusive(args: argparse.Namespace) -> None:
    """``--plan`` and ``--limits`` and the options that go with them.

    Raises:
        InvalidOptionError: ``--fail`` or ``--plan-name`` without ``--plan``,
            ``--no-points`` without ``--limits``, or ``--plan`` or ``--limits``
            with each other, ``--q``, ``--lock``, ``--self-motion``, ``--best``
            or ``--workspace`` (``--limits`` takes ``--q``).
    """
    if args.plan is None:
        for option, value in (("--fail", args.fail), ("--plan-name", args.plan_name)):
            if value is not None:
                raise InvalidOptionError(f"{option} goes with --plan PLAN.json")
    if args.limits is None and args.no_points:
        raise InvalidOptionError("--no-points goes with --limits LIMITS.json")
    for option, value in (("--plan", args.plan), ("--limits", args.limits)):
        if value is None:
            continue
        others = {
            "--lock": args.lock is not None,
            "--self-motion": args.self_motion,
            "--best": args.best,
            "--workspace": args.workspace is not None,
            "--q": option == "--plan" and args.q is not None,
            "--limits": option == "--plan" and args.limits is not None,
        }
        clash = [name for name, given in others.items() if given]
        if clash:
            raise InvalidOptionError(
                f"{option} shows its own configurations; give {option} or {clash[0]}, not both"
            )


def _serve(
    args: argparse.Namespace,
    arm: Any,
    q: Any,
    host: str,
    workspace: Any,
    loop: Any,
    extras: dict[str, Any] | None = None,
) -> int:
    """Start the viewer, show what was asked for, write the files; serve unless told not to."""
    from ftrobot.viewer import ArmViewer

    extras = extras or {}
    with ArmViewer(arm, port=args.port, open_browser=args.open, host=host) as viewer:
        if viewer.port_notice:
            print(f"ftrobot view: {viewer.port_notice}", file=sys.stderr)
        if viewer.geometry_notice:
            print(f"ftrobot view: warning: {viewer.geometry_notice}", file=sys.stderr)
        viewer.show(q)
        if workspace is not None:
            viewer.show_workspace(workspace)
        if loop is not None:
            print(viewer.show_self_motion(loop=loop).message)
        if extras.get("plan") is not None:
            name = args.plan_name or "planned"
            print(viewer.show_plan(extras["plan"], name, extras.get("fail")).message)
        if extras.get("limits") is not None:
            print(viewer.show_limits(extras["limits"], q, extras.get("points")).message)
        if args.lock is not None:
            result = viewer.lock(args.lock, task=args.task)
            print(
                f"joint {result.joint} locked: post-failure sigma_min = "
                f"{result.sigma_after_failure:.4f} ({args.task} task; K = {result.k:.4f}, "
                f"critical joint {result.worst_joint})"
            )
            print(result.self_motion.message)
        print(f"meshcat viewer: {viewer.url()}")
        if args.html:
            print(f"wrote {viewer.write_html(args.html)}")
        if args.screenshot:
            print(f"wrote {viewer.screenshot(args.screenshot)}")
        if args.html or args.screenshot or args.no_serve:
            return 0
        print("serving; press Ctrl-C to stop", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            print("stopped")
    return 0
