"""How many designs the full stage of a screened sweep will measure, projected from its store.

Reads a store of ``ftrobot sweep --measures full --screen-samples N`` (read
only, so it can run while the sweep does) and replays the full stage's rounds
with the rule of :mod:`ftrobot.sweep.screen`, in the sweep's own order (the
pending order of :func:`~ftrobot.sweep.screen.screen_state` does not change
between rounds). A design already measured enters with its full measures; a
pending one is **projected**: its full-stage counts are its screen estimates
scaled to the full stage's samples (V_6d is measured at those samples in both
stages, so it is exact; V_FT_best and each lock's retained fraction keep
their screen fractions). Prints

* the check of the projection on the designs measured so far (full minus
  screen estimate, mean and spread, per objective);
* the designs the full stage will measure in all, and its CPU time at the
  mean cost per design measured so far;
* the same count had the screen's bounds come from more samples (``--at N``,
  counts scaled likewise): what an intermediate stage at ``N`` samples could
  save at most, and, at the full stage's own samples, the floor no schedule
  of the same rule can go below;
* with ``--schedule N1,N2,... ``, the sweep with those refining stages
  (``--refine-samples``) replayed round by round: each round's designs get
  their next stage, a refined design's bounds are its projected counts at
  that stage's samples and the error of each bound accounts for every stage;
  its refining and full designs and CPU time (a refining stage at ``N``
  samples costs the store's mean for that stage if it has one, else the
  screen's CPU time per design times ``N`` over the screen's samples, an
  upper estimate: the screen's volume run at the full samples does not grow
  with ``N``). Without ``--schedule``, the store's own
  refining stages, if it has any. With ``--loop-cache FIXED,MS`` each
  schedule is also costed as a sweep with the loop cache
  (:mod:`ftrobot.sweep.loop_cache`), where a stage traces only the samples
  beyond its design's previous stage: ``REFINE`` CPU-s a refining stage and
  ``FULL`` a full one, plus ``MS`` milliseconds a sample the stage adds
  (``benchmarks/bench_loop_cache.py`` measures them).

A projection, not a measurement: the screen estimates are noisy, and the
least of 90 noisy lock estimates is biased low, so the count is rough (the
check line says by how much the measured designs moved).

Usage::

    python reproduce/screen_projection.py results/ranking_loops.sqlite [--at 4000 10000] \
        [--schedule 4000 --schedule 2000,8000 ...] [--full-cost 22] [--loop-cache 0.9,1.9,0.5]
"""

from __future__ import annotations

import argparse
import itertools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ftrobot.sweep.screen import (
    Objectives,
    bounds_matrix,
    interval_error,
    point_estimates,
    screen_state,
    store_levels,
)
from ftrobot.sweep.store import SweepStore


def scaled(block: Mapping[str, Any], ft: str, samples: int, of: int) -> dict[str, Any]:
    """``block`` (screen measures at ``of`` samples) with its fractions at ``samples`` instead.

    V_6d is kept (the screen measures it at the full stage's samples already).
    """
    k = samples / of
    c, n = block[ft]["count"], block[ft]["samples"]
    rows = []
    for r in block["failure"]["retained"]:
        m = round(r[5] * k)
        rows.append([r[0], r[1], r[2], r[3], round(r[4] / r[5] * m) if r[5] else 0, m])
    return {
        "V_6d": block["V_6d"],
        ft: {"count": round(c / n * samples), "samples": samples},
        "failure": {"retained": rows},
    }


