"""``ftrobot limits``: artificial joint limits that maximise the failure-tolerant workspace."""

from __future__ import annotations

import argparse
import contextlib
import math
from collections.abc import Iterator
from typing import Any

from ftrobot import validate
from ftrobot.exceptions import InvalidOptionError

from .common import add_options, add_robot_options
from .sweep import MAX_TOP

#: ``--task`` choices.
TASK_CHOICES = ("position", "pose", "both")


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "limits",
        help="artificial joint limits that maximise the failure-tolerant workspace",
        description=(
            "Search a box of artificial joint limits B (per joint [a_f, b_f] inside the physical "
            "limits, any arc for a full-turn joint) that maximises the failure-tolerant "
            "workspace FTW(B): what the arm reaches with q in B before a failure and still "
            "reaches after joint f locks at any angle of [a_f, b_f], its other joints in their "
            "physical ranges. 6-D task from the self-motion loops (every lock angle of the "
            "box), 3-D task from the locked arm's IK on a lock grid. The search runs on one "
            "sample set; W and FTW of the physical limits, of the best box, of each start's "
            "box and of the trade-off boxes are measured on fresh samples of another seed "
            "(docs/limits.md)."
        ),
    )
    p.add_argument(
        "robot",
        nargs="?",
        default=None,
        help="bundled robot name (see `ftrobot robots`) or a URDF path (not with --front)",
    )
    add_robot_options(p)
    p.add_argument(
        "--task",
        dest="limits_task",
        choices=TASK_CHOICES,
        default=None,
        help="FTW in positions (3-D), poses (6-D, 7-joint arms) or both (default; with "
        "--front: pose)",
    )
    add_options(
        p,
        samples=(20_000, "workspace samples N per sample set (default 20000)"),
        reach_samples=(1_000_000, "random joint vectors for R_max (default 1000000)"),
        restarts=(10, "extra IK attempts after the design point (default 10), as for analyze"),
        seed="seed of the search's samples (default 0)",
    )
    p.add_argument(
        "--validation-seed",
        type=validate.seed_arg(),
        default=None,
        metavar="S",
        help="seed of the fresh samples every number is measured on (default: --seed + 1)",
    )
    p.add_argument(
        "--starts",
        type=validate.count_arg(minimum=1, maximum=64),
        default=4,
        metavar="R",
        help="starts of the search (default 4): the physical limits, a box about the design "
        "point, then random boxes",
    )
    p.add_argument(
        "--failures",
        type=validate.count_arg(minimum=1, maximum=2),
        default=1,
        metavar="{1,2}",
        help="1 (default), or 2 with --task position: the search maximises FTW2(B), what "
        "stays reachable after any two joints lock at angles of their sides (pairs of the "
        "lock grid's angles); FTW2 and FTW1 are both reported",
    )
    p.add_argument(
        "--objective",
        choices=("volume", "region"),
        default="volume",
        help="maximise the FTW volume (default) or the share of the --region points in FTW(B)",
    )
    p.add_argument(
        "--region",
        default=None,
        metavar="FILE",
        help="with --objective region: a CSV of positions x,y,z or poses x,y,z,qw,qx,qy,qz [m] "
        "in the base frame that must be failure tolerant (docs/limits.md)",
    )
    p.add_argument(
        "--centre",
        choices=("free", "design"),
        default="free",
        help="free: each side moves on its own (default); design: every box centred at the "
        "design point",
    )
    p.add_argument(
        "--angles",
        type=validate.count_arg(minimum=2, maximum=360),
        default=12,
        metavar="N",
        help="lock angles per joint of the 3-D task's grid, plus the design angle (default 12)",
    )
    p.add_argument(
        "--resolution",
        type=float,
        default=2.0,
        metavar="DEG",
        help="the 6-D search moves a side by multiples of this (default 2 deg)",
    )
    p.add_argument(
        "--loop-points",
        type=validate.count_arg(minimum=2, maximum=100_000),
        default=256,
        metavar="M",
        help="configurations kept per traced loop for the box test (default 256)",
    )
    p.add_argument(
        "--urdf",
        default=None,
        metavar="OUT.urdf",
        help="write the arm with the best box as its joint limits (the 6-D task's box when it "
        "ran, else the 3-D one), with a comment that they are artificial pre-failure limits",
    )
    add_options(
        p,
        workers="N > 1: the work on a local Dask cluster of N worker processes (default: this "
        "process, a thread per core); the numbers do not depend on it",
        store="folder for the saved units of the run (docs/limits.md; default: none)",
        resume=True,
        scheduler="run the work on this existing Dask scheduler (docs/cluster.md)",
    )
    add_options(
        p,
        json="write results as JSON (docs/limits.md)",
        plot="write the trade-off curve and the workspace slice coloured by W and FTW "
        "membership (PNGs) here",
        no_progress="no stage lines",
    )
    add_front_options(p)
    p.set_defaults(run=run)


