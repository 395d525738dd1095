"""``ftrobot tool-offset``: K and the elbow-lock sigma of the PA-10-like arm vs tool offset."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot import validate

from .common import add_options

#: Largest ``--starts`` and ``--maxiter``: refinements per offset and task, iterations of each.
MAX_STARTS = 1000
MAX_ITERATIONS = 10**6


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "tool-offset",
        help="PA-10-like arm: K and the elbow-lock sigma against the tool offset",
        description=(
            "For the PA-10-like arm and tool offsets along joint 7's axis, print K (Eq. 3) "
            "and the minimum singular value with the elbow (joint 4) locked, over uniform "
            "samples and at the best configuration found, in the 6-D and the 3-D "
            "positioning task, next to the Eq. (4) optimum sigma_1 sqrt((n-m)/n)."
        ),
    )
    p.add_argument(
        "--offsets",
        type=validate.length_list_arg(),
        default=None,
        help="comma-separated tool offsets [m] (default: 0,0.1,...,1)",
    )
    add_options(
        p, samples=(20_000, "uniform samples (default 20000)"), seed="sampler seed (default 0)"
    )
    p.add_argument(
        "--starts",
        type=validate.count_arg(maximum=MAX_STARTS),
        default=5,
        help="best samples refined by Nelder-Mead per offset and task (default 5)",
    )
    p.add_argument(
        "--maxiter",
        type=validate.count_arg(maximum=MAX_ITERATIONS),
        default=600,
        help="Nelder-Mead iterations per start (default 600)",
    )
    add_options(
        p,
        plot="write tool_offset.png in DIR",
        json="write the study as JSON ('-')",
        csv="write the table as CSV",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from ftrobot.plots.tool_offset import plot_tool_offset
    from ftrobot.studies.tool_offset import DEFAULT_OFFSETS, tool_offset_study

    from .common import check_paths, write_json, write_text, wrote

    offsets = tuple(args.offsets) if args.offsets is not None else DEFAULT_OFFSETS
    check_paths(
        {"--json": args.json, "--csv": args.csv},
        folders={"--plot": (args.plot, ["tool_offset.png"])},
    )
    with tqdm(total=len(offsets), desc="tool offsets", unit="offset", leave=False) as bar:
        study = tool_offset_study(
            offsets,
            samples=args.samples,
            seed=args.seed,
            starts=args.starts,
            maxiter=args.maxiter,
            on_offset=lambda _offset: bar.update(1),
        )
    print(study.format())
    if args.plot:
        path = plot_tool_offset(study, Path(args.plot) / "tool_offset.png")
        print(f"wrote {path}")
    if args.csv:
        write_text(args.csv, study.to_csv())
        wrote(args.csv)
    if args.json:
        write_json(args.json, study.to_dict())
    return 0
