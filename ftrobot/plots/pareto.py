"""The Pareto front of a sweep: every pair of the four objectives, front designs marked.

:func:`plot_pareto` draws, for the designs of a store with full measures
(:func:`ftrobot.sweep.pareto.pareto_front`), the six pairs of R_max, V_6d,
the fault-tolerant volume and the least retained fraction: every design in
grey, the front designs in colour with one-standard-error bars, the
recommended arm as a star, and Robot 1 and Robot 2 where the store has them;
with a certificate (:mod:`ftrobot.sweep.certificate`), the front designs
proven on the true front ringed in green. :func:`plot_pooled_pareto` draws
the front of several Jacobians' rankings pooled (:mod:`ftrobot.sweep.pool`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import combinations
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ftrobot.plots.figure import pyplot, save
from ftrobot.sweep.pareto import front_picks, pareto_front
from ftrobot.sweep.report import NAMED, stderr_of

if TYPE_CHECKING:
    from ftrobot.sweep.certificate import Certificate
    from ftrobot.sweep.pool import Pool


def plot_pareto(
    designs: Sequence[Mapping[str, Any]],
    path: str | Path,
    title: str | None = None,
    named: Mapping[str, str] = NAMED,
    certificate: Certificate | None = None,
) -> Path:
    """Six panels, one per pair of objectives; the front in colour, the recommended arm starred.

    The recommended arm is that of :func:`~ftrobot.sweep.pareto.front_picks`: with a
    ``certificate`` that proves a front design, the best certified one, and the
    maximin pick over the whole front, if it is another design, is an open star.

    Args:
        designs: Records of a sweep store (:meth:`ftrobot.sweep.store.SweepStore.designs`).
        path: Output image (``.png``, ``.pdf``, ``.svg``).
        title: Figure title (default: how many designs and front designs).
        named: Order -> name marked on the panels (the paper's robots by default;
            :func:`ftrobot.sweep.report.named_designs` gives a store's).
        certificate: Ring the certified front designs
            (:func:`ftrobot.sweep.certificate.store_certificate`).

    Raises:
        StoreError: No design has full measures.
    """
    objectives, done, values, mask = pareto_front(designs)
    orders = [d["order"] for d in done]
    best, maximin, _ = front_picks(values, mask, orders, certificate)
    # The report's measure behind each objective (R_max has no standard error).
    names = ("r_max_m", "V_6d", objectives.ft, "least_retained_6d")
    errors = np.array([[stderr_of(dict(d), n) for n in names] for d in done])
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(12.0, 7.5))
    front = np.flatnonzero(mask)
    certified = np.array(
        [k for k in front if certificate is not None and certificate.certified(orders[k])],
        dtype=int,
    )
    for ax, (i, j) in zip(axes.ravel(), combinations(range(4), 2), strict=True):
        ax.scatter(values[:, i], values[:, j], s=8, color="0.75", label="measured designs")
        ax.errorbar(
            values[front, i],
            values[front, j],
            xerr=errors[front, i],
            yerr=errors[front, j],
            fmt="o",
            ms=4,
            color="tab:blue",
            ecolor="tab:blue",
            elinewidth=0.6,
            label="Pareto front (± 1 s.e.)",
        )
        if certified.size:
            ax.plot(
                values[certified, i], values[certified, j], "o", ms=9, mfc="none",
                mew=1.4, color="tab:green", label="certified on the true front",
            )  # fmt: skip
        if maximin != best:
            ax.plot(
                values[maximin, i], values[maximin, j], "*", ms=12, mfc="none", mew=1.2,
                color="tab:red", label="maximin pick (not certified)",
            )  # fmt: skip
        ax.plot(values[best, i], values[best, j], "*", ms=14, color="tab:red", label="recommended")
        for k, order in enumerate(orders):
            if order in named:
                ax.plot(values[k, i], values[k, j], "s", ms=7, mfc="none", color="k")
                ax.annotate(
                    named[order], (values[k, i], values[k, j]), xytext=(4, 4),
                    textcoords="offset points", fontsize=8,
                )  # fmt: skip
        ax.set_xlabel(objectives.labels[i])
        ax.set_ylabel(objectives.labels[j])
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    cert = f"; {certified.size} certified" if certificate is not None else ""
    note = "" if objectives.ft.startswith("V_FT_best") else f" ({objectives.ft} for V_FT_best)"
    fig.suptitle(
        title
        or f"Pareto front: {front.size} of {len(done)} designs with full measures "
        f"(recommended {orders[best]}{cert}){note}"
    )
    fig.tight_layout()
    return save(fig, path)


def plot_pooled_pareto(pool: Pool, path: str | Path) -> Path:
    """Six panels of a pooled front (:func:`ftrobot.sweep.pool.pool_rankings`): each
    ranking's front designs in its colour, those certified in the pool ringed in green, each
    ranking's own recommended arm starred in its colour.

    Args:
        pool: The pooled rankings.
        path: Output image (``.png``, ``.pdf``, ``.svg``).
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(12.0, 7.5))
    values, mask, orders, labels = pool.values, pool.mask, pool.orders, pool.objectives.labels
    of = np.array([o.split(":", 1)[0] for o in orders])
    proven = np.array([pool.certificate.certified(o) for o in orders], dtype=bool)
    colours = ("tab:blue", "tab:red", "tab:purple", "tab:brown", "tab:olive", "tab:cyan")
    for ax, (i, j) in zip(axes.ravel(), combinations(range(4), 2), strict=True):
        ax.scatter(values[:, i], values[:, j], s=6, color="0.8", label="measured designs")
        for k, name in enumerate(pool.names):
            on = mask & (of == name)
            ax.plot(values[on, i], values[on, j], "o", ms=4, color=colours[k % len(colours)],
                    label=f"{name}: on the pooled front")  # fmt: skip
        ax.plot(values[proven, i], values[proven, j], "o", ms=9, mfc="none", mew=1.4,
                color="tab:green", label="certified on the true front of the pool")  # fmt: skip
        for k, name in enumerate(pool.names):
            b, colour = pool.index(pool.own[name]), colours[k % len(colours)]
            ax.plot(values[b, i], values[b, j], "*", ms=15, color=colour, mec="k", mew=0.6,
                    label=f"{pool.own[name]} (its own recommended arm)")  # fmt: skip
        ax.set_xlabel(labels[i])
        ax.set_ylabel(labels[j])
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(
        f"{' and '.join(pool.names)} pooled: {int(mask.sum())} of {len(orders)} designs with "
        f"full measures on the front, {int((mask & proven).sum())} certified on the true front "
        "of the pool"
    )
    fig.tight_layout()
    return save(fig, path)
