"""The Pareto front of a sweep's designs, and the recommended arm on it.

The objectives (all maximised) are those of :class:`~ftrobot.sweep.screen.Objectives`:
R_max [m], V_6d [% of the R_max sphere], the fault-tolerant volume
(V_FT_best(K>t) in a sweep with ``--self-motion``, V_FT(K>t) in its place
otherwise; the report says which) [%] and the
least retained fraction of the pre-failure poses over every joint and lock
angle [%]. A design is on the front when no other design with full measures is
at least as good on every objective and better on one, comparing the
full-stage estimates (the screen's safety is a statement about the true
values, :mod:`ftrobot.sweep.screen`).

The **maximin pick** is the front design whose worst objective, scaled to
``[0, 1]`` by the least and largest value among the designs with full
measures, is largest (ties: the larger sum of the scaled objectives, then the
smaller order): the design that gives up least on any one objective. The
**best certified** design is the same rule over the front designs that
:mod:`ftrobot.sweep.certificate` proves on the true front. The **recommended
arm** is the best certified design when the certificate proves one, and the
maximin pick otherwise: the maximin pick may be dominated by a design not yet
measured, or by a measured one within its intervals, the best certified one
may not.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ftrobot.exceptions import StoreError
from ftrobot.sweep.screen import Objectives, dominance_counts

if TYPE_CHECKING:
    from ftrobot.sweep.certificate import Certificate


def measured(designs: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The designs with full measures (volumes and post-failure workspaces)."""
    return [d for d in designs if (d.get("measures") or {}).get("failure")]


def objective_values(design: Mapping[str, Any], objectives: Objectives) -> np.ndarray:
    """R_max [m] and the three percentages of one design with full measures."""
    m = design["measures"]
    return np.array(
        [
            float(design["r_max_m"]),
            float(m["V_6d"]["percent"]),
            float(m[objectives.ft]["percent"]),
            100.0 * float(m["failure"]["least_retained_6d"]["fraction"] or 0.0),
        ]
    )


def front_mask(points: np.ndarray) -> np.ndarray:
    """Which rows are not dominated by another row (maximising every column)."""
    return dominance_counts(np.asarray(points, dtype=float)) == 0


def pareto_front(
    designs: Sequence[Mapping[str, Any]], path: str = "the store"
) -> tuple[Objectives, list[Mapping[str, Any]], np.ndarray, np.ndarray]:
    """``(objectives, measured designs, their objective values, front mask)``.

    Raises:
        StoreError: No design has full measures (``path`` names the store).
    """
    done = measured(designs)
    if not done:
        raise StoreError(
            f"{path} has no design with full measures (volumes and post-failure "
            "workspaces); run `ftrobot sweep --measures full` into it first"
        )
    objectives = Objectives.of(done)
    values = np.array([objective_values(d, objectives) for d in done])
    return objectives, done, values, front_mask(values)


def maximin_index(values: np.ndarray, mask: np.ndarray, orders: Sequence[str]) -> int:
    """Index (into ``values``) of the maximin pick of the front (see the module docstring)."""
    lo, hi = values.min(axis=0), values.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    scaled = (values - lo) / span
    candidates = [int(i) for i in np.flatnonzero(mask)]
    return min(candidates, key=lambda i: (-scaled[i].min(), -scaled[i].sum(), orders[i]))


def best_certified_index(
    values: np.ndarray, mask: np.ndarray, orders: Sequence[str], certificate: Certificate
) -> int | None:
    """The maximin rule over the certified front designs only (``None``: none).

    The scales are those of every design with full measures, as for
    :func:`maximin_index`: the best design proven on the true front.
    """
    proven = mask & np.array([certificate.certified(o) for o in orders], dtype=bool)
    return maximin_index(values, proven, orders) if proven.any() else None


class Picks(NamedTuple):
    """Indices (into ``values``) of the front's named designs (see the module docstring)."""

    recommended: int
    maximin: int
    best_certified: int | None


def front_picks(
    values: np.ndarray,
    mask: np.ndarray,
    orders: Sequence[str],
    certificate: Certificate | None = None,
) -> Picks:
    """The recommended arm, the maximin pick and the best certified design (``None``: none).

    The recommended arm is the best certified design (:func:`best_certified_index`)
    where the ``certificate`` proves a front design, else the maximin pick
    (:func:`maximin_index`).
    """
    maximin = maximin_index(values, mask, orders)
    proven = None
    if certificate is not None:
        proven = best_certified_index(values, mask, orders, certificate)
    return Picks(maximin if proven is None else proven, maximin, proven)


def recommended_index(
    values: np.ndarray,
    mask: np.ndarray,
    orders: Sequence[str],
    certificate: Certificate | None = None,
) -> int:
    """Index of the recommended arm (:func:`front_picks`)."""
    return front_picks(values, mask, orders, certificate).recommended


