"""Benchmark (b): IK on the same reachable pose targets, side by side in one process.

The targets are the forward kinematics of ``--targets`` seeded random joint
vectors of Robot 1. Every method starts from the design point and is timed in
CPU time on one thread, the best of several passes (5 for the batched engine,
3 for the others: the machines are shared, and a single pass of the others
would weigh their noise against ftrobot's best):

* one search each: the batched engine (``BatchEngine.ik``, with the classic
  and with the adaptive step rule of :class:`ftrobot.arm.ik.IKOptions`, on
  lanes of SIMD and one target at a time), the per-sample
  Pinocchio loop in Python (``ftrobot.arm.ik.solve_ik``, at most 400 targets)
  and Robotics Toolbox for Python's C++ ``ETS.ik_LM`` (``slimit=1``);
* with restarts: the batched engine with up to 20 random restarts for the
  failures, the Pinocchio loop with as many, ``ik_LM`` with its 100 searches.

``ik_LM`` runs on an ETS built from ftrobot's own chain arrays (one fixed
transform and one rotation per joint, :func:`ets_from_chain`), so that both
solve the same kinematics. Every reported success is verified with Pinocchio
FK at one common tolerance (1e-4 m and 1e-4 rad, within the joint limits).

    python benchmarks/bench_ik.py [--targets 2000] [--seed 7]
    pip install -e ".[bench]"     # Robotics Toolbox for Python
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import pinocchio as pin

from ftrobot import load_robot
from ftrobot.arm.ik import IKOptions, solve_ik
from ftrobot.arm.model import ArmModel
from ftrobot.kinematics.chain import Chain
from ftrobot.kinematics.engine import BatchEngine

POS_TOL = 1e-4  # [m] the common check of every method's successes
ROT_TOL = 1e-4  # [rad]
RESTARTS = 20  # random restarts for the failures (ik_LM makes up to 100 searches)
PINOCCHIO_TARGETS = 400  # the Python loop is slow: at most this many targets
#: Timed passes of the Pinocchio loop and of ik_LM, the best kept (the batched engine: 5).
PASSES = 3


@dataclass(frozen=True)
class Row:
    """One method's figures: µs per solve (CPU time, one thread), success and verified rates."""

    name: str
    us: float
    success: float
    verified: float
    steps: float = float("nan")


def verified(arm: ArmModel, q: Any, target: pin.SE3) -> bool:
    """Pinocchio FK of ``q`` meets ``target``; full-turn joints are wrapped into range first."""
    q = arm.clip_to_limits(np.asarray(q, dtype=float))
    m = arm.forward_kinematics(q)
    return bool(
        np.linalg.norm(m.translation - target.translation) <= POS_TOL
        and np.linalg.norm(pin.log3(target.rotation @ m.rotation.T)) <= ROT_TOL
        and arm.within_limits(q)
    )


def ets_from_chain(chain: Chain) -> Any:
    """Robotics Toolbox ETS of a chain: per joint its fixed placement, then its rotation.

    The tip placement closes the sequence. Joints about a general axis have
    no ET; the bundled robots turn about coordinate axes only.
    """
    import roboticstoolbox as rtb

    rotations = (rtb.ET.Rx, rtb.ET.Ry, rtb.ET.Rz)
    ets = rtb.ETS()
    for i in range(chain.n):
        placement = np.eye(4)
        placement[:3, :3], placement[:3, 3] = chain.rotations[i], chain.translations[i]
        if int(chain.kinds[i]) > 2:
            raise ValueError(f"joint {i + 1} turns about a general axis: no ET for it")
        joint = rotations[int(chain.kinds[i])](qlim=[chain.lower[i], chain.upper[i]])
        if not np.array_equal(placement, np.eye(4)):
            ets = ets * rtb.ET.SE3(placement)
        ets = ets * joint
    tip = np.eye(4)
    tip[:3, :3], tip[:3, 3] = chain.rotations[-1], chain.translations[-1]
    return ets * rtb.ET.SE3(tip)


def _batched(
    engine: BatchEngine, pos: np.ndarray, rots: np.ndarray, restarts: int, seed: int
) -> tuple[float, np.ndarray, np.ndarray, int]:
    """Best of 5 CPU times [s] of the batched engine (one thread), its q, success, IK steps."""
    arm = engine.arm
    engine.ik(pos[:10], rots[:10])  # compiled already; warm the caches
    best = np.inf
    for _ in range(5):
        t = time.process_time()
        res = engine.ik(pos, rots)
        q, ok, steps = res.q.copy(), res.success.copy(), int(res.iterations.sum())
        r = np.random.default_rng(seed + 1)
        for _attempt in range(restarts):
            todo = np.flatnonzero(~ok)
            if todo.size == 0:
                break
            again = engine.ik(pos[todo], rots[todo], q0=arm.random_configurations(todo.size, r))
            q[todo[again.success]] = again.q[again.success]
            ok[todo[again.success]] = True
            steps += int(again.iterations.sum())
        best = min(best, time.process_time() - t)
    return best, q, ok, steps


