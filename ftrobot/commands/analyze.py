"""``ftrobot analyze``: R_max and the Monte Carlo volumes of one arm (Tables II, III)."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot import validate

from .common import SCALE_FREE_SAMPLES, add_options, add_robot_options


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
    add_robot_options(p)
    add_options(
        p,
        samples=(100_000, "workspace samples N (default 100000; the paper uses 1000000)"),
        reach_samples=(1_000_000, "random joint vectors for R_max (default 1000000)"),
        k_min=True,
    )
    p.add_argument(
        "--gamma",
        type=validate.fraction_arg(),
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
        help="also trace the self-motion loops of every 6-D-reached sample (one per distinct IK "
        "solution): V_FT_best (some configuration on a loop of the pose has K > t) and "
        "V_FT_loop (every one on the design-point solution's loop has), 7-joint arms",
    )
    p.add_argument(
        "--loop-k",
        choices=("values", "bands"),
        default="values",
        help="with --self-motion: 'values' computes K at every point of every loop (the report's "
        "K quantiles); 'bands' only compares K with the thresholds where an extreme may cross "
        "one: the same measures in about half the self-motion time, no K quantiles",
    )
    p.add_argument(
        "--scale-free-samples",
        type=validate.count_arg(minimum=0),
        default=SCALE_FREE_SAMPLES,
        metavar="N",
        help="samples of the scale-free reading, V_FT(K_s > 0.001) with lengths over the arm's "
        f"length (default {SCALE_FREE_SAMPLES}, at most --samples; 0: none)",
    )
    add_options(p, seed="base seed (default 0)")
    add_options(p, workers="threads (default: every core)", chunk=True)
    add_options(p, store="folder for saved chunks (default results/runs/<robot>-<hash>)")
    add_options(
        p, resume=True, scheduler="run the chunks on this existing Dask scheduler (docs/cluster.md)"
    )
    add_options(
        p,
        json="write results as JSON",
        plot="write the convergence plot (Fig. 2 style) as PNG and CSV here",
        no_progress="no progress bar",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ftrobot.arm.ik import IKOptions
    from ftrobot.exceptions import InvalidOptionError
    from ftrobot.files import check_output_folder
    from ftrobot.sweep.cluster import scheduler_chunks
    from ftrobot.workspace.analysis import analyze, default_store, run_params, warm_up
    from ftrobot.workspace.options import VolumeOptions
    from ftrobot.workspace.run_store import RunStore

    from .common import (
        announce,
        check_k_min,
        check_paths,
        compile_kernels,
        load_robots,
        progress_bar,
        robot_file,
        scale_free_lines,
        scale_free_reading,
        set_workers,
        with_k_min,
        write_json,
        wrote,
    )

    urdf = robot_file(args.robot)
    if args.store is not None:
        check_output_folder(args.store)  # the folder may be made here, its parent must exist
    (arm,) = load_robots([args.robot], args=args)
    if arm.n < 7 and args.task == "pose":
        raise InvalidOptionError(
            f"{arm.name} has {arm.n} joints: a 6-D fault-tolerance measure needs at least 7 "
            "(use --task position for a 3-D positioning task)"
        )
    check_k_min(args.k_min, [arm], args.task)
    plots = [f"{arm.name}_convergence.png", f"{arm.name}_convergence.csv"]
    outputs = {"--json": args.json}
    inputs = {"ROBOT": urdf, "--store": args.store}
    folders = {"--plot": (args.plot, plots)}
    check_paths(outputs, inputs, folders=folders, stores={"--store": args.store})
    set_workers(args.workers)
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
    # The store is checked before the kernels and the progress bar start.
    params = run_params(arm, options, ik, args.reach_samples)
    store = RunStore(args.store or default_store(arm, params), params)
    if args.store is None:  # the default store: no output may be in it either
        check_paths(outputs, inputs, folders=folders, stores={"--store": store.folder})
    store.check(args.resume, arm.tool_position)
    announce(arm, args.task)  # after every check: a refusal prints one line only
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
                exact_loop_k=args.loop_k == "values",
            )
    print(result.table())
    print()
    print("Every reading of the counts (percent of the R_max sphere ± s.e.):")
    print(result.readings_table())
    scale_free = None
    if args.scale_free_samples and (arm.n >= 7 or args.task == "position"):
        length, scale_free = scale_free_reading(arm, result, options, ik, args.scale_free_samples)
        print()
        print("\n".join(scale_free_lines(result, length, scale_free)))
    print(f"chunks saved in {result.store}")
    if args.json:
        data = result.to_json()
        if scale_free is not None:
            data["scale_free"] = {"length_m": length, **scale_free.to_dict()}
        write_json(args.json, data)
        wrote(args.json)
    if args.plot:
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
            folder / plots[0],
            title=f"{arm.name}: estimates against the number of samples",
        )
        atomic_write_text(folder / plots[1], convergence_csv(points))
        print(f"wrote {png} and {folder / plots[1]}")
    return 0
