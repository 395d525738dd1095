"""Co-design: the optimised box of artificial limits over a sweep's Pareto front.

``ftrobot limits --front STORE`` asks which arm of a ranking is best for a
*guaranteed* workspace: for each design of the sweep store's Pareto front
(:mod:`ftrobot.sweep.pareto`; or only its certified designs), synthesized
again from the sweep's Jacobian and written as a URDF by
:func:`~ftrobot.sweep.pareto.write_front` (what ``ftrobot design --best``
writes), it runs the artificial-limit study of :mod:`ftrobot.failure.limits`
(:func:`~ftrobot.failure.limits.limits_study`, the study of ``ftrobot limits
URDF``) and ranks the designs by ``FTW(B*)`` measured on the fresh samples.

Two stages, since the whole front at the study's default counts costs too
much CPU: a **screen** of every design at a small sample count and few
starts, then a **refinement** of the screen's top ``K``, the recommended arm
and the paper's Robot 1 (the bundled ``robot1``, the reference, when the
store was swept from the paper's Jacobian) at the full counts. The screen's
ranking carries intervals as wide as its sample count gives; only the
refined numbers answer the question.

Each design's study is one unit of a :class:`CodesignStore` (a
:class:`~ftrobot.workspace.run_store.RunStore`: the study's JSON in
``<label>-<digest of the options>.npz``, written atomically as soon as the
design is done, with the digest of the arm's limits parameters, its URDF's
SHA-256 among them); ``--resume`` reads back every unit of the same options
and arm and runs only the rest, so an interrupted run continues and gives the
same numbers. A unit does not depend on the stage it was run for: the
screen's unit of a design is reused by any run at the same options.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.exceptions import InvalidOptionError, StoreError
from ftrobot.failure.limits import LimitsOptions, limits_study
from ftrobot.failure.limits_store import limits_params
from ftrobot.workspace.run_store import (
    RunStore,
    check_holds_only,
    is_run_store_entry,
    params_digest,
    params_sha256,
)

#: ``--designs`` choices: every front design, or the certified ones only.
DESIGN_SETS = ("front", "certified")
#: The paper's arm, the reference of a store of the paper's Jacobian (a bundled robot).
REFERENCE = "robot1"
#: Version of the units' layout and meaning (a store of another version is refused).
CODESIGN_VERSION = 1
#: The sweep measures of each row: name (:func:`ftrobot.sweep.report.value_of`) -> heading.
SWEEP_MEASURES = {
    "r_max_m": "R_max [m]",
    "V_6d": "V_6d [%]",
    "least_retained_6d": "least retained 6-D [%]",
    "guaranteed_V_6d": "guaranteed V_6d [%]",
}


@dataclass(frozen=True)
class FrontArm:
    """One arm of the co-design: a front design, or the reference.

    Attributes:
        label: The design's column order, or the reference robot's name.
        robot: What :func:`~ftrobot.arm.robots.load_robot` loads: the written URDF's
            path, or the bundled robot's name.
        names: Its names in the ranking (``Robot 1``, ``recommended``,
            ``certified``, ``best certified``, ``maximin pick``, ``reference``).
        on_front: Whether it is a front design.
        sweep: Its sweep measures, name -> ``(value, standard error)``
            (:data:`SWEEP_MEASURES` and the fault-tolerant volume; empty when the
            store holds none for it).
    """

    label: str
    robot: str
    names: tuple[str, ...]
    on_front: bool
    sweep: dict[str, tuple[float, float]]


def _sweep_measures(design: Mapping[str, Any], ft: str) -> dict[str, tuple[float, float]]:
    from ftrobot.sweep.report import stderr_of, value_of

    d = dict(design)
    return {name: (value_of(d, name), stderr_of(d, name)) for name in (*SWEEP_MEASURES, ft)}


def front_arms(
    path: str | Path, jacobian: Any, folder: str | Path, designs: str = "front"
) -> tuple[list[FrontArm], str]:
    """The arms of the co-design of the sweep store ``path``, and the fault-tolerant measure.

    The front designs (``designs="certified"``: only those the certificate
    proves on the true front), largest R_max first, each written to ``folder``
    by :func:`~ftrobot.sweep.pareto.write_front` (the sweep's ``jacobian`` is
    checked against its digest); then the reference :data:`REFERENCE` when the
    store is of the paper's Jacobian, with the sweep measures of its order.

    Raises:
        StoreError: A missing or unreadable store, no full measures, another
            Jacobian than the sweep's, or no certified design with ``"certified"``.
        InvalidOptionError: ``designs`` is not one of :data:`DESIGN_SETS`.
    """
    from ftrobot.sweep.certificate import store_certificate
    from ftrobot.sweep.pareto import pareto_front, write_front
    from ftrobot.sweep.report import named_designs
    from ftrobot.sweep.store import SweepStore

    if designs not in DESIGN_SETS:
        raise InvalidOptionError(f"--designs is 'front' or 'certified', got {designs!r}")
    with SweepStore.read(path) as store:
        rows, meta = store.designs(), store.meta
    objectives, done, _, _ = pareto_front(rows, str(path))  # no full measures: StoreError
    ft = objectives.ft
    cert = store_certificate(rows, meta)
    records = write_front(rows, meta, jacobian, folder, str(path), cert)
    named = named_designs(meta.get("params") or {})
    by_order = {d["order"]: d for d in done}
    arms = []
    for r in records:
        if designs == "certified" and not r["certified"]:
            continue
        order = r["order"]
        names = [named[order]] if order in named else []
        names += [k.replace("_", " ") for k in ("recommended", "best_certified") if r.get(k)]
        if r["maximin"] and not r["recommended"]:
            names.append("maximin pick")
        if r.get("certified") and not r.get("best_certified"):
            names.append("certified")
        arms.append(
            FrontArm(order, r["urdf"], tuple(names), True, _sweep_measures(by_order[order], ft))
        )
    if not arms:
        raise StoreError(
            f"{path}: no front design is certified on the true front; use --designs front"
        )
    if named:
        ref_order = next(o for o, n in named.items() if n == "Robot 1")
        if ref_order not in {a.label for a in arms}:
            ref = by_order.get(ref_order)
            arms.append(
                FrontArm(
                    REFERENCE,
                    REFERENCE,
                    ("Robot 1", "reference", "off the front"),
                    False,
                    _sweep_measures(ref, ft) if ref is not None else {},
                )
            )
    return arms, ft


def options_key(options: LimitsOptions) -> dict[str, Any]:
    """The options a design's study depends on, as JSON (the region is refused here)."""
    if options.region is not None:
        raise InvalidOptionError("--front runs the volume objective; --region is for one arm")
    out = dataclasses.asdict(options)
    out.pop("region")
    return json.loads(json.dumps(out))


