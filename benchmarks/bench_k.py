"""Microseconds per K (Eq. (3)): the compiled kernel against the one it replaced, in one run.

``k_measure`` of :mod:`ftrobot.kinematics.k_kernel` (LQ of J, one tridiagonal
reduction, the secular equations of all joints side by side) against the kernel
of commit ``--old`` (default ``1a7fa24``, before issue 30: a cyclic Jacobi
eigen-decomposition of ``J J^T`` and a secular equation per joint), loaded
from git into a temporary module. Both run on the same Jacobians on one
thread, interleaved repeat by repeat, so that they share the machine's load;
the figure is the best CPU time of ``--repeat`` passes over all of them:

* random revolute Jacobians (unit axes ``w``, points ``p`` at a scale from 0.3
  to 2.3: columns ``[p x w; w]``, seeded), the pose (6 rows) and the position
  (3 rows) task;
* Robot 1's Jacobians at seeded random configurations, both tasks.

The third column is :func:`ftrobot.kinematics.k_lanes.k_lanes`, the same K on
lanes of SIMD (many Jacobians side by side, what ``BatchEngine.fault_tolerance``
runs), with whether its every ``^f sigma_m`` equals ``k_measure``'s bit for bit,
and the fourth :func:`ftrobot.kinematics.k_lanes.k_lanes_least`, K alone (what
``BatchEngine.k`` runs: only the joints that can be the worst iterate to the
end), with whether its K equals ``k_measure``'s bit for bit.

It also prints, per set, the largest error of each kernel against numpy's SVD
of every ``^f J`` in units of ``eps sigma_1`` (the bound of the kernel's
docstring), on the first ``--check`` Jacobians.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_k.py [--jacobians 20000] [--repeat 7]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numba as nb
import numpy as np
from old_source import module_at

from ftrobot import load_robot
from ftrobot.kinematics import k_kernel
from ftrobot.kinematics.k_kernel import TaskRows
from ftrobot.kinematics.k_lanes import k_lanes, k_lanes_least, new_k_lane_buffers

TASKS = {"pose": TaskRows(0, 6), "position": TaskRows(0, 3)}
EPS = float(np.finfo(float).eps)


def old_kernel(rev: str, folder: Path) -> ModuleType:
    """``ftrobot/kinematics/k_kernel.py`` at git revision ``rev``, imported from ``folder``."""
    return module_at(rev, "ftrobot/kinematics/k_kernel.py", folder)


def timing_loop(kernel: ModuleType):
    """A compiled loop of ``kernel.k_measure`` over a stack of Jacobians."""

    @nb.njit(cache=False)
    def run(jacs, task, out, sig):
        kb = kernel.new_k_buffers(jacs.shape[2])
        for s in range(jacs.shape[0]):
            out[s], _w = kernel.k_measure(jacs[s], task, kb)
            for f in range(jacs.shape[2]):
                sig[s, f] = kb.sig[f]

    return run


def lanes_run(jacs: np.ndarray, task: TaskRows, out: np.ndarray, sig: np.ndarray) -> None:
    """:func:`k_lanes` over the stack (its own buffers, as ``batch_k``'s tasks have)."""
    worst = np.empty(len(jacs), np.int64)
    buffers = new_k_lane_buffers(jacs.shape[2])
    k_lanes(jacs, 0, len(jacs), task.first, task.m, buffers, out, worst, sig)


def least_run(jacs: np.ndarray, task: TaskRows, out: np.ndarray, sig: np.ndarray) -> None:
    """K alone over the stack, as ``BatchEngine.k`` runs it: :func:`k_lanes_least` for the
    pose task (``sig`` is not written), :func:`k_lanes` for the position task."""
    worst = np.empty(len(jacs), np.int64)
    buffers = new_k_lane_buffers(jacs.shape[2])
    if task.m == 6:
        k_lanes_least(jacs, 0, len(jacs), task.first, buffers, out, worst, 1.0)
    else:
        k_lanes(jacs, 0, len(jacs), task.first, task.m, buffers, out, worst, sig)


def random_jacobians(count: int, seed: int) -> np.ndarray:
    """Random revolute Jacobians ``[p x w; w]``, unit axes, point scales 0.3 .. 2.3."""
    rng = np.random.default_rng(seed)
    out = np.empty((count, 6, 7))
    for i in range(count):
        w = rng.normal(size=(7, 3))
        w /= np.linalg.norm(w, axis=1, keepdims=True)
        p = (0.3 + (i % 200) / 100) * rng.normal(size=(7, 3))
        out[i] = np.vstack([np.cross(p, w).T, w.T])
    return out


def robot_jacobians(count: int, seed: int) -> np.ndarray:
    """Robot 1's 6 x 7 Jacobians at seeded random configurations."""
    arm = load_robot("robot1")
    qs = arm.random_configurations(count, np.random.default_rng(seed))
    return np.array([arm.jacobian(q) for q in qs])


def svd_error(jacs: np.ndarray, task: TaskRows, sig: np.ndarray) -> float:
    """Largest ``|sigma - svd| / (eps sigma_1)`` over the Jacobians and joints."""
    worst = 0.0
    for jac, s in zip(jacs, sig, strict=True):
        sub = jac[task.first : task.first + task.m]
        ref = [np.linalg.svd(np.delete(sub, f, 1), compute_uv=False).min() for f in range(7)]
        worst = max(worst, float(np.abs(s - ref).max() / (EPS * np.linalg.norm(sub, 2))))
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jacobians", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--check", type=int, default=2000, help="Jacobians checked by SVD")
    parser.add_argument("--old", default="1a7fa24", help="git revision of the old kernel")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    print(
        f"machine: {os.cpu_count()} cores, NUMBA_NUM_THREADS="
        f"{os.environ.get('NUMBA_NUM_THREADS', 'unset')}, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    sets = {
        "random": random_jacobians(args.jacobians, args.seed),
        "robot1": robot_jacobians(args.jacobians, args.seed + 1),
    }
    with tempfile.TemporaryDirectory() as folder:
        old = old_kernel(args.old, Path(folder))
        runs = {
            "old": timing_loop(old),
            "new": timing_loop(k_kernel),
            "lanes": lanes_run,
            "least": least_run,
        }
        print(
            f"{'set':<8} {'task':<9} {'old us/K':>9} {'new us/K':>9} {'ratio':>6}"
            f" {'lanes us/K':>10} {'new/lanes':>9} {'same bits':>9}"
            f" {'K alone us':>10} {'/lanes':>6} {'same K':>6}"
            f"   {'old err':>9} {'new err':>9}  (err: max |sigma - svd| / (eps sigma_1))"
        )
        for name, jacs in sets.items():
            for task_name, task in TASKS.items():
                out = {key: np.empty(len(jacs)) for key in runs}
                sig = {key: np.empty((len(jacs), 7)) for key in runs}
                for key, run in runs.items():  # compile
                    run(jacs[:2], task, out[key][:2], sig[key][:2])
                best = dict.fromkeys(runs, np.inf)
                for _ in range(args.repeat):
                    for key, run in runs.items():
                        t0 = time.process_time()
                        run(jacs, task, out[key], sig[key])
                        best[key] = min(best[key], time.process_time() - t0)
                us = {key: 1e6 * best[key] / len(jacs) for key in runs}
                check = slice(0, min(args.check, len(jacs)))
                err = {key: svd_error(jacs[check], task, sig[key][check]) for key in ("old", "new")}
                same = np.array_equal(sig["lanes"].view(np.int64), sig["new"].view(np.int64))
                same_k = np.array_equal(out["least"].view(np.int64), out["new"].view(np.int64))
                print(
                    f"{name:<8} {task_name:<9} {us['old']:9.3f} {us['new']:9.3f} "
                    f"{us['old'] / us['new']:6.2f} {us['lanes']:10.3f} "
                    f"{us['new'] / us['lanes']:9.2f} {same!s:>9} "
                    f"{us['least']:10.3f} {us['least'] / us['lanes']:6.2f} {same_k!s:>6}   "
                    f"{err['old']:9.3g} {err['new']:9.3g}"
                )
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
