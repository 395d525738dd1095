"""``ftrobot fault-tolerance``: K, every post-failure sigma and the worst joint."""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_options, add_robot_options, positive_int


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "fault-tolerance",
        help="K (Eq. 3) of a Jacobian file, or of a robot at its design point and at its best",
        description="Print K (Eq. 3), every post-failure minimum singular value, the "
        "worst joint, the Eq. (4) bound and the realizability residuals. Given a robot "
        "(a bundled name or a URDF path), the same at its design point, then the "
        "configuration of largest K (searched from --samples uniform configurations), "
        "as a --design-q value.",
    )
    p.add_argument(
        "file", help="'paper', a .csv / .npy Jacobian file, or a robot (name or URDF path)"
    )
    add_robot_options(p)
    add_options(p, task=True)
    p.add_argument(
        "--samples",
        type=positive_int,
        default=2000,
        help="uniform configurations that rank the starts of the search for a robot's "
        "largest K (default 2000)",
    )
    add_options(p, json="write the result as JSON", seed="seed of the configurations (default 0)")
    p.set_defaults(run=run)


def _is_robot(source: str) -> bool:
    from ftrobot.arm.robots import BUNDLED

    return source in BUNDLED or source.lower().endswith(".urdf")


def run_robot(args: argparse.Namespace) -> int:
    """K of a robot at its design point, then at the configuration of largest K."""
    import numpy as np

    from ftrobot.arm.scale import characteristic_length, scale_free_k
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.studies.best_k import best_k

    from .common import announce, check_paths, load_robots, write_json

    (arm,) = load_robots([args.file], "FILE", args=args)
    check_paths({"--json": args.json}, {"FILE": arm.urdf_path})
    task = args.task
    announce(arm, None)
    length = characteristic_length(arm)
    ft = arm.fault_tolerance(arm.design_q, task)
    print(
        f"{arm.name} at its design point ({task} task): K = {ft.k:.6g}, scale-free "
        f"K_s = {scale_free_k(arm, arm.design_q, task):.6g} (lengths / L = {length:.4g} m), "
        f"worst joint {ft.worst_joint}"
    )
    rng = np.random.default_rng(args.seed)
    qs = arm.random_configurations(args.samples, rng)
    best = best_k(BatchEngine(arm), task, qs, arm.jacobians(qs), length)
    q_best = np.asarray(best.q)
    print(
        f"largest K found: {best.k:.6g} (scale-free K_s = {scale_free_k(arm, q_best, task):.6g}) "
        f"at --design-q {','.join(f'{v:.4f}' for v in q_best)}"
    )
    print(
        f"largest K_s found: {best.k_scaled:.6g} at --design-q "
        f"{','.join(f'{v:.4f}' for v in best.q_scaled)}"
    )
    if args.json:
        write_json(
            args.json,
            {
                "robot": arm.name,
                "task": task,
                "length_scale_m": length,
                "k_design": ft.k,
                "q_design": [float(v) for v in arm.design_q],
                "k_best": best.k,
                "q_best": list(best.q),
                "k_scaled_best": best.k_scaled,
                "q_scaled_best": list(best.q_scaled),
            },
        )
    return 0


def run(args: argparse.Namespace) -> int:
    from ftrobot.jacobian.fault_tolerance import fault_tolerance, is_optimally_fault_tolerant
    from ftrobot.jacobian.files import load_jacobian
    from ftrobot.jacobian.realizability import realizability

    from .common import check_paths, jacobian_file, write_json

    if _is_robot(args.file):
        return run_robot(args)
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
