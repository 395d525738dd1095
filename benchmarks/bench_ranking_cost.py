"""The cost of an archived ranking on this machine and code, from a seeded sample of its designs.

A ranking (``ftrobot sweep --measures full --screen-samples ... --refine-samples
...``) screens every order, refines some and measures fewer in full. This
benchmark reads an archived ranking (its parameters and rows), draws
``--designs`` orders at random (``--seed``) from each of its three kinds of
design (screened only, refined and dropped, measured in full), runs each
drawn design's stages as the ranking ran them, in order, with the loop cache
on (``evaluate_design(..., loop_cache=...)``), and prints per stage the mean
CPU time (and its standard error) next to the archived rows' own CPU time
of the same designs. The projected cost of the whole ranking is each
stage's mean times the ranking's count of that stage::

    NUMBA_NUM_THREADS=1 python benchmarks/bench_ranking_cost.py \\
        [--archive docs/data/stores/ranking_optimized] \\
        [--jacobian docs/data/jacobian_optimized.csv] [--designs 8] [--seed 0]

Run it with one numba thread, as a sweep worker runs. It also compares each
new block with the archived one, every cell but the cost, as
``reproduce/remeasure_check.py`` does: SAME (every cell), ROUNDING (every
integer equal, the other numbers within 1e-9 relative: another platform's
last bits) or DIFFERENT, with the percentages that moved.

``--dump FILE`` writes the new blocks (JSON, every cell but the cost), and
``--against FILE`` compares each new block with that of an earlier dump in
the same way (a NaN cell equals a NaN, so two equal blocks with one print
``ROUNDING (0.0e+00)``): run once on an older checkout (``PYTHONPATH=OLD_TREE python
benchmarks/bench_ranking_cost.py --dump old.json``) and once on this one
with ``--against old.json``, same seed, to see whether a change of the code
moves any cell of real designs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.jacobian.files import load_jacobian
from ftrobot.sweep.archive import _read_all, parts
from ftrobot.sweep.measures import rounding_only, without_cost
from ftrobot.sweep.run import Stage, evaluate_design, jacobian_digest, params_from_json

STAGES: tuple[Stage, ...] = ("screen", "refine", "full")
COLUMN = {"screen": "screen", "refine": "refine", "full": "measures"}


def kind(row: dict[str, Any]) -> tuple[Stage, ...]:
    """The stages a design of the ranking went through."""
    if row.get("measures") is not None:
        return STAGES if row.get("refine") else ("screen", "full")
    return ("screen", "refine") if row.get("refine") else ("screen",)


def stored(row: dict[str, Any], stage: str) -> dict[str, Any]:
    """The archived block of ``stage`` (the first refining stage's for ``refine``)."""
    block = row[COLUMN[stage]]
    return block[0] if stage == "refine" else block


def compare(new: dict[str, Any], ref: dict[str, Any]) -> str:
    """SAME, ROUNDING or DIFFERENT (module docstring), with the percentages that moved."""
    a, b = without_cost(new), without_cost(ref)
    if a == b:
        return "SAME"
    exact, worst = rounding_only(a, b)
    if exact and worst <= 1e-9:
        return f"ROUNDING ({worst:.1e})"
    moved = [
        f"{key} {b[key]['percent']:.2f}% -> {a[key]['percent']:.2f}%"
        for key in sorted(set(a) & set(b))
        if a[key] != b[key] and isinstance(a[key], dict) and "percent" in a[key]
    ]
    return "DIFFERENT: " + ("; ".join(moved) or "no percentage moved")


def mean_se(xs: list[float]) -> tuple[float, float]:
    """Mean and its standard error."""
    a = np.asarray(xs, float)
    se = float(a.std(ddof=1) / math.sqrt(len(a))) if len(a) > 1 else math.nan
    return float(a.mean()), se


def load_ranking(archive: str, jacobian_file: str) -> tuple[Any, dict[str, Any], np.ndarray]:
    """``(params, rows, jacobian)`` of an archived ranking, its Jacobian checked against it."""
    meta, rows = _read_all(parts(archive))
    if meta is None:
        raise SystemExit(f"{archive} holds no archive parts")
    params = params_from_json(meta["params"])
    jacobian = load_jacobian(jacobian_file)
    if params.jacobian_sha256 != jacobian_digest(jacobian):
        raise SystemExit(f"{archive} is a ranking of another Jacobian than {jacobian_file}")
    return params, rows, jacobian


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--archive", default="docs/data/stores/ranking_optimized")
    parser.add_argument("--jacobian", default="docs/data/jacobian_optimized.csv")
    parser.add_argument("--designs", type=int, default=8, help="designs drawn per kind")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dump", type=Path, help="write the new blocks here (JSON)")
    parser.add_argument("--against", type=Path, help="compare with the blocks of a --dump")
    args = parser.parse_args(argv)
    params, rows, jacobian = load_ranking(args.archive, args.jacobian)
    by_kind: dict[tuple[Stage, ...], list[str]] = {}
    for order, row in sorted(rows.items()):
        by_kind.setdefault(kind(row), []).append(order)
    counts = {s: sum(len(o) for k, o in by_kind.items() if s in k) for s in STAGES}
    archived = {
        s: sum(stored(r, s)["cost"]["cpu_seconds"] for r in rows.values() if s in kind(r))
        for s in STAGES
    }
    print(
        f"{args.archive}: {len(rows)} designs; stages screen {counts['screen']}, "
        f"refine {counts['refine']}, full {counts['full']}; archived CPU-s "
        + ", ".join(f"{s} {archived[s]:.0f}" for s in STAGES)
        + f", in all {sum(archived.values()):.0f}"
    )
    print(
        f"machine: {os.cpu_count()} cores, NUMBA_NUM_THREADS="
        f"{os.environ.get('NUMBA_NUM_THREADS', 'unset')}, load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    rng = np.random.default_rng(args.seed)
    new: dict[str, list[float]] = {s: [] for s in STAGES}
    old: dict[str, list[float]] = {s: [] for s in STAGES}
    verdicts = {"SAME": 0, "ROUNDING": 0, "DIFFERENT": 0}
    earlier = json.loads(args.against.read_text()) if args.against else None
    against = {"SAME": 0, "ROUNDING": 0, "DIFFERENT": 0, "absent": 0}
    dump: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"  # load (or compile) the kernels before timing
        warm.mkdir()
        for stage in ("screen", "full"):
            evaluate_design(jacobian, [1, 2, 3, 4, 5, 6, 7], params, warm, stage, loop_cache=warm)
        for stages, orders in sorted(by_kind.items()):
            drawn = rng.choice(orders, size=min(args.designs, len(orders)), replace=False)
            for order in drawn:
                folder = Path(tmp) / str(order)
                folder.mkdir()
                for stage in stages:
                    t0 = time.process_time()
                    row = evaluate_design(
                        jacobian, [int(c) for c in order], params, folder, stage, loop_cache=folder
                    )
                    cpu = time.process_time() - t0
                    block = row.get("measures") or row.get("screen") or row.get("refine")
                    assert block is not None, f"{order} {stage}: the row has no measures"
                    ref = stored(rows[str(order)], stage)
                    new[stage].append(cpu)
                    old[stage].append(float(ref["cost"]["cpu_seconds"]))
                    verdict = compare(block, ref)
                    verdicts[verdict.split()[0].rstrip(":")] += 1
                    cells = json.loads(json.dumps(without_cost(block)))  # as a dump reads back
                    dump.setdefault(str(order), {})[stage] = cells
                    line = (
                        f"  {order} {stage:6s} {cpu:7.2f} CPU-s (archived "
                        f"{old[stage][-1]:.2f}) {verdict}"
                    )
                    if earlier is not None:
                        before = earlier.get(str(order), {}).get(stage)
                        v = "absent" if before is None else compare(cells, before)
                        against[v.split()[0].rstrip(":")] += 1
                        line += f"; against {args.against.name}: {v}"
                    print(line)
    head = f"{'stage':<7} {'designs':>7} {'CPU-s now':>14} {'archived':>9} {'ratio':>6}"
    print(f"{head} {'projected':>10}")
    projected = 0.0
    for s in STAGES:
        m, se = mean_se(new[s])
        mo, _ = mean_se(old[s])
        projected += counts[s] * m
        print(
            f"{s:<7} {len(new[s]):7d} {m:8.2f} ± {se:4.2f} {mo:9.2f} {m / mo:6.2f} "
            f"{counts[s] * m:10.0f}"
        )
    print(
        f"projected: {projected:.0f} CPU-s, {projected / 7200:.2f} hours of 2 cores "
        f"(archived {sum(archived.values()):.0f}); blocks against the archive: "
        + ", ".join(f"{v} {c}" for v, c in verdicts.items())
    )
    if earlier is not None:
        print(
            f"blocks against {args.against}: " + ", ".join(f"{v} {c}" for v, c in against.items())
        )
    if args.dump:
        args.dump.write_text(json.dumps(dump, indent=1, sort_keys=True))
        print(f"new blocks written to {args.dump}")
    print("load average at the end " + " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
