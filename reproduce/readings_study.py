"""How the volume estimates depend on IK restarts and on the reading of the counts.

    python reproduce/readings_study.py [--robot robot1] [--samples 100000]

For each number of restarts R it prints V_r, V_6d, V_FT(K>0.2), V_FT(K>0) in percent
of the R_max sphere under every reading (endpoint / restarts / path, see
ftrobot.workspace.estimate.READINGS), with binomial standard errors. The samples and the design
point are the same for every R, so differences are the IK's, not the sampling's.
"""

from __future__ import annotations

import argparse
import time

from ftrobot import load_robot
from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.estimate import Thresholds, estimate_volumes
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import max_reach
from ftrobot.workspace.volumes import run_volumes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--restarts", default="0,2,5,10")
    parser.add_argument(
        "--ik-variants",
        action="store_true",
        help="also: the endpoint reading under other (equally valid) IK settings",
    )
    args = parser.parse_args()
    arm = load_robot(args.robot)
    engine = BatchEngine(arm)
    r_max = max_reach(engine, 1_000_000, 0).r_max
    print(f"{args.robot}: R_max {r_max:.4f} m, {args.samples:,} samples, seed 0")
    print(
        f"{'R':>3} {'reading':<9} {'V_r %':>13} {'V_6d %':>13} {'V_FT(K>0.2) %':>14} "
        f"{'V_FT(K>0) %':>13} {'s':>6}"
    )
    for restarts in (int(x) for x in args.restarts.split(",")):
        opts = VolumeOptions(samples=args.samples, restarts=restarts, track_path=True)
        t = time.perf_counter()
        res = run_volumes(engine, r_max, opts)
        dt = time.perf_counter() - t
        report = estimate_volumes(res, r_max, opts, Thresholds.resolve(opts, 0.0))
        for reading, table in report.readings.items():
            cells = [f"{table[n].percent:6.2f}±{table[n].percent_stderr:4.2f}" for n in table]
            print(
                f"{restarts:>3} {reading:<9} " + " ".join(f"{c:>13}" for c in cells) + f" {dt:6.1f}"
            )
        c = report.counts
        print(
            f"    decided only by restarts: {c['only_restarts_3d']} (3-D), "
            f"{c['only_restarts_6d']} (6-D); design-point paths that crossed K = 0: "
            f"{c['path_crossed_k0']}"
        )
    if args.ik_variants:
        ik_variants(arm, r_max, args.samples)


def ik_variants(arm: ArmModel, r_max: float, samples: int) -> None:
    """The endpoint reading (no restarts) under other, equally valid, IK settings."""
    from ftrobot.arm.ik import IKOptions

    print("\nEndpoint reading (no restarts) under other IK settings, same samples:")
    variants = {
        "default": IKOptions(),
        "max_step 0.2 rad": IKOptions(max_step=0.2),
        "max_step 1.0 rad": IKOptions(max_step=1.0),
        "mu0 1e-4": IKOptions(mu0=1e-4),
        "stall 24 steps": IKOptions(stall_iters=24),
        "max_iter 300": IKOptions(max_iter=300, stall_iters=24),
    }
    for name, ik in variants.items():
        opts = VolumeOptions(samples=samples, restarts=0)
        res = run_volumes(BatchEngine(arm, ik), r_max, opts)
        table = estimate_volumes(res, r_max, opts, Thresholds.resolve(opts, 0.0)).readings[
            "endpoint"
        ]
        cells = [f"{table[n].percent:6.2f}±{table[n].percent_stderr:4.2f}" for n in table]
        print(f"{name:<18} " + " ".join(f"{c:>13}" for c in cells))


if __name__ == "__main__":
    main()
