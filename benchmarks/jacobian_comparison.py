"""Two Jacobians compared over all their column orders, from the screens of two sweep stores.

Reads two stores of ``ftrobot sweep --measures full --screen-samples N`` at the
same counts (read only), for example Eq. (6) and the Jacobian of
``ftrobot optimize-jacobian``, and prints, for each front objective (R_max,
V_6d, the fault-tolerant volume, the least retained 6-D fraction over the
screen's locks):

* its quantiles over each store's designs;
* ``P(B > A)``: the probability that an order of B beats an order of A drawn
  independently (the Mann-Whitney statistic over ``n_A n_B``, 0.5: no
  difference), with the test's two-sided p-value;
* the best design of each store.

Then the designs not dominated on the screen estimates of the two stores
together, and how many come from each Jacobian. The screen's fractions are
estimates at the screen's samples (V_6d and R_max at the full stage's): the
spread of a distribution includes their noise, alike for both stores, and
the least retained fraction, a least over many noisy locks, is biased low
in both. ``--plot PNG`` overlays the two histograms of each objective.

``--full`` compares the two rankings' full measures instead (stores of the
same schedule, finished or not):

* the front of the designs measured in full in both stores together, and how
  many of its designs come from each Jacobian;
* the **pooled certificate** (:func:`ftrobot.sweep.certificate.certify` with
  ``space = 2 n!``): the designs proven on the true front of both Jacobians'
  orders together, every design of either store a possible rival, and the
  recommended arm of the pool (:func:`ftrobot.sweep.pareto.front_picks`);
* each store's own recommended arm, and the two side by side: each objective
  with its standard error and the difference ``B - A`` with its standard
  error and z (the two designs' samples are independent).

``--full --plot PNG`` draws the pooled front, pair by pair of objectives.

Usage::

    python benchmarks/jacobian_comparison.py A.sqlite B.sqlite [--names A B] [--plot PNG]
    python benchmarks/jacobian_comparison.py A.sqlite B.sqlite --full [--names A B]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import mannwhitneyu

from ftrobot.sweep.certificate import Certificate, certify, store_certificate
from ftrobot.sweep.pareto import front_picks, pareto_front
from ftrobot.sweep.report import stderr_of
from ftrobot.sweep.screen import (
    Objectives,
    dominance_counts,
    point_estimates,
    screen_state,
    store_levels,
)
from ftrobot.sweep.store import SweepStore

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
#: Parameters that must agree for the two screens to be comparable.
SAME = ("samples", "screen_samples", "restarts", "failure_angles", "reach_samples",
        "self_motion", "failure_method", "k_min")  # fmt: skip


def load(path: str) -> tuple[list[str], np.ndarray, dict[str, Any], Objectives]:
    """Orders, screen points (R_max [m] and the three objectives in %) and params of a store."""
    with SweepStore.read(path) as store:
        designs, params = store.designs(), store.params
    designs = [d for d in designs if d.get("screen")]
    obj = Objectives.of(designs)
    pts = np.array([point_estimates(d["r_max_m"], d["screen"], obj) for d in designs])
    m = designs[0]["screen"]["V_6d"]
    sphere = m["percent"] / (m["count"] / m["samples"])  # % of the sphere per unit fraction
    pts[:, 1:3] *= sphere
    pts[:, 3] *= 100.0
    return [d["order"] for d in designs], pts, params, obj


def _errors(design: dict[str, Any], ft: str) -> np.ndarray:
    """Standard errors of the four objectives of a design with full measures (as the front
    plot's: 0 for R_max, a search, not a sample)."""
    return np.array([stderr_of(design, n) for n in ("r_max_m", "V_6d", ft, "least_retained_6d")])


def plot_pooled(
    values: np.ndarray,
    mask: np.ndarray,
    orders: list[str],
    cert: Certificate,
    names: tuple[str, str],
    best: list[str],
    labels: tuple[str, ...],
    path: Path,
) -> None:
    """Six panels of the pooled front: each Jacobian's front designs in its colour, those
    certified in the pool ringed in green, each store's recommended arm starred."""
    from itertools import combinations

    from ftrobot.plots.figure import pyplot, save

    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(12.0, 7.5))
    of = np.array([o.split(":")[0] for o in orders])
    proven = np.array([cert.certified(o) for o in orders], dtype=bool)
    for ax, (i, j) in zip(axes.ravel(), combinations(range(4), 2), strict=True):
        ax.scatter(values[:, i], values[:, j], s=6, color="0.8", label="measured designs")
        for name, colour in zip(names, ("tab:blue", "tab:red"), strict=True):
            on = mask & (of == name)
            ax.plot(values[on, i], values[on, j], "o", ms=4, color=colour,
                    label=f"{name}: on the pooled front")  # fmt: skip
        ax.plot(values[proven, i], values[proven, j], "o", ms=9, mfc="none", mew=1.4,
                color="tab:green", label="certified on the true front of both")  # fmt: skip
        for order, colour in zip(best, ("tab:blue", "tab:red"), strict=True):
            k = orders.index(order)
            ax.plot(values[k, i], values[k, j], "*", ms=15, color=colour, mec="k", mew=0.6,
                    label=f"{order.replace(':', ' ')} (its own recommended arm)")  # fmt: skip
        ax.set_xlabel(labels[i])
        ax.set_ylabel(labels[j])
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(
        f"{names[0]} and {names[1]} pooled: {int(mask.sum())} of {len(orders)} designs with "
        f"full measures on the front, {int((mask & proven).sum())} certified on the true front "
        "of both"
    )
    fig.tight_layout()
    print(f"wrote {save(fig, path)}")


