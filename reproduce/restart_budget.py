"""What the restart options and the wrist test cost and change, on the same samples.

    python reproduce/restart_budget.py [--robot robot1] [--samples 40000]

Rows:

* ``design-point IK options`` : restarts with the design-point attempt's own IK
  options (0.5 rad steps, 12 steps without progress), no wrist test, as in
  ftrobot's first release;
* ``restart options``         : the restarts with :data:`ftrobot.workspace.options.RESTART_IK`
  (1 rad steps, 6 steps without progress), no wrist test;
* ``+ wrist test``            : the default: also skip the pose IK the wrist test
  proves useless;
* ``20 restarts``             : the default with twice the restarts, for scale.

For each: samples counted in V_r and V_6d, the change against the first row, IK
steps and wall time. The design-point attempt is the same in every row, so V_FT
(endpoint reading) is identical in all of them; the script checks that, and that
the wrist test changes no sample's flags.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ftrobot import load_robot
from ftrobot.arm.ik import IKOptions
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace import classify as vk
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import max_reach, wrist_reach
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.volumes import run_volumes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--samples", type=int, default=40_000)
    args = parser.parse_args()
    engine = BatchEngine(load_robot(args.robot))
    r_max = max_reach(engine, 1_000_000, 0).r_max
    wrist = wrist_reach(engine)
    print(
        f"{args.robot}: R_max {r_max:.4f} m, wrist reach {wrist.last:.4f} / "
        f"{wrist.second_last:.4f} m, {args.samples:,} samples, seed 0"
    )
    base = VolumeOptions(samples=args.samples, track_path=False)
    rows = {
        "design-point IK options": VolumeOptions(
            samples=args.samples, track_path=False, restart_ik=IKOptions(), wrist_test=False
        ),
        "restart options": VolumeOptions(samples=args.samples, track_path=False, wrist_test=False),
        "+ wrist test": base,
        "20 restarts": VolumeOptions(samples=args.samples, track_path=False, restarts=20),
    }
    run_volumes(engine, r_max, VolumeOptions(samples=64), wrist=wrist)  # compiled, warm
    results: dict[str, SampleResults] = {}
    print(f"{'':<24} {'V_r':>7} {'V_6d':>7} {'dV_6d':>6} {'IK steps':>11} {'wall s':>7}")
    for name, opts in rows.items():
        t = time.perf_counter()
        res = run_volumes(engine, r_max, opts, wrist=wrist if opts.wrist_test else None)
        dt = time.perf_counter() - t
        results[name] = res
        n3 = int(np.count_nonzero(res.flags & vk.POS_ANY))
        n6 = int(np.count_nonzero(res.flags & vk.POSE_ANY))
        ref = results["design-point IK options"]
        d6 = n6 - int(np.count_nonzero(ref.flags & vk.POSE_ANY))
        print(f"{name:<24} {n3:>7} {n6:>7} {d6:>+6} {int(res.iterations.sum()):>11,} {dt:>7.2f}")
    ref = results["design-point IK options"]
    same_design = all(
        np.array_equal(r.k_design, ref.k_design, equal_nan=True) for r in results.values()
    )
    on, off = results["+ wrist test"], results["restart options"]
    same_flags = np.array_equal(on.flags & ~vk.WRIST_CUT, off.flags)
    cut = int(np.count_nonzero(on.flags & vk.WRIST_CUT))
    print(f"design-point results identical in every row: {same_design}")
    print(f"wrist test: {cut:,} samples proven 6-D unreachable; flags unchanged: {same_flags}")


if __name__ == "__main__":
    main()
