"""``ftrobot compare``: fault-tolerance profiles of several arms in one table."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot.exceptions import InvalidOptionError

from .common import add_k_min_option, add_task_option, positive_int, tool_offsets

DEFAULT_TOOL_OFFSETS = "0,0.25,0.5,0.75,1"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "compare",
        help="compare the fault tolerance of several arms (volumes, K, critical joint)",
        description=(
            "For each robot: R_max, V_r, V_6d and V_FT per threshold (Eq. 11-13, in % of the "
            "R_max sphere with 95% intervals), the distribution of K, K at its best "
            "configuration (also with lengths scaled so that R_max = 1) and the critical "
            "joint. With pa10 among the robots, also the tool-offset trend."
        ),
    )
    p.add_argument("robots", nargs="+", metavar="ROBOT", help="bundled robot names or URDF paths")
    p.add_argument(
        "--samples", type=positive_int, default=20_000, help="workspace samples (default 20000)"
    )
    p.add_argument(
        "--reach-samples",
        type=positive_int,
        default=100_000,
        help="random joint vectors for R_max (default 100000)",
    )
    p.add_argument(
        "--joint-samples",
        type=positive_int,
        default=20_000,
        help="uniform joint configurations for K and the critical joint (default 20000)",
    )
    add_k_min_option(p)
    add_task_option(p)
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument(
        "--tool-offsets",
        default=DEFAULT_TOOL_OFFSETS,
        help=f"tool offsets [m] for the pa10 trend (default {DEFAULT_TOOL_OFFSETS})",
    )
    p.add_argument(
        "--tool-offset-samples",
        type=positive_int,
        default=2000,
        help="uniform samples per tool offset (default 2000)",
    )
    p.add_argument("--json", default=None, metavar="OUT", help="write a JSON list ('-': stdout)")
    p.add_argument("--plot", default=None, metavar="DIR", help="write the PNG plots in DIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from ftrobot.arm.robots import load_robot
    from ftrobot.studies.compare import (
        check_arm,
        compare,
        format_tool_offset_trend,
        plot_comparison,
    )
    from ftrobot.workspace.options import VolumeOptions

    from .common import progress_bar, write_json

    offsets = tool_offsets(args.tool_offsets, "--tool-offsets")
    options = VolumeOptions(
        samples=args.samples,
        seed=args.seed,
        k_min=tuple(args.k_min) if args.k_min is not None else (0.2, 0.0),
        task=args.task,
        track_path=False,
    )
    seen: set[str] = set()
    for name in args.robots:
        if name in seen:
            raise InvalidOptionError(f"robot {name!r} is given more than once")
        seen.add(name)
    arms = [load_robot(name) for name in args.robots]
    for arm in arms:
        check_arm(arm, args.task)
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
            on_robot=on_robot,
        )
    finally:
        for bar in bars:
            bar.close()
    # With --json - the JSON owns stdout; the human-readable text goes to stderr.
    out = sys.stderr if args.json == "-" else sys.stdout
    print(result.table(), file=out)
    data = result.to_json()
    study = None
    if any(arm.name == "pa10" for arm in arms):
        from ftrobot.studies.tool_offset import tool_offset_study

        study = tool_offset_study(
            offsets, samples=args.tool_offset_samples, seed=args.seed, starts=3, maxiter=400
        )
        print(file=out)
        print(format_tool_offset_trend(study), file=out)
        for obj in data:
            if obj["robot"] == "pa10":
                obj["tool_offset_trend"] = study.to_dict()
    if args.json:
        write_json(args.json, data)
        if args.json != "-":
            print(f"wrote {args.json}", file=out)
    if args.plot:
        paths = plot_comparison(result, args.plot)
        if study is not None:
            from pathlib import Path

            from ftrobot.studies.tool_offset import plot_tool_offset

            paths.append(plot_tool_offset(study, Path(args.plot) / "compare_tool_offset.png"))
        print("wrote " + ", ".join(str(p) for p in paths), file=out)
    return 0