def certificate_line(cert: Certificate, front: Sequence[str]) -> str:
    """One line: how many of the ``front`` orders the certificate proves on the true front."""
    if cert.unmeasured:
        return (
            f"None certified on the true front: {cert.unmeasured} of the {cert.designs} orders "
            "have no measures in the store, and each could dominate any design"
        )
    done = sum(cert.certified(o) for o in front)
    return (
        f"Certified on the true front of all {cert.designs} orders: {done} of the {len(front)} "
        f"front designs, all at once with probability >= {1 - cert.alpha:g} (rivals: the "
        f"designs not ruled out as dominators, each bound at error {cert.error:.3g})"
    )


def front_table(
    designs: Sequence[Mapping[str, Any]],
    path: str = "the store",
    named: Mapping[str, str] | None = None,
    certificate: Certificate | None = None,
) -> str:
    """The front as text: one line per design, largest R_max first, with standard errors.

    ``named``: order -> name tag (default :data:`ftrobot.sweep.report.NAMED`, the
    paper's robots; :func:`~ftrobot.sweep.report.named_designs` gives a store's).
    ``certificate`` (:func:`ftrobot.sweep.certificate.store_certificate`): a
    line of how many front designs are proven on the true front, and each
    design's rivals.
    """
    from ftrobot.sweep.report import NAMED

    if named is None:
        named = NAMED

    objectives, done, values, mask = pareto_front(designs, path)
    orders = [d["order"] for d in done]
    best, maximin, proven = front_picks(values, mask, orders, certificate)
    if objectives.ft.startswith("V_FT("):
        note = (
            f" ({objectives.ft} stands in for V_FT_best, which only a sweep with --self-motion "
            "measures)"
        )
    else:
        base = "V_FT(" + objectives.ft[len("V_FT_best(") :]
        note = f" ({objectives.ft}, the best K on each pose's self-motion loop, in place of {base})"
    front = sorted(np.flatnonzero(mask), key=lambda i: (-values[i, 0], orders[i]))
    w = max([8, *(len(orders[i]) for i in front)])  # labelled orders of a pool are longer
    lines = [
        f"Pareto front of {len(done)} designs with full measures: {int(mask.sum())} designs" + note,
        f"{'order':>{w}} {'R_max [m]':>9} {'V_6d [%]':>14} {objectives.ft + ' [%]':>20} "
        f"{'least retained 6-D [%]':>24}  "
        + (f"{'worst lock':<18}  rivals" if certificate is not None else "worst lock"),
    ]
    if certificate is not None:
        lines.insert(1, certificate_line(certificate, [orders[i] for i in front]))
    for i in front:
        m = done[i]["measures"]
        least = {**m["failure"]["least_retained_6d"], **m["failure"]["least_retained_6d_lock"]}
        tags = [named[orders[i]]] if orders[i] in named else []
        if i == best:
            tags.append("recommended")
        elif i == maximin:
            tags.append("maximin pick")
        lock = f"joint {least['joint']} at {np.degrees(least['angle_rad']):.0f} deg"
        rivals = ""
        if certificate is not None:
            lock = f"{lock:<18}"
            rivals = f"  {certificate.rival_count(orders[i]):>6}"
            if certificate.certified(orders[i]):
                tags.append("certified")
            if i == proven:
                tags.append("best certified")
        lines.append(
            f"{orders[i]:>{w}} {values[i, 0]:>9.3f} "
            f"{values[i, 1]:>7.2f} ± {m['V_6d']['percent_stderr']:<4.2f} "
            f"{values[i, 2]:>13.2f} ± {m[objectives.ft]['percent_stderr']:<4.2f} "
            f"{values[i, 3]:>17.2f} ± {100 * (least['stderr'] or 0.0):<4.2f}  "
            f"{lock}" + rivals + (f"  ({', '.join(tags)})" if tags else "")
        )
    if certificate is not None and not certificate.certified(orders[maximin]):
        listed = certificate.rivals[orders[maximin]]
        shown = ", ".join(listed[:10]) + (", ..." if len(listed) > 10 else "")
        head = (
            f"The recommended arm is {orders[best]}, the best certified design (the maximin "
            f"over the certified front); the maximin pick over the whole front, {orders[maximin]}, "
            if proven is not None
            else f"The recommended {orders[maximin]}, the maximin pick, "
        )
        lines.append(
            head + f"is not certified: {certificate.rival_count(orders[maximin])} designs may "
            "dominate it"
            + (f" ({shown})" if listed else "")
            + "; more samples of them, or their full measures, would settle it"
        )
    return "\n".join(lines)


def front_orders(designs: Sequence[Mapping[str, Any]], path: str = "the store") -> list[str]:
    """Orders of the front designs, largest R_max first."""
    _, done, values, mask = pareto_front(designs, path)
    idx = sorted(np.flatnonzero(mask), key=lambda i: (-values[i, 0], done[i]["order"]))
    return [done[i]["order"] for i in idx]


