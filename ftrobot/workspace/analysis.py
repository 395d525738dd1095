"""The global analysis of one arm: R_max, then the Monte Carlo volumes (Tables II, III).

:func:`analyze` ties :mod:`ftrobot.workspace.reach`, :mod:`ftrobot.workspace.volumes` and
:mod:`ftrobot.workspace.run_store` together and returns an :class:`Analysis` whose
:meth:`~Analysis.to_json` is the stable interface of ``ftrobot analyze --json``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError, StoreError
from ftrobot.files import file_sha256
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.classify import POS_ANY, POSE_ANY
from ftrobot.workspace.estimate import Thresholds, VolumeReport, estimate_volumes
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.reach import (
    ReachResult,
    WristReach,
    max_reach,
    wrist_reach,
    wrist_reach_samples,
)
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.run_store import RunStore, params_digest
from ftrobot.workspace.sampling import workspace_positions
from ftrobot.workspace.self_motion_volumes import (
    LoopArrays,
    SelfMotionVolumes,
    loop_arrays_from,
    self_motion_estimates,
    self_motion_volumes,
    trace_sample_loops,
)
from ftrobot.workspace.volumes import classify_samples, run_volumes

#: Version of the numbers' recipe; stored with results to refuse mixing. 4: K's extremes
#: along a self-motion loop are refined between the traced points (K max, k_best,
#: V_FT_best no longer depend on the step), and K comes from an LQ factorisation.
ALGORITHM_VERSION = "4"


class VolumeRun(NamedTuple):
    """What an analysis measured before its estimates: R_max, the wrist reach, each sample.

    :attr:`Analysis.volume_run` gives it; :func:`analyze`'s ``volume_run``
    takes it back, so a later analysis of the same arm at the same options and
    samples (with the self-motion stage, say) skips the IK of every sample.

    Attributes:
        reach: The R_max estimate.
        wrist: The wrist reach (``None``: no wrist test).
        results: The per-sample results.
    """

    reach: ReachResult
    wrist: WristReach | None
    results: SampleResults


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze`.

    Attributes:
        robot: Robot name.
        options: Volume options.
        reach: The R_max estimate.
        k_design: K (Eq. (3)) at the design point, in the chosen task.
        thresholds: The absolute K thresholds used.
        report: The volume estimates.
        results: Per-sample results.
        seconds: Wall time of the volume part [s].
        reach_seconds: Wall time of the reach part [s] (R_max and the wrist reach).
        wrist: Reach of the last two joint origins for the wrist test (None: no test).
        store: Folder the per-sample results were saved in (None: kept in memory only).
        self_motion: The self-motion measures (None: not asked for,
            :attr:`VolumeOptions.self_motion`); their estimates are also in
            ``report.measures``.
    """

    robot: str
    options: VolumeOptions
    reach: ReachResult
    k_design: float
    thresholds: Thresholds
    report: VolumeReport
    results: SampleResults
    seconds: float
    reach_seconds: float
    wrist: WristReach | None = None
    store: Path | None = None
    self_motion: SelfMotionVolumes | None = None

    @property
    def r_max(self) -> float:
        """Maximum reach [m]."""
        return self.reach.r_max

    @property
    def volume_run(self) -> VolumeRun:
        """R_max, the wrist reach and each sample's results: :func:`analyze`'s ``volume_run``."""
        return VolumeRun(self.reach, self.wrist, self.results)

    def table(self) -> str:
        """The estimates in Table II's layout, with standard errors and 95% intervals."""
        lines = [
            f"Global measures for {self.robot} ({self.options.samples:,} samples, seed "
            f"{self.options.seed}, restarts {self.options.restarts}, K in the "
            f"{'6-D' if self.options.task == 'pose' else '3-D positioning'} task)",
            f"{'Global measure':<24} {'value':>12} {'unit':<10} {'%':>7} {'± s.e.':>7}  "
            f"{'95% interval [%]':<18}",
            f"{'R_max':<24} {self.r_max:>12.3f} {'m':<10} {'-':>7}",
        ]
        for name, est in self.report.measures.items():
            lo, hi = est.ci95_percent()
            lines.append(
                f"{name:<24} {est.value:>12.4g} {est.unit:<10} {est.percent:>7.2f} "
                f"{est.percent_stderr:>7.2f}  [{lo:.2f}, {hi:.2f}]"
            )
        c = self.report.counts
        lines.append(
            f"K at the design point: {self.k_design:.4f}; decided only by restarts: "
            f"{c['only_restarts_3d']} (3-D), {c['only_restarts_6d']} (6-D) samples; "
            f"proven 6-D unreachable by the wrist test: {c['wrist_test_unreachable']}; "
            f"{self.seconds:.1f} s"
        )
        if self.self_motion is not None:
            lines.append(self.self_motion.summary_line())
        return "\n".join(lines)

    def readings_table(self) -> str:
        """Percentages under every reading of :data:`ftrobot.workspace.estimate.READINGS`."""
        names = list(self.report.readings["endpoint"])
        lines = [f"{'reading':<10} " + " ".join(f"{n:>16}" for n in names)]
        for reading, table in self.report.readings.items():
            lines.append(
                f"{reading:<10} "
                + " ".join(
                    f"{table[n].percent:>9.2f}±{table[n].percent_stderr:<6.2f}" for n in names
                )
            )
        return "\n".join(lines)

    def workspace_points(self, limit: int = 5000) -> dict[str, Any]:
        """Sampled 3-D-reachable target positions with K, for ``ftrobot view --workspace``."""
        count = min(len(self.results), max(limit * 4, 1))
        radius = self.options.radius_factor * self.r_max
        positions = workspace_positions(self.options.seed, 0, count, radius)
        flags = self.results.flags[:count]
        keep = np.flatnonzero(flags & POS_ANY)[:limit]
        k = self.results.k_design[keep]
        return {
            "position": positions[keep].round(6).tolist(),
            "k": [None if not math.isfinite(x) else float(x) for x in k],
            "reachable_6d": [bool(f & POSE_ANY) for f in flags[keep]],
        }

    def to_json(self, workspace_limit: int = 2000) -> dict[str, Any]:
        """The stable JSON form (documented in ``docs/cli.md``).

        With the self-motion measures, ``measures`` also holds ``V_FT_best(...)``
        and ``V_FT_loop(...)`` and a ``self_motion`` key is added; without them
        the keys are exactly those of a run before they existed.
        """
        out = {
            "robot": self.robot,
            "samples": self.options.samples,
            "seed": self.options.seed,
            "restarts": self.options.restarts,
            "task": self.options.task,
            "r_max_m": self.r_max,
            "reach": {
                "r_max_m": self.reach.r_max,
                "best_sample_m": self.reach.r_best_sample,
                "ascent_gain_m": self.reach.gain,
                "samples": self.reach.samples,
            },
            "k_design": self.k_design,
            "k_floor": self.options.k_floor,
            "wrist_reach_m": None
            if self.wrist is None
            else {"last": self.wrist.last, "second_last": self.wrist.second_last},
            "thresholds": dict(zip(self.thresholds.labels, self.thresholds.values, strict=True)),
            "measures": {n: e.to_dict() for n, e in self.report.measures.items()},
            "readings": {
                r: {n: e.to_dict() for n, e in t.items()} for r, t in self.report.readings.items()
            },
            "counts": self.report.counts,
            "seconds": self.seconds,
            "algorithm_version": ALGORITHM_VERSION,
            "workspace_points": self.workspace_points(workspace_limit),
        }
        if self.self_motion is not None:
            out["self_motion"] = self.self_motion.to_json()
        return out