def _arm_key(arm: Any, options: LimitsOptions) -> str:
    """SHA-256 of the arm's limits parameters, its URDF's path left out (its SHA-256 kept)."""
    params = limits_params(arm, options)
    params.pop("urdf", None)
    return params_sha256(params)


class CodesignStore:
    """The folder of a resumable ``ftrobot limits --front`` run (module docstring).

    Args:
        folder: The store's folder (made by :meth:`open`; its parent must exist).
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.units = RunStore(
            self.folder, {"command": "limits --front", "codesign_version": CODESIGN_VERSION}
        )

    def check(self) -> None:
        """Refuse a file, another command's store or other files (nothing is changed).

        Raises:
            StoreError: What is refused, in one line.
        """
        if self.folder.exists() and not self.folder.is_dir():
            raise StoreError(f"store {self.folder} is a file, not a folder; use another --store")
        check_holds_only(self.folder, is_run_store_entry, "a co-design store")
        self.units.read_manifest()

    def open(self) -> None:
        """Make the folder and write the manifest unless it is there (after :meth:`check`)."""
        if self.units.read_manifest() is None:
            self.units.write_manifest({})

    @staticmethod
    def unit_name(label: str, options: LimitsOptions) -> str:
        """``<label>-<12 digits of the options' SHA-256>``."""
        return f"{label}-{params_digest(options_key(options))}"

    def load(self, label: str, options: LimitsOptions, arm_key: str) -> dict[str, Any] | None:
        """A design's saved study JSON (``None``: not saved).

        Raises:
            StoreError: The unit is corrupt, of other options, or of another arm.
        """
        name = self.unit_name(label, options)
        arrays = self.units.load_arrays(name)
        if arrays is None:
            return None
        path = self.units.arrays_path(name)
        try:
            key, study = str(arrays["arm_sha256"]), json.loads(str(arrays["study"]))
            same = json.loads(str(arrays["options"])) == options_key(options)
        except (KeyError, ValueError) as e:
            raise StoreError(
                f"resume file {path} is not a co-design unit ({e}); delete it to recompute it"
            ) from e
        if key != arm_key or not same or not isinstance(study, dict):
            raise StoreError(
                f"resume file {path} was made for another arm or other options (the design's "
                "URDF changed since?); delete it to recompute it"
            )
        return study

    def save(self, label: str, options: LimitsOptions, arm_key: str, study: Any) -> None:
        """Save a design's study JSON atomically."""
        self.units.save_arrays(
            self.unit_name(label, options),
            {
                "arm_sha256": np.array(arm_key),
                "options": np.array(json.dumps(options_key(options), sort_keys=True)),
                "study": np.array(json.dumps(study, sort_keys=True)),
            },
        )


