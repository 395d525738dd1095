"""Markdown tables of a sweep store for docs/design_search.md: designs side by side, the front.

Every measure of the chosen designs (full measures) as ``value ± standard
error [95% interval]``, one row per measure and one column per design, and
the Pareto front (:mod:`ftrobot.sweep.pareto`) with its recommended design.

With ``--with STORE`` the side-by-side table also takes designs from other
stores of the same sweep parameters (checked), such as Robot 1 and Robot 2
measured apart by ``ftrobot sweep --orders 1234567,7642315`` with the
ranking's options: their seeds, and so their numbers, are the ranking's.

Usage::

    python reproduce/ranking_table.py results/ranking.sqlite 1234567 7642315 ORDER ... \
        [--with results/named.sqlite]
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ftrobot.sweep.certificate import Certificate, store_certificate
from ftrobot.sweep.pareto import front_picks, pareto_front
from ftrobot.sweep.report import named_designs
from ftrobot.sweep.store import SweepStore

#: (label, where in a design's measures, scale to percent).
ROWS: tuple[tuple[str, tuple[str, ...], float], ...] = (
    ("V_r [% of the sphere]", ("V_r",), 1.0),
    ("V_6d [%]", ("V_6d",), 1.0),
    ("V_FT(K>0.2) [%] (paper's Eq. 13)", ("V_FT(K>0.2)",), 1.0),
    ("V_FT(K>0) [%]", ("V_FT(K>0)",), 1.0),
    ("V_FT_best(K>0.2) [%]", ("V_FT_best(K>0.2)",), 1.0),
    ("V_FT_best(K>0) [%]", ("V_FT_best(K>0)",), 1.0),
    ("V_FT_loop(K>0.2) [%]", ("V_FT_loop(K>0.2)",), 1.0),
    ("least retained, position [% of V_r]", ("failure", "least_retained_r"), 100.0),
    ("least retained, 6-D [% of V_6d]", ("failure", "least_retained_6d"), 100.0),
    ("guaranteed V_r [%]", ("failure", "guaranteed_V_r"), 1.0),
    ("guaranteed V_6d [%]", ("failure", "guaranteed_V_6d"), 1.0),
)


def _cell(entry: Mapping[str, Any] | None, scale: float) -> str:
    if entry is None:
        return "-"
    if "percent" in entry:
        v, se, (lo, hi) = entry["percent"], entry["percent_stderr"], entry["ci95_percent"]
    else:
        v, se, (lo, hi) = entry["fraction"], entry["stderr"], entry["ci95"]
        v, se, lo, hi = (scale * x for x in (v, se, lo, hi))
    return f"{v:.2f} ± {se:.2f} [{lo:.2f}, {hi:.2f}]"


def _entry(design: Mapping[str, Any], path: Sequence[str]) -> Any:
    x: Any = design["measures"]
    for key in path:
        x = (x or {}).get(key)
    return x


def side_by_side(
    designs: Sequence[Mapping[str, Any]],
    orders: Sequence[str],
    names: Mapping[str, str],
    cert: Certificate | None = None,
) -> str:
    """Markdown table: one column per order (``names``: labels of some orders; ``cert``: a row
    of each design's certificate, ``-`` for a design it does not cover)."""
    by = {d["order"]: d for d in designs}
    head = [f"{o} ({names[o]})" if o in names else o for o in orders]
    lines = ["| measure | " + " | ".join(head) + " |", "|---" * (len(orders) + 1) + "|"]
    lines.append("| R_max [m] | " + " | ".join(f"{by[o]['r_max_m']:.3f}" for o in orders) + " |")
    k = " | ".join(f"{by[o]['k_design']:.4f}" for o in orders)
    lines.append(f"| K at the design point | {k} |")
    for label, path, scale in ROWS:
        cells = [_cell(_entry(by[o], path), scale) for o in orders]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for key in ("r", "6d"):
        cells = []
        for o in orders:
            f = by[o]["measures"]["failure"]
            lk = f.get(f"least_retained_{key}_lock")  # no position task with the loop method
            cells.append(
                f"joint {lk['joint']} at {np.degrees(lk['angle_rad']):.0f} deg" if lk else "-"
            )
        lines.append(f"| least retained {key} at | " + " | ".join(cells) + " |")
    cells = []
    for o in orders:
        cont = by[o]["measures"]["failure"].get("continuum_6d")
        least = min(cont, key=lambda c: c["retained_6d"]["fraction"]) if cont else None
        cells.append(
            f"{_cell(least['retained_6d'], 100.0)} (joint {least['joint']} at "
            f"{np.degrees(least['angle_rad']):.0f} deg)"
            if least
            else "-"
        )
    lines.append("| least retained 6-D over every lock angle [%] | " + " | ".join(cells) + " |")
    if cert is not None:
        cells = [
            ("yes" if cert.certified(o) else f"no ({cert.rival_count(o)} rivals)")
            if o in cert.rivals
            else "-"
            for o in orders
        ]
        lines.append("| certified on the true front | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def front(designs: Sequence[Mapping[str, Any]], names: Mapping[str, str], cert: Certificate) -> str:
    """Markdown table of the front, largest R_max first, the recommended design marked."""
    objectives, done, values, mask = pareto_front(designs)
    orders = [d["order"] for d in done]
    best, maximin, proven = front_picks(values, mask, orders, cert)
    lines = [
        f"Front objective for fault tolerance: {objectives.ft}; "
        f"{int(mask.sum())} of {len(done)} designs on the front.",
        "",
        "| order | R_max [m] | V_6d [%] | " + objectives.ft + " [%] | least retained 6-D [%] | |",
        "|---|---|---|---|---|---|",
    ]
    for i in sorted(np.flatnonzero(mask), key=lambda i: (-values[i, 0], orders[i])):
        m = done[i]["measures"]
        tags = [names[orders[i]]] if orders[i] in names else []
        tags += ["**recommended**"] if i == best else []
        tags += ["maximin pick"] if i == maximin and i != best else []
        tags += ["certified"] if cert.certified(orders[i]) else []
        tags += ["**best certified**"] if i == proven else []
        lines.append(
            f"| {orders[i]} | {values[i, 0]:.3f} "
            f"| {_cell(m['V_6d'], 1.0)} | {_cell(m[objectives.ft], 1.0)} "
            f"| {_cell(m['failure']['least_retained_6d'], 100.0)} | {', '.join(tags)} |"
        )
    return "\n".join(lines)


def write_csv(designs: Sequence[Mapping[str, Any]], cert: Certificate, path: str) -> None:
    """One row per design with full measures (see the module docstring)."""
    import csv

    objectives, done, values, mask = pareto_front(designs)
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["order", "r_max_m", "V_6d_pct", "V_6d_se", f"{objectives.ft}_pct",
                    f"{objectives.ft}_se", "least_retained_6d_pct", "least_retained_6d_se",
                    "pareto", "certified", "rivals"])  # fmt: skip
        for d, v, on in sorted(zip(done, values, mask, strict=True), key=lambda t: -t[1][0]):
            m = d["measures"]
            least = m["failure"]["least_retained_6d"]
            w.writerow([
                d["order"], f"{v[0]:.4f}", f"{v[1]:.2f}", f"{m['V_6d']['percent_stderr']:.2f}",
                f"{v[2]:.2f}", f"{m[objectives.ft]['percent_stderr']:.2f}", f"{v[3]:.2f}",
                f"{100 * (least['stderr'] or 0.0):.2f}", int(on), int(cert.certified(d["order"])),
                cert.rival_count(d["order"]),
            ])  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("store")
    ap.add_argument("orders", nargs="*", help="designs to set side by side")
    ap.add_argument("--with", dest="extra", action="append", default=[], metavar="STORE")
    ap.add_argument("--csv", metavar="OUT")
    args = ap.parse_args()
    with SweepStore.read(args.store) as store:
        every, meta = store.designs(), store.meta
        params = store.params
    designs = [d for d in every if d.get("measures")]
    names = named_designs(params)  # Robot 1 and 2 are orders of Eq. (6) only
    cert = store_certificate(every, meta)
    print(front(designs, names, cert))
    if args.csv:
        write_csv(designs, cert, args.csv)
    more = []
    for path in args.extra:
        with SweepStore.read(path) as other:
            if other.params != params:
                raise SystemExit(f"{path} was swept with other parameters than {args.store}")
            have = {d["order"] for d in designs}
            more += [d for d in other.designs() if d.get("measures") and d["order"] not in have]
    if args.orders:
        print()
        print(side_by_side(designs + more, args.orders, names, cert))


if __name__ == "__main__":
    main()
