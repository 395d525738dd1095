"""Benchmarks of the global analysis, run side by side in one process.

(a) the full analysis of Robot 1 (R_max from 1,000,000 joint vectors, then all four
    volumes from --samples workspace samples, 10 restarts), wall time, as
    ``ftrobot analyze robot1`` runs it and with the path reading (--track-path) too;
(b) IK on the same reachable pose targets (FK of random joint vectors, started from the
    design point): the batched engine, a straightforward per-sample Pinocchio DLS loop
    in Python (ftrobot.arm.ik.solve_ik) and Robotics Toolbox for Python's C++ ``ik_LM``
    (``robot.ets()`` built once), in microseconds per solve and success rate, every
    success verified with Pinocchio FK;
(c) FK + Jacobian evaluations per second: the batched kernel against Pinocchio.

    python benchmarks/bench_analysis.py [--samples 1000000] [--targets 2000] [--skip-a]

Machines here are shared: compare the ratios printed in one run.
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np
import pinocchio as pin

from ftrobot import load_robot
from ftrobot.arm.ik import solve_ik
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.analysis import analyze
from ftrobot.workspace.options import VolumeOptions

POS_TOL = 1e-4  # [m] common check of every method's successes
ROT_TOL = 1e-4  # [rad]
RESTARTS = 20  # random restarts for the failures (ik_LM makes up to 100 searches)


def verified(arm, q, target) -> bool:  # type: ignore[no-untyped-def]
    """Pinocchio FK of q meets the target; full-turn joints are wrapped into range first."""
    q = arm.clip_to_limits(np.asarray(q, dtype=float))
    m = arm.forward_kinematics(q)
    return bool(
        np.linalg.norm(m.translation - target.translation) <= POS_TOL
        and np.linalg.norm(pin.log3(target.rotation @ m.rotation.T)) <= ROT_TOL
        and arm.within_limits(q)
    )


def bench_ik(targets: int, seed: int) -> list[tuple[str, float, float, float]]:
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    rng = np.random.default_rng(seed)
    qs = arm.random_configurations(targets, rng)
    rots, pos, _ = engine.fk_jacobian(qs)
    poses = [pin.SE3(rots[i], pos[i]) for i in range(targets)]
    rows = []

    # Batched engine, one thread (per core), then every core; restarts for the failures.
    for threads in (1, min(2, os.cpu_count() or 1)):
        numba.set_num_threads(threads)
        engine.ik(pos[:10], rots[:10])  # compiled already; warm caches
        best = np.inf
        for _ in range(3):
            t = time.perf_counter()
            res = engine.ik(pos, rots)
            q = res.q.copy()
            ok = res.success.copy()
            r = np.random.default_rng(seed + 1)
            for _attempt in range(RESTARTS):
                todo = np.flatnonzero(~ok)
                if todo.size == 0:
                    break
                starts = arm.random_configurations(todo.size, r)
                again = engine.ik(pos[todo], rots[todo], q0=starts)
                q[todo[again.success]] = again.q[again.success]
                ok[todo[again.success]] = True
            best = min(best, time.perf_counter() - t)
        first = float(res.success.mean())
        ver = np.mean([verified(arm, q[i], poses[i]) for i in range(targets)])
        rows.append(
            (
                f"ftrobot batched, {threads} thread(s), <={RESTARTS} restarts",
                best / targets * 1e6,
                float(ok.mean()),
                float(ver),
            )
        )
        rows.append((f"  (design-point start only, {threads} thread(s))", np.nan, first, np.nan))
    numba.set_num_threads(1)

    # Straightforward per-sample Pinocchio DLS loop in Python (the reference solver).
    count = min(targets, 400)
    t = time.perf_counter()
    sols = [
        solve_ik(arm, poses[i], restarts=RESTARTS, rng=np.random.default_rng(i))
        for i in range(count)
    ]
    dt = time.perf_counter() - t
    rows.append(
        (
            f"Pinocchio DLS loop in Python (ftrobot.arm.ik), <={RESTARTS} restarts",
            dt / count * 1e6,
            float(np.mean([s.success for s in sols])),
            float(np.mean([verified(arm, s.q, poses[i]) for i, s in enumerate(sols)])),
        )
    )

    try:
        import roboticstoolbox as rtb
    except ImportError:
        rows.append(
            (
                "roboticstoolbox ik_LM: not installed (pip install -e '.[bench]')",
                np.nan,
                np.nan,
                np.nan,
            )
        )
        return rows
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        robot = rtb.Robot.URDF(str(arm.urdf_path))
    ets = robot.ets(end="tool")
    q0 = arm.design_q
    ets.ik_LM(poses[0].homogeneous, q0=q0)
    # tol bounds E = 0.5 |e|^2: 1e-6 (the default) allows ~1.4 mm; 1e-10 ~ 14 um, close to
    # ftrobot's 1e-6 L position and 1e-6 rad orientation tolerances.
    for tol in (1e-6, 1e-10):
        t = time.perf_counter()
        out = [ets.ik_LM(p.homogeneous, q0=q0, tol=tol) for p in poses]
        dt = time.perf_counter() - t
        rows.append(
            (
                f"Robotics Toolbox ets.ik_LM (C++), slimit 100, tol {tol:g}",
                dt / targets * 1e6,
                float(np.mean([bool(o.success) for o in out])),
                float(
                    np.mean([verified(arm, np.asarray(o.q), poses[i]) for i, o in enumerate(out)])
                ),
            )
        )
    return rows


def bench_fk(count: int) -> list[tuple[str, float]]:
    arm = load_robot("robot1")
    engine = BatchEngine(arm)
    qs = arm.random_configurations(count, np.random.default_rng(0))
    numba.set_num_threads(1)
    engine.fk_jacobian(qs[:10])
    t = time.perf_counter()
    engine.fk_jacobian(qs)
    batched = count / (time.perf_counter() - t)
    model, data, fid = arm.model, arm.data, arm.tip_id
    n = min(count, 50_000)
    t = time.perf_counter()
    for q in qs[:n]:
        pin.framesForwardKinematics(model, data, q)
        pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    loop = n / (time.perf_counter() - t)
    return [
        ("ftrobot batched kernel, 1 thread", batched),
        ("Pinocchio from Python (FK + frame Jacobian per call)", loop),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--targets", type=int, default=2000)
    parser.add_argument("--skip-a", action="store_true")
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    if not args.skip_a:
        numba.set_num_threads(os.cpu_count() or 1)
        arm = load_robot("robot1")
        analyze(arm, VolumeOptions(samples=2000), reach_samples=2000)  # compile
        # As `ftrobot analyze robot1 --samples N` runs it, then with the path reading too.
        for track, label in ((False, "as the CLI runs it"), (True, "with --track-path")):
            t = time.perf_counter()
            res = analyze(arm, VolumeOptions(samples=args.samples, track_path=track))
            wall = time.perf_counter() - t
            print(
                f"\n(a) full analysis of robot1 {label}, {args.samples:,} samples, restarts "
                f"{res.options.restarts}, {os.cpu_count()} threads: {wall:.1f} s wall "
                f"(R_max and wrist reach {res.reach_seconds:.1f} s, volumes {res.seconds:.1f} s, "
                f"{res.report.counts['ik_iterations']:,} IK steps)"
            )
        print(res.table())
    print(f"\n(b) IK on {args.targets} reachable pose targets of robot1 from the design point")
    print(f"{'method':<62} {'us/solve':>9} {'success':>8} {'verified':>9}")
    rows = bench_ik(args.targets, 7)
    for name, us, succ, ver in rows:
        print(f"{name:<62} {us:>9.1f} {succ:>8.3f} {ver:>9.3f}")
    ours = rows[0][1]
    for name, us, _s, _v in rows:
        if name.startswith("Robotics"):
            print(
                f"ratio {name.split(',')[-1].strip()} ik_LM / ftrobot (1 thread): {us / ours:.1f}x"
            )
    print("\n(c) FK + Jacobian evaluations per second")
    fk = bench_fk(200_000)
    for name, rate in fk:
        print(f"{name:<62} {rate:>12,.0f}/s")
    print(f"ratio: {fk[0][1] / fk[1][1]:.1f}x")


if __name__ == "__main__":
    main()