def full_comparison(a: str, b: str, names: tuple[str, str], plot: Path | None = None) -> None:
    """Print the ``--full`` comparison of two ranking stores (see the module docstring)."""
    rows: dict[str, list[dict[str, Any]]] = {}
    params: dict[str, dict[str, Any]] = {}
    own = {}
    for name, path in zip(names, (a, b), strict=True):
        with SweepStore.read(path) as store:
            designs, meta, params[name] = store.designs(), store.meta, store.params
        objectives, done, values, mask = pareto_front(designs, path)
        orders = [d["order"] for d in done]
        cert = store_certificate(designs, meta)
        own[name] = (done, values, front_picks(values, mask, orders, cert), cert)
        p = meta.get("params") or {}
        state = screen_state(designs, float(p.get("alpha") or 0.05), len(designs[0]["dh"]),
                             store_levels(p)).counts()  # fmt: skip
        print(
            f"{name}: {len(done)} measured in full, {state['dropped']} dropped, "
            f"{state['pending']} pending; {int(mask.sum())} on its front, "
            f"{sum(cert.certified(o) for o in orders)} certified on its own true front ({path})"
        )
        rows[name] = [{**d, "order": f"{name}:{d['order']}"} for d in designs]
    pa, pb = (params[n] for n in names)
    differ = [k for k in (*SAME, "refine_samples", "alpha") if pa.get(k) != pb.get(k)]
    if differ:
        raise SystemExit(f"the stores differ in {', '.join(differ)}: not comparable")
    pooled = rows[names[0]] + rows[names[1]]
    n_joints = len(pooled[0]["dh"])
    cert = certify(
        pooled, float(pa.get("alpha") or 0.05), n_joints, levels=store_levels(pa),
        space=2 * math.factorial(n_joints),
    )  # fmt: skip
    objectives, done, values, mask = pareto_front(pooled)
    orders = [d["order"] for d in done]
    picks = front_picks(values, mask, orders, cert)
    for name in names:
        on = [o for o, m in zip(orders, mask, strict=True) if m and o.startswith(name + ":")]
        proven = [o for o in on if cert.certified(o)]
        print(
            f"pooled front: {len(on)} designs of {name}, {len(proven)} certified on the "
            f"true front of both ({', '.join(o.split(':')[1] for o in proven) or 'none'})"
        )
    print(f"pooled certificate: each bound at error {cert.error:.2e}, alpha {cert.alpha}")
    print(
        f"pooled recommended arm: {orders[picks.recommended]} "
        f"({'best certified' if picks.best_certified is not None else 'maximin pick'}); "
        f"maximin pick {orders[picks.maximin]}"
    )
    best = {}
    for name in names:
        done_n, values_n, picks_n, _ = own[name]
        i = picks_n.recommended
        best[name] = (done_n[i], values_n[i], _errors(done_n[i], objectives.ft))
        how = "best certified" if picks_n.best_certified is not None else "maximin pick"
        rivals = cert.rivals[f"{name}:{done_n[i]['order']}"]
        split = ", ".join(f"{sum(r.startswith(n + ':') for r in rivals)} of {n}" for n in names)
        print(
            f"{name}'s recommended arm: {done_n[i]['order']} ({how}); in the pool "
            + ("certified" if not rivals else f"{len(rivals)} rivals ({split})")
            + (f": {', '.join(sorted(rivals))}" if 0 < len(rivals) <= 5 else "")
        )
    (da, va, sa), (db, vb, sb) = (best[n] for n in names)
    head_a, head_b = (f"{n} {d['order']}" for n, d in zip(names, (da, db), strict=True))
    print(f"{'objective':28s} {head_a:>22s} {head_b:>22s} {'B - A':>16s} {'z':>7s}")
    for i, label in enumerate(objectives.labels):
        se = math.hypot(sa[i], sb[i])
        z = f"{(vb[i] - va[i]) / se:+7.1f}" if se > 0 else f"{'exact':>7s}"  # R_max: no noise
        print(
            f"{label:28s} {va[i]:13.3f} ± {sa[i]:5.2f} {vb[i]:13.3f} ± {sb[i]:5.2f} "
            f"{vb[i] - va[i]:+9.3f} ± {se:4.2f} {z}"
        )
    if plot:
        pooled_best = [f"{n}:{d['order']}" for n, d in zip(names, (da, db), strict=True)]
        plot_pooled(values, mask, orders, cert, names, pooled_best, objectives.labels, plot)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--names", nargs=2, default=("A", "B"))
    parser.add_argument("--plot", type=Path)
    parser.add_argument("--full", action="store_true", help="compare the full measures")
    args = parser.parse_args()
    if args.full:
        full_comparison(args.a, args.b, tuple(args.names), args.plot)
        return
    oa, pa, qa, obj = load(args.a)
    ob, pb, qb, obj_b = load(args.b)
    na, nb = args.names
    differ = [k for k in SAME if qa.get(k) != qb.get(k)]
    if differ or obj.ft != obj_b.ft:
        raise SystemExit(f"the stores differ in {', '.join(differ) or 'objective'}: not comparable")
    print(f"{na}: {len(oa)} orders ({args.a}); {nb}: {len(ob)} orders ({args.b})")
    print("quantiles (" + ", ".join(f"{q:g}" for q in QUANTILES) + ")")
    for i, label in enumerate(obj.labels):
        for name, p in ((na, pa), (nb, pb)):
            qs = np.nanquantile(p[:, i], QUANTILES)
            print(f"  {label:28s} {name:>10s} " + "  ".join(f"{x:7.2f}" for x in qs))
        x, y = pb[:, i][np.isfinite(pb[:, i])], pa[:, i][np.isfinite(pa[:, i])]
        test = mannwhitneyu(x, y, alternative="two-sided")
        p_beats = test.statistic / (len(x) * len(y))
        ka, kb = int(np.nanargmax(pa[:, i])), int(np.nanargmax(pb[:, i]))
        print(
            f"  {'':28s} P({nb} > {na}) = {p_beats:.3f} (Mann-Whitney p = {test.pvalue:.1e}); "
            f"best {na} {oa[ka]} {pa[ka, i]:.2f}, best {nb} {ob[kb]} {pb[kb, i]:.2f}"
        )
    both = np.vstack([pa, pb])
    front = np.flatnonzero(dominance_counts(both) == 0)
    from_a = int(np.sum(front < len(oa)))
    print(
        f"not dominated on the screen estimates of both stores: {front.size} designs, "
        f"{from_a} of {na} and {front.size - from_a} of {nb}"
    )
    if args.plot:
        from ftrobot.plots.figure import pyplot, save

        plt = pyplot()
        fig, axes = plt.subplots(1, 4, figsize=(16, 4.2))
        for i, ax in enumerate(axes):
            lo = np.nanmin([pa[:, i].min(), pb[:, i].min()])
            hi = np.nanmax([pa[:, i].max(), pb[:, i].max()])
            bins = np.linspace(lo, hi, 51)
            ax.hist(pa[:, i], bins=bins, alpha=0.55, color="C0", label=na)
            ax.hist(pb[:, i], bins=bins, alpha=0.55, color="C3", label=nb)
            ax.set_xlabel(obj.labels[i])
            ax.set_ylabel("orders")
        axes[0].legend(fontsize=8)
        fig.suptitle(f"screen estimates of every column order: {na} against {nb}")
        fig.tight_layout()
        print(f"wrote {save(fig, args.plot)}")


if __name__ == "__main__":
    main()