@contextlib.contextmanager
def limits_client(scheduler: str | None, workers: int | None, quiet: bool) -> Iterator[Any]:
    """The Dask client of a run: ``--scheduler``'s, a LocalCluster of ``--workers`` > 1
    (on 127.0.0.1, one numba thread a worker), or ``None`` (this process)."""
    from ftrobot.sweep.cluster import CHUNKS_CONNECT_TIMEOUT, sweep_client

    if scheduler is None and (workers is None or workers <= 1):
        yield None
        return
    quiet = quiet or scheduler is not None
    with sweep_client(scheduler, workers, timeout=CHUNKS_CONNECT_TIMEOUT, quiet=quiet) as client:
        yield client


def run(args: argparse.Namespace) -> int:
    import sys
    from dataclasses import replace

    from ftrobot.failure.limits import limits_study
    from ftrobot.failure.limits_urdf import limits_urdf

    from .common import (
        announce,
        check_paths,
        load_robots,
        robot_file,
        set_workers,
        write_json,
        wrote,
    )

    if not (math.isfinite(args.resolution) and 0.1 <= args.resolution <= 90.0):
        raise InvalidOptionError(
            f"--resolution must be between 0.1 and 90 deg, got {args.resolution}"
        )
    if args.front is not None or args.robot is None:
        return run_front(args)
    front_only = ("--designs", "--screen-samples", "--screen-starts", "--top", "--jacobian")
    given = [o for o in front_only if getattr(args, o[2:].replace("-", "_")) is not None]
    if given:
        raise InvalidOptionError(f"{', '.join(given)} go with --front STORE, not with ROBOT")
    if args.limits_task is None:
        args.limits_task = "both"
    from ftrobot.failure.region import read_region

    if args.failures == 2 and args.limits_task != "position":
        raise InvalidOptionError(
            "--failures 2 is the 3-D task only: two locked joints leave a 7-joint arm 5 joints "
            "for the 6 pose coordinates (poses of measure zero); use --task position"
        )
    if (args.objective == "region") != (args.region is not None):
        raise InvalidOptionError("--objective region needs --region FILE, and --region needs it")
    region = read_region(args.region) if args.region is not None else None
    set_workers(args.workers)
    (arm,) = load_robots([args.robot], args=args)
    tasks = ("position", "pose") if args.limits_task == "both" else (args.limits_task,)
    if "pose" in tasks and arm.n != 7:
        raise InvalidOptionError(
            f"the 6-D task traces self-motion loops and needs 7 joints; {arm.name} has "
            f"{arm.n}: use --task position"
        )
    options = replace(
        study_options(args, tasks), objective=args.objective, region=region, failures=args.failures
    )
    plots = [f"{arm.name}_limits_tradeoff.png"]
    if args.failures == 1:  # two failures keep no per-sample masks
        plots.append(f"{arm.name}_limits_slice.png")
    check_paths(
        {"--json": args.json, "--urdf": args.urdf},
        {"ROBOT": robot_file(args.robot), "--region": args.region, "--store": args.store},
        folders={"--plot": (args.plot, plots)},
        stores={"--store": args.store},
    )
    from ftrobot.failure.limits_store import checked_store

    store = checked_store(args.store, arm, options, args.resume)  # refused: nothing written
    announce(arm, "pose" if arm.n >= 7 else "position")

    def stage(text: str) -> None:
        if not args.no_progress:
            print(f"limits: {text}", file=sys.stderr, flush=True)

    with limits_client(args.scheduler, args.workers, quiet=args.no_progress) as client:
        study = limits_study(
            arm, options, on_stage=stage, store=store, resume=args.resume, client=client
        )
    print(study.table())
    if args.json:
        write_json(args.json, study.to_json())
        wrote(args.json)
    if args.urdf:
        from ftrobot.files import atomic_write_text

        task = "pose" if study.tasks.get("pose") is not None else "position"
        result = study.tasks[task]
        assert result is not None
        what = (
            f"the {task} task's best box of `ftrobot limits {arm.name}`, seed {options.seed}, "
            f"{options.samples} samples"
        )
        atomic_write_text(args.urdf, limits_urdf(arm, result.box, what))
        wrote(args.urdf)
    if args.plot:
        from ftrobot.plots.limits import plot_limits_slice, plot_tradeoff, slice_tasks

        wrote(plot_tradeoff(study, f"{args.plot}/{arm.name}_limits_tradeoff.png"))
        if slice_tasks(study):  # none: two failures, or units resumed from before the masks
            wrote(plot_limits_slice(study, f"{args.plot}/{arm.name}_limits_slice.png"))
    return 0


