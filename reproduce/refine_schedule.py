"""What more refining stages would have saved the archived ranking: designs dropped, CPU-s.

The ranking screens every order at 1,000 samples, refines the kept ones at
4,000 and measures the still-kept ones in full at 20,000
(``docs/data/stores/ranking_optimized``: 1,980 in full). With the loop cache a
design's stages trace only the samples that are new, so a refining stage
between 4,000 and 20,000 costs little more than the bookkeeping, and each
design it drops saves the rest of its full stage. This script asks, for each
schedule of ``--schedules``, how many of the 1,980 would have been dropped
at each added stage, what that would have saved, and the front, the
certified designs and the recommended arm the ranking would then have had
(``as archived``: the same sets and arm as the archive's).

The approximation: a design's counts at ``n`` samples are taken as its full
stage's fractions times ``n`` (the first ``n`` of its 20,000 samples are a
subsample of them, so that is their expectation; the real counts scatter
around it by their binomial noise, which moves single designs both ways).
Its upper bounds at ``n`` are those the screen would compute from such
counts (:func:`ftrobot.sweep.screen.bounds_matrix`'s rule, at the error of
a sweep with that many stages), and it is dropped when some design with full
measures beats it on every objective (the screen's rule; a chain of such
designs ends in one that is not beaten, so the designs measured in full
anyway suffice). The saving of a design dropped at ``n`` is its archived full
stage's CPU time times ``(20000 - n) / (20000 - 4000)``: the share of the new
samples it no longer traces. The added stages' own bookkeeping is not
counted, nor that the added stages' smaller error per bound keeps a few
more designs at the screen and at 4,000. The front, the certificate and the
pick are then those of the designs as the ranking would have held them, the
dropped ones with the added stage's counts in place of their full measures:
the certificate could lose a design there, as a dropped design's wider
bounds may no longer rule it out as a rival.

Usage::

    python reproduce/refine_schedule.py [--archive docs/data/stores/ranking_optimized] \\
        [--schedules 4000,10000 4000,8000,12000,16000]
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from rerun_check import front_summary

from ftrobot.sweep.archive import _read_all, parts
from ftrobot.sweep.screen import (
    Objectives,
    bounds_matrix,
    dominated_by,
    interval_error,
    upper_bound_array,
)


def scaled_upper_bounds(
    full: Sequence[Mapping[str, Any]], objectives: Objectives, n: int, a: float
) -> np.ndarray:
    """``U`` of each design from its full stage's fractions at ``n`` samples (module docstring)."""
    out = np.empty((len(full), 4))
    for i, d in enumerate(full):
        m = d["measures"]
        out[i, 0] = d["r_max_m"]
        for col, name in ((1, "V_6d"), (2, objectives.ft)):
            c = round(m[name]["count"] / m[name]["samples"] * n)
            out[i, col] = upper_bound_array(
                np.array([c], float), np.array([n], float), np.array([a])
            )[0]
        rows = np.array([[r[4], r[5]] for r in m["failure"]["retained"]], dtype=float)
        of = np.round(rows[:, 1] * n / m["V_6d"]["samples"])
        counts = np.round(rows[:, 0] / np.maximum(rows[:, 1], 1.0) * of)
        out[i, 3] = upper_bound_array(counts, of, np.full(len(of), a / len(of))).min()
    return out


def scaled_block(design: Mapping[str, Any], objectives: Objectives, n: int) -> dict[str, Any]:
    """The design's full measures as counts at ``n`` samples (the fields the bounds read)."""
    m = design["measures"]
    total = m["V_6d"]["samples"]
    block: dict[str, Any] = {}
    for name in ("V_6d", objectives.ft):
        block[name] = {"count": round(m[name]["count"] / m[name]["samples"] * n), "samples": n}
    retained = []
    for r in m["failure"]["retained"]:
        of = round(r[5] * n / total)
        retained.append([*r[:4], round(r[4] / max(r[5], 1) * of), of])
    block["failure"] = {"retained": retained}
    return block


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--archive", default="docs/data/stores/ranking_optimized")
    parser.add_argument(
        "--schedules",
        nargs="+",
        default=["4000", "4000,10000", "4000,12000", "4000,8000,14000", "4000,8000,12000,16000"],
        help="refining counts of each schedule, comma-separated",
    )
    args = parser.parse_args(argv)
    meta, rows = _read_all(parts(args.archive))
    if meta is None:
        raise SystemExit(f"{args.archive} holds no archive parts")
    params = meta["params"]
    designs = list(rows.values())
    objectives = Objectives.of(designs)
    full = [d for d in designs if d.get("measures")]
    samples = int(params["samples"])
    first = int(params["refine_samples"][0])
    cost = np.array([d["measures"]["cost"]["cpu_seconds"] for d in full])
    print(
        f"{args.archive}: {len(designs)} designs, {len(full)} in full "
        f"({cost.sum():.0f} CPU-s of full stages); refined at {params['refine_samples']}"
    )
    print(
        f"{'schedule':<24} {'error a':>9} {'dropped at each added stage':<30} "
        f"{'in full':>7} {'saved CPU-s':>11} {'front':>6} {'certified':>9} {'recommended':>11} "
        "as archived"
    )
    archived = front_summary(designs, meta)
    for text in args.schedules:
        schedule = [int(x) for x in text.split(",")]
        if schedule[0] != first:
            raise SystemExit(f"a schedule starts at the archive's first refining count, {first}")
        a = interval_error(float(params["alpha"]), 5040, 1 + len(schedule))
        lower = bounds_matrix(
            [d["measures"] for d in full], [d["r_max_m"] for d in full], objectives, a, upper=False
        )
        alive = np.ones(len(full), dtype=bool)
        saved = 0.0
        dropped = []
        what_if = {d["order"]: dict(d) for d in designs}
        for n in schedule[1:]:
            live = [d for d, k in zip(full, alive, strict=True) if k]
            upper = scaled_upper_bounds(live, objectives, n, a)
            hit = np.flatnonzero(alive)[dominated_by(upper, lower) >= 0]
            alive[hit] = False
            saved += float(cost[hit].sum()) * (samples - n) / (samples - first)
            dropped.append(f"{n}: {len(hit)}")
            for i in hit:
                d = what_if[full[i]["order"]]
                d.pop("measures")
                d["refine"] = [*d["refine"], scaled_block(full[i], objectives, n)]
        picked = front_summary(
            list(what_if.values()), {**meta, "params": {**params, "refine_samples": schedule}}
        )
        front, certified, chosen = picked["front"], picked["certified"], picked["recommended"]
        print(
            f"{text:<24} {a:9.2e} {', '.join(dropped) or '-':<30} "
            f"{int(alive.sum()):7d} {saved:11.0f} {len(front):6d} {len(certified):9d} {chosen:>11} "
            + ("yes" if picked == archived else "no")
        )


if __name__ == "__main__":
    main()
