"""The wall time of a ranking's rounds on W workers, with the stages in either order.

After the screen, a ranking measures its designs in rounds
(:func:`ftrobot.sweep.run.run_full_stage`): the rule picks the round's
designs, each gets its next stage (a refining stage or its full measures) in
batches of ``--batch-size``, and the next round waits for the last batch.
This script replays the archived ranking's rounds from its own rows: it
starts from the screens, applies the rule (:func:`ftrobot.sweep.screen.screen_state`)
before each round, gives each design of the round the block it has in the
archive, and schedules the round's batches on ``--workers`` workers, each
batch on the first worker free, in the order of submission, each lasting
the sum of its designs' archived wall seconds. It prints the rounds' summed
makespan for the order of :func:`ftrobot.sweep.run.round_jobs` (the full
measures first) and for the refining stages first (the order before it),
against the ideal, the total time over the workers. Task overheads and the
rule's own time between rounds are left out. The replay must take the
archive's designs in every round; it stops if a round asks for a block the
archive does not have::

    python reproduce/round_schedule.py [--archive docs/data/stores/ranking_optimized] \\
        [--workers 2] [--batch-size 4] [--round 48]
"""

from __future__ import annotations

import argparse
import heapq
from typing import Any

from ftrobot.sweep.archive import _read_all, parts
from ftrobot.sweep.run import Job, round_jobs
from ftrobot.sweep.screen import refine_level, screen_state, store_levels


def seconds(row: dict[str, Any], stage: str, level: int) -> float:
    """The archived wall seconds of a design's stage (refining stage ``level`` or full)."""
    block = row["measures"] if stage == "full" else row["refine"][level]
    return float(block["cost"]["seconds"])


def makespan(durations: list[float], workers: int) -> float:
    """List scheduling: each task, in order, on the first worker free; the last finish."""
    free = [0.0] * workers
    for d in durations:
        heapq.heappush(free, heapq.heappop(free) + d)
    return max(free)


def batches(jobs: list[Job], rows: dict[str, Any], batch: int) -> list[float]:
    """The durations of a round's batches in the order they are submitted."""
    out = []
    for orders, stage, level in jobs:
        for i in range(0, len(orders), batch):
            out.append(sum(seconds(rows[o], stage, level) for o in orders[i : i + batch]))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--archive", default="docs/data/stores/ranking_optimized")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--batch-size", type=int, default=4)
    parser.add_argument("--round", type=int, default=48)
    args = parser.parse_args(argv)
    meta, rows = _read_all(parts(args.archive))
    if meta is None:
        raise SystemExit(f"{args.archive} holds no archive parts")
    params = meta["params"]
    levels = store_levels(params)
    n = len(next(iter(rows.values()))["dh"])
    # the replay's store: every design as screened, stages added as the rounds give them
    live = {
        o: {k: v for k, v in r.items() if k not in ("refine", "measures")} for o, r in rows.items()
    }
    rounds = 0
    new_order = old_order = ideal = 0.0
    while True:
        state = screen_state(list(live.values()), float(params["alpha"]), n, levels)
        if not state.pending:
            break
        todo = state.pending[: args.round]
        done = {o: refine_level(live[o]) for o in todo}
        jobs = round_jobs(todo, done, levels)
        for orders, stage, level in jobs:
            for o in orders:
                have = (
                    rows[o].get("measures")
                    if stage == "full"
                    else (rows[o].get("refine") or [])[level:]
                )
                if not have:
                    raise SystemExit(
                        f"round {rounds + 1} asks for {o}'s {stage} stage, not archived"
                    )
                if stage == "full":
                    live[o]["measures"] = rows[o]["measures"]
                else:
                    live[o]["refine"] = rows[o]["refine"][: level + 1]
        first = batches(jobs, rows, args.batch_size)
        before = batches(list(reversed(jobs)), rows, args.batch_size)
        new_order += makespan(first, args.workers)
        old_order += makespan(before, args.workers)
        ideal += sum(first) / args.workers
        rounds += 1
    full = sum(1 for r in live.values() if r.get("measures"))
    same = full == sum(1 for r in rows.values() if r.get("measures"))
    print(
        f"{args.archive}: {rounds} rounds of {args.round}, {full} designs in full "
        f"({'as archived' if same else 'NOT as archived'}); {args.workers} workers, "
        f"batches of {args.batch_size}"
    )
    for label, t in (
        ("full measures first (round_jobs)", new_order),
        ("refining stages first (before)", old_order),
        ("ideal: total / workers", ideal),
    ):
        print(f"  {label:<34} {t / 3600:6.2f} h  ({t / ideal:.3f} of the ideal)")


if __name__ == "__main__":
    main()