def study_options(args: argparse.Namespace, tasks: tuple[str, ...]) -> Any:
    """The :class:`~ftrobot.failure.limits.LimitsOptions` of the command line, the volume
    objective and one failure (the one-arm study replaces those it is given)."""
    from ftrobot.failure.limits import LimitsOptions

    return LimitsOptions(
        tasks=tasks,
        samples=args.samples,
        seed=args.seed,
        validation_seed=args.validation_seed,
        restarts=args.restarts,
        starts=args.starts,
        angle_count=args.angles,
        resolution=math.radians(args.resolution),
        points=args.loop_points,
        reach_samples=args.reach_samples,
        centre=args.centre,
    )


def add_front_options(p: Any) -> None:
    """The options of ``--front STORE``, the co-design over a sweep's Pareto front."""
    p.add_argument(
        "--front",
        default=None,
        metavar="STORE",
        help="co-design: the study of every design of a sweep store's Pareto front "
        "(synthesized from --jacobian as `design --best` does) and of Robot 1, ranked by "
        "FTW(B*) on the fresh samples (docs/limits.md); --store DIR keeps one unit a design",
    )
    p.add_argument(
        "--designs",
        choices=("front", "certified"),  # ftrobot.sweep.codesign.DESIGN_SETS
        default=None,
        help="with --front: every front design (default) or the certified ones only",
    )
    p.add_argument(
        "--jacobian",
        default=None,
        help="with --front: the sweep's Jacobian, 'paper' (Eq. (6), default) or a .csv/.npy file",
    )
    p.add_argument(
        "--screen-samples",
        type=validate.count_arg(minimum=1),
        default=None,
        metavar="N",
        help="with --front: screen every design at N samples and --screen-starts starts, then "
        "run the --top best, the recommended arm and Robot 1 at --samples and --starts",
    )
    p.add_argument(
        "--screen-starts",
        type=validate.count_arg(minimum=1, maximum=64),
        default=None,
        metavar="R",
        help="starts of the screen (default 2)",
    )
    p.add_argument(
        "--top",
        type=validate.count_arg(minimum=1, maximum=MAX_TOP),  # as sweep's --top
        default=None,
        metavar="K",
        help="designs of the screen that are run again at the full counts (default 5)",
    )


