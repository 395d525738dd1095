"""R_max convergence against reach samples and ascent starts, for choosing sweep defaults.

For a few designs (Robot 1, Robot 2 and random column orders of Eq. (6)) it
runs :func:`ftrobot.workspace.reach.max_reach` with each design's sweep seed at several
sample counts and ascent starts, and compares with a reference: the best of
1,000,000 samples with 32 ascents under two seeds. It prints, per setting,
how many designs reached the reference (within 1e-6 m), the worst shortfall
and the mean wall and CPU time per design.

    python reproduce/sweep_reach_convergence.py --designs 24

Like a Dask worker it runs numba and OpenBLAS on one thread each (set before
numpy is imported): a multi-threaded OpenBLAS makes each L-BFGS-B step of the
ascent several times slower on a busy machine.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from ftrobot import PAPER_JACOBIAN, all_orders, dh_to_urdf, load_arm, synthesize  # noqa: E402
from ftrobot.jacobian.matrix import ROBOT1_ORDER, ROBOT2_ORDER  # noqa: E402
from ftrobot.kinematics.engine import BatchEngine  # noqa: E402
from ftrobot.sweep.run import design_seed  # noqa: E402
from ftrobot.workspace.reach import max_reach  # noqa: E402

SAMPLES = (250, 500, 1000, 2000, 5000, 20000, 100000)
STARTS = (1, 2, 4, 8)
TOL = 1e-6


def engines(count: int, seed: int, folder: Path) -> list[tuple[str, BatchEngine]]:
    rng = np.random.default_rng(seed)
    orders = all_orders(7)
    picks = [ROBOT1_ORDER, ROBOT2_ORDER]
    picks += [orders[i] for i in rng.choice(len(orders), size=count - 2, replace=False)]
    out = []
    for order in picks:
        syn = synthesize(PAPER_JACOBIAN, order)
        path = folder / f"d{syn.order_string}.urdf"
        path.write_text(dh_to_urdf(syn.dh, f"d{syn.order_string}"))
        out.append((syn.order_string, BatchEngine(load_arm(path))))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=24)
    parser.add_argument("--seed", type=int, default=0, help="base seed of the sweep")
    parser.add_argument("--pick-seed", type=int, default=1, help="seed choosing the designs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        designs = engines(args.designs, args.pick_seed, Path(tmp))
        max_reach(designs[0][1], 1000, 0, 1)  # load the compiled kernels
        reference = {}
        for order, eng in designs:
            s = design_seed(args.seed, [int(c) for c in order])
            reference[order] = max(
                max_reach(eng, 1_000_000, s, 32).r_max,
                max_reach(eng, 1_000_000, s + 1, 32).r_max,
            )
        print(f"{len(designs)} designs: " + " ".join(o for o, _ in designs))
        ref = np.array([reference[o] for o, _ in designs])
        print(
            f"reference R_max [m]: min {ref.min():.4f}  median {np.median(ref):.4f}  "
            f"max {ref.max():.4f}  (robot1 {reference['1234567']:.4f}, "
            f"robot2 {reference['7642315']:.4f})"
        )
        print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
        print()
        print(
            f"{'samples':>8} {'starts':>6} {'at ref':>7} {'worst gap [m]':>14} "
            f"{'s/design':>9} {'cpu s':>6} {'load':>5}"
        )
        for samples in SAMPLES:
            for starts in STARTS:
                hits, worst = 0, 0.0
                t0, c0 = time.perf_counter(), time.process_time()
                for order, eng in designs:
                    s = design_seed(args.seed, [int(c) for c in order])
                    gap = reference[order] - max_reach(eng, samples, s, starts).r_max
                    hits += gap < TOL
                    worst = max(worst, gap)
                per = (time.perf_counter() - t0) / len(designs)
                cpu = (time.process_time() - c0) / len(designs)
                print(
                    f"{samples:>8} {starts:>6} {hits:>3}/{len(designs):<3} {worst:>14.2e} "
                    f"{per:>9.3f} {cpu:>6.3f} {os.getloadavg()[0]:>5.1f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
