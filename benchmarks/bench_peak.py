"""How near the core's peak each kernel runs: floating-point operations per second, in one run.

The peak is measured, not taken from a data sheet: a compiled loop of fused
multiply-adds on 16 independent accumulators of 4 doubles (the most AVX2
with FMA can keep in flight), whose rate is what one core of this machine
gives numba-compiled code; the best of a measurement before the kernels and
one after (the shared host's speed drifts: 26-45 GFlop/s in runs an hour
apart). Then, on one thread, each kernel's time per call
on seeded inputs (best of ``--repeat`` passes), with its floating-point
operations per call counted from the source (a multiply, add, subtract,
divide or square root is one; a fused multiply-add two; ``sincos`` 40;
``atan2`` 40, the operations of a libm ``atan2``; the counts are for a
7-joint arm whose joints turn about z and whose fixed placements turn
about x, as Robot 1):

* ``fk_jac``: 883 per configuration (7 joints x 109: placement 36, axis 15,
  ``sincos`` 40, turn 18; the tip's placement 36; 7 cross products 12);
* ``fk_jac_lanes``: the same 883 per configuration, :data:`LANES` side by side;
* an IK step (``ik_solve``, one at a time): 1,660 (FK 883, error 120,
  normal matrix 315, Cholesky and solves 172, joint step 112, update 58),
  timed as whole solves over their steps;
* the same step on lanes (``ik_lanes``);
* ``k_measure`` (K of Eq. (3), pose task): about 4,300 (LQ 400, Q 760,
  Gram 112, tridiagonal 200, Laguerre 4.5 x 144, secular 4.2 x 7 x 72),
  the iteration counts measured on random Jacobians.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_peak.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import os
import time

import numba as nb
import numpy as np

from ftrobot import load_robot
from ftrobot.arm.ik import IKOptions
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.fk import fk_jac
from ftrobot.kinematics.fk_lanes import fk_jac_lanes
from ftrobot.kinematics.ik_lanes import LANES
from ftrobot.kinematics.k_kernel import TaskRows, k_measure, new_k_buffers

FLOPS = {
    "fk_jac": 883,
    "fk_jac_lanes": 883,
    "IK step, one at a time": 1660,
    "IK step, lanes": 1660,
    "k_measure": 4300,
}


@nb.njit(fastmath={"contract"}, cache=False)
def _fma_peak(x, reps):
    """16 independent chains of ``a = a * b + c`` on 4 doubles each: 2 flops per lane and step."""
    acc = np.empty((16, 4))
    for i in range(16):
        for j in range(4):
            acc[i, j] = x[i * 4 + j]
    for _ in range(reps):
        for i in range(16):
            for j in range(4):
                acc[i, j] = acc[i, j] * 0.999999 + 1e-7
    s = 0.0
    for i in range(16):
        for j in range(4):
            s += acc[i, j]
    return s


@nb.njit(cache=False)
def _fk_loop(qs, chain, reps):
    r, p, jac = np.empty((3, 3)), np.empty(3), np.empty((6, qs.shape[1]))
    s = 0.0
    for _ in range(reps):
        for i in range(qs.shape[0]):
            fk_jac(qs[i], chain, r, p, jac)
            s += jac[0, 0]
    return s


@nb.njit(cache=False)
def _fk_lanes_loop(blocks, chain, reps):
    n = blocks.shape[1]
    lanes = blocks.shape[2]
    fr, fp, jac = np.empty((9, lanes)), np.empty((3, lanes)), np.empty((6, n, lanes))
    s = 0.0
    for _ in range(reps):
        for b in range(blocks.shape[0]):
            fk_jac_lanes(blocks[b], chain, fr, fp, jac, lanes)
            s += jac[0, 0, 0]
    return s


@nb.njit(cache=False)
def _k_loop(jacs, task, reps):
    kb = new_k_buffers(jacs.shape[2])
    s = 0.0
    for _ in range(reps):
        for i in range(jacs.shape[0]):
            k, _w = k_measure(jacs[i], task, kb)
            s += k
    return s


def best_of(repeat: int, fn) -> float:  # type: ignore[no-untyped-def]
    """Best CPU time [s] of ``repeat`` calls of ``fn``."""
    best = np.inf
    for _ in range(repeat):
        t = time.process_time()
        fn()
        best = min(best, time.process_time() - t)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--targets", type=int, default=2000)
    args = parser.parse_args()
    nb.set_num_threads(1)
    print(
        f"machine: {os.cpu_count()} cores, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    chain = engine.chain.arrays
    rng = np.random.default_rng(11)

    x = rng.uniform(0.5, 1.0, 64)
    reps = 2_000_000
    _fma_peak(x, 10)

    def peak_rate() -> float:
        return 16 * 4 * 2 * reps / best_of(args.repeat, lambda: _fma_peak(x, reps))

    peak = peak_rate()

    qs = np.ascontiguousarray(arm.random_configurations(32 * LANES, rng))
    blocks = np.ascontiguousarray(qs.reshape(32, LANES, arm.n).transpose(0, 2, 1))
    _fk_loop(qs[:2], chain, 1)
    _fk_lanes_loop(blocks[:1], chain, 1)
    seconds = {
        "fk_jac": best_of(args.repeat, lambda: _fk_loop(qs, chain, 20)) / (20 * qs.shape[0]),
        "fk_jac_lanes": best_of(args.repeat, lambda: _fk_lanes_loop(blocks, chain, 20))
        / (20 * qs.shape[0]),
    }
    jacs = np.ascontiguousarray(engine.fk_jacobian(qs)[2])
    _k_loop(jacs[:2], TaskRows(0, 6), 1)
    seconds["k_measure"] = best_of(args.repeat, lambda: _k_loop(jacs, TaskRows(0, 6), 5)) / (
        5 * jacs.shape[0]
    )
    targets = arm.random_configurations(args.targets, rng)
    rots, pos, _ = engine.fk_jacobian(targets)
    for lanes, name in ((False, "IK step, one at a time"), (True, "IK step, lanes")):
        engine.lanes = lanes
        engine.options = IKOptions()
        steps = int(engine.ik(pos, rots).iterations.sum())
        seconds[name] = best_of(args.repeat, lambda: engine.ik(pos, rots)) / steps
    peak = max(peak, peak_rate())  # before and after the kernels: the best of both
    print(f"peak of one core (FMA loop, best before and after): {peak / 1e9:.1f} GFlop/s")
    print(f"{'kernel':<24} {'flops':>6} {'ns/call':>8} {'GFlop/s':>8} {'of peak':>8}")
    for name, s in seconds.items():
        rate = FLOPS[name] / s
        print(f"{name:<24} {FLOPS[name]:>6} {s * 1e9:>8.1f} {rate / 1e9:>8.2f} {rate / peak:>8.1%}")
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
