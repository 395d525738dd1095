"""The volumes of Eq. (11)-(13) from per-sample results, with their binomial errors.

With ``N_x`` of the ``N`` samples of a kind, the volume is ``(N_x / N) V_max``
where ``V_max = 4/3 pi R^3`` [m^3] for V_r (Eq. (11)) and
``4/3 pi R^3 pi^2`` [m^3 rad^3] for V_6d (Eq. (12)) and V_FT (Eq. (13)) (the
half 3-sphere of quaternions has area ``pi^2``). Percentages are of the
``R_max`` sphere, as Tables II and III give them.

The kernel records, per sample, enough to evaluate every reading of the
paper's fault-tolerant count (:data:`READINGS`); see ``docs/reproduction.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ftrobot.exceptions import InvalidOptionError
from ftrobot.workspace.classify import INSIDE, POS_ANY, POS_DESIGN, POSE_ANY, POSE_DESIGN, WRIST_CUT
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults

#: How the fault-tolerant count can be read:
#: ``endpoint``: pose IK from the design point converged and K at the
#: configuration reached meets the threshold (the default, Eq. (13));
#: ``restarts``: as ``endpoint`` but a sample reached only by a restart counts
#: with K at the configuration that restart reached; ``path``: the design-point
#: IK converged and K stayed above the threshold at every accepted step of its
#: path (for K > 0: no post-failure determinant changed sign on the way).
READINGS = ("endpoint", "restarts", "path")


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

    @property
    def possible_fraction(self) -> float:
        """The largest fraction ``N_x / N`` the volume can have: the R_max sphere's share.

        Samples are drawn in a ball larger than the R_max sphere (110% of
        R_max, Section III-D), and no reachable point lies outside the sphere,
        so the fraction is at most ``100 / percent_scale`` (``1 / 1.1^3``).
        """
        return min(1.0, 100.0 / self.percent_scale) if self.percent_scale > 0 else 1.0

    def interval(self, confidence: float = 0.95) -> tuple[float, float]:
        """Exact (Clopper-Pearson) interval of ``N_x / N``, clipped to what is possible.

        The upper end is at most :attr:`possible_fraction` (the whole R_max
        sphere), unless the estimate itself is larger; clipping the interval
        to the values the fraction can take keeps its coverage.
        """
        from scipy.stats import beta

        a = 1 - confidence
        k, n = self.count, self.samples
        lo = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
        hi = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
        return lo, min(hi, max(self.possible_fraction, self.fraction))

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
        return ((flags & POSE_DESIGN) != 0) & (results.k_design > t)
    if reading == "restarts":
        return ((flags & POSE_ANY) != 0) & (results.k_any > t)
    if reading == "path":
        reached = (flags & POSE_DESIGN) != 0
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
    res = results if upto is None else results.head(upto)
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

    pos_any = (flags & POS_ANY) != 0
    pos_design = (flags & POS_DESIGN) != 0
    pose_any = (flags & POSE_ANY) != 0
    pose_design = (flags & POSE_DESIGN) != 0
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
        "inside_r_max": int(np.count_nonzero(flags & INSIDE)),
        "reachable_3d": int(np.count_nonzero(pos_any)),
        "reachable_6d": int(np.count_nonzero(pose_any)),
        "only_restarts_3d": int(np.count_nonzero(pos_any & ~pos_design)),
        "only_restarts_6d": int(np.count_nonzero(pose_any & ~pose_design)),
        "path_crossed_k0": int(np.count_nonzero(res.crossed == 1)),
        "wrist_test_unreachable": int(np.count_nonzero(flags & WRIST_CUT)),
        "ik_iterations": int(res.iterations.sum()),
    }
    return VolumeReport(measures=measures, readings=readings, counts=counts)
