"""Monte Carlo workspace volumes: V_r (Eq. (11)), V_6d (Eq. (12)), V_FT (Eq. (13)).

``N`` samples are drawn in the ball of radius ``R = 1.1 R_max`` times the
half 3-sphere of quaternions (:mod:`ftrobot.workspace.sampling`). Each is classified by
the compiled kernel :func:`ftrobot.workspace.classify.volume_samples`. With
``N_x`` the samples of a kind, the volume is ``(N_x / N) V_max`` where
``V_max = 4/3 pi R^3`` [m^3] for V_r and ``4/3 pi R^3 pi^2`` [m^3 rad^3]
for the six-dimensional volumes (the half 3-sphere has area ``pi^2``).
Percentages are of the ``R_max`` sphere, as Tables II and III give them.

The kernel records, per sample, enough to evaluate every reading of the
paper's counting (:data:`READINGS`); see ``docs/reproduction.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ftrobot.arm.ik import IKOptions
from ftrobot.arm.model import Task
from ftrobot.exceptions import InvalidOptionError
from ftrobot.kinematics.engine import BatchEngine, task_rows_of
from ftrobot.workspace import classify as vk
from ftrobot.workspace.reach import WristReach, wrist_reach
from ftrobot.workspace.sampling import workspace_samples

#: How the fault-tolerant count can be read (see the module docstring):
#: ``endpoint``: pose IK from the design point converged and K at the
#: configuration reached meets the threshold (the default, Eq. (13));
#: ``restarts``: as ``endpoint`` but a sample reached only by a restart counts
#: with K at the configuration that restart reached; ``path``: the design-point
#: IK converged and K stayed above the threshold at every accepted step of its
#: path (for K > 0: no post-failure determinant changed sign on the way).
READINGS = ("endpoint", "restarts", "path")

#: IK options of the restarts. A restart starts far from its solution, so
#: steps of up to 1 rad (not 0.5) and giving up after 6 steps without
#: progress (not 12) cost 0.6 times the steps for the same V_6d: on 40,000
#: samples of either robot, within 4 of the ~10^4 samples the design-point
#: options find (``benchmarks/restart_budget.py``). The design-point attempt,
#: which decides V_FT, keeps the engine's own options.
RESTART_IK = IKOptions(max_step=1.0, stall_iters=6)

#: Relative margin on the reach of the wrist points in the wrist test
#: (:func:`ftrobot.workspace.classify.wrist_unreachable`): the test stays a proof of
#: unreachability even if the ascent of :func:`ftrobot.workspace.reach.wrist_reach`
#: fell short of the true reach by up to 1%.
WRIST_MARGIN = 0.01


@dataclass(frozen=True)
class VolumeOptions:
    """Options of a volume run.

    Attributes:
        samples: Number of samples N.
        seed: Base seed.
        restarts: Extra IK attempts after the design point (0 = none).
        k_min: Absolute K thresholds for V_FT.
        gamma: Thresholds as fractions of K at the design point.
        task: ``"pose"`` (K in the 6-D task) or ``"position"`` (3-D task).
        k_floor: K at or below this counts as zero ("K > 0" means K > k_floor).
        radius_factor: Sampling-ball radius over R_max (1.1 in the paper).
        chunk: Samples per chunk (does not change the numbers).
        track_path: Watch K along the design-point IK path (for ``path``).
        restart_ik: IK options of the restart attempts (:data:`RESTART_IK`).
        wrist_test: Skip the pose IK of samples whose wrist points are out of
            reach (a proof that the pose is unreachable; the numbers are the
            same with and without it, only faster).
    """

    samples: int = 100_000
    seed: int = 0
    restarts: int = 10
    k_min: tuple[float, ...] = (0.2, 0.0)
    gamma: tuple[float, ...] = ()
    task: Task = "pose"
    k_floor: float = 1e-6
    radius_factor: float = 1.1
    chunk: int = 16384
    track_path: bool = True
    restart_ik: IKOptions = RESTART_IK
    wrist_test: bool = True

    def __post_init__(self) -> None:
        if self.samples < 1:
            raise InvalidOptionError(f"samples must be positive, got {self.samples}")
        if self.restarts < 0:
            raise InvalidOptionError(f"restarts must be >= 0, got {self.restarts}")
        if self.chunk < 1:
            raise InvalidOptionError(f"chunk must be positive, got {self.chunk}")
        for k in self.k_min:
            if not (math.isfinite(k) and k >= 0):
                raise InvalidOptionError(f"a K threshold must be a number >= 0, got {k}")
        for g in self.gamma:
            if not (math.isfinite(g) and 0 <= g <= 1):
                raise InvalidOptionError(f"gamma must lie in [0, 1], got {g}")
        if self.task not in ("pose", "position"):
            raise InvalidOptionError(f"task must be 'pose' or 'position', got {self.task!r}")
        if not self.radius_factor >= 1.0:
            raise InvalidOptionError("radius_factor must be >= 1")
        if not self.k_floor >= 0:
            raise InvalidOptionError("k_floor must be >= 0")

    def key(self) -> dict[str, Any]:
        """The options that change the per-sample results (for resume checks)."""
        return {
            "seed": self.seed,
            "restarts": self.restarts,
            "task": self.task,
            "radius_factor": self.radius_factor,
            "track_path": self.track_path,
            "restart_ik": dataclasses.asdict(self.restart_ik),
            "wrist_test": self.wrist_test,
        }


@dataclass
class SampleResults:
    """Per-sample results of a volume run, in sample order.

    Attributes:
        flags: Bit flags of :mod:`ftrobot.workspace.classify` (INSIDE, POS_DESIGN, ...).
        k_design: K at the configuration pose IK reached from the design point (NaN if not).
        k_any: K at the first configuration any attempt reached (NaN if none).
        kmin_path: Least K along the design-point IK path (NaN if not reached).
        crossed: 1 if that path crossed a K = 0 surface, 0 if not, -1 if unknown.
        iterations: IK steps spent on the sample.
    """

    flags: np.ndarray
    k_design: np.ndarray
    k_any: np.ndarray
    kmin_path: np.ndarray
    crossed: np.ndarray
    iterations: np.ndarray

    @staticmethod
    def empty(count: int) -> SampleResults:
        """Arrays for ``count`` samples."""
        return SampleResults(
            flags=np.zeros(count, dtype=np.int64),
            k_design=np.full(count, np.nan),
            k_any=np.full(count, np.nan),
            kmin_path=np.full(count, np.nan),
            crossed=np.full(count, -1, dtype=np.int64),
            iterations=np.zeros(count, dtype=np.int64),
        )

    @staticmethod
    def concatenate(parts: Sequence[SampleResults]) -> SampleResults:
        """Join chunks in order."""
        return SampleResults(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Arrays for storage: flags and counts compact, K at full precision (a resumed
        run must give the numbers of an uninterrupted one, bit for bit)."""
        return {
            "flags": self.flags.astype(np.int8),
            "k_design": self.k_design.astype(np.float64),
            "k_any": self.k_any.astype(np.float64),
            "kmin_path": self.kmin_path.astype(np.float64),
            "crossed": self.crossed.astype(np.int8),
            "iterations": self.iterations.astype(np.int32),
        }

    @staticmethod
    def from_arrays(arrays: Any) -> SampleResults:
        """Inverse of :meth:`to_arrays`."""
        return SampleResults(
            flags=np.asarray(arrays["flags"], dtype=np.int64),
            k_design=np.asarray(arrays["k_design"], dtype=float),
            k_any=np.asarray(arrays["k_any"], dtype=float),
            kmin_path=np.asarray(arrays["kmin_path"], dtype=float),
            crossed=np.asarray(arrays["crossed"], dtype=np.int64),
            iterations=np.asarray(arrays["iterations"], dtype=np.int64),
        )

    def __len__(self) -> int:
        return int(self.flags.shape[0])


