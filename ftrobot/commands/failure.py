"""``ftrobot failure``: the post-failure workspace of every joint locked at every angle."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ftrobot import validate
from ftrobot.exceptions import InvalidOptionError

from .common import add_options, add_robot_options, positive_int

#: The choices of ``--method``: :data:`ftrobot.failure.loops.METHODS` (a test
#: says so), spelled here so that building the parser imports no kernel.
METHOD_CHOICES = ("ik", "loops", "union")


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "failure",
        help="post-failure workspaces: each joint locked at each angle",
        description=(
            "For every joint f and lock angle theta (default: 12 angles evenly over the joint's "
            "range plus its design-point angle), the Monte Carlo V_r and V_6d of the arm with "
            "joint f locked at theta, over the same samples as `ftrobot analyze` with the same "
            "seed, the retained fraction of the pre-failure workspace (binomial, 95% "
            "Clopper-Pearson interval), per joint the least / mean / largest retained fraction, "
            "and the guaranteed workspace reached after any single failure of the grid. With "
            "--method loops the pose task comes from the self-motion loops of the pre-failure "
            "run instead (7-joint arms), with each joint's least retained fraction over its "
            "whole range. With --method union a sample counts as retained when either method "
            "retains it (both run; the tightest lower bound of the two), with what each "
            "method contributes per lock. With --failures 2, every pair of joints locked at "
            "every pair of angles of their grids (default 7 angles a joint, the design angle "
            "among them) in the 3-D task: per pair the least / mean / largest retained fraction "
            "and the worst angle pair, the worst pair, and the workspace guaranteed after any "
            "two failures of the grid."
        ),
    )
    p.add_argument("robot", help="bundled robot name (see `ftrobot robots`) or a URDF path")
    add_robot_options(p)
    p.add_argument(
        "--joints",
        default=None,
        metavar="J1,J2,...",
        help="failed joints, 1-based, comma separated (default: every joint)",
    )
    p.add_argument(
        "--failures",
        type=validate.count_arg(minimum=1, maximum=2),
        default=1,
        metavar="{1,2}",
        help="locked joints at once: 1 (default) or 2 (every pair of joints, 3-D task only)",
    )
    p.add_argument(
        "--pairs",
        default=None,
        metavar="F-G,...",
        help="with --failures 2: these pairs of joints only, 1-based (default: every pair of "
        "--joints)",
    )
    angles = p.add_mutually_exclusive_group()
    angles.add_argument(
        "--angles",
        type=positive_int,
        default=None,
        metavar="N",
        help="lock angles per joint, evenly over its range, plus its design angle (default 12); "
        "with --failures 2, N angles a joint with the design angle among them (default 7)",
    )
    angles.add_argument(
        "--angle",
        type=float,
        action="append",
        default=None,
        metavar="DEG",
        help="lock every joint at this angle [deg] instead, repeatable",
    )
    p.add_argument(
        "--task",
        dest="failure_task",
        choices=("position", "pose", "both"),
        default="both",
        help="V_r (position), V_6d (pose) or both (default)",
    )
    p.add_argument(
        "--method",
        choices=METHOD_CHOICES,
        default="ik",
        help="pose task by the locked arm's IK per lock (ik, default), from the pre-failure "
        "self-motion loops, every lock angle at once (loops: 7-joint arms; the position task "
        "stays by IK), or retained by either (union: both methods, 7-joint arms)",
    )
    add_options(
        p,
        samples=(20_000, "workspace samples N (default 20000)"),
        reach_samples=(1_000_000, "random joint vectors for R_max (default 1000000)"),
        restarts=(10, "extra IK attempts after the design point (default 10)"),
        seed="base seed (default 0), as for analyze",
    )
    add_options(p, workers="threads (default: every core)", chunk=True)
    add_options(p, store="folder for saved chunks (default results/failure/<robot>-<hash>)")
    add_options(
        p, resume=True, scheduler="run the chunks on this existing Dask scheduler (docs/cluster.md)"
    )
    add_options(
        p,
        json="write results as JSON",
        plot="write the failure map and slice (PNG) here",
        no_progress="no progress bar",
    )
    p.set_defaults(run=run)


def parse_joints(text: str | None, n: int) -> tuple[int, ...] | None:
    """``--joints 1,4,7`` -> ``(1, 4, 7)``; ``None`` stays ``None`` (every joint).

    Raises:
        OptionValueError: Empty, an empty item (``1,,2``), not whole numbers
            in ``1..n``, or a joint listed twice.
    """
    if text is None:
        return None
    return validate.joint_list(text, "--joints", n)


def parse_pairs(text: str | None, n: int) -> tuple[tuple[int, int], ...] | None:
    """``--pairs 4-6,2-4`` -> ``((4, 6), (2, 4))``; ``None`` stays ``None`` (every pair).

    Raises:
        OptionValueError: Empty, an item not two joints ``F-G`` in ``1..n``, a pair
            with the same joint twice, or a pair given twice.
    """
    from ftrobot.exceptions import OptionValueError

    if text is None:
        return None

    def item(part: str) -> tuple[int, int]:
        ends = part.split("-")
        if len(ends) != 2:
            raise OptionValueError(
                "--pairs", text, f"must be pairs of joints F-G (like 4-6,2-4); got {part!r}"
            )
        f, g = (validate.joint(x.strip(), n, "--pairs") for x in ends)
        if f == g:
            raise OptionValueError(
                "--pairs", text, f"pair {part!r} locks joint {f} twice; a pair is two joints"
            )
        return (f, g)

    pairs = tuple(validate.csv_list(text, "--pairs", item, what="pair of joints"))
    keys = [tuple(sorted(p)) for p in pairs]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise OptionValueError(
            "--pairs", text, f"lists the pair {twice[0][0]}-{twice[0][1]} twice; give it once"
        )
    return pairs


#: The file in a ``ftrobot failure`` store that says which ``--method`` made it.
METHOD_FILE = "method.json"  # ftrobot.failure.grid.METHOD_FILE (a test says so)


def check_store_method(store: Any, method: str) -> None:
    """Refuse a store made with another ``--method`` (nothing in it is touched).

    A store without :data:`METHOD_FILE` was made by the IK method if it holds
    lock folders (the method before the option existed).

    Raises:
        StoreError: The store was made with another method, or its method file is corrupt.
    """
    import json
    from pathlib import Path

    from ftrobot.exceptions import StoreError
    from ftrobot.failure.grid import check_failure_store

    folder = Path(store)
    check_failure_store(folder)  # another command's store, or other files: refused
    marker = folder / METHOD_FILE
    if marker.is_file():
        try:
            made = json.loads(marker.read_text())["method"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise StoreError(
                f"{marker} is not a failure store's method file; give another --store"
            ) from e
    elif method != "ik" and folder.is_dir() and any(folder.glob("lock*")):
        made = "ik"
    else:
        return
    if made != method:
        raise StoreError(
            f"the store {folder} was made with --method {made}; use --method {made} or "
            "another --store"
        )


def _write_method(store: Any, method: str) -> None:
    from pathlib import Path

    from ftrobot.files import atomic_write_json

    marker = Path(store) / METHOD_FILE
    if not marker.exists():
        atomic_write_json(marker, {"method": method})


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace
    from pathlib import Path

    from ftrobot.arm.ik import IKOptions
    from ftrobot.failure.grid import FailureOptions, failure_analysis
    from ftrobot.failure.loops import (
        check_loop_arm,
        check_loops,
        loop_failure,
        with_position,
    )
    from ftrobot.failure.union import union_failure
    from ftrobot.files import check_output_folder
    from ftrobot.sweep.cluster import scheduler_chunks
    from ftrobot.workspace.analysis import analyze, run_params, warm_up
    from ftrobot.workspace.options import VolumeOptions
    from ftrobot.workspace.run_store import params_digest

    from .common import (
        announce,
        check_paths,
        compile_kernels,
        load_robots,
        progress_bar,
        robot_file,
        set_workers,
        write_json,
        wrote,
    )

    if args.restarts < 0:
        raise InvalidOptionError(f"--restarts must be >= 0, got {args.restarts}")
    set_workers(args.workers)
    (arm,) = load_robots([args.robot], args=args)
    loops = args.method in ("loops", "union")  # the pre-failure run traces its loops
    union = args.method == "union"
    both = args.failure_task == "both"
    tasks: tuple[Any, ...] = ("position", "pose") if both else (args.failure_task,)
    if loops:
        check_loop_arm(arm)
        if "pose" not in tasks:
            raise InvalidOptionError(
                f"--method {args.method} gives the pose task (V_6d); with --task position "
                "use --method ik"
            )
    two = args.failures == 2
    pair_opts = None
    if two:
        from ftrobot.failure.pairs import DEFAULT_PAIR_ANGLE_COUNT, PairOptions, pair_count

        if args.method != "ik":
            raise InvalidOptionError(
                f"--failures 2 runs the locked arms' IK; --method {args.method} is for one failure"
            )
        if "position" not in tasks:
            raise InvalidOptionError(
                "--failures 2 is the 3-D positioning task (two locks leave 5 joints for the 6 "
                "pose coordinates); give --task position or both"
            )
        if args.pairs is not None and args.joints is not None:
            raise InvalidOptionError("give --pairs or --joints, not both")
        pair_opts = PairOptions(
            joints=parse_joints(args.joints, arm.n),
            pairs=parse_pairs(args.pairs, arm.n),
            angle_count=args.angles if args.angles is not None else DEFAULT_PAIR_ANGLE_COUNT,
            angles=None if args.angle is None else tuple(math.radians(a) for a in args.angle),
            single_tasks=tasks,
        )
        failure = pair_opts.single(arm)
    else:
        if args.pairs is not None:
            raise InvalidOptionError("--pairs needs --failures 2")
        failure = FailureOptions(
            joints=parse_joints(args.joints, arm.n),
            angle_count=args.angles if args.angles is not None else 12,
            angles=None if args.angle is None else tuple(math.radians(a) for a in args.angle),
            tasks=tasks,
        )
    grid = failure.grid(arm)  # bad joints and angles fail here, before any work
    plots = [f"{arm.name}_failure_map.png", f"{arm.name}_failure_slice.png"]
    if two:
        plots.append(f"{arm.name}_pair_map.png")
    inputs = {"ROBOT": robot_file(args.robot), "--store": args.store}
    options = VolumeOptions(
        samples=args.samples,
        seed=args.seed,
        restarts=args.restarts,
        chunk=args.chunk,
        task="pose" if arm.n >= 7 else "position",  # K of the pre-failure table only
        self_motion=loops,
    )
    ik = IKOptions()
    digest = params_digest(run_params(arm, options, ik, args.reach_samples))
    name = f"{arm.name}-{args.method}-{digest}" if loops else f"{arm.name}-{digest}"
    default_folder = Path("results") / "failure" / name
    # Every output before any work, and none inside the store (given or default).
    check_paths(
        {"--json": args.json},
        inputs,
        folders={"--plot": (args.plot, plots)},
        stores={"--store": args.store or default_folder},
    )
    if args.store is not None:
        check_output_folder(args.store)  # the folder may be made here, its parent must exist
    check_store_method(args.store or default_folder, args.method)
    announce(arm, "pose" if arm.n >= 7 else "position")  # after every check
    store = args.store
    by_ik = tasks if not loops or union else tuple(t for t in tasks if t == "position")
    total = args.samples * (len(grid) * bool(by_ik) + 1)
    if pair_opts is not None:
        total += args.samples * pair_count(arm, pair_opts)
    with scheduler_chunks(args.scheduler):  # an unreachable scheduler fails here, in 5 s
        if store is None:  # made once the scheduler answered: a refused run writes nothing
            from ftrobot.files import make_folder

            store = make_folder(default_folder, make_parents=True)
        # the locked arms run the same kernels, on chains of the same types
        compile_kernels(lambda: warm_up(arm, options, ik))
        with progress_bar(total, "samples", disable=args.no_progress) as bar:

            def on_lock(lock: Any) -> None:
                bar.set_description(f"joint {lock.joint} at {math.degrees(lock.angle):.1f} deg")

            from ftrobot.files import make_folder

            store = make_folder(store)
            _write_method(store, args.method)
            pre = None
            if loops:
                bar.set_description("pre-failure run and its self-motion loops")
                pre = analyze(
                    arm,
                    options,
                    reach_samples=args.reach_samples,
                    ik=ik,
                    store=store / "pre",
                    resume=args.resume,
                    progress=bar.update,
                    exact_loop_k=False,  # the loop method reads the joint intervals, not K
                )
                check_loops(arm, pre)
            position = None
            pairs_result = None
            if pair_opts is not None:
                from ftrobot.failure.pairs import two_failure_analysis

                def on_pair(first: Any, second: Any) -> None:
                    bar.set_description(
                        f"joints {first.joint}, {second.joint} at "
                        f"{math.degrees(first.angle):.1f}, {math.degrees(second.angle):.1f} deg"
                    )

                pairs_result = two_failure_analysis(
                    arm,
                    options,
                    pair_opts,
                    reach_samples=args.reach_samples,
                    ik=ik,
                    store=store,
                    resume=args.resume,
                    progress=bar.update,
                    on_lock=on_lock,
                    on_pair=on_pair,
                )
                position = pairs_result.single
            elif by_ik:
                position = failure_analysis(
                    arm,
                    options,
                    replace(failure, tasks=by_ik),
                    reach_samples=args.reach_samples,
                    ik=ik,
                    store=store,
                    resume=args.resume,
                    progress=bar.update,
                    on_lock=on_lock,
                    pre=pre,
                )
    if union:
        assert pre is not None and position is not None
        union_result = union_failure(loop_failure(arm, pre, failure), position)
        result = union_result.result
        table = union_result.table()
        data = union_result.to_json() if args.json else {}
    elif pre is not None:
        loop_result = loop_failure(arm, pre, failure)
        if position is not None:
            loop_result = with_position(loop_result, position)
        result = loop_result.result
        table = loop_result.table()
        data = loop_result.to_json() if args.json else {}
    elif pairs_result is not None:
        result = pairs_result.single
        table = pairs_result.table()
        data = {**pairs_result.to_json(), "methods": {t: "ik" for t in tasks}} if args.json else {}
    else:
        assert position is not None
        result = position
        table = result.table()
        data = {**result.to_json(), "methods": {t: "ik" for t in tasks}} if args.json else {}
    print(table)
    print(f"chunks saved in {store}")
    if args.json:
        write_json(args.json, data)
        wrote(args.json)
    if args.plot:
        from ftrobot.plots.failure import plot_failure_map, plot_failure_slice

        paths = [
            plot_failure_map(result, f"{args.plot}/{arm.name}_failure_map.png"),
            plot_failure_slice(result, f"{args.plot}/{arm.name}_failure_slice.png"),
        ]
        if pairs_result is not None:
            from ftrobot.plots.failure import plot_pair_map

            paths.append(plot_pair_map(pairs_result, f"{args.plot}/{arm.name}_pair_map.png"))
        print("wrote " + ", ".join(str(p) for p in paths))
    return 0
