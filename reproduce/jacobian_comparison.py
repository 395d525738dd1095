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
* the **pooled certificate** (:func:`ftrobot.sweep.pool.pool_rankings`,
  which certifies with ``space = 2 n!``): the designs proven on the true front
  of both Jacobians' orders together, every design of either store a possible
  rival, and the recommended arm of the pool;
* each store's own recommended arm, and the two side by side: each objective
  with its standard error and the difference ``B - A`` with its standard
  error and z (the two designs' samples are independent).

``--full --plot PNG`` draws the pooled front, pair by pair of objectives.

Usage::

    python reproduce/jacobian_comparison.py A.sqlite B.sqlite [--names A B] [--plot PNG]
    python reproduce/jacobian_comparison.py A.sqlite B.sqlite --full [--names A B]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import mannwhitneyu

from ftrobot.plots.pareto import plot_pooled_pareto
from ftrobot.sweep.pareto import pareto_front
from ftrobot.sweep.pool import COMPARABLE, Ranking, arms_side_by_side, pool_lines, pool_rankings
from ftrobot.sweep.screen import (
    Objectives,
    dominance_counts,
    point_estimates,
    screen_state,
    store_levels,
)
from ftrobot.sweep.store import SweepStore

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
#: Parameters that must agree for the two screens to be comparable (the pool's, less the
#: refining schedule and the error, which a screen comparison does not use).
SAME = tuple(k for k in COMPARABLE if k not in ("refine_samples", "alpha"))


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


def full_comparison(a: str, b: str, names: tuple[str, str], plot: Path | None = None) -> None:
    """Print the ``--full`` comparison of two ranking stores (see the module docstring): each
    store's counts and own certificate, then the pool of :mod:`ftrobot.sweep.pool`, as
    ``ftrobot sweep --report A --pool B --pareto`` prints it without the front table."""
    rankings = []
    for name, path in zip(names, (a, b), strict=True):
        with SweepStore.read(path) as store:
            rankings.append(Ranking(name, store.designs(), store.params))
    pool = pool_rankings(rankings)
    for r, path in zip(rankings, (a, b), strict=True):
        _, done, _, mask = pareto_front(r.designs, path)
        cert = pool.own_certificates[r.name]
        state = screen_state(r.designs, float(r.params.get("alpha") or 0.05),
                             len(r.designs[0]["dh"]), store_levels(r.params)).counts()  # fmt: skip
        print(
            f"{r.name}: {len(done)} measured in full, {state['dropped']} dropped, "
            f"{state['pending']} pending; {int(mask.sum())} on its front, "
            f"{sum(cert.certified(d['order']) for d in done)} certified on its own true front "
            f"({path})"
        )
    print(f"pooled certificate: each bound at error {pool.certificate.error:.2e}, "
          f"alpha {pool.certificate.alpha}")  # fmt: skip
    for line in [*pool_lines(pool), *arms_side_by_side(pool)]:
        print(line)
    if plot:
        print(f"wrote {plot_pooled_pareto(pool, plot)}")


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
