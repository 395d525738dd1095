"""``ftrobot fault-tolerance``: K, every post-failure sigma and the worst joint."""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_options


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "fault-tolerance",
        help="K (Eq. 3) of a Jacobian file",
        description="Print K (Eq. 3), every post-failure minimum singular value, the "
        "worst joint, the Eq. (4) bound and the realizability residuals.",
    )
    p.add_argument("file", help="'paper', or a .csv / .npy Jacobian file")
    add_options(p, json="write the result as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ftrobot.jacobian.fault_tolerance import fault_tolerance, is_optimally_fault_tolerant
    from ftrobot.jacobian.files import load_jacobian
    from ftrobot.jacobian.realizability import realizability

    from .common import check_paths, jacobian_file, write_json

    check_paths({"--json": args.json}, {"FILE": jacobian_file(args.file, "FILE")})
    jac = load_jacobian(args.file)
    ft = fault_tolerance(jac)
    print(f"Jacobian {jac.shape[0]} x {jac.shape[1]} from {args.file}")
    print(f"K (Eq. 3) = {ft.k:.6f}, worst joint {ft.worst_joint}")
    print(
        f"Eq. (4) bound = {ft.bound:.6f}; optimally fault tolerant: "
        f"{'yes' if is_optimally_fault_tolerant(jac) else 'no'}"
    )
    print("joint  sigma_min after its failure")
    for f, s in enumerate(ft.sigma_after_failure, start=1):
        mark = "  <- worst" if f == ft.worst_joint else ""
        print(f"{f:>5}  {s:.6f}{mark}")
    out: dict[str, Any] = {
        "k": ft.k,
        "worst_joint": ft.worst_joint,
        "k_bound": ft.bound,
        "sigma_after_failure": ft.sigma_after_failure.tolist(),
        "singular_values": ft.singular_values.tolist(),
    }
    if jac.shape[0] == 6:
        res = realizability(jac)
        print(
            f"realizability residuals: max ||w|-1| = {res.norm_residual.max():.3g}, "
            f"max |v.w| = {res.orthogonality_residual.max():.3g}"
        )
        out["norm_residual"] = res.norm_residual.tolist()
        out["orthogonality_residual"] = res.orthogonality_residual.tolist()
    if args.json:
        write_json(args.json, out)
    return 0