_FIELDS = ("flags", "k_design", "k_any", "kmin_path", "crossed", "iterations")


def wrist_cuts(wrist: WristReach | None) -> np.ndarray:
    """The two distances of the wrist test, with :data:`WRIST_MARGIN` (``inf``: no test)."""
    if wrist is None:
        return np.array([np.inf, np.inf])
    return np.array([wrist.last, wrist.second_last]) * (1.0 + WRIST_MARGIN)


def classify_samples(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    start: int,
    stop: int,
    wrist: WristReach | None = None,
) -> SampleResults:
    """Run the kernel on samples ``start <= i < stop`` (same result for any split).

    ``wrist`` (from :func:`ftrobot.workspace.reach.wrist_reach`) enables the wrist test.
    """
    c = engine.chain
    radius = options.radius_factor * r_max
    block = workspace_samples(options.seed, start, stop, radius, c.lower, c.upper, options.restarts)
    count = stop - start
    out = SampleResults.empty(count)
    row0, rows = task_rows_of(options.task)
    params = engine.options.params(engine.length_scale)
    params_restart = options.restart_ik.params(engine.length_scale)
    # Targets beyond R_max (plus a relative margin for round-off) cannot be reached.
    r_cut = r_max * (1.0 + 1e-9)
    vk.volume_samples(
        block.positions,
        block.rotations,
        block.restarts,
        np.asarray(engine.arm.design_q, float),
        r_cut,
        wrist_cuts(wrist),
        c.arrays,
        params,
        params_restart,
        row0,
        rows,
        1 if options.track_path else 0,
        out.flags,
        out.k_design,
        out.k_any,
        out.kmin_path,
        out.crossed,
        out.iterations,
    )
    return out