def beaten(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """For each row of ``upper``: whether some row of ``lower`` is above it in every objective."""
    return np.any(np.all(lower[None, :, :] > upper[:, None, :], axis=2), axis=1)


def replay(
    order: list[int], upper: np.ndarray, lower: np.ndarray, measured: set[int], size: int
) -> int:
    """Designs measured in full by rounds of ``size`` in ``order`` under the drop rule."""
    status = np.zeros(len(upper), dtype=int)  # 0 pending, 1 full, 2 dropped
    for i in measured:
        status[i] = 1
    full = sorted(measured)
    while True:
        if full:
            pend = np.flatnonzero(status == 0)
            beats = beaten(lower[full], upper[pend])
            status[pend[beats]] = 2
        todo = [i for i in order if status[i] == 0][:size]
        if not todo:
            return int((status == 1).sum())
        status[todo] = 1
        full += todo


def refine_cost(
    designs: list[dict[str, Any]], params: Mapping[str, Any], samples: int, guess: float
) -> float:
    """Mean CPU-s of the store's refining stage at ``samples``, else ``guess``."""
    counts = list(params.get("refine_samples") or ())
    if samples not in counts:
        return guess
    k = counts.index(samples)
    cpu = [d["refine"][k]["cost"]["cpu_seconds"] for d in designs if len(d.get("refine") or ()) > k]
    return float(np.mean(cpu)) if cpu else guess


def replay_stages(
    order: list[int],
    uppers: list[np.ndarray],
    lower: np.ndarray,
    measured: set[int],
    size: int,
    start: np.ndarray | None = None,
) -> list[int]:
    """Designs reaching each stage by rounds of ``size``: ``uppers[k]`` are the bounds after
    stage ``k`` (0 the screen, then each refining stage); returns the count per refining stage
    and, last, the designs measured in full. ``start``: the stage each design has already
    had (the store's refining stages; not counted again)."""
    last = len(uppers) - 1
    level = np.zeros(len(lower), dtype=int) if start is None else start.copy()
    status = np.zeros(len(lower), dtype=int)  # 0 pending, 1 full, 2 dropped
    for i in measured:
        status[i] = 1
    full = sorted(measured)
    reached = [0] * len(uppers)
    while True:
        pend = np.flatnonzero(status == 0)
        if full and pend.size:
            up = np.array([uppers[level[i]][i] for i in pend]).reshape(len(pend), -1)
            beats = beaten(lower[full], up)
            status[pend[beats]] = 2
        todo = [i for i in order if status[i] == 0][:size]
        if not todo:
            return [*reached[1:], int((status == 1).sum())]
        for i in todo:
            if level[i] < last:
                level[i] += 1
                reached[level[i]] += 1
            else:
                status[i] = 1
                full.append(i)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("store")
    parser.add_argument("--at", type=int, nargs="*", default=[4000, 10000], metavar="N")
    parser.add_argument("--workers", type=int, nargs="*", default=[2, 32])
    parser.add_argument("--schedule", action="append", default=None, metavar="N1,N2,...")
    parser.add_argument("--full-cost", type=float, default=None, metavar="CPU_S",
                        help="CPU-s of a full design (default: the store's mean)")  # fmt: skip
    parser.add_argument("--refine-cost", type=float, default=None, metavar="CPU_S",
                        help="CPU-s of a refining stage (default: the store's mean at its "
                        "samples, else the screen's scaled)")  # fmt: skip
    parser.add_argument("--loop-cache", default=None, metavar="REFINE,FULL,MS",
                        help="also cost each schedule with the loop cache: REFINE CPU-s a "
                        "refining stage, FULL a full one, plus MS ms a sample beyond the "
                        "previous stage's")  # fmt: skip
    args = parser.parse_args()
    with SweepStore.read(args.store) as store:
        designs, params = store.designs(), store.meta["params"]
    designs = [d for d in designs if d.get("screen")]
    obj = Objectives.of(designs)
    n_full, n_screen = int(params["samples"]), int(params["screen_samples"])
    a = interval_error(float(params["alpha"]), math.factorial(len(designs[0]["dh"])))
    n_joints = len(designs[0]["dh"])
    state = screen_state(designs, float(params["alpha"]), n_joints, store_levels(params))
    index = {d["order"]: i for i, d in enumerate(designs)}
    measured = {i for i, d in enumerate(designs) if d.get("measures")}
    r = [float(d["r_max_m"]) for d in designs]
    full_blocks = [
        d["measures"] if d.get("measures") else scaled(d["screen"], obj.ft, n_full, n_screen)
        for d in designs
    ]
    lower = bounds_matrix(full_blocks, r, obj, a, upper=False)
    upper = bounds_matrix([d["screen"] for d in designs], r, obj, a, upper=True)
    # the sweep's order: measured designs first (already taken), then the pending order
    order = [index[o] for o in state.pending]
    order += [i for i in range(len(designs)) if i not in set(order) and i not in measured]

    done = [d for d in designs if d.get("measures")]
    print(f"{args.store}: {len(designs)} screened, {state.counts()}")
    if done:
        a_pts = np.array([point_estimates(d["r_max_m"], d["screen"], obj) for d in done])
        b_pts = np.array([point_estimates(d["r_max_m"], d["measures"], obj) for d in done])
        diff = 100 * (b_pts - a_pts)[:, 1:]
        print(f"check on the {len(done)} measured designs, full minus screen estimate [points]:")
        for name, col in zip(obj.names[1:], diff.T, strict=True):
            print(f"  {name}: mean {col.mean():+.2f}, s.d. {col.std():.2f}")
    cost = np.mean([d["measures"]["cost"]["cpu_seconds"] for d in done]) if done else math.nan
    if args.full_cost is not None:
        cost = args.full_cost
    size = int(params.get("round") or 48)
    total = replay(order, upper, lower, measured, size)
    rest = total - len(measured)
    print(f"projected without refining stages: {total} designs measured in full ({rest} more), "
          f"rounds of {size}")  # fmt: skip
    print(f"  at {cost:.1f} CPU-s a design: {rest * cost:,.0f} CPU-s more", end="")
    print("".join(f"; {rest * cost / w / 3600:.1f} h on {w} workers" for w in args.workers))
    for n in sorted({*args.at, n_full}):
        up = bounds_matrix(
            [scaled(d["screen"], obj.ft, n, n_screen) for d in designs], r, obj, a, upper=True
        )
        count = replay(order, up, lower, measured, size)
        label = "the floor (bounds at the full samples)" if n == n_full else f"bounds at {n}"
        print(f"  {label}: {count} designs measured in full")
    schedules = args.schedule or (
        [",".join(map(str, params["refine_samples"]))] if params.get("refine_samples") else []
    )
    screen_cost = float(np.mean([d["screen"]["cost"]["cpu_seconds"] for d in designs]))
    for spec in schedules:
        counts = [int(x) for x in spec.split(",")]
        levels = 1 + len(counts)
        m = math.factorial(len(designs[0]["dh"]))
        a_k = interval_error(float(params["alpha"]), m, levels)
        low = bounds_matrix(full_blocks, r, obj, a_k, upper=False)
        ups = [bounds_matrix([d["screen"] for d in designs], r, obj, a_k, upper=True)]
        # the store's own schedule: designs it refined start at their stage, with its bounds
        own = counts == [int(x) for x in params.get("refine_samples") or ()]
        start = np.array([len(d.get("refine") or ()) if own else 0 for d in designs])
        ups += [
            bounds_matrix(
                [d["refine"][k] if start[i] > k else scaled(d["screen"], obj.ft, n, n_screen)
                 for i, d in enumerate(designs)],
                r, obj, a_k, upper=True,
            )
            for k, n in enumerate(counts)
        ]  # fmt: skip
        *refined, total = replay_stages(order, ups, low, measured, size, start)
        cpu = sum(k * (args.refine_cost if args.refine_cost is not None else
                       refine_cost(designs, params, n, screen_cost * n / n_screen))
                  for k, n in zip(refined, counts, strict=True))  # fmt: skip
        cpu += (total - len(measured)) * cost
        stages = ", ".join(f"{k} more refined at {n}" for k, n in zip(refined, counts, strict=True))
        print(
            f"schedule {spec}: {stages}, {total} measured in full; {cpu:,.0f} CPU-s more"
            + "".join(f"; {cpu / w / 3600:.1f} h on {w} workers" for w in args.workers)
        )
        if args.loop_cache:
            fixed_r, fixed_f, ms = (float(x) for x in args.loop_cache.split(","))
            steps = [n_screen, *counts, n_full]
            fixed = [fixed_r] * len(counts) + [fixed_f]
            per = [f + ms / 1000 * (b - a)
                   for f, (a, b) in zip(fixed, itertools.pairwise(steps), strict=True)]  # fmt: skip
            cached = sum(k * c for k, c in zip(refined, per, strict=False))
            cached += (total - len(measured)) * per[-1]
            print(
                f"  with the loop cache: stages at {', '.join(f'{c:.1f}' for c in per)} CPU-s, "
                f"{cached:,.0f} CPU-s more"
                + "".join(f"; {cached / w / 3600:.1f} h on {w} workers" for w in args.workers)
            )


if __name__ == "__main__":
    main()
