"""The pair maps of several arms side by side, from their ``ftrobot failure --failures 2`` stores.

Each ``ROBOT=STORE`` is an arm (bundled name or URDF path) and the store of its
``ftrobot failure ROBOT --failures 2 --task position --store STORE`` run on the
defaults (20,000 samples, seed 0, 10 restarts, 7 angles a joint); the runs are
resumed from their chunks (nothing missing is recomputed unless a chunk is
lost) and their maps drawn with :func:`ftrobot.plots.failure.plot_pair_maps`.

    python reproduce/two_failure_maps.py OUT.png robot1=ST1 robot2=ST2 ...
"""

from __future__ import annotations

import argparse

from ftrobot import VolumeOptions, load_arm, load_robot
from ftrobot.failure.pairs import PairOptions, two_failure_analysis
from ftrobot.plots.failure import plot_pair_maps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("runs", nargs="+", metavar="ROBOT=STORE")
    parser.add_argument("--samples", type=int, default=20_000)
    args = parser.parse_args()
    results = []
    for run in args.runs:
        robot, store = run.split("=", 1)
        arm = load_arm(robot) if robot.endswith(".urdf") else load_robot(robot)
        options = VolumeOptions(samples=args.samples, restarts=10, task="pose")
        results.append(two_failure_analysis(arm, options, PairOptions(), store=store, resume=True))
        print(results[-1].pair_table().splitlines()[-1])
    print(plot_pair_maps(results, args.out))


if __name__ == "__main__":
    main()
