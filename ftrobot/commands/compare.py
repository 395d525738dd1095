"""``ftrobot compare``: fault-tolerance profiles of several arms in one table."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot import validate
from ftrobot.exceptions import InvalidOptionError

from .common import add_options, add_robot_options, positive_int

DEFAULT_TOOL_OFFSETS = "0,0.25,0.5,0.75,1"

#: Default ``--scale-free-samples``: the first 5,000 of the samples (about a second an arm).
SCALE_FREE_SAMPLES = 5000

#: Largest ``--failure-angles``: one lock angle per degree of a full turn.
MAX_FAILURE_ANGLES = 360
#: Largest ``--pair-angles`` (a pair of joints then has 36 x 36 angle pairs).
MAX_PAIR_ANGLES = 36


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "compare",
        help="compare the fault tolerance of several arms (volumes, K, critical joint)",
        description=(
            "For each robot: R_max, V_r, V_6d and V_FT per threshold (Eq. 11-13, in % of the "
            "R_max sphere with 95% intervals) and beside them the scale-free V_FT(K_s > 0.001) "
            "of `ftrobot analyze` (lengths over the arm's length, on --scale-free-samples of the "
            "samples), the distribution of K, K at its best "
            "configuration (also with lengths scaled so that R_max = 1) and the critical "
            "joint; after a locked-joint failure (same samples, every joint at --failure-angles "
            "angles): the worst joint, the least retained fraction of the workspace and the "
            "guaranteed workspace; with --pair-angles N, after two locked joints (3-D task, "
            "every pair of joints at N angles each): the worst pair and the workspace "
            "guaranteed after any two failures; K at its best configuration on the design point's "
            "self-motion loop (7-joint arms), and with --self-motion V_FT_best and V_FT_loop. "
            "With pa10 among the robots, also the tool-offset trend."
        ),
    )
    p.add_argument("robots", nargs="+", metavar="ROBOT", help="bundled robot names or URDF paths")
    add_robot_options(p, several=True)
    add_options(
        p,
        samples=(20_000, "workspace samples (default 20000)"),
        reach_samples=(100_000, "random joint vectors for R_max (default 100000)"),
    )
    p.add_argument(
        "--joint-samples",
        type=positive_int,
        default=20_000,
        help="uniform joint configurations for K and the critical joint (default 20000)",
    )
    add_options(p, k_min=True, task=True, seed="base seed (default 0)")
    p.add_argument(
        "--scale-free-samples",
        type=validate.count_arg(minimum=0),
        default=SCALE_FREE_SAMPLES,
        metavar="N",
        help="samples of the scale-free row, V_FT(K_s > 0.001) with lengths over the arm's "
        f"length, as analyze's (the first N of --samples; default {SCALE_FREE_SAMPLES}, at most "
        "--samples; 0: none)",
    )
    p.add_argument(
        "--tool-offsets",
        type=validate.length_list_arg(),
        default=DEFAULT_TOOL_OFFSETS,
        help=f"tool offsets [m] for the pa10 trend (default {DEFAULT_TOOL_OFFSETS})",
    )
    p.add_argument(
        "--tool-offset-samples",
        type=positive_int,
        default=2000,
        help="uniform samples per tool offset (default 2000)",
    )
    p.add_argument(
        "--failure-angles",
        type=validate.count_arg(minimum=0, maximum=MAX_FAILURE_ANGLES),
        default=4,
        metavar="N",
        help="lock angles per joint for the post-failure columns, plus the design angle "
        "(default 4; 0: no post-failure columns)",
    )
    p.add_argument(
        "--pair-angles",
        type=validate.count_arg(minimum=0, maximum=MAX_PAIR_ANGLES),
        default=0,
        metavar="N",
        help="lock angles per joint, the design angle among them, for the two-failure rows "
        "(3-D task; every pair of joints at N x N angle pairs; default 0: none)",
    )
    p.add_argument(
        "--self-motion",
        action="store_true",
        help="also trace the self-motion loops of every 6-D-reached sample of the 7-joint "
        "arms: V_FT_best (some configuration on a loop of the pose has K > t) and V_FT_loop "
        "(every configuration on the design-point solution's loop has K > t), as "
        "'analyze --self-motion'; other arms get n/a",
    )
    add_options(
        p,
        json="write a JSON list ('-': stdout)",
        plot="write the PNG plots in DIR",
        no_progress="no progress bars",
    )
    p.set_defaults(run=run)


#: Files ``--plot DIR`` receives (the last one only with pa10 among the robots).
PLOTS = (
    "compare_k_histograms.png",
    "compare_volumes.png",
    "compare_critical_joints.png",
    "compare_tool_offset.png",
    "compare_pair_maps.png",
)


def run(args: argparse.Namespace) -> int:

    from ftrobot.plots.compare import plot_comparison
    from ftrobot.studies.compare import compare
    from ftrobot.studies.tool_offset_report import format_tool_offset_trend
    from ftrobot.workspace.options import VolumeOptions

    from .common import (
        announce,
        check_k_min,
        check_paths,
        floor_warning,
        load_robots,
        progress_bar,
        robot_file,
        scale_free_warning,
        with_k_min,
        write_json,
        wrote,
    )

    offsets = tuple(args.tool_offsets)
    seen: set[str] = set()
    for name in args.robots:
        if name in seen:
            raise InvalidOptionError(f"robot {name!r} is given more than once")
        seen.add(name)
    inputs = {f"ROBOT {name}": robot_file(name) for name in args.robots}
    check_paths({"--json": args.json}, inputs, folders={"--plot": (args.plot, PLOTS)})
    base = VolumeOptions(
        samples=args.samples,
        seed=args.seed,
        task=args.task,
        track_path=False,
        self_motion=args.self_motion,
    )
    options = with_k_min(base, args)
    arms = load_robots(args.robots, args=args, files_only=True)
    check_k_min(args.k_min, arms, args.task)
    from ftrobot.studies.profile import check_arm

    for arm in arms:  # every arm checked before any is announced: a refusal is one line
        check_arm(arm, args.task)
    for arm in arms:
        announce(arm, args.task)
    bars: list[Any] = []

    def on_robot(name: str) -> Any:
        for bar in bars:
            bar.close()
        bars[:] = [progress_bar(args.samples, f"{name} samples", disable=args.no_progress)]
        return bars[0].update

    try:
        result = compare(
            arms,
            options,
            reach_samples=args.reach_samples,
            joint_samples=args.joint_samples,
            failure_angles=args.failure_angles,
            pair_angles=args.pair_angles,
            on_robot=on_robot,
            on_checked=lambda: _compile(arms, options),
        )
    finally:
        for bar in bars:
            bar.close()
    if args.scale_free_samples:
        result = with_scale_free(result, arms, args.scale_free_samples)
    # With --json - the JSON owns stdout; the human-readable text goes to stderr.
    print(result.table())
    for i, profile in enumerate(result.profiles):
        if result.scale_free:
            warning = scale_free_warning(profile.analysis, result.scale_free[i].estimate)
        else:
            warning = floor_warning(profile.analysis)
        if warning:
            print(warning)
    data = result.to_json()
    study = None
    if any(arm.name == "pa10" for arm in arms):
        from ftrobot.studies.tool_offset import tool_offset_study

        study = tool_offset_study(
            offsets, samples=args.tool_offset_samples, seed=args.seed, starts=3, maxiter=400
        )
        print()
        print(format_tool_offset_trend(study))
        for obj in data:
            if obj["robot"] == "pa10":
                obj["tool_offset_trend"] = study.to_dict()
    if args.json:
        write_json(args.json, data)
        wrote(args.json)
    if args.plot:
        paths = plot_comparison(result, args.plot)
        if study is not None:
            from pathlib import Path

            from ftrobot.plots.tool_offset import plot_tool_offset

            paths.append(plot_tool_offset(study, Path(args.plot) / PLOTS[3]))
        if result.pairs:
            from pathlib import Path

            from ftrobot.plots.failure import plot_pair_maps

            paths.append(plot_pair_maps(list(result.pairs), Path(args.plot) / PLOTS[4]))
        print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def with_scale_free(result: Any, arms: Any, samples: int) -> Any:
    """``result`` with each arm's scale-free reading (:func:`.common.scale_free_reading`).

    The reading of ``ftrobot analyze``, on the first ``samples`` samples of each
    arm's own analysis (same seed, its R_max scaled, the default IK options
    the profile ran with).
    """
    from dataclasses import replace

    from ftrobot.arm.ik import IKOptions
    from ftrobot.studies.compare import ScaleFree

    from .common import scale_free_reading

    readings = []
    for arm, profile in zip(arms, result.profiles, strict=True):
        analysis = profile.analysis
        length, estimate = scale_free_reading(arm, analysis, analysis.options, IKOptions(), samples)
        readings.append(ScaleFree(length, estimate))
    return replace(result, scale_free=tuple(readings))


def _compile(arms: Any, options: Any) -> None:
    """Compile the kernels (with the notice on a cold cache) before the progress bars start."""
    from .common import compile_kernels

    compile_kernels(lambda: _warm_up(arms, options))


def _warm_up(arms: Any, options: Any) -> None:
    """The kernels of :func:`ftrobot.studies.compare.compare` on one sample each.

    The self-motion kernels compile on the first arm that has a loop (7 joints).
    """
    from dataclasses import replace

    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.kinematics.self_motion import trace_self_motion
    from ftrobot.studies.compare import no_loop_reason
    from ftrobot.workspace.analysis import warm_up

    arm = arms[0]
    looped = [a for a in arms if not no_loop_reason(a, options.task)]
    warm_up(arm, replace(options, self_motion=options.self_motion and arm in looped[:1]))
    if looped:
        if options.self_motion and looped[0] is not arm:
            warm_up(looped[0], options)
        trace_self_motion(looped[0], looped[0].design_q)
    BatchEngine(arm).fault_tolerance(arm.design_q[None, :], options.task)
