"""A/B of the volume kernel: this checkout against another one, alternated, CPU time.

Each run is a separate process (so that each tree loads its own compiled
kernels) on one numba thread; the trees alternate, and the ratio of every
pair is printed, as the machine's speed drifts. Make the other tree with,
for example, ``git archive <rev> | tar -x -C /tmp/old``.

    python reproduce/ab_trees.py /tmp/old [--robot robot1] [--samples 100000] [--pairs 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

RUN = r"""
import json, sys, time
import numba
numba.set_num_threads(1)
from ftrobot import load_robot
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import max_reach, wrist_reach
from ftrobot.workspace.volumes import run_volumes
name, count = sys.argv[1], int(sys.argv[2])
engine = BatchEngine(load_robot(name))
r_max = max_reach(engine, 100_000, 0).r_max
wrist = wrist_reach(engine)
run_volumes(engine, r_max, VolumeOptions(samples=64), wrist=wrist)  # compiled, warm
t = time.process_time()
res = run_volumes(engine, r_max, VolumeOptions(samples=count, track_path=False), wrist=wrist)
print(json.dumps({"cpu": time.process_time() - t, "steps": int(res.iterations.sum())}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("other", help="the other checkout (its folder holds ftrobot/)")
    parser.add_argument("--robot", default="robot1")
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--pairs", type=int, default=3)
    args = parser.parse_args()
    trees = {"other": Path(args.other).resolve(), "this": HERE}
    cpu: dict[str, list[float]] = {k: [] for k in trees}
    print(f"load average {os.getloadavg()[0]:.2f}")
    for pair in range(args.pairs):
        for key, tree in trees.items():
            env = {**os.environ, "PYTHONPATH": str(tree)}
            out = subprocess.run(
                [sys.executable, "-c", RUN, args.robot, str(args.samples)],
                env=env,
                cwd=tree,
                capture_output=True,
                text=True,
                check=True,
            )
            row = json.loads(out.stdout.strip().splitlines()[-1])
            cpu[key].append(row["cpu"])
            print(
                f"pair {pair} {key:<5}: {row['cpu']:7.2f} s CPU, {row['steps']:,} IK steps, "
                f"load {os.getloadavg()[0]:.2f}",
                flush=True,
            )
    ratios = [t / o for t, o in zip(cpu["this"], cpu["other"], strict=True)]
    print(
        f"this / other CPU time: median {statistics.median(ratios):.3f} "
        f"(pairs: {', '.join(f'{r:.3f}' for r in ratios)})"
    )


if __name__ == "__main__":
    main()