def run_params(
    arm: ArmModel, options: VolumeOptions, ik: IKOptions, reach_samples: int
) -> dict[str, Any]:
    """Everything the per-sample results depend on (the URDF by path and by content)."""
    return {
        "algorithm_version": ALGORITHM_VERSION,
        "robot": arm.name,
        "urdf": str(arm.urdf_path) if arm.urdf_path else None,
        "urdf_sha256": file_sha256(arm.urdf_path) if arm.urdf_path else None,
        "tip": arm.tip,
        # the base frame, when the chain is not expressed in the URDF's root (else unchanged)
        **({"base": arm.base} if arm.base_placement is not None else {}),
        "design_q": [float(x) for x in arm.design_q],
        "reach_samples": reach_samples,
        "ik": {k: getattr(ik, k) for k in ik.__dataclass_fields__},
        **options.key(),
    }


def default_store(arm: ArmModel, params: dict[str, Any]) -> Path:
    """``results/runs/<robot>-<hash>``: one folder per set of parameters."""
    return Path("results") / "runs" / f"{arm.name}-{params_digest(params)}"


def analyze(
    arm: ArmModel,
    options: VolumeOptions | None = None,
    *,
    reach_samples: int = 1_000_000,
    ik: IKOptions | None = None,
    store: str | Path | bool | None = None,
    resume: bool = False,
    progress: Callable[[int], None] | None = None,
    exact_loop_k: bool = True,
    loops_head: LoopArrays | None = None,
    reach: ReachResult | None = None,
    volume_run: VolumeRun | None = None,
) -> Analysis:
    """R_max (Section III-D) then V_r, V_6d and V_FT (Eq. (11)-(13)) of one arm.

    Args:
        arm: The arm.
        options: Volume options.
        reach_samples: Random joint vectors for R_max.
        ik: IK options of the batched engine.
        store: Folder to save chunks in; ``True`` for :func:`default_store`;
            ``None`` or ``False``: keep in memory only.
        resume: Reuse R_max and the chunks already in ``store``.
        progress: Called with the number of samples finished by each chunk.
        exact_loop_k: With ``options.self_motion``, compute K at every point
            of every loop (the default); False: the tracer's threshold mode,
            the same measures in about half the self-motion time but no K
            quantiles (:func:`~ftrobot.workspace.self_motion_volumes.self_motion_volumes`).
        loops_head: With ``options.self_motion``, the loops of the first
            samples as a run at fewer samples traced them, in the same mode
            (``exact_loop_k``): only the later samples' loops are traced, for
            the same numbers (:func:`~ftrobot.workspace.self_motion_volumes.trace_sample_loops`).
        reach: R_max as an earlier run measured it for this arm, with the
            same ``reach_samples`` and seed: taken instead of measured again
            (the same numbers).
        volume_run: An earlier analysis's :attr:`Analysis.volume_run` for
            this arm, with the same options but ``self_motion``, the same
            samples and ``reach_samples``: its R_max, wrist reach and
            per-sample results are taken and only what follows them runs (K
            at the design point, the estimates, the self-motion stage), for
            the numbers of running it all. The caller vouches for the arm and
            the options; not with ``store``.

    Raises:
        StoreError: ``store`` was made with other parameters, or a file in it
            is corrupt.
        InvalidOptionError: ``reach`` or ``volume_run`` is not of these
            samples, seed or wrist test, or comes with ``store``.
    """
    opts = options or VolumeOptions()
    ik_opts = ik or IKOptions()
    if volume_run is not None:
        _check_volume_run(volume_run, opts, reach, store)
        reach = volume_run.reach
    if reach is not None and (reach.samples, reach.seed) != (reach_samples, opts.seed):
        raise InvalidOptionError(
            f"the given R_max is of {reach.samples} reach samples at seed {reach.seed}, not "
            f"{reach_samples} at seed {opts.seed}: pass the reach of a run with these, or none"
        )
    params = run_params(arm, opts, ik_opts, reach_samples)
    folder = default_store(arm, params) if store is True else store or None
    run_store = RunStore(folder, params, make_parents=store is True) if folder else None
    # Read before any work: a store made with other parameters is refused here.
    manifest = run_store.read_manifest() if run_store is not None else None
    engine = BatchEngine(arm, ik_opts)
    t0 = time.perf_counter()
    if reach is None:
        stored = run_store.stored_reach(arm.tool_position) if resume and run_store else None
        reach = stored or max_reach(engine, reach_samples, opts.seed)
    wrist = None
    if volume_run is not None:
        wrist = volume_run.wrist
    elif opts.wrist_test:
        wrist = wrist_reach(engine, wrist_reach_samples(reach_samples), opts.seed)
    reach_seconds = time.perf_counter() - t0
    t1 = time.perf_counter()
    if volume_run is not None:
        results = volume_run.results
    else:
        results = stored_volumes(
            engine,
            reach.r_max,
            opts,
            run_store,
            manifest=manifest,
            manifest_extra={"reach": reach.to_dict()},
            resume=resume,
            progress=progress,
            wrist=wrist,
        )
    seconds = time.perf_counter() - t1
    k_design = arm.k(arm.design_q, opts.task)
    thresholds = Thresholds.resolve(opts, k_design)
    report = estimate_volumes(results, reach.r_max, opts, thresholds)
    loops = None
    if opts.self_motion:
        loops = _self_motion_stage(
            engine, reach.r_max, opts, results, thresholds, exact_loop_k, run_store, resume,
            loops_head,
        )  # fmt: skip
        report = VolumeReport({**report.measures, **loops.measures}, report.readings, report.counts)
    return Analysis(
        robot=arm.name,
        options=opts,
        reach=reach,
        k_design=k_design,
        thresholds=thresholds,
        report=report,
        results=results,
        seconds=seconds,
        reach_seconds=reach_seconds,
        wrist=wrist,
        store=None if folder is None else Path(folder),
        self_motion=loops,
    )