def run_front(args: argparse.Namespace) -> int:
    """``--front STORE``: the limits study of each front design, ranked (ftrobot.sweep.codesign)."""
    import sys
    import tempfile
    import time
    from dataclasses import replace

    from ftrobot.files import check_output_folder
    from ftrobot.jacobian.files import load_jacobian
    from ftrobot.sweep.codesign import (
        CodesignStore,
        front_arms,
        refine_arms,
        run_stage,
        stage_json,
        stage_table,
    )

    from .common import check_paths, jacobian_file, set_workers, write_json, wrote

    if args.front is None:
        raise InvalidOptionError(
            "limits needs ROBOT, or --front STORE for the designs of a sweep's Pareto front"
        )
    if args.robot is not None:
        raise InvalidOptionError(f"give ROBOT or --front STORE, not both (got {args.robot})")
    given = [
        o
        for o, v in {
            "--urdf": args.urdf,
            "--plot": args.plot,
            "--region": args.region,
            "--tip": args.tip,
            "--base": args.base,
            "--design-q": args.design_q,
        }.items()
        if v is not None
    ]
    given += ["--objective region"] if args.objective != "volume" else []
    given += [f"--failures {args.failures}"] if args.failures != 1 else []
    if given:
        raise InvalidOptionError(
            "--front ranks the front designs by the one-failure FTW volume of their own "
            f"URDFs: drop {', '.join(given)}"
        )
    screen = args.screen_samples is not None
    if not screen and (args.screen_starts is not None or args.top is not None):
        raise InvalidOptionError(
            "--screen-starts and --top go with --screen-samples N (the screen whose best "
            "designs are run again)"
        )
    if screen and args.screen_samples >= args.samples:
        raise InvalidOptionError(
            f"--screen-samples {args.screen_samples} must be below --samples {args.samples}: "
            "the screen is the cheap stage"
        )
    if args.resume and args.store is None:
        raise InvalidOptionError("--resume needs --store DIR, the store to resume")
    task = args.limits_task or "pose"
    jacobian = args.jacobian or "paper"
    full = study_options(args, ("position", "pose") if task == "both" else (task,))
    check_paths(
        {"--json": args.json},
        {"--front": args.front, "--jacobian": jacobian_file(jacobian), "--store": args.store},
        stores={"--store": args.store},
    )
    store = CodesignStore(args.store) if args.store is not None else None
    if store is not None:
        store.check()  # refused: nothing written
        check_output_folder(args.store)
    matrix = load_jacobian(jacobian)
    set_workers(args.workers)

    def stage(text: str) -> None:
        if not args.no_progress:
            print(f"limits --front: {text}", file=sys.stderr, flush=True)

    t0, c0 = time.perf_counter(), time.process_time()
    stages = []
    with tempfile.TemporaryDirectory(prefix="ftrobot-front-") as tmp:
        arms, ft = front_arms(args.front, matrix, tmp, args.designs or "front")
        if store is not None:
            store.open()
        run = {"store": store, "resume": args.resume, "on_stage": stage}
        with limits_client(args.scheduler, args.workers, quiet=args.no_progress) as client:
            if screen:
                opts = replace(full, samples=args.screen_samples, starts=args.screen_starts or 2)
                first = run_stage("screen", arms, opts, client=client, **run)
                print(stage_table(first, ft))
                stages.append(first)
                chosen = refine_arms(first, arms, args.top or 5)
                last = run_stage("refined", chosen, full, client=client, **run)
            else:
                last = run_stage("front", arms, full, client=client, **run)
    print(stage_table(last, ft))
    stages.append(last)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(f"limits --front: {wall:.0f} s wall, {cpu:.0f} s CPU")
    if args.json:
        write_json(
            args.json,
            {
                "front": str(args.front),
                "designs": args.designs or "front",
                "ft_measure": ft,
                "stages": [stage_json(s) for s in stages],
                "seconds": wall,
                "cpu_seconds": cpu,
            },
        )
        wrote(args.json)
    return 0


__all__ = ["TASK_CHOICES", "add_front_options", "add_parser", "limits_client", "run", "run_front"]