@dataclass(frozen=True)
class VolumeEstimate:
    """A Monte Carlo volume with its binomial uncertainty.

    Attributes:
        name: Measure name, e.g. ``V_6d`` or ``V_FT(K>0.2)``.
        count: Samples counted, ``N_x``.
        samples: Samples drawn, ``N``.
        v_max: Volume of the sampled region (``4/3 pi R^3`` [m^3], times ``pi^2`` for 6-D).
        unit: ``m^3`` or ``m^3 rad^3``.
        percent_scale: Percent of the R_max sphere per unit fraction ``N_x / N``.
    """

    name: str
    count: int
    samples: int
    v_max: float
    unit: str
    percent_scale: float

    @property
    def fraction(self) -> float:
        """``N_x / N``."""
        return self.count / self.samples

    @property
    def value(self) -> float:
        """The volume ``(N_x / N) V_max`` in :attr:`unit`."""
        return self.fraction * self.v_max

    @property
    def fraction_stderr(self) -> float:
        """Binomial standard error of :attr:`fraction`."""
        p = self.fraction
        return math.sqrt(p * (1 - p) / self.samples)

    @property
    def stderr(self) -> float:
        """Binomial standard error of :attr:`value`."""
        return self.fraction_stderr * self.v_max

    @property
    def percent(self) -> float:
        """Percent of the R_max sphere (Tables II and III)."""
        return self.fraction * self.percent_scale

    @property
    def percent_stderr(self) -> float:
        """Standard error of :attr:`percent`."""
        return self.fraction_stderr * self.percent_scale

    def interval(self, confidence: float = 0.95) -> tuple[float, float]:
        """Exact (Clopper-Pearson) interval of the fraction ``N_x / N``."""
        from scipy.stats import beta

        a = 1 - confidence
        k, n = self.count, self.samples
        lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
        hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
        return lo, hi

    def ci95_percent(self) -> tuple[float, float]:
        """95% interval of :attr:`percent`."""
        lo, hi = self.interval(0.95)
        return lo * self.percent_scale, hi * self.percent_scale

    def ci95_value(self) -> tuple[float, float]:
        """95% interval of :attr:`value`."""
        lo, hi = self.interval(0.95)
        return lo * self.v_max, hi * self.v_max

    def to_dict(self) -> dict[str, Any]:
        """The stable JSON form (``value``, ``unit``, ``percent``, ``percent_stderr``, ...)."""
        return {
            "value": self.value,
            "unit": self.unit,
            "stderr": self.stderr,
            "ci95": list(self.ci95_value()),
            "percent": self.percent,
            "percent_stderr": self.percent_stderr,
            "ci95_percent": list(self.ci95_percent()),
            "count": self.count,
            "samples": self.samples,
        }


def threshold_label(k: float) -> str:
    """``0.2 -> "K>0.2"``, ``0 -> "K>0"``."""
    return f"K>{k:g}"


@dataclass(frozen=True)
class Thresholds:
    """Absolute K thresholds with their labels."""

    values: tuple[float, ...]
    labels: tuple[str, ...]

    @staticmethod
    def resolve(options: VolumeOptions, k_design: float) -> Thresholds:
        """Absolute thresholds from ``k_min`` and ``gamma * K(design)`` (order kept, no repeats)."""
        values: list[float] = []
        labels: list[str] = []
        for k in options.k_min:
            if threshold_label(k) not in labels:
                values.append(float(k))
                labels.append(threshold_label(k))
        for g in options.gamma:
            label = f"gamma={g:g} ({threshold_label(round(g * k_design, 4))})"
            values.append(float(g * k_design))
            labels.append(label)
        return Thresholds(tuple(values), tuple(labels))


def fault_tolerant_mask(
    results: SampleResults, threshold: float, reading: str, k_floor: float
) -> np.ndarray:
    """Samples counted in ``V_FT`` at ``threshold`` under a reading of :data:`READINGS`."""
    t = max(threshold, k_floor)
    flags = results.flags
    if reading == "endpoint":
        return ((flags & vk.POSE_DESIGN) != 0) & (results.k_design > t)
    if reading == "restarts":
        return ((flags & vk.POSE_ANY) != 0) & (results.k_any > t)
    if reading == "path":
        reached = (flags & vk.POSE_DESIGN) != 0
        if threshold <= 0 and np.all(results.crossed[reached] >= 0):
            return reached & (results.crossed == 0)
        return reached & (results.kmin_path > t)
    raise InvalidOptionError(f"reading must be one of {', '.join(READINGS)}, got {reading!r}")