def _check_volume_run(
    run: VolumeRun, options: VolumeOptions, reach: ReachResult | None, store: Any
) -> None:
    """Refuse a :class:`VolumeRun` that cannot be this analysis's (see :func:`analyze`)."""
    why = None
    if store:
        why = "it comes with a store (the store's own chunks are its resume)"
    elif len(run.results) != options.samples:
        why = f"it holds {len(run.results)} samples, not {options.samples}"
    elif (run.wrist is None) == options.wrist_test:
        why = f"its wrist test is {'off' if run.wrist is None else 'on'}, not as these options"
    elif reach is not None and reach.to_dict() != run.reach.to_dict():
        why = "the given reach is not its own"
    if why is not None:
        raise InvalidOptionError(
            f"cannot take an earlier volume run: {why}; run the analysis without it"
        )


#: File names (without ``.npz``) of a run store's self-motion loops, by :func:`analyze`'s mode.
LOOP_FILES = {True: "loops_values", False: "loops_bands"}


def _self_motion_stage(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    results: SampleResults,
    thresholds: Thresholds,
    exact_k: bool,
    run_store: RunStore | None,
    resume: bool,
    head: LoopArrays | None = None,
) -> SelfMotionVolumes:
    """The self-motion stage of :func:`analyze`, saved in the run store and reused on resume.

    With a store, the loops are saved once traced (``loops_values.npz``, or
    ``loops_bands.npz`` in the threshold mode, atomically, with the
    parameters' SHA-256); a resumed run reads them back instead of tracing
    again (the threshold mode also takes the every-point file, whose K values
    fall in the right bands). Their ``seconds`` is then 0.

    Raises:
        StoreError: A saved loops file is corrupt or of other parameters (named, left in place).
    """
    if run_store is not None and resume:
        for exact in (True,) if exact_k else (False, True):
            saved = run_store.load_arrays(LOOP_FILES[exact])
            if saved is None:
                continue
            try:
                loops = loop_arrays_from(saved, len(results), options.restarts + 1, engine.n)
            except ValueError as e:
                raise StoreError(
                    f"resume file {run_store.arrays_path(LOOP_FILES[exact])} is corrupt ({e}); "
                    "delete that file to trace the loops again (the chunks are kept)"
                ) from e
            measures = self_motion_estimates(loops, r_max, options, thresholds)
            return SelfMotionVolumes(loops, measures, 0.0, exact)
    sm = self_motion_volumes(
        engine, r_max, options, results, thresholds, exact_k=exact_k, head=head
    )
    if run_store is not None:
        run_store.save_arrays(LOOP_FILES[exact_k], sm.loops._asdict())
    return sm