def bench_ik(targets: int, seed: int) -> list[Row]:
    """All rows of benchmark (b), one search first, then with restarts."""
    numba.set_num_threads(1)
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    qs = arm.random_configurations(targets, np.random.default_rng(seed))
    rots, pos, _ = engine.fk_jacobian(qs)
    poses = [pin.SE3(rots[i], pos[i]) for i in range(targets)]

    def rate(qs_out: Any, count: int) -> float:
        return float(np.mean([verified(arm, qs_out[i], poses[i]) for i in range(count)]))

    rows = []
    count = min(targets, PINOCCHIO_TARGETS)
    try:
        ets = ets_from_chain(engine.chain)
    except ImportError:
        ets = None
    for restarts in (0, RESTARTS):
        label = "one search" if restarts == 0 else f"<= {restarts} restarts"
        for rule in ("classic", "adaptive"):
            engine.options = IKOptions(adaptive=rule == "adaptive")
            for lanes in (True, False):
                engine.lanes = lanes
                dt, q, ok, steps = _batched(engine, pos, rots, restarts, seed)
                way = "lanes" if lanes else "one at a time"
                rows.append(
                    Row(
                        f"ftrobot BatchEngine.ik ({rule} rule, {way}), {label}",
                        dt / targets * 1e6,
                        float(ok.mean()),
                        rate(q, targets),
                        steps / targets,
                    )
                )
            engine.lanes = True
        dt = np.inf
        for _ in range(PASSES):
            t = time.process_time()
            sols = [
                solve_ik(arm, poses[i], restarts=restarts, rng=np.random.default_rng(i))
                for i in range(count)
            ]
            dt = min(dt, time.process_time() - t)
        rows.append(
            Row(
                f"Pinocchio loop in Python (ftrobot.arm.ik), {label} ({count} targets)",
                dt / count * 1e6,
                float(np.mean([s.success for s in sols])),
                rate([s.q for s in sols], count),
                float(np.mean([s.iterations for s in sols])),
            )
        )
        if ets is None:
            continue
        searches = 1 if restarts == 0 else 100
        ets.ik_LM(poses[0].homogeneous, q0=arm.design_q)  # load the extension
        # tol bounds E = 0.5 |e|^2: 1e-6 (the default) allows ~1.4 mm, 1e-10 ~14 um.
        for tol in (1e-6, 1e-10):
            dt = np.inf
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for _ in range(PASSES):
                    t = time.process_time()
                    out = [
                        ets.ik_LM(p.homogeneous, q0=arm.design_q, tol=tol, slimit=searches)
                        for p in poses
                    ]
                    dt = min(dt, time.process_time() - t)
            rows.append(
                Row(
                    f"Robotics Toolbox ETS.ik_LM (C++), {searches} search(es), tol {tol:g}",
                    dt / targets * 1e6,
                    float(np.mean([bool(o.success) for o in out])),
                    rate([np.asarray(o.q) for o in out], targets),
                    float(np.mean([o.iterations for o in out])),
                )
            )
    if ets is None:
        missing = "roboticstoolbox: not installed (pip install -e '.[bench]')"
        rows.append(Row(missing, np.nan, np.nan, np.nan))
    return rows


def print_rows(rows: list[Row]) -> None:
    """The table, then each method's time over the adaptive batched engine's, same budget."""
    print(f"{'method':<72} {'us/solve':>9} {'success':>8} {'verified':>9} {'steps':>6}")
    for row in rows:
        print(
            f"{row.name:<72} {row.us:>9.2f} {row.success:>8.4f} {row.verified:>9.4f} "
            f"{row.steps:>6.1f}"
        )
    base_name = "ftrobot BatchEngine.ik (adaptive rule, lanes)"
    ours = {row.name.split(", ")[-1]: row.us for row in rows if row.name.startswith(base_name)}
    for row in rows:
        if row.name.startswith(base_name):
            continue
        one = "one search" in row.name or "1 search" in row.name
        base = ours["one search"] if one else ours[f"<= {RESTARTS} restarts"]
        print(f"ratio {row.name} / ftrobot adaptive on lanes: {row.us / base:.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    print(f"(b) IK on {args.targets} reachable pose targets of robot1 from the design point")
    print_rows(bench_ik(args.targets, args.seed))
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