@dataclass(frozen=True)
class VolumeReport:
    """Estimates of one run.

    Attributes:
        measures: Name -> estimate (``V_r``, ``V_6d``, ``V_FT(K>0.2)``, ...), default reading.
        readings: Reading -> name -> estimate, for every reading of the counts.
        counts: Diagnostic counts (inside R_max, decided only by restarts, ...).
    """

    measures: dict[str, VolumeEstimate]
    readings: dict[str, dict[str, VolumeEstimate]]
    counts: dict[str, int] = field(default_factory=dict)


def estimate_volumes(
    results: SampleResults,
    r_max: float,
    options: VolumeOptions,
    thresholds: Thresholds,
    upto: int | None = None,
) -> VolumeReport:
    """Eq. (11)-(13) from per-sample results (the first ``upto`` samples if given)."""
    res = results if upto is None else SampleResults(*(getattr(results, f)[:upto] for f in _FIELDS))
    n = len(res)
    radius = options.radius_factor * r_max
    v3 = 4.0 / 3.0 * math.pi * radius**3
    v6 = v3 * math.pi**2
    scale = 100.0 * options.radius_factor**3  # percent of the R_max sphere
    flags = res.flags

    def est(name: str, mask: np.ndarray, six: bool) -> VolumeEstimate:
        return VolumeEstimate(
            name,
            int(np.count_nonzero(mask)),
            n,
            v6 if six else v3,
            "m^3 rad^3" if six else "m^3",
            scale,
        )

    pos_any = (flags & vk.POS_ANY) != 0
    pos_design = (flags & vk.POS_DESIGN) != 0
    pose_any = (flags & vk.POSE_ANY) != 0
    pose_design = (flags & vk.POSE_DESIGN) != 0
    readings: dict[str, dict[str, VolumeEstimate]] = {}
    for reading in READINGS:
        if reading == "path" and not options.track_path:
            continue  # the path was not watched
        table = {
            "V_r": est("V_r", pos_design if reading != "restarts" else pos_any, False),
            "V_6d": est("V_6d", pose_design if reading != "restarts" else pose_any, True),
        }
        for value, label in zip(thresholds.values, thresholds.labels, strict=True):
            name = f"V_FT({label})"
            table[name] = est(name, fault_tolerant_mask(res, value, reading, options.k_floor), True)
        readings[reading] = table
    measures = {
        "V_r": est("V_r", pos_any, False),
        "V_6d": est("V_6d", pose_any, True),
    }
    for label in thresholds.labels:
        name = f"V_FT({label})"
        measures[name] = readings["endpoint"][name]
    counts = {
        "samples": n,
        "inside_r_max": int(np.count_nonzero(flags & vk.INSIDE)),
        "reachable_3d": int(np.count_nonzero(pos_any)),
        "reachable_6d": int(np.count_nonzero(pose_any)),
        "only_restarts_3d": int(np.count_nonzero(pos_any & ~pos_design)),
        "only_restarts_6d": int(np.count_nonzero(pose_any & ~pose_design)),
        "path_crossed_k0": int(np.count_nonzero(res.crossed == 1)),
        "wrist_test_unreachable": int(np.count_nonzero(flags & vk.WRIST_CUT)),
        "ik_iterations": int(res.iterations.sum()),
    }
    return VolumeReport(measures=measures, readings=readings, counts=counts)


def run_volumes(
    engine: BatchEngine,
    r_max: float,
    options: VolumeOptions,
    done: dict[int, SampleResults] | None = None,
    on_chunk: Callable[[int, SampleResults], None] | None = None,
    wrist: WristReach | None = None,
) -> SampleResults:
    """Classify all samples chunk by chunk, skipping chunks already in ``done``.

    Args:
        engine: The batched engine of the arm.
        r_max: Maximum reach [m].
        options: Run options.
        done: Chunk start -> results already computed (resume).
        on_chunk: Called with ``(start, results)`` after each new chunk (saving, progress).
        wrist: Reach of the wrist points for the wrist test (computed here when
            ``options.wrist_test`` is set and it is not given).
    """
    parts: list[SampleResults] = []
    have = done or {}
    if options.wrist_test and wrist is None:
        wrist = wrist_reach(engine, seed=options.seed)
    elif not options.wrist_test:
        wrist = None
    for start in range(0, options.samples, options.chunk):
        stop = min(start + options.chunk, options.samples)
        if start in have and len(have[start]) == stop - start:
            parts.append(have[start])
            continue
        chunk = classify_samples(engine, r_max, options, start, stop, wrist)
        if on_chunk is not None:
            on_chunk(start, chunk)
        parts.append(chunk)
    return SampleResults.concatenate(parts)