def stored_volumes(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    run_store: RunStore | None,
    *,
    manifest: dict[str, Any] | None,
    manifest_extra: dict[str, Any],
    resume: bool,
    progress: Callable[[int], None] | None,
    wrist: WristReach | None,
    asks: np.ndarray | None = None,
    executor: Any | None = None,
) -> SampleResults:
    """:func:`~ftrobot.workspace.volumes.run_volumes` with every chunk saved in ``run_store``.

    Args:
        engine: The batched engine of the arm.
        r_max: Radius of the sampling ball over its factor [m].
        options: Volume options.
        run_store: Where chunks go (``None``: memory only).
        manifest: The store's manifest as read before any work (``None``: none yet,
            so one is written with ``manifest_extra``).
        manifest_extra: What the manifest records besides the parameters (R_max).
        resume: Reuse the chunks already in the store.
        progress: Called with the number of samples finished by each chunk.
        wrist: Reach of the wrist points for the wrist test.
        asks: What to find out about each sample (default: everything).
        executor: A ``distributed.Client`` to run the chunks on (default: the one
            set by :func:`~ftrobot.workspace.volumes.chunks_on`, else this
            process); the chunks are saved here, by the client, as they arrive.
    """
    done: dict[int, SampleResults] = {}
    if run_store is not None:
        # Without resume every chunk is recomputed and overwritten in place; the
        # results are the same (same parameters), so nothing saved is lost.
        if resume:
            done = run_store.load_chunks()
        if manifest is None:
            run_store.write_manifest(manifest_extra)
    if progress is not None:
        progress(sum(len(c) for s, c in done.items() if s < options.samples))

    def on_chunk(start: int, chunk: SampleResults) -> None:
        if run_store is not None:
            run_store.save_chunk(start, chunk)
        if progress is not None:
            progress(len(chunk))

    return run_volumes(
        engine,
        r_max,
        options,
        done=done,
        on_chunk=on_chunk,
        wrist=wrist,
        asks=asks,
        executor=executor,
    )


def warm_up(
    arm: ArmModel, options: VolumeOptions | None = None, ik: IKOptions | None = None
) -> None:
    """Compile the kernels :func:`analyze` runs, or load them from numba's cache.

    R_max of one random joint vector and one ascent, then one volume sample:
    the kernels see the argument types of a full run, so that run finds them
    compiled. Nothing is returned or saved; no number of a later run changes.
    """
    opts = options or VolumeOptions()
    engine = BatchEngine(arm, ik or IKOptions())
    reach = max_reach(engine, 1, opts.seed, 1)
    wrist = WristReach(math.inf, math.inf) if opts.wrist_test else None
    one = classify_samples(engine, reach.r_max, opts, 0, 1, wrist)
    if opts.self_motion:
        trace_sample_loops(engine, reach.r_max, opts, one)
