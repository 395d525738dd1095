"""Reports of a sweep store: summary, ranking table (text and CSV), the JSON export.

Fig. 3 of a store is drawn by :func:`ftrobot.plots.sweep.plot_fig3`, the Pareto
front by :func:`ftrobot.plots.pareto.plot_pareto`.

Measures ranked: ``r_max_m`` [m], every volume of the full measures (``V_r``,
``V_6d``, ``V_FT(K>t)``, ``V_FT_best(K>t)``: % of the R_max sphere) and the
post-failure ones (:data:`FAILURE_MEASURES`): the least retained fractions [%
of the pre-failure workspace] and the guaranteed workspaces [% of the R_max sphere].
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ftrobot.jacobian.matrix import ROBOT1_ORDER, ROBOT2_ORDER, format_order

if TYPE_CHECKING:
    from ftrobot.sweep.certificate import Certificate

#: The paper's named designs (orders of the paper's Jacobian, Eq. (6)).
NAMED = {format_order(ROBOT1_ORDER): "Robot 1", format_order(ROBOT2_ORDER): "Robot 2"}


def named_designs(params: Mapping[str, Any]) -> dict[str, str]:
    """The names of :data:`NAMED` for a store swept from the paper's Jacobian (Eq. (6)).

    Another Jacobian's orders 1234567 and 7642315 are other robots: no names.

    Args:
        params: The store's parameters (``meta["params"]``, with ``jacobian_sha256``).
    """
    from ftrobot.jacobian.matrix import PAPER_JACOBIAN
    from ftrobot.sweep.run import jacobian_digest

    same = params.get("jacobian_sha256") == jacobian_digest(PAPER_JACOBIAN)
    return dict(NAMED) if same else {}


#: Post-failure measures: name -> (key in ``measures["failure"]``, scale to percent).
FAILURE_MEASURES: dict[str, tuple[str, float]] = {
    "least_retained_r": ("least_retained_r", 100.0),
    "least_retained_6d": ("least_retained_6d", 100.0),
    "guaranteed_V_r": ("guaranteed_V_r", 1.0),
    "guaranteed_V_6d": ("guaranteed_V_6d", 1.0),
}
#: Keys of the full measures that are not volumes.
_NOT_VOLUMES = ("failure", "cost")


def measure_names(designs: Sequence[dict[str, Any]]) -> list[str]:
    """``r_max_m``, every volume measure present (``V_r``, ``V_6d``, ``V_FT(...)``,
    ``V_FT_best(...)``, even while null), then the post-failure measures if any."""
    names = ["r_max_m"]
    failure = False
    for d in designs:
        measures = d.get("measures") or {}
        failure = failure or bool(measures.get("failure"))
        for name in measures:
            if name not in names and name not in _NOT_VOLUMES:
                names.append(name)
    return names + (list(FAILURE_MEASURES) if failure else [])


def _entry(design: dict[str, Any], name: str) -> tuple[dict[str, Any] | None, float]:
    measures = design.get("measures") or {}
    if name in FAILURE_MEASURES:
        key, scale = FAILURE_MEASURES[name]
        return (measures.get("failure") or {}).get(key), scale
    return measures.get(name), 1.0


def value_of(design: dict[str, Any], name: str) -> float:
    """R_max [m], or a measure in percent (NaN if absent or null): see the module docstring."""
    if name == "r_max_m":
        return float(design["r_max_m"])
    m, scale = _entry(design, name)
    if m is None:
        return math.nan
    value = m.get("percent", m.get("fraction"))
    return math.nan if value is None else scale * float(value)


def stderr_of(design: dict[str, Any], name: str) -> float:
    """Standard error of :func:`value_of` (0 for R_max, NaN if absent)."""
    if name == "r_max_m":
        return 0.0
    m, scale = _entry(design, name)
    if m is None:
        return math.nan
    value = m.get("percent_stderr", m.get("stderr"))
    return math.nan if value is None else scale * float(value)


def ascending(designs: Sequence[dict[str, Any]], name: str) -> list[dict[str, Any]]:
    """Designs sorted by a measure, smallest first (ties by order): Fig. 3's x axis.

    Designs without the measure come first (they rank last).
    """

    def key(d: dict[str, Any]) -> tuple[float, str]:
        v = value_of(d, name)
        return (-math.inf if math.isnan(v) else v, d["order"])

    return sorted(designs, key=key)


def rank_of(designs: Sequence[dict[str, Any]], order: str, name: str = "r_max_m") -> int | None:
    """1-based position of ``order`` in increasing order of a measure (``None`` if absent)."""
    for i, d in enumerate(ascending(designs, name), start=1):
        if d["order"] == order:
            return i
    return None


def _label(name: str) -> str:
    if name == "r_max_m":
        return "R_max [m]"
    if name.startswith("least_retained"):
        return f"{name} [% of the pre-failure workspace]"
    return f"{name} [% of the R_max sphere]" if name in FAILURE_MEASURES else f"{name} [%]"


def summary(designs: Sequence[dict[str, Any]], meta: dict[str, Any], top: int = 5) -> str:
    """Text summary: parameters, R_max statistics, Robot 1/2 ranks, best and worst designs."""
    params = meta.get("params", {})
    named = named_designs(params)
    lines = [
        f"{len(designs)} designs; measures {params.get('measures')}, reach samples "
        f"{params.get('reach_samples')}, ascent starts {params.get('ascent_starts')}, "
        f"base seed {params.get('base_seed')}"
        + (f", samples {params.get('samples')}" if params.get("measures") == "full" else "")
        + (", self-motion loops (V_FT_best, V_FT_loop)" if params.get("self_motion") else "")
        + (
            ", post-failure 6-D workspaces from the loops"
            if params.get("failure_method") == "loops"
            else ""
        ),
    ]
    if not designs:
        return "\n".join([*lines, "the store holds no designs yet"])
    r = np.array([d["r_max_m"] for d in designs])
    k = np.array([d["k_design"] for d in designs])
    lines.append(
        f"R_max [m]: min {r.min():.4f}  median {np.median(r):.4f}  max {r.max():.4f}; "
        f"K at the design point: {k.min():.4f} .. {k.max():.4f}"
    )
    for order, label in named.items():
        pos = rank_of(designs, order)
        if pos is not None:
            d = next(x for x in designs if x["order"] == order)
            lines.append(
                f"{label} ({order}): R_max {d['r_max_m']:.4f} m, index {pos} of {len(designs)} "
                f"in increasing order (rank {len(designs) - pos + 1} from the top)"
            )
    if params.get("screen_samples") is not None:
        lines += screen_lines(designs, meta)
    for name in measure_names(designs):
        ranked = [d for d in ascending(designs, name)[::-1] if not math.isnan(value_of(d, name))]
        if not ranked:
            lines += ["", f"{_label(name)}: not measured (null in every design)"]
            continue
        lines.append("")
        lines.append(f"Best and worst by {_label(name)}:")
        n = len(ranked)
        best = list(range(min(top, n)))
        worst = list(range(max(n - top, len(best)), n))
        for i in best + ([-1] if worst and worst[0] > best[-1] + 1 else []) + worst:
            if i < 0:
                lines.append("    ...")
                continue
            d = ranked[i]
            tag = f"  {named[d['order']]}" if d["order"] in named else ""
            lines.append(f"  {i + 1:>5}. {d['order']}  {value_of(d, name):10.4f}{tag}")
    return "\n".join(lines)


def screen_lines(designs: Sequence[dict[str, Any]], meta: dict[str, Any]) -> list[str]:
    """The screen's state (full, dropped, pending) and the CPU cost of each stage."""
    from ftrobot.sweep.screen import screen_state, store_levels

    params = meta.get("params", {})
    locks = (
        "every lock of the grid from the self-motion loops"
        if params.get("failure_method") == "loops"
        else f"{params.get('screen_angles')} lock angles per joint besides the design angle"
    )
    refine = params.get("refine_samples")
    then = f"; then refined at {', '.join(map(str, refine))} samples" if refine else ""
    lines = [
        f"screen: {params.get('screen_samples')} samples, {locks}{then}; family-wise error "
        f"alpha {params.get('alpha')}"
    ]
    if any(d.get("screen") for d in designs):
        n = len(designs[0]["dh"])
        state = screen_state(designs, float(params["alpha"]), n, store_levels(params))
        c = state.counts()
        lines.append(
            f"designs: {c['full']} with full measures, {c['dropped']} dropped by the screen, "
            f"{c['pending']} pending (each bound at error {state.error:.3g})"
        )
    stages: list[tuple[str, list[Any]]] = [("screen stage", [d.get("screen") for d in designs])]
    for level, samples in enumerate(refine or ()):
        blocks = [(d.get("refine") or [])[level : level + 1] for d in designs]
        name = f"refining stage {level + 1} ({samples} samples)"
        stages.append((name, [b[0] if b else None for b in blocks]))
    stages.append(("full stage", [d.get("measures") for d in designs]))
    for stage, blocks in stages:
        cpu = [float(b["cost"]["cpu_seconds"]) for b in blocks if (b or {}).get("cost")]
        if cpu:
            lines.append(
                f"{stage}: {len(cpu)} designs, CPU {np.mean(cpu):.2f} s per design "
                f"(median {np.median(cpu):.2f} s, total {sum(cpu):.0f} s)"
            )
    return lines


