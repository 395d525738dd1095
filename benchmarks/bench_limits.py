"""Benchmark: FTW(B) of one box in the 6-D task, the inner loop of ``ftrobot limits``.

For one robot (default Robot 1) at N samples (default 20,000), 10 restarts,
seed 0: the pre-failure run, the loops traced with their kept configurations
(:func:`~ftrobot.failure.loop_points.trace_loop_points`) and the per-sample
data (:class:`~ftrobot.failure.pose_ftw.PoseFTW`) once; then the wall time of

* ``ftw_count(B)`` (the search's objective: the cover test, then the box test
  of the covered samples' loops only) and
* ``count_box(B)`` (W(B) and FTW(B) of every sample: every loop box-tested)

for the physical box, a box of half the range about the design point, the
best box of a ``ftrobot limits --json`` file if given, and 50 random boxes
(median, 90th percentile, largest). It also prints the preparation times and
the sizes (traced samples, loops, kept configurations). The target of issue 27
is 50 ms a box over 20,000 samples.

    python benchmarks/bench_limits.py [--robot robot1] [--samples 20000] [--limits robot1.json]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from ftrobot import VolumeOptions, load_robot
from ftrobot.failure.box import box_from_sides, make_box, physical_box
from ftrobot.failure.loop_points import trace_loop_points
from ftrobot.failure.pose_ftw import PoseFTW
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import analyze


def _times(fn, repeat: int = 5) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="robot1")
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--restarts", type=int, default=10)
    ap.add_argument("--points", type=int, default=256)
    ap.add_argument("--limits", default=None, help="a `ftrobot limits --json` file (its B*)")
    args = ap.parse_args()
    arm = load_robot(args.robot)
    opts = VolumeOptions(samples=args.samples, seed=0, restarts=args.restarts)
    t0 = time.perf_counter()
    pre = analyze(arm, opts)
    t1 = time.perf_counter()
    points = trace_loop_points(BatchEngine(arm), pre.r_max, opts, pre.results, args.points)
    t2 = time.perf_counter()
    ftw = PoseFTW(arm, points)
    t3 = time.perf_counter()
    print(
        f"{arm.name}: {args.samples:,} samples, {args.restarts} restarts; {ftw.traced:,} traced "
        f"samples, {points.loops:,} loops, {points.q.shape[1]} configurations kept a loop "
        f"({points.q.nbytes / 1e6:.0f} MB)"
    )
    print(
        f"pre-failure run {t1 - t0:.1f} s, loops traced again {t2 - t1:.1f} s, "
        f"per-sample data {t3 - t2:.2f} s"
    )
    c = arm.design_q
    span = physical_box(arm).domain_upper - physical_box(arm).domain_lower
    boxes = {
        "physical limits": physical_box(arm),
        "half range about the design point": make_box(
            arm,
            np.where(arm.wraps, c - span / 4, np.maximum(c - span / 4, arm.lower)),
            np.where(arm.wraps, c + span / 4, np.minimum(c + span / 4, arm.upper)),
        ),
    }
    if args.limits:
        data = json.load(open(args.limits, encoding="utf-8"))
        boxes["B* of " + args.limits] = box_from_sides(arm, data["tasks"]["pose"]["box"])
    for name, box in boxes.items():
        ftw.ftw_count(box)  # compiled on first use
        a = _times(lambda b=box: ftw.ftw_count(b))
        b = _times(lambda b=box: ftw.count_box(b))
        print(
            f"{name}: |FTW| = {ftw.ftw_count(box)}; ftw_count {a * 1e3:.1f} ms, "
            f"count_box {b * 1e3:.1f} ms"
        )
    rng = np.random.default_rng(0)
    objective, full = [], []
    for _ in range(50):
        lo = rng.uniform(-math.pi, math.pi, arm.n)
        box = make_box(arm, lo, lo + rng.uniform(0.2, 1.0, arm.n) * span)
        objective.append(_times(lambda b=box: ftw.ftw_count(b), 3))
        full.append(_times(lambda b=box: ftw.count_box(b), 3))
    for name, t in (("ftw_count", objective), ("count_box", full)):
        q = np.quantile(np.array(t) * 1e3, [0.5, 0.9, 1.0])
        print(
            f"50 random boxes, {name}: median {q[0]:.1f} ms, 90% {q[1]:.1f} ms, "
            f"largest {q[2]:.1f} ms"
        )


if __name__ == "__main__":
    main()