def recommended_order(
    designs: Sequence[Mapping[str, Any]],
    path: str = "the store",
    certificate: Certificate | None = None,
) -> str:
    """Order of the recommended arm (:func:`recommended_index`)."""
    _, done, values, mask = pareto_front(designs, path)
    orders = [d["order"] for d in done]
    return orders[recommended_index(values, mask, orders, certificate)]


def reproduce_args(
    design: Mapping[str, Any], params: Mapping[str, Any], urdf: str
) -> dict[str, Any]:
    """The ``ftrobot analyze`` and ``ftrobot failure`` arguments that give a design's numbers.

    ``analyze`` gets ``--self-motion`` when the sweep traced the loops, and
    ``failure`` gets ``--method loops --task pose`` in a sweep of the loop method.

    Args:
        design: A design of the store.
        params: The store's sweep parameters.
        urdf: Path of the design's URDF.
    """
    common = [
        urdf,
        "--samples", str(params["samples"]),
        "--seed", str(design["seed"]),
        "--restarts", str(params["restarts"]),
        "--reach-samples", str(params["reach_samples"]),
    ]  # fmt: skip
    k_min = [a for k in params.get("k_min") or () for a in ("--k-min", f"{k:g}")]
    loops = ["--self-motion"] if params.get("self_motion") else []
    method = ["--method", "loops", "--task", "pose"] if params.get("failure_method") else []
    return {
        "analyze": ["analyze", *common, *k_min, *loops],
        "failure": ["failure", *common, "--angles", str(params["failure_angles"]), *method],
    }


def write_front(
    designs: Sequence[Mapping[str, Any]],
    meta: Mapping[str, Any],
    jacobian: Any,
    folder: str | Path,
    path: str = "the store",
    certificate: Certificate | None = None,
) -> list[dict[str, Any]]:
    """Write each front design's URDF and DH table to ``folder``; their records.

    Each front design ``ORDER`` is synthesized again from ``jacobian`` (the
    sweep's: its digest is checked, and its DH table must be the stored one, to
    the last bits another machine's BLAS kernels change,
    :func:`~ftrobot.sweep.run.same_dh`) and written as ``design_ORDER.urdf`` and
    ``design_ORDER_dh.csv``. The records hold the order, whether it is the
    recommended arm (:func:`recommended_index`) and the ``maximin`` pick, the
    files, its objectives and the ``ftrobot analyze`` and ``ftrobot failure``
    arguments that reproduce its numbers; with a
    ``certificate``, also whether it is ``certified`` on the true front, its
    number of ``rivals`` and whether it is the ``best_certified`` design
    (:func:`best_certified_index`).

    Raises:
        StoreError: No full measures, or ``jacobian`` is not the sweep's.
    """
    from ftrobot.design.synthesis import synthesize
    from ftrobot.design.urdf_export import write_urdf
    from ftrobot.files import atomic_write_text
    from ftrobot.sweep.run import jacobian_digest, same_dh

    params = dict(meta.get("params") or {})
    if jacobian_digest(jacobian) != params.get("jacobian_sha256"):
        raise StoreError(
            f"{path} was swept from another Jacobian (SHA-256 {params.get('jacobian_sha256')}); "
            "give the sweep's --jacobian"
        )
    objectives, done, values, mask = pareto_front(designs, path)
    orders = [d["order"] for d in done]
    best, maximin, proven = front_picks(values, mask, orders, certificate)
    front = sorted(np.flatnonzero(mask), key=lambda i: (-values[i, 0], orders[i]))
    synthesized = {}
    for i in front:  # every table checked before any file is written
        d = done[i]
        syn = synthesize(jacobian, d["order"])
        if not same_dh(d["dh"], syn.dh.to_json_rows()):
            raise StoreError(
                f"{path}: design {d['order']} does not synthesize to its stored DH table; "
                "the synthesis has changed since the sweep: run the sweep again"
            )
        synthesized[i] = syn
    out_dir = Path(folder)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = []
    for i in front:
        d, syn = done[i], synthesized[i]
        name = f"design_{d['order']}"
        urdf = write_urdf(syn.dh, out_dir / f"{name}.urdf", name=name)
        dh_csv = out_dir / f"{name}_dh.csv"
        atomic_write_text(dh_csv, syn.dh.to_csv())
        proof = {}
        if certificate is not None:
            proof = {
                "certified": certificate.certified(d["order"]),
                "rivals": certificate.rival_count(d["order"]),
                "best_certified": bool(i == proven),
            }
        records.append(
            {
                "order": d["order"],
                "recommended": bool(i == best),
                "maximin": bool(i == maximin),
                **proof,
                "urdf": str(urdf),
                "dh_csv": str(dh_csv),
                "seed": d["seed"],
                "objectives": dict(zip(objectives.names, values[i].tolist(), strict=True)),
                "dh": d["dh"],
                "reproduce": reproduce_args(d, params, str(urdf)),
            }
        )
    return records
