"""``ftrobot optimize-jacobian``: the realizable 6 x n Jacobian of largest K (Eq. (3))."""

from __future__ import annotations

import argparse
from typing import Any

from ftrobot.validate import MAX_LENGTH, count_arg, float_arg, integer_arg

from .common import add_options

#: Defaults of :func:`ftrobot.jacobian.optimize.optimize_jacobian`, for the help; a test
#: checks that they are its defaults (not imported here: that module loads scipy.optimize).
DEFAULT_JOINTS = 7
DEFAULT_STARTS = 8
DEFAULT_LENGTH = 1.0
MAX_STARTS = 10_000
MAX_JOINTS = 24

#: File name of the convergence figure in ``--plot DIR``.
PLOT_NAME = "optimize_jacobian_convergence.png"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "optimize-jacobian",
        help="maximise K (Eq. 3) over Jacobians whose every column is a revolute joint's",
        description=(
            "Maximise K (Eq. 3) over 6 x n Jacobians [v; w] with |w_i| = 1, w_i . v_i = 0 "
            "and |v_i| = --length, from --starts seeded random starts: a log-sum-exp "
            "soft-min warm start (L-BFGS-B), then the epigraph 'maximise t subject to "
            "sigma_min(^fJ) >= t for every f' (SLSQP), over three angles per column so the "
            "columns are revolute by construction. Print K, the Eq. (4) bound at column norm "
            "sqrt(1 + L^2), the gap and the realizability residuals; write the Jacobian as a "
            "CSV that `ftrobot design --jacobian` reads."
        ),
    )
    p.add_argument(
        "--joints",
        type=integer_arg(),
        default=DEFAULT_JOINTS,
        metavar="N",
        help=f"number of joints n, 7..{MAX_JOINTS}: the 6-D task needs more than 6 "
        f"(default {DEFAULT_JOINTS})",
    )
    p.add_argument(
        "--starts",
        type=count_arg(maximum=MAX_STARTS),
        default=DEFAULT_STARTS,
        metavar="N",
        help=f"seeded random starts (default {DEFAULT_STARTS})",
    )
    add_options(p, seed="seed of the starts (default 0)")
    p.add_argument(
        "--length",
        type=float_arg(minimum=0.0, maximum=MAX_LENGTH),
        default=DEFAULT_LENGTH,
        metavar="M",
        help=f"length scale |v_i| [m], > 0 and <= {MAX_LENGTH:g} (default 1, the scale of "
        "Eq. (5)-(6))",
    )
    p.add_argument("--out", default=None, metavar="J.csv", help="write the Jacobian as CSV")
    p.add_argument(
        "--json", default=None, metavar="OUT", help="write the result as JSON ('-': stdout)"
    )
    p.add_argument("--plot", default=None, metavar="DIR", help=f"write DIR/{PLOT_NAME}")
    p.set_defaults(run=run)


def optimization_json(result: Any) -> dict[str, Any]:
    """The stable JSON form of a :class:`~ftrobot.jacobian.optimize.JacobianOptimization`."""
    res = result.residuals
    return {
        "joints": result.joints,
        "length_m": result.length,
        "seed": result.seed,
        "starts": len(result.starts),
        "k": result.k,
        "k_bound": result.bound,
        "gap": result.gap,
        "fraction_of_bound": result.fraction_of_bound,
        "column_norm": result.column_norm,
        "sigma_after_failure": result.sigma_after_failure.tolist(),
        "sigma_gap": result.sigma_gap,
        "norm_residual": float(res.norm.max()),
        "orthogonality_residual": float(res.orthogonality.max()),
        "length_residual": float(res.length.max()),
        "best_start": result.best_start,
        "jacobian": result.jacobian.tolist(),
        "start_results": [
            {
                "start": s.index,
                "k_start": s.k_start,
                "k_warm": s.k_warm,
                "k": s.k,
                "warm_iterations": s.warm_iterations,
                "iterations": s.iterations,
                "success": s.success,
                "message": s.message,
                "history": s.history.tolist(),
            }
            for s in result.starts
        ],
    }


def summary(result: Any) -> str:
    """The printed report: every start, then K, the bound, the gap and the residuals."""
    res = result.residuals
    n = result.joints
    lines = [
        f"Optimised 6 x {n} Jacobian of revolute columns, |v_i| = {result.length:g} m "
        f"({len(result.starts)} starts, seed {result.seed})",
        "start  K at start  after warm start  K at end  iterations warm+epigraph  SLSQP",
    ]
    for s in result.starts:
        status = "converged" if s.success else s.message
        lines.append(
            f"{s.index:>5}  {s.k_start:>10.6f}  {s.k_warm:>16.6f}  {s.k:>8.6f}  "
            f"{f'{s.warm_iterations}+{s.iterations}':>25}  {status}"
        )
    lines += [
        "",
        f"K (Eq. 3):                      {result.k:.10f}  (start {result.best_start})",
        f"Eq. (4) bound c*sqrt((n-m)/m):  {result.bound:.10f}  "
        f"(column norm c = sqrt(1 + L^2) = {result.column_norm:.6f})",
        f"gap bound - K:                  {result.gap:.10f}  "
        f"(K is {100 * result.fraction_of_bound:.3f}% of the bound)",
        f"realizability residuals:        max ||w_i|-1| = {res.norm.max():.2g}, "
        f"max |w_i.v_i| = {res.orthogonality.max():.2g} m, "
        f"max ||v_i|-L| = {res.length.max():.2g} m",
        f"smooth at the solution:         each ^fJ's least singular value is simple (the "
        f"next is >= {1 + result.sigma_gap:.3f} times it)"
        if result.sigma_gap > 0
        else "not smooth at the solution:     a ^fJ has a repeated least singular value",
        "joint  sigma_min after its failure (Eq. 2)",
    ]
    lines += [f"{f:>5}  {s:.10f}" for f, s in enumerate(result.sigma_after_failure, start=1)]
    lines.append("Jacobian [v; w], one row per line:")
    lines += ["  " + " ".join(f"{x:>9.6f}" for x in row) for row in result.jacobian]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from threadpoolctl import threadpool_limits

    from ftrobot.jacobian.optimize import jacobian_csv, optimize_jacobian

    from .common import check_paths, write_json, write_text, wrote

    # Every output before any work; --plot DIR may be made, its parent must exist.
    outputs = {"--out": args.out, "--json": args.json}
    check_paths(outputs, folders={"--plot": (args.plot, [PLOT_NAME])})
    began = time.perf_counter()
    # scipy.optimize loads its own BLAS after the CLI limited the others to one thread; the
    # optimiser's 6 x 6 matrices only lose time to more.
    with threadpool_limits(limits=1, user_api="blas"):
        result = optimize_jacobian(args.joints, args.starts, args.seed, args.length)
    elapsed = time.perf_counter() - began
    print(summary(result))
    print(f"optimised in {elapsed:.2f} s")
    if args.out:
        write_text(args.out, jacobian_csv(result.jacobian))
        wrote(args.out)
    if args.plot:
        from ftrobot.plots.optimize import plot_optimization

        print(f"wrote {plot_optimization(result, Path(args.plot) / PLOT_NAME)}")
    if args.json:
        write_json(args.json, optimization_json(result))
        wrote(args.json)
    return 0