def annotated(
    designs: Sequence[dict[str, Any]],
    meta: dict[str, Any],
    pareto: bool = False,
    certificate: Certificate | None = None,
) -> list[dict[str, Any]]:
    """The JSON export: each design, with ``status`` and ``dropped_by`` in a screened
    sweep (``"full"``, ``"dropped"``, ``"pending"``) and ``pareto`` with ``pareto=True``
    (``true`` on each front design, ``false`` elsewhere, and, on each design with
    full measures, ``certified`` and ``rivals`` of
    :func:`ftrobot.sweep.certificate.store_certificate`, or the ``certificate`` given)."""
    out = [dict(d) for d in designs]
    params = meta.get("params", {})
    if params.get("screen_samples") is not None and any(d.get("screen") for d in designs):
        from ftrobot.sweep.screen import screen_state, store_levels

        n = len(designs[0]["dh"])
        state = screen_state(designs, float(params["alpha"]), n, store_levels(params))
        for d in out:
            d["status"] = state.status.get(d["order"], "pending")
            d["dropped_by"] = state.dropped_by.get(d["order"])
    if pareto:
        from ftrobot.sweep.certificate import store_certificate
        from ftrobot.sweep.pareto import front_orders

        front = set(front_orders(designs))
        cert = store_certificate(designs, meta) if certificate is None else certificate
        for d in out:
            d["pareto"] = d["order"] in front
            if d["order"] in cert.rivals:
                d["certified"] = cert.certified(d["order"])
                d["rivals"] = cert.rival_count(d["order"])
    return out


def ranking_csv(designs: Sequence[dict[str, Any]], named: Mapping[str, str] = NAMED) -> str:
    """CSV, best R_max first: order, K, each measure and its rank (1 = largest).

    Empty cells: a measure the design does not have (or that is null).
    """
    names = measure_names(designs)
    ranks = {
        name: {d["order"]: i for i, d in enumerate(ascending(designs, name)[::-1], start=1)}
        for name in names
    }
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    header = ["order", "name", "k_design"]
    for name in names:
        header += [name if name == "r_max_m" else f"{name}_percent", f"rank_{name}"]
        if name != "r_max_m":
            header.append(f"{name}_percent_stderr")
    writer.writerow(header)
    for d in ascending(designs, "r_max_m")[::-1]:
        row: list[Any] = [d["order"], named.get(d["order"], ""), f"{d['k_design']:.6f}"]
        for name in names:
            value = value_of(d, name)
            row += [_cell(value), ranks[name][d["order"]] if not math.isnan(value) else ""]
            if name != "r_max_m":
                row.append(_cell(stderr_of(d, name)))
        writer.writerow(row)
    return buf.getvalue()


def _cell(x: float) -> str:
    return "" if math.isnan(x) else f"{x:.6f}"
