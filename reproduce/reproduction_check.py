"""Does a ranking store reproduce the committed CSVs of an earlier run, digit for digit?

The CSVs in ``docs/data`` were written from an earlier store of the same
ranking (same Jacobian, seeds, counts and algorithm version), which is lost:
``screen_paper.csv`` by ``reproduce/screen_summary.py --csv`` (every
design's screen estimates) and ``full_stage_paper.csv`` by
``reproduce/ranking_table.py --csv`` (the designs measured in full then).
This script writes the same CSVs from ``STORE`` with the same code and
compares every numeric cell of the orders both hold (the status, front and
certificate columns depend on how far each run had got, so they are left
out). Read only; it can run while the sweep does.

Usage::

    python reproduce/reproduction_check.py results/ranking_paper.sqlite \
        [--screen docs/data/screen_paper.csv] [--full docs/data/full_stage_paper.csv]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

import ranking_table
import screen_summary

from ftrobot import PAPER_JACOBIAN
from ftrobot.sweep.certificate import store_certificate
from ftrobot.sweep.run import jacobian_digest
from ftrobot.sweep.store import SweepStore

#: Columns that depend on the state of a run, not on a design's numbers.
STATE_COLUMNS = {"status", "pareto", "certified", "rivals"}


def _rows(path: Path) -> dict[str, dict[str, str]]:
    with path.open(newline="") as f:
        return {r["order"]: r for r in csv.DictReader(f)}


def compare(old: Path, new: Path, what: str) -> None:
    """Print how many orders of both files agree in every numeric cell, and the first misses."""
    a, b = _rows(old), _rows(new)
    common = sorted(set(a) & set(b))
    columns = [c for c in next(iter(a.values()), {}) if c not in STATE_COLUMNS | {"order"}]
    differ = [o for o in common if any(a[o][c] != b[o][c] for c in columns)]
    print(
        f"{what}: {len(common)} orders in both ({len(a)} in {old}, {len(b)} in the store); "
        f"{len(common) - len(differ)} agree in every cell of {', '.join(columns)}"
    )
    for o in differ[:5]:
        cells = [f"{c} {a[o][c]} -> {b[o][c]}" for c in columns if a[o][c] != b[o][c]]
        print(f"  {o}: {'; '.join(cells)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("store")
    ap.add_argument("--screen", type=Path, default=Path("docs/data/screen_paper.csv"))
    ap.add_argument(
        "--full",
        type=Path,
        default=None,
        help="default: docs/data/full_stage_paper.csv for a store of the paper's Jacobian",
    )
    args = ap.parse_args()
    with SweepStore.read(args.store) as store:
        designs, meta = store.designs(), store.meta
    paper = meta.get("params", {}).get("jacobian_sha256") == jacobian_digest(PAPER_JACOBIAN)
    if args.full is None and paper:
        args.full = Path("docs/data/full_stage_paper.csv")
    with tempfile.TemporaryDirectory() as tmp:
        screen_csv, full_csv = Path(tmp) / "screen.csv", Path(tmp) / "full.csv"
        screen_summary.write_csv(screen_summary.summarize(designs, meta), screen_csv)
        compare(args.screen, screen_csv, "screen")
        full = [d for d in designs if d.get("measures")]
        if args.full is None:
            print("full stage: no CSV to compare with (give --full for another Jacobian)")
        elif full:
            ranking_table.write_csv(full, store_certificate(designs, meta), str(full_csv))
            compare(args.full, full_csv, "full stage")
        else:
            print("full stage: no design of the store has full measures yet")


if __name__ == "__main__":
    main()
