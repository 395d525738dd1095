"""``ftrobot analyze``: R_max and the Monte Carlo volumes of one arm (Tables II, III)."""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_options, k_threshold, positive_int


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "analyze",
        help="maximum reach and Monte Carlo 3-D / 6-D / fault-tolerant volumes",
        description=(
            "R_max (Section III-D), then V_r (Eq. 11), V_6d (Eq. 12) and V_FT (Eq. 13) by "
            "Monte Carlo, in Table II's layout with binomial standard errors and 95% "
            "(Clopper-Pearson) intervals."
        ),
    )
    p.add_argument("robot", help="bundled robot name (see `ftrobot robots`) or a URDF path")
    p.add_argument("--tip", default=None, help="tip frame (default: the robot's own)")
    add_options(
        p,
        samples=(100_000, "workspace samples N (default 100000; the paper uses 1000000)"),
        reach_samples=(1_000_000, "random joint vectors for R_max (default 1000000)"),
        k_min=True,
    )
    p.add_argument(
        "--gamma",
        type=k_threshold,
        action="append",
        default=None,
        help="threshold as a fraction of K at the design point, repeatable",
    )
    add_options(
        p,
        task=True,
        restarts=(
            10,
            "extra IK attempts after the design point (default 10: V_6d changes by less "
            "than 0.5 points of the R_max sphere beyond it)",
        ),
    )
    p.add_argument(
        "--track-path",
        action="store_true",
        help="watch K along each design-point IK path (the 'path' reading; slower)",
    )
    p.add_argument(
        "--no-wrist-test",
        action="store_true",
        help="run pose IK even where the wrist test proves a pose unreachable (same numbers, "
        "slower; for checking)",
    )
    p.add_argument(
        "--self-motion",
        action="store_true",
        help="also trace the self-motion loop of every 6-D-reached sample: V_FT_best (some "
        "configuration on the loop has K > t) and V_FT_loop (every one has), 7-joint arms",
    )
    add_options(p, seed="base seed (default 0)")
    p.add_argument("--workers", type=int, default=None, help="threads (default: every core)")
    p.add_argument("--chunk", type=positive_int, default=16384, help="samples per saved chunk")
    add_options(p, store="folder for saved chunks (default results/runs/<robot>-<hash>)")
    p.add_argument("--resume", action="store_true", help="continue from saved chunks")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run the chunks on this existing Dask scheduler (docs/cluster.md)",
    )
    add_options(
        p,
        json="write results as JSON",
        plot="write the convergence plot (Fig. 2 style) as PNG and CSV here",
        no_progress="no progress bar",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ftrobot.arm.ik import IKOptions
    from ftrobot.arm.robots import load_robot
    from ftrobot.exceptions import InvalidOptionError
    from ftrobot.sweep.cluster import scheduler_chunks
    from ftrobot.workspace.analysis import analyze, warm_up
    from ftrobot.workspace.options import VolumeOptions

    from .common import compile_kernels, progress_bar, set_workers, with_k_min, write_json

    if args.restarts < 0:
        raise InvalidOptionError(f"--restarts must be >= 0, got {args.restarts}")
    set_workers(args.workers)
    arm = load_robot(args.robot, args.tip)
    if arm.n < 7 and args.task == "pose":
        raise InvalidOptionError(
            f"{arm.name} has {arm.n} joints: a 6-D fault-tolerance measure needs at least 7 "
            "(use --task position for a 3-D positioning task)"
        )
    base = VolumeOptions(
        samples=args.samples,
        seed=args.seed,
        restarts=args.restarts,
        gamma=tuple(args.gamma or ()),
        task=args.task,
        chunk=args.chunk,
        track_path=args.track_path,
        wrist_test=not args.no_wrist_test,
        self_motion=args.self_motion,
    )
    options = with_k_min(base, args)
    ik = IKOptions()
    if args.self_motion and arm.n != 7:
        raise InvalidOptionError(
            f"{arm.name} has {arm.n} joints: --self-motion needs one degree of redundancy in "
            "the 6-D task (7 joints)"
        )
    with scheduler_chunks(args.scheduler):  # an unreachable scheduler fails here, in 5 s
        compile_kernels(lambda: warm_up(arm, options, ik))
        with progress_bar(args.samples, "samples", disable=args.no_progress) as bar:
            result = analyze(
                arm,
                options,
                reach_samples=args.reach_samples,
                ik=ik,
                store=args.store or True,
                resume=args.resume,
                progress=bar.update,
            )
    print(result.table())
    print()
    print("Every reading of the counts (percent of the R_max sphere ± s.e.):")
    print(result.readings_table())
    print(f"chunks saved in {result.store}")
    if args.json:
        write_json(args.json, result.to_json())
        print(f"wrote {args.json}")
    if args.plot:
        from pathlib import Path

        from ftrobot.files import atomic_write_text
        from ftrobot.plots.convergence import plot_convergence
        from ftrobot.workspace.convergence import convergence, convergence_csv

        points = convergence(result.results, result.r_max, options, result.thresholds)
        if result.self_motion is not None:
            from ftrobot.workspace.self_motion_volumes import self_motion_convergence

            points += self_motion_convergence(
                result.self_motion.loops, result.r_max, options, result.thresholds
            )
        folder = Path(args.plot)
        png = plot_convergence(
            points,
            folder / f"{arm.name}_convergence.png",
            title=f"{arm.name}: estimates against the number of samples",
        )
        atomic_write_text(folder / f"{arm.name}_convergence.csv", convergence_csv(points))
        print(f"wrote {png} and {folder / f'{arm.name}_convergence.csv'}")
    return 0
