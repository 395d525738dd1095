"""``ftrobot sweep``: every column order of a Jacobian as a robot (Section IV, Fig. 3)."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot import validate
from ftrobot.exceptions import InvalidOptionError

from .common import add_options, positive_int

#: The command's own store; its missing folder is made (any other store's folder must exist).
DEFAULT_STORE = "results/sweep.sqlite"

#: Largest ``--ascent-starts`` (each is an L-BFGS-B ascent per design),
#: ``--batch-size`` (orders per Dask task) and ``--top`` (rows per ranking).
MAX_ASCENT_STARTS = 1000
MAX_BATCH = 100_000
MAX_TOP = 100_000

#: Files ``--plot DIR`` receives.
PLOTS = ("sweep_rmax.png", "sweep_pareto.png")
#: The figure ``--report A --pool B --pareto --plot DIR`` writes.
POOLED_PLOT = "sweep_pooled_pareto.png"

#: Screen defaults (used only with --screen-samples).
DEFAULT_SCREEN_ANGLES = 2
DEFAULT_ALPHA = 0.05


def add_parser(sub: Any) -> None:
    from ftrobot.failure.grid import DEFAULT_ANGLE_COUNT
    from ftrobot.sweep.run import (
        DEFAULT_ASCENT_STARTS,
        DEFAULT_BATCH,
        DEFAULT_REACH_SAMPLES,
        DEFAULT_ROUND,
    )

    p = sub.add_parser(
        "sweep",
        help="DH table, K and R_max (and volumes) of every column order, on Dask",
        description=(
            "Synthesize a robot for each column order of the Jacobian (7! = 5040 for Eq. (6)) "
            "and record its DH table, K at the design point and R_max (with --measures full "
            "also V_r, V_6d, V_FT and the post-failure workspaces: least retained fraction and "
            "guaranteed workspace, as `ftrobot analyze` and `ftrobot failure` give them) in a "
            "SQLite store, one committed row per design. With --screen-samples, every design "
            "is first screened at few samples and only those the screen cannot prove off the "
            "Pareto front get the full measures. Runs on a local Dask cluster or an existing "
            "scheduler; rerun the same command to resume. With --report STORE, summarize an "
            "existing store instead (--pareto: its Pareto front)."
        ),
    )
    add_options(p, jacobian="'paper' (Eq. (6)), a .csv or .npy file")
    p.add_argument(
        "--measures",
        choices=("rmax", "full"),
        default="rmax",
        help="rmax: DH, K, R_max (default); full: also the Monte Carlo volumes and the "
        "post-failure workspaces",
    )
    p.add_argument(
        "--failure-angles",
        type=positive_int,
        default=DEFAULT_ANGLE_COUNT,
        metavar="N",
        help="lock angles per joint for --measures full, as `ftrobot failure --angles` "
        f"(default {DEFAULT_ANGLE_COUNT}, plus the design angle)",
    )
    p.add_argument(
        "--screen-samples",
        type=positive_int,
        default=None,
        metavar="N",
        help="screen every design at N samples first; full measures only for the designs "
        "the screen cannot prove off the Pareto front (default: no screen)",
    )
    p.add_argument(
        "--screen-angles",
        type=int,
        default=None,
        metavar="N",
        help="grid angles per joint the screen locks besides the design angle "
        f"(default {DEFAULT_SCREEN_ANGLES})",
    )
    p.add_argument(
        "--alpha",
        type=float,
        default=None,
        help="the screen's family-wise error: the probability that it drops a design of the "
        f"true Pareto front is at most this (default {DEFAULT_ALPHA})",
    )
    p.add_argument(
        "--self-motion",
        action="store_true",
        help="with --measures full, also trace every 6-D-reached sample's self-motion loop, as "
        "`ftrobot analyze --self-motion`: V_FT_best (the front's fault-tolerant objective) "
        "and V_FT_loop",
    )
    p.add_argument(
        "--failure-method",
        choices=("ik", "loops"),
        default=None,
        help="ik (default): the post-failure workspaces by one run of the locked arm per lock, "
        "as `ftrobot failure`; loops: the 6-D ones of every lock from the self-motion loops "
        "(needs --self-motion), as `ftrobot failure --method loops --task pose`, with no "
        "position task, and the screen counts every lock of the grid",
    )
    p.add_argument(
        "--refine-samples",
        type=validate.csv_list_arg(positive_int, "sample count"),
        default=None,
        metavar="N[,N...]",
        help="with --screen-samples: before its full measures, a design the screen keeps is "
        "screened again at each of these counts in turn (increasing, between --screen-samples "
        "and --samples) and measured in full only if still kept (default: none)",
    )
    p.add_argument(
        "--screen-only",
        action="store_true",
        help="with --screen-samples: screen every design and stop before the full stage "
        "(the same command without it resumes there; the store's parameters are the same)",
    )
    p.add_argument(
        "--loop-cache",
        default=None,
        metavar="DIR|none",
        help="with a screen: folder where the screen keeps each design's volume run and each "
        "stage its self-motion loops (--self-motion) for the next, which then runs only what "
        "is new (the same numbers; default STORE.loops beside the store, removed when nothing "
        "is pending, and none with --scheduler, whose workers need a folder they share; none: "
        "run everything in every stage)",
    )
    p.add_argument(
        "--round",
        type=positive_int,
        default=DEFAULT_ROUND,
        metavar="N",
        help=f"designs measured per round after the screen (default {DEFAULT_ROUND})",
    )
    add_options(
        p,
        samples=(20_000, "workspace samples per design for --measures full (default 20000)"),
        reach_samples=(
            DEFAULT_REACH_SAMPLES,
            f"random joint vectors per design for R_max (default {DEFAULT_REACH_SAMPLES})",
        ),
    )
    p.add_argument(
        "--ascent-starts",
        type=validate.count_arg(maximum=MAX_ASCENT_STARTS),
        default=DEFAULT_ASCENT_STARTS,
        help=f"farthest samples ascended to the boundary (default {DEFAULT_ASCENT_STARTS})",
    )
    p.add_argument(
        "--orders",
        default="all",
        help="'all' (default), a file with one order per line, or 7642315,1234567,...",
    )
    add_options(p, store=(DEFAULT_STORE, "SQLite result store (resumable)"))
    add_options(p, scheduler="existing Dask scheduler, tcp://HOST:PORT")
    add_options(p, workers="local worker processes (every core)")
    p.add_argument(
        "--batch-size",
        type=validate.count_arg(maximum=MAX_BATCH),
        default=DEFAULT_BATCH,
        help=f"orders per Dask task (default {DEFAULT_BATCH})",
    )
    add_options(
        p,
        seed="base seed (default 0)",
        restarts=(2, "IK restarts for volumes (default 2)"),
        k_min=True,
    )
    p.add_argument("--report", default=None, metavar="STORE", help="summarize an existing store")
    p.add_argument(
        "--pool",
        action="append",
        default=None,
        metavar="STORE",
        help="with --report STORE --pareto: pool the ranking of another Jacobian at the same "
        "options (repeatable) and print the front and certificate of all their orders together, "
        "each order labelled by its store's file name (with --plot: draw the pooled front)",
    )
    p.add_argument(
        "--archive",
        default=None,
        metavar="DIR",
        help="with --report: write the store's rows not yet archived in DIR as its next "
        "compressed part (part-NNN.jsonl.xz), to commit; --restore rebuilds the store",
    )
    p.add_argument(
        "--restore",
        default=None,
        metavar="DIR",
        help="rebuild a store from the archive parts in DIR into --store (a new path), "
        "bit for bit, and stop; rerun the sweep command on it to resume",
    )
    add_options(
        p,
        json="export the designs as JSON",
        plot="write Fig. 3 (PNG) here",
        csv="write the ranking table as CSV",
    )
    p.add_argument(
        "--top",
        type=validate.count_arg(maximum=MAX_TOP),
        default=5,
        help="designs shown per ranking",
    )
    p.add_argument(
        "--pareto",
        action="store_true",
        help="print the Pareto front of the designs with full measures (with --plot: draw it; "
        "with --json: mark pareto true on each front design)",
    )
    add_options(p, no_progress="no progress bar, no dashboard link")
    p.set_defaults(run=run)


def _params(args: argparse.Namespace, jacobian: Any) -> Any:
    from ftrobot.sweep.run import SweepParams, jacobian_digest
    from ftrobot.workspace.options import VolumeOptions

    full = args.measures == "full"
    screened = args.screen_samples is not None
    if args.self_motion and jacobian.shape[1] != 7:
        raise InvalidOptionError(
            f"--self-motion traces the one-dimensional self-motion of 7-joint arms; the "
            f"Jacobian has {jacobian.shape[1]} columns"
        )
    if not screened and (args.screen_angles is not None or args.alpha is not None):
        raise InvalidOptionError("--screen-angles and --alpha need --screen-samples")
    if not screened and args.refine_samples is not None:
        raise InvalidOptionError("--refine-samples needs --screen-samples (a screened sweep)")
    if not screened and args.screen_only:
        raise InvalidOptionError("--screen-only needs --screen-samples (a screened sweep)")
    loops = args.failure_method == "loops"
    if args.failure_method is not None and not full:
        raise InvalidOptionError("--failure-method needs --measures full")
    k_min = tuple(args.k_min) if args.k_min is not None else VolumeOptions.k_min
    return SweepParams(
        jacobian_sha256=jacobian_digest(jacobian),
        measures=args.measures,
        reach_samples=args.reach_samples,
        ascent_starts=args.ascent_starts,
        base_seed=args.seed,
        samples=args.samples if full else None,
        k_min=k_min if full else (),
        restarts=args.restarts if full else None,
        failure_angles=args.failure_angles if full else None,
        screen_samples=args.screen_samples,
        screen_angles=(
            (DEFAULT_SCREEN_ANGLES if args.screen_angles is None else args.screen_angles)
            if screened and not loops
            else args.screen_angles
        ),
        alpha=(DEFAULT_ALPHA if args.alpha is None else args.alpha) if screened else None,
        self_motion=True if args.self_motion else None,
        failure_method="loops" if loops else None,
        refine_samples=tuple(args.refine_samples) if args.refine_samples is not None else None,
    )


def _orders_file(spec: str) -> Any:
    """The file ``--orders`` names, checked (``None`` for ``all`` or a list of orders).

    Raises:
        OptionValueError: A path that is not a readable regular file, or a list
            with an empty item (``","``, ``"1234567,,7654321"``).
    """
    import os

    if spec == "all":
        return None
    if os.path.lexists(spec) or "/" in spec or os.sep in spec:
        return validate.input_file(spec, "--orders", "file of column orders")
    validate.csv_list(spec, "--orders", what="column order")
    return None


def _check_k_min(args: argparse.Namespace, n: int) -> None:
    """Refuse a ``--k-min`` no ``n``-joint design can reach (the volumes are in the 6-D task)."""
    if args.k_min is None or n < 7:
        return
    ceiling = validate.rotation_k_ceiling(n)
    bound = f"no arm of {n} revolute joints has a larger K: sqrt((n-1)/3), rotation_k_ceiling"
    for k in args.k_min:
        validate.k_threshold(k, "--k-min", ceiling=ceiling, bound=bound)


def run(args: argparse.Namespace) -> int:
    from ftrobot.files import check_output_file
    from ftrobot.sweep.store import SweepStore, gc_paused

    from .common import check_paths, store_files

    outputs = {"--json": args.json, "--csv": args.csv}
    plots = {"--plot": (args.plot, PLOTS)}
    if args.archive is not None and args.report is None:
        raise InvalidOptionError("--archive DIR goes with --report STORE (the store to archive)")
    if args.pool is not None:
        with gc_paused():
            return _pooled(args)
    if args.restore is not None:
        return _restore(args)
    if args.report is not None:
        inputs = {k.replace("--store", "--report"): v for k, v in store_files(args.report).items()}
        check_paths(outputs, inputs, folders=plots)
        with SweepStore.read(args.report) as store, gc_paused():
            _outputs(args, store)
        return 0

    import os
    import time

    from ftrobot.design.synthesis import synthesize
    from ftrobot.exceptions import SchedulerError
    from ftrobot.jacobian.files import load_jacobian
    from ftrobot.jacobian.matrix import format_order
    from ftrobot.sweep.cluster import sweep_client
    from ftrobot.sweep.run import parse_orders, run_sweep, warm_up

    from .common import compile_kernels, jacobian_file, progress_bar

    jacobian_path = jacobian_file(args.jacobian)
    orders_file = _orders_file(args.orders)
    default_store = args.store == DEFAULT_STORE
    if not default_store:
        check_output_file(args.store)  # a directory, a device or a missing folder is refused
    inputs = {**store_files(args.store), "--jacobian": jacobian_path, "--orders": orders_file}
    check_paths(outputs, inputs, folders=plots)
    jacobian = load_jacobian(args.jacobian)
    orders = parse_orders(args.orders, jacobian.shape[1])
    _check_k_min(args, jacobian.shape[1])
    synthesize(jacobian, orders[0])  # a Jacobian that cannot be built fails here, not in workers
    params = _params(args, jacobian)
    loop_cache = _loop_cache(args, params)
    if loop_cache is not None:  # its files are removed as designs finish: no output there
        check_paths(outputs, inputs, folders=plots, stores={"--loop-cache": loop_cache})
    if args.scheduler is not None and not os.path.lexists(args.store):
        with sweep_client(args.scheduler, quiet=True):  # unreachable: refused before the store
            pass
    with SweepStore.open(args.store, params.to_json(), make_parents=default_store) as store:
        have = store.orders()
        todo = sum(format_order(o) not in have for o in orders)
        t0 = time.perf_counter()
        errors: list[str] = []
        pending = (
            params.screened
            and not args.screen_only
            and not todo
            and _pending(store, params, jacobian.shape[1])
        )
        if todo or pending:
            if args.scheduler is None:  # the local workers share this machine's numba cache
                compile_kernels(lambda: warm_up(jacobian, orders[0], params))
            with sweep_client(args.scheduler, args.workers, quiet=args.no_progress) as client:
                computed = 0
                if todo:
                    with progress_bar(len(orders), "designs", disable=args.no_progress) as bar:
                        bar.update(len(orders) - todo)
                        computed, errors = run_sweep(
                            jacobian,
                            orders,
                            params,
                            store,
                            client,
                            batch_size=args.batch_size,
                            progress=bar.update,
                            loop_cache=loop_cache,
                        )
                if params.screened and not errors and not args.screen_only:
                    measured, errors = _full_stage(
                        args, jacobian, params, store, client, loop_cache
                    )
                    print(f"full measures of {measured} designs")
            print(f"computed {computed} designs in {time.perf_counter() - t0:.1f} s")
        else:
            print(f"all {len(orders)} designs already in {args.store}")
        print(f"store {args.store}: {store.count()} designs")
        if errors and computed == 0:
            raise SchedulerError(
                f"every batch failed ({errors[0]}); no design was computed, so rerunning the "
                "same command would fail the same way: fix what the error names first"
            )
        if errors:
            raise SchedulerError(
                f"{len(errors)} batches failed ({errors[0]}); completed designs are saved, "
                "rerun the same command to compute the rest"
            )
        _outputs(args, store)
    return 0


def _restore(args: argparse.Namespace) -> int:
    """``--restore DIR --store NEW``: rebuild the store from its archive parts."""
    from pathlib import Path

    from ftrobot.sweep.archive import restore

    if args.report is not None or args.json or args.csv or args.plot or args.pareto:
        raise InvalidOptionError(
            "--restore only rebuilds a store; report on it afterwards with --report"
        )
    if args.store == DEFAULT_STORE:
        Path(args.store).parent.mkdir(exist_ok=True)
    count = restore(args.restore, args.store)
    print(f"restored {count} designs from {args.restore} into {args.store}")
    return 0


def _pending(store: Any, params: Any, n: int) -> bool:
    """Whether a screened store has designs the screen keeps that lack full measures."""
    from ftrobot.sweep.screen import screen_state

    designs = store.designs()
    return bool(designs) and bool(screen_state(designs, params.alpha, n, params.levels).pending)


def _loop_cache(args: argparse.Namespace, params: Any) -> str | None:
    """The ``--loop-cache`` folder, absolute, or ``None`` when off or unused.

    The default is ``STORE.loops`` with local workers, and none with
    ``--scheduler``: the workers of another machine may not see this one's
    folders (give one they share to have the cache there).

    Raises:
        OutputPathError: The folder is a file, not writable, or its parent is missing.
    """
    import os

    from ftrobot.files import check_output_folder

    if args.loop_cache == "none" or not params.screened:
        return None
    if args.loop_cache is None and args.scheduler is not None:
        return None
    folder = args.loop_cache or f"{args.store}.loops"
    check_output_folder(folder)
    return os.path.abspath(folder)


def _full_stage(
    args: argparse.Namespace,
    jacobian: Any,
    params: Any,
    store: Any,
    client: Any,
    loop_cache: str | None,
) -> tuple[int, list[str]]:
    """The full measures of the designs the screen keeps, with a progress bar."""
    from ftrobot.sweep.run import run_full_stage

    from .common import progress_bar

    with progress_bar(0, "full designs", disable=args.no_progress) as bar:

        def on_round(state: Any) -> None:
            bar.total = bar.n + len(state.pending)
            c = state.counts()
            bar.set_description(f"{c['dropped']} dropped, {c['pending']} pending")
            bar.refresh()

        return run_full_stage(
            jacobian,
            params,
            store,
            client,
            batch_size=args.batch_size,
            round_size=args.round,
            progress=bar.update,
            on_round=on_round,
            loop_cache=loop_cache,
        )


def _pooled(args: argparse.Namespace) -> int:
    """``--report A --pool B --pareto``: the rankings of several Jacobians pooled."""
    from pathlib import Path

    from ftrobot.plots.pareto import plot_pooled_pareto
    from ftrobot.sweep.pareto import front_table
    from ftrobot.sweep.pool import Ranking, arms_side_by_side, pool_lines, pool_rankings
    from ftrobot.sweep.report import named_designs
    from ftrobot.sweep.store import SweepStore

    from .common import check_paths, store_files

    if args.report is None or not args.pareto:
        raise InvalidOptionError(
            "--pool STORE pools Pareto fronts: give it with --report STORE --pareto"
        )
    given = [o for o in ("json", "csv", "archive") if getattr(args, o) is not None]
    if given:
        raise InvalidOptionError(
            f"--pool prints and draws the pooled front; --{', --'.join(given)} export one "
            "store: run them with --report STORE, without --pool"
        )
    paths = [args.report, *args.pool]
    if len({Path(p).resolve() for p in paths}) < len(paths):
        raise InvalidOptionError("--report and --pool name the same store twice: pool others")
    inputs = {
        f"{option} {path} {key.removeprefix('--store').strip()}".strip(): f
        for option, path in (("--report", args.report), *(("--pool", p) for p in args.pool))
        for key, f in store_files(path).items()
    }
    check_paths({}, inputs, folders={"--plot": (args.plot, (POOLED_PLOT,))})
    rankings, named = [], {}
    for path in paths:
        with SweepStore.read(path) as store:
            name = Path(path).stem
            rankings.append(Ranking(name, store.designs(), store.params))
            for order, tag in named_designs(store.params).items():
                named[f"{name}:{order}"] = f"{name} {tag}"
    pool = pool_rankings(rankings)
    cert = pool.certificate
    print(
        f"{len(paths)} rankings pooled: {len(pool.designs)} designs of {cert.designs} orders, "
        f"{len(pool.orders)} with full measures; each bound at error {cert.error:.3g}"
    )
    for line in [*pool_lines(pool), "", *arms_side_by_side(pool), ""]:
        print(line)
    print(front_table(pool.designs, "the pool", named, cert))
    if args.plot:
        print(f"wrote {plot_pooled_pareto(pool, Path(args.plot) / POOLED_PLOT)}")
    return 0


def _outputs(args: argparse.Namespace, store: Any) -> None:
    from pathlib import Path

    from ftrobot.plots.sweep import plot_fig3
    from ftrobot.sweep.report import annotated, named_designs, ranking_csv, summary

    from .common import write_json, write_text, wrote

    designs = store.designs()
    front = cert = None
    named = named_designs(store.meta.get("params", {}))
    if args.pareto:
        from ftrobot.sweep.certificate import store_certificate
        from ftrobot.sweep.pareto import front_table, pareto_front

        pareto_front(designs, str(store.path))  # no full measures: StoreError, exit 2
        cert = store_certificate(designs, store.meta)
        front = front_table(designs, str(store.path), named, cert)
    print(summary(designs, store.meta, top=args.top))
    if front is not None:
        print("")
        print(front)
    if args.json:
        write_json(args.json, annotated(designs, store.meta, pareto=args.pareto, certificate=cert))
        wrote(args.json)
    if args.csv:
        write_text(args.csv, ranking_csv(designs, named))
        wrote(args.csv)
    if args.plot and designs:
        png = plot_fig3(designs, Path(args.plot) / PLOTS[0], named=named)
        print(f"wrote {png}")
        if args.pareto:
            from ftrobot.plots.pareto import plot_pareto

            pareto_png = plot_pareto(
                designs, Path(args.plot) / PLOTS[1], named=named, certificate=cert
            )
            print(f"wrote {pareto_png}")
    if args.archive:
        from ftrobot.sweep.archive import write_part

        part = write_part(store, args.archive)
        done = f"{args.archive}: every row already archived" if part is None else f"wrote {part}"
        print(done)
