"""How much the approximations of ``ftrobot limits`` move its answer (docs/limits.md).

From a ``ftrobot limits --json`` file (its B* of each task) and fresh samples
(default seed 2, which neither the search nor the validation saw):

* **6-D, kept configurations per loop**: W(B) and FTW(B) of B* and of the
  physical limits with 256 configurations kept a loop against 1024 (a
  quarter of the spacing; a loop's recorded points are at most 3 h / 2 apart);
  the difference is what the box test misses between kept configurations;
* **3-D, the lock grid**: FTW(B*) with 6, 12 and 24 lock angles per joint
  (plus the design angle; a finer grid asks more angles inside each side,
  so FTW can only shrink, up to the IK's misses);
* **3-D, between grid angles**: for up to 300 samples of FTW(B*) on the
  12-angle grid, the arm locked at a random angle of a random side of B*
  (not a grid angle) and its position IK run as the classification runs it
  (the design point, then the restarts): the share not reached is an upper
  bound of the grid's optimism (a miss may be the IK's).

    python reproduce/limits_errors.py robot1.json [--samples 20000] [--seed 2]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from ftrobot import VolumeOptions, load_robot
from ftrobot.failure import loop_points
from ftrobot.failure.box import box_from_sides, physical_box
from ftrobot.failure.grid import FailureOptions, failure_analysis
from ftrobot.failure.loop_points import trace_loop_points
from ftrobot.failure.pose_ftw import PoseFTW
from ftrobot.failure.position_ftw import PositionFTW
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import analyze


def _pct(count: int, n: int) -> str:
    """``count / N`` in % of the R_max sphere (the ball's radius is 1.1 R_max) ± s.e."""
    p, scale = count / n, 100 * 1.1**3
    return f"{scale * p:.2f} ± {scale * math.sqrt(p * (1 - p) / n):.2f} % ({count})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("limits", help="a `ftrobot limits --json` file")
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--checks", type=int, default=300)
    args = ap.parse_args()
    data = json.load(open(args.limits, encoding="utf-8"))
    arm = load_robot(data["robot"])
    n = args.samples
    opts = VolumeOptions(samples=n, seed=args.seed, restarts=data["restarts"])
    t0 = time.perf_counter()
    pre = analyze(arm, opts)
    took = time.perf_counter() - t0
    print(f"{arm.name}: {n:,} samples of seed {args.seed}, pre-failure run {took:.0f} s")
    phys = physical_box(arm)
    pose = data["tasks"].get("pose")
    if pose is not None:
        best = box_from_sides(arm, pose["box"])
        engine = BatchEngine(arm)
        loop_points.BLOCK = 256  # a smaller scratch for the 1024 configurations a loop
        for m in (256, 1024):
            t0 = time.perf_counter()
            pts = trace_loop_points(engine, pre.r_max, opts, pre.results, m)
            ftw = PoseFTW(arm, pts)
            line = []
            for name, box in (("physical", phys), ("B*", best)):
                got = ftw.count_box(box)
                line.append(
                    f"{name}: W {_pct(int(got.w.sum()), n)}, FTW {_pct(int(got.ftw.sum()), n)}"
                )
            print(
                f"6-D, {m} configurations a loop ({time.perf_counter() - t0:.0f} s): "
                + "; ".join(line)
            )
    position = data["tasks"].get("position")
    if position is not None:
        best = box_from_sides(arm, position["box"])
        found: dict[int, PositionFTW] = {}
        for count in (6, 12, 24):
            t0 = time.perf_counter()
            grid = failure_analysis(
                arm, pre=pre, failure=FailureOptions(tasks=("position",), angle_count=count)
            )
            found[count] = PositionFTW(arm, pre, grid)
            w, f = found[count].count_box(best)
            _, fp = found[count].count_box(phys)
            print(
                f"3-D, {count} lock angles a joint ({time.perf_counter() - t0:.0f} s): "
                f"physical FTW {_pct(int(fp.sum()), n)}; B*: W {_pct(int(w.sum()), n)}, "
                f"FTW {_pct(int(f.sum()), n)}"
            )
        ftw12 = found[12]
        _, f = ftw12.count_box(best)
        samples = np.flatnonzero(f)
        rng = np.random.default_rng(27)
        pick = rng.choice(samples, size=min(args.checks, samples.size), replace=False)
        missed = 0
        for s in pick:
            j = int(rng.integers(arm.n))
            theta = float(best.lower[j] + rng.uniform() * best.width[j])
            if arm.wraps[j]:
                theta = float(arm.lower[j] + (theta - arm.lower[j]) % (2 * math.pi))
            locked = arm.locked(j + 1, theta)
            design = BatchEngine(locked)
            restart = BatchEngine(locked, opts.restart_ik, design.length_scale)
            p = ftw12.positions[s : s + 1]
            ok = bool(design.ik(p, q0=locked.design_q, mode="position").success[0])
            for k in range(ftw12.restarts.shape[1]):
                if ok:
                    break
                start = np.delete(ftw12.restarts[s, k], j)
                ok = bool(restart.ik(p, q0=start, mode="position").success[0])
            missed += not ok
        print(
            f"3-D, {pick.size} samples of FTW(B*) (12 angles) locked at a random angle of a "
            f"random side: {missed} not reached by the locked arm's IK "
            f"({100 * missed / max(pick.size, 1):.1f}%)"
        )


if __name__ == "__main__":
    main()