def ranking_task(tasks: Sequence[str]) -> str:
    """The task the designs are ranked in: the 6-D task when it ran, else the 3-D one."""
    return "pose" if "pose" in tasks else "position"


@dataclass(frozen=True)
class Stage:
    """One stage of the co-design: its name, options and one study JSON per arm."""

    name: str
    options: LimitsOptions
    arms: tuple[FrontArm, ...]
    studies: tuple[dict[str, Any], ...]
    seconds: float
    cpu_seconds: float

    def ranked(self) -> list[tuple[FrontArm, dict[str, Any]]]:
        """``(arm, study)`` by FTW(B*) of the ranking task on the fresh samples, largest first."""
        task = ranking_task(self.options.tasks)

        def key(pair: tuple[FrontArm, dict[str, Any]]) -> tuple[float, str]:
            ftw = pair[1]["tasks"][task]["optimised"]["FTW"]
            return (-float(ftw["percent"]), pair[0].label)

        return sorted(zip(self.arms, self.studies, strict=True), key=key)


def run_stage(
    name: str,
    arms: Sequence[FrontArm],
    options: LimitsOptions,
    *,
    store: CodesignStore | None = None,
    resume: bool = False,
    client: Any = None,
    on_stage: Callable[[str], None] | None = None,
) -> Stage:
    """The limits study of each arm at ``options``, unit by unit (module docstring).

    Each study is :func:`~ftrobot.failure.limits.limits_study` of the loaded
    arm, the study of ``ftrobot limits ROBOT`` with the same options; its JSON
    is saved in ``store`` as soon as it is done (``resume``: read back).
    """
    from ftrobot.arm.robots import load_robot

    say = on_stage or (lambda text: None)
    t0, c0 = time.perf_counter(), time.process_time()
    studies = []
    for k, a in enumerate(arms, start=1):
        arm = load_robot(a.robot)
        key = _arm_key(arm, options)
        saved = store.load(a.label, options, key) if store is not None and resume else None
        if saved is not None:
            studies.append(saved)
            say(f"{name} {k}/{len(arms)}: {a.label} read back")
            continue
        t1 = time.perf_counter()
        study = limits_study(arm, options, client=client).to_json()
        study = json.loads(json.dumps(study, sort_keys=True))  # as the store reads it back
        if store is not None:
            store.save(a.label, options, key, study)
        ftw = study["tasks"][ranking_task(options.tasks)]["optimised"]["FTW"]
        say(
            f"{name} {k}/{len(arms)}: {a.label} FTW(B*) {ftw['percent']:.2f} ± "
            f"{ftw['percent_stderr']:.2f}% ({time.perf_counter() - t1:.0f} s)"
        )
        studies.append(study)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return Stage(name, options, tuple(arms), tuple(studies), wall, cpu)


def refine_arms(screen: Stage, arms: Sequence[FrontArm], top: int) -> list[FrontArm]:
    """The screen's ``top`` front designs, then the recommended arm and the reference."""
    ranked = [a for a, _ in screen.ranked()]
    chosen = [a for a in ranked if a.on_front][:top]
    for a in arms:
        if ("recommended" in a.names or a.label == REFERENCE) and a not in chosen:
            chosen.append(a)
    return chosen


def _m(m: Mapping[str, Any]) -> str:
    lo, hi = m["ci95_percent"]
    return f"{m['percent']:.2f} ± {m['percent_stderr']:.2f} [{lo:.2f}, {hi:.2f}]"


