"""Speed of the compiled self-motion tracer: microseconds per step, milliseconds per loop.

Traces the loops through ``--loops`` random configurations of a robot (seeded)
with :func:`ftrobot.kinematics.trace_kernel.trace_loop` on one thread, as the
per-sample use will call it: buffers allocated once, no points recorded
(``TracePoints`` of zero rows), then once more recording the points, then in
the threshold mode the volume measures use (thresholds ``--bands``, as
``V_FT_best`` / ``V_FT_loop(K>0.2)`` and ``(K>0)`` compare: K only where an
extreme changes band), once following the least K (a design-point loop) and
once not. Also times the parts of one step on one Jacobian: FK + Jacobian,
K (Eq. (3)), the threshold mode's ``k_above`` and ``rank_above`` and the
post-failure determinant signs, and the peak refinement's cost in each mode:
the time with it (the default) and without (``P_REFINE`` 0, interleaved), the
steps it searched and its K evaluations.

    python benchmarks/bench_self_motion.py [--robot robot1] [--loops 200] [--step 0.1]

Machines here are shared: take the best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import time

import numba as nb
import numpy as np

from ftrobot import load_robot
from ftrobot.kinematics import fk, k_kernel
from ftrobot.kinematics import trace_kernel as tk
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.kinematics.kernel_cache import stamp_kernels
from ftrobot.kinematics.self_motion import TraceOptions


@nb.njit(cache=True)
def _trace_all(qs, chain, params, tb, kb, pts, summary, out):
    for i in range(qs.shape[0]):
        tk.trace_loop(qs[i], chain, params, tb, kb, pts, summary)
        for j in range(summary.shape[0]):
            out[i, j] = summary[j]


@nb.njit(cache=True)
def _fk(q, chain, tb, reps):
    for _ in range(reps):
        fk.fk_jac(q, chain, tb.r, tb.p, tb.jac)


@nb.njit(cache=True)
def _k(tb, kb, reps):
    for _ in range(reps):
        k_kernel.k_measure(tb.jac, tk.POSE_ROWS, kb.k)


@nb.njit(cache=True)
def _k_above(tb, kb, reps):
    for _ in range(reps):
        k_kernel.k_above(tb.jac, tk.POSE_ROWS, 0.2, kb.k)


@nb.njit(cache=True)
def _rank_above(tb, kb, reps):
    for _ in range(reps):
        k_kernel.rank_above(tb.jac, tk.POSE_ROWS, 1e-6, kb.k)


@nb.njit(cache=True)
def _signs(tb, kb, reps):
    for _ in range(reps):
        k_kernel.det_signs(tb.jac, tk.POSE_ROWS, kb.work, kb.signs)


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


# The loops above are cached with ftrobot's kernels linked into them: tie their cache to
# the kernels' sources as ftrobot's own modules do, or an edit of the tracer would be
# timed with the tracer of this file's first run.
stamp_kernels(globals())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="robot1")
    ap.add_argument("--loops", type=int, default=200)
    ap.add_argument("--step", type=float, default=TraceOptions().step)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bands", default="1e-6,0.2", help="K thresholds of the threshold mode")
    args = ap.parse_args()

    arm = load_robot(args.robot)
    engine = BatchEngine(arm)
    chain = engine.chain.arrays
    opts = TraceOptions(step=args.step)
    params = opts.params(engine.length_scale)
    qs = np.ascontiguousarray(
        arm.random_configurations(args.loops, np.random.default_rng(args.seed))
    )
    tb, kb = tk.new_trace_buffers(arm.n), k_kernel.new_track_buffers(arm.n)
    summary = np.zeros(tk.SUMMARY_SIZE)
    out = np.zeros((args.loops, tk.SUMMARY_SIZE))
    none = tk.new_trace_points(0, arm.n)
    recorded = tk.new_trace_points(opts.max_steps + 1, arm.n)
    _trace_all(qs[:2], chain, params, tb, kb, none, summary, out[:2])  # compile
    _trace_all(qs[:2], chain, params, tb, kb, recorded, summary, out[:2])

    t_none = _best(lambda: _trace_all(qs, chain, params, tb, kb, none, summary, out), args.repeat)
    steps = out[:, tk.S_STEPS].sum()
    rejected = out[:, tk.S_REJECTED].sum()
    t_rec = _best(
        lambda: _trace_all(qs, chain, params, tb, kb, recorded, summary, out), args.repeat
    )
    bands = sorted(float(x) for x in args.bands.split(","))
    banded = np.concatenate([params, bands])
    banded[tk.P_K_COUNT] = len(bands)
    t_band = {}
    for watch in (1.0, 0.0):
        banded[tk.P_WATCH_MIN] = watch
        _trace_all(qs[:2], chain, banded, tb, kb, none, summary, out[:2])
        t_band[watch] = _best(
            lambda: _trace_all(qs, chain, banded, tb, kb, none, summary, out), args.repeat
        )
        assert out[:, tk.S_STEPS].sum() == steps  # the same path in both modes
    # the peak refinement's cost: each mode with it (the default) and without, interleaved
    refine_rows = []
    modes = [("K at every point", params.copy())]
    for watch, label in (
        (1.0, "threshold mode, following the least K"),
        (0.0, "threshold mode, largest K only"),
    ):
        modes.append((label, banded.copy()))
        modes[-1][1][tk.P_WATCH_MIN] = watch
    for label, p in modes:
        off = p.copy()
        off[tk.P_REFINE] = 0.0
        _trace_all(qs[:2], chain, off, tb, kb, none, summary, out[:2])
        t_on, t_off = np.inf, np.inf
        for _ in range(args.repeat):
            for which in (off, p):
                t0 = time.perf_counter()
                _trace_all(qs, chain, which, tb, kb, none, summary, out)
                t = time.perf_counter() - t0
                if which is off:
                    t_off = min(t_off, t)
                else:
                    t_on = min(t_on, t)
        work = out[:, [tk.S_REFINED, tk.S_REFINE_EVALS, tk.S_WINDOW_K]].sum(axis=0)
        refine_rows.append((label, t_on, t_off, work))
    reps = 20_000
    us_k = []
    for q in qs[:20]:  # K's eigen-solver takes a varying number of sweeps
        _fk(q, chain, tb, 1)
        us_k.append(_best(lambda: _k(tb, kb, reps), args.repeat) / reps * 1e6)
    part = {
        "FK + Jacobian": _best(lambda: _fk(qs[0], chain, tb, reps), args.repeat) / reps * 1e6,
        "K (k_measure, median)": float(np.median(us_k)),
        "k_above": _best(lambda: _k_above(tb, kb, reps), args.repeat) / reps * 1e6,
        "rank_above": _best(lambda: _rank_above(tb, kb, reps), args.repeat) / reps * 1e6,
        "det signs": _best(lambda: _signs(tb, kb, reps), args.repeat) / reps * 1e6,
    }

    closed = int(np.sum(out[:, tk.S_STOP] == tk.CLOSED))
    print(
        f"{arm.name}: {args.loops} loops (seed {args.seed}), step {args.step} rad, one thread, "
        f"best of {args.repeat}"
    )
    print(
        f"  {closed} closed; {steps:.0f} accepted steps ({steps / args.loops:.0f} per loop), "
        f"{rejected:.0f} rejected; mean length {out[:, tk.S_LENGTH].mean():.1f} rad"
    )
    print(
        f"  no points recorded: {t_none / steps * 1e6:.1f} us per accepted step, "
        f"{t_none / args.loops * 1e3:.2f} ms per loop"
    )
    print(
        f"  points recorded:    {t_rec / steps * 1e6:.1f} us per accepted step, "
        f"{t_rec / args.loops * 1e3:.2f} ms per loop"
    )
    for watch, label in ((1.0, "following the least K"), (0.0, "largest K only")):
        t = t_band[watch]
        print(
            f"  threshold mode, bands {bands}, {label}: {t / steps * 1e6:.1f} us per accepted "
            f"step, {t / args.loops * 1e3:.2f} ms per loop ({t_none / t:.2f}x)"
        )
    print("  parts of one step, us per call: " + ", ".join(f"{k} {v:.2f}" for k, v in part.items()))
    for label, t_on, t_off, (count, evals, window) in refine_rows:
        print(
            f"  peak refinement, {label}: {t_on / steps * 1e6:.2f} us per accepted step with it, "
            f"{t_off / steps * 1e6:.2f} without ({t_on / t_off:.3f}x); {count:.0f} steps "
            f"searched ({count / steps * 100:.2f}%), {evals:.0f} K evaluations on the loop and "
            f"{window:.0f} at recorded points ({(evals + window) / steps * 100:.1f}% of the steps)"
        )


if __name__ == "__main__":
    main()
