"""A ranking run again against its archive: every block, then the front, certificate and pick.

Issue 30 asks for the optimised Jacobian's ranking to be run again with
today's code and compared with the archived one
(``docs/data/stores/ranking_optimized``). This script reads a ranking store
(finished or still running; read only) and an archive of the same sweep
(same Jacobian and parameters; the code's algorithm version may differ), and prints:

* per stage (screen, refining stage, full), how many of the designs both hold
  are the same in every cell but the cost (SAME), differ only in the last
  bits of their floats (ROUNDING, at most 1e-9 relative), or differ
  (DIFFERENT); for the last, each measure that moved, how often, and its
  largest move in points and in units of that design's standard error;
* R_max: how many designs have the same value, bit for bit, and how far
  apart the others are (a volume's value in m^3 rad^3 scales with it, its
  fraction does not);
* the designs whose status differs (full in one, dropped in the other);
* once neither run has a pending design: the Pareto front, the certified
  designs and the recommended arm of each, and what differs.

Usage::

    python reproduce/rerun_check.py results/ranking_rerun.sqlite \\
        [--archive docs/data/stores/ranking_optimized]
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

from ftrobot.sweep.archive import _read_all, parts
from ftrobot.sweep.certificate import store_certificate
from ftrobot.sweep.measures import rounding_only, without_cost
from ftrobot.sweep.pareto import front_picks, pareto_front
from ftrobot.sweep.screen import screen_state, store_levels
from ftrobot.sweep.store import SweepStore

#: Each stage's block in a design row (the refining stages are a list).
STAGES = (("screen", "screen"), ("refine", "refine"), ("full", "measures"))


def block(design: Mapping[str, Any], column: str) -> Any:
    """The design's block of a stage (its first refining stage's for ``refine``), or None."""
    value = design.get(column)
    if column == "refine":
        return value[0] if value else None
    return value


def verdict(new: Any, old: Any) -> str:
    """SAME, ROUNDING or DIFFERENT, every cell but the cost."""
    a, b = without_cost(new), without_cost(old)
    if a == b:
        return "SAME"
    exact, worst = rounding_only(a, b)
    return "ROUNDING" if exact and worst <= 1e-9 else "DIFFERENT"


def moves(new: Mapping[str, Any], old: Mapping[str, Any]) -> list[tuple[str, float, float]]:
    """``(measure, move [points], move / standard error)`` of each percentage that moved."""
    out = []
    for key in sorted(set(new) & set(old)):
        a, b = new[key], old[key]
        if not (isinstance(a, dict) and "percent" in a) or a == b:
            continue
        d = float(a["percent"]) - float(b["percent"])
        if d == 0.0:
            continue  # the same fraction (its value in m^3 moves with R_max)
        se = float(b.get("percent_stderr") or 0.0)
        out.append((key, d, d / se if se > 0 else math.inf))
    fa, fb = new.get("failure"), old.get("failure")
    if fa and fb and fa.get("least_retained_6d") != fb.get("least_retained_6d"):
        la, lb = fa["least_retained_6d"], fb["least_retained_6d"]
        d = 100.0 * (float(la["fraction"] or 0.0) - float(lb["fraction"] or 0.0))
        se = 100.0 * float(lb.get("stderr") or 0.0)
        out.append(("least_retained_6d", d, d / se if se > 0 else math.inf))
    return out


def compare_stage(
    new: Mapping[str, Mapping[str, Any]], old: Mapping[str, Mapping[str, Any]], column: str
) -> tuple[Counter[str], dict[str, list[tuple[float, float]]]]:
    """Verdicts of the designs both hold at this stage, and the moves of each measure."""
    verdicts: Counter[str] = Counter()
    moved: dict[str, list[tuple[float, float]]] = {}
    for order in sorted(set(new) & set(old)):
        a, b = block(new[order], column), block(old[order], column)
        if a is None or b is None:
            continue
        v = verdict(a, b)
        verdicts[v] += 1
        if v == "DIFFERENT":
            for key, d, z in moves(a, b):
                moved.setdefault(key, []).append((d, z))
    return verdicts, moved


def finished(designs: Sequence[Mapping[str, Any]], params: Mapping[str, Any], n: int) -> bool:
    """Whether every one of the ``n!`` orders is settled (screened, and full or dropped)."""
    if len(designs) < math.factorial(n):
        return False
    state = screen_state(designs, float(params["alpha"]), n, store_levels(params))
    return state.counts()["pending"] == 0


def front_summary(designs: Sequence[Mapping[str, Any]], meta: Mapping[str, Any]) -> dict[str, Any]:
    """The front's orders, the certified ones and the recommended arm of a finished ranking."""
    _obj, done, values, mask = pareto_front(list(designs))
    orders = [str(d["order"]) for d in done]
    cert = store_certificate(list(designs), meta)
    picks = front_picks(values, mask, orders, cert)
    front = {o for o, m in zip(orders, mask, strict=True) if m}
    return {
        "front": front,
        "certified": {o for o in front if cert.certified(o)},
        "recommended": orders[picks.recommended],
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store", help="the ranking store run again (SQLite)")
    parser.add_argument("--archive", default="docs/data/stores/ranking_optimized")
    args = parser.parse_args(argv)
    store = SweepStore.read(args.store)
    with store:
        new_meta = dict(store.meta)
        new = {str(d["order"]): d for d in store.designs()}
    old_meta, old = _read_all(parts(args.archive))
    if old_meta is None:
        raise SystemExit(f"{args.archive} holds no archive parts")
    if new_meta.get("params") != old_meta.get("params"):
        raise SystemExit(f"{args.store} is not a run of the sweep archived in {args.archive}")
    print(
        f"{args.store}: {len(new)} designs (code {new_meta.get('code_version')}); "
        f"{args.archive}: {len(old)} designs (code {old_meta.get('code_version')})"
    )
    for stage, column in STAGES:
        verdicts, moved = compare_stage(new, old, column)
        line = ", ".join(f"{k} {verdicts[k]}" for k in ("SAME", "ROUNDING", "DIFFERENT"))
        print(f"{stage:<7} {sum(verdicts.values()):5d} in both: {line}")
        for key, ds in sorted(moved.items()):
            big = max(ds, key=lambda t: abs(t[0]))
            worst_z = max(abs(z) for _, z in ds)
            mean = sum(d for d, _ in ds) / len(ds)
            up = sum(d > 0 for d, _ in ds)
            print(
                f"        {key}: moved in {len(ds)} ({up} up), mean {mean:+.2f} points, "
                f"largest {big[0]:+.2f}, at most {worst_z:.2f} standard errors"
            )
    both = sorted(set(new) & set(old))
    same_r = sum(new[o]["r_max_m"] == old[o]["r_max_m"] for o in both)
    rel = max(
        (abs(new[o]["r_max_m"] - old[o]["r_max_m"]) / old[o]["r_max_m"] for o in both), default=0.0
    )
    print(f"R_max: {same_r} of {len(both)} the same, bit for bit; at most {rel:.1e} relative apart")

    def status(d: Mapping[str, Any]) -> str:
        return "full" if d.get("measures") else ("refined" if d.get("refine") else "screened")

    changed = Counter(
        f"{status(old[o])} -> {status(new[o])}"
        for o in both
        if status(old[o]) != status(new[o]) and new[o].get("measures")
    )
    if changed:
        print(
            "measured in full here, not there: " + ", ".join(f"{k} {v}" for k, v in changed.items())
        )
    n = len(next(iter(old.values()))["dh"])
    new_done = finished(list(new.values()), new_meta["params"], n)
    old_done = finished(list(old.values()), old_meta["params"], n)
    if not (new_done and old_done):
        print(f"front: not compared (finished: the store {new_done}, the archive {old_done})")
        return
    a = front_summary(list(new.values()), new_meta)
    b = front_summary(list(old.values()), old_meta)
    for key in ("front", "certified"):
        print(
            f"{key}: {len(a[key])} designs here, {len(b[key])} in the archive; "
            f"{len(a[key] & b[key])} in both; only here {sorted(a[key] - b[key])}; "
            f"only in the archive {sorted(b[key] - a[key])}"
        )
    print(f"recommended arm: {a['recommended']} here, {b['recommended']} in the archive")


if __name__ == "__main__":
    main()