def comparison(stage: Stage) -> dict[str, Any] | None:
    """The best design against the recommended arm and the reference, in combined s.e.

    ``{"best", "others": [{"label", "names", "difference", "z"}]}``: the
    difference of FTW(B*) [points of %] and how many combined standard errors
    it is (``None`` without a recommended arm or reference in the stage).
    """
    task = ranking_task(stage.options.tasks)
    ranked = stage.ranked()
    best, best_study = ranked[0]
    b = best_study["tasks"][task]["optimised"]["FTW"]
    others = []
    for a, s in ranked[1:]:
        if "recommended" not in a.names and a.label != REFERENCE:
            continue
        f = s["tasks"][task]["optimised"]["FTW"]
        diff = float(b["percent"]) - float(f["percent"])
        se = math.hypot(float(b["percent_stderr"]), float(f["percent_stderr"]))
        others.append(
            {
                "label": a.label,
                "names": list(a.names),
                "difference": diff,
                "z": diff / se if se > 0 else math.inf,
            }
        )
    return {"best": best.label, "best_names": list(best.names), "others": others}


def stage_table(stage: Stage, ft: str, rows: int | None = None) -> str:
    """The stage as text: one line per arm by FTW(B*) (fresh samples), with the sweep measures."""
    o = stage.options
    task = ranking_task(o.tasks)
    lines = [
        f"{stage.name}: {len(stage.arms)} arms, {task} task, {o.samples:,} samples (search seed "
        f"{o.seed}, fresh seed {o.fresh_seed}), {o.starts} starts; volumes in % of the R_max "
        "sphere ± s.e. [95%] on the fresh samples",
        f"{'rank':>4} {'design':>8} {'FTW(B*)':>24} {'FTW(physical)':>24} {'W(B*)':>24}  "
        f"{'R_max':>6} {'V_6d':>6} {ft:>16} {'least ret.':>10} {'guar. V_6d':>10}  names",
    ]
    ranked = stage.ranked()
    for i, (a, s) in enumerate(ranked[:rows] if rows else ranked, start=1):
        t = s["tasks"][task]
        sw = a.sweep

        def cell(name: str, digits: int, width: int, measures: Mapping[str, Any] = sw) -> str:
            v = measures.get(name, (math.nan, math.nan))[0]
            return f"{v:>{width}.{digits}f}" if not math.isnan(v) else f"{'-':>{width}}"

        lines.append(
            f"{i:>4} {a.label:>8} {_m(t['optimised']['FTW']):>24} {_m(t['physical']['FTW']):>24} "
            f"{_m(t['optimised']['W']):>24}  {cell('r_max_m', 3, 6)} {cell('V_6d', 2, 6)} "
            f"{cell(ft, 2, 16)} {cell('least_retained_6d', 2, 10)} "
            f"{cell('guaranteed_V_6d', 2, 10)}  {', '.join(a.names)}"
        )
    c = comparison(stage)
    if c is not None:
        for other in c["others"]:
            lines.append(
                f"best {c['best']} ({', '.join(c['best_names']) or 'front design'}) against "
                f"{other['label']} ({', '.join(other['names'])}): FTW(B*) "
                f"{other['difference']:+.2f} points, {other['z']:.1f} combined standard errors"
            )
    lines.append(f"{stage.name}: {stage.seconds:.0f} s wall, {stage.cpu_seconds:.0f} s CPU")
    return "\n".join(lines)


def stage_json(stage: Stage) -> dict[str, Any]:
    """A stage's JSON: its options, a row an arm by rank (its whole study), the comparison."""
    task = ranking_task(stage.options.tasks)
    rows = []
    for i, (a, s) in enumerate(stage.ranked(), start=1):
        t = s["tasks"][task]
        rows.append(
            {
                "rank": i,
                "label": a.label,
                "robot": Path(a.robot).name if a.on_front else a.robot,
                "names": list(a.names),
                "on_front": a.on_front,
                "FTW_optimised": t["optimised"]["FTW"],
                "FTW_physical": t["physical"]["FTW"],
                "W_optimised": t["optimised"]["W"],
                "sweep": {k: {"value": v, "stderr": e} for k, (v, e) in a.sweep.items()},
                "limits": s,
            }
        )
    return {
        "stage": stage.name,
        "task": task,
        "options": options_key(stage.options),
        "rows": rows,
        "comparison": comparison(stage),
        "seconds": stage.seconds,
        "cpu_seconds": stage.cpu_seconds,
    }


__all__ = [
    "CODESIGN_VERSION",
    "DESIGN_SETS",
    "REFERENCE",
    "SWEEP_MEASURES",
    "CodesignStore",
    "FrontArm",
    "Stage",
    "comparison",
    "front_arms",
    "options_key",
    "ranking_task",
    "refine_arms",
    "run_stage",
    "stage_json",
    "stage_table",
]
