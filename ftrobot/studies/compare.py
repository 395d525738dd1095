"""Fault-tolerance profiles of several arms, side by side (issue 5).

For each arm, :func:`profile` gathers:

* the global volumes of :func:`ftrobot.workspace.analysis.analyze` (Eq. (11)-(13)),
  as percentages of the ``R_max`` sphere with 95% (Clopper-Pearson) intervals;
* the distribution of K (Eq. (3)) over the reachable workspace: a histogram,
  on the fixed bins :data:`K_BINS`, of ``k_design`` (K at the configuration
  pose IK reached from the design point) over the 6-D-reachable samples of the
  analysis (``k_design`` is NaN, so not counted, for the samples that only a
  restart reached: the histogram counts exactly the samples V_FT is counted
  from); and, as a second view, of K at uniform random joint configurations
  within the limits;
* the critical joint: for each uniform random joint configuration (the same
  ones as above; the analysis does not keep the configurations IK reached) the
  joint whose locked failure sets K, recomputed with
  :meth:`ftrobot.kinematics.engine.BatchEngine.fault_tolerance`, counted in the 6-D and the
  3-D positioning task; the critical joint is the most frequent one;
* K at its best configuration: the best random configurations refined by
  Nelder-Mead (K is not smooth) with joint values clipped to the limits.

Scale-free K. K's linear rows scale with the arm's size, its angular rows do
not, so K of a 9 m arm and of a 1 m arm cannot be compared as they are. The
scaled K is K after all lengths are divided by ``R_max``, so that ``R_max = 1``:
a revolute column is ``[w x r; w]``, so dividing lengths by ``R_max`` divides
the linear rows of J by ``R_max`` and leaves the angular rows alone,

.. math:: J_s = \\mathrm{diag}(1/R_{max}, 1/R_{max}, 1/R_{max}, 1, 1, 1)\\, J,
          \\qquad K_s = \\min_f {}^f\\sigma_m(J_s)

(for the 3-D task ``K_s = K / R_max`` exactly). ``k_best_scaled`` maximizes
``K_s`` itself (its maximizer need not be K's). For reference, a 6 x 7 isotropic
J of norm 1 has ``K = sqrt(1/7) = 0.378`` by Eq. (4).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ftrobot.arm.model import ArmModel, Task, task_rows
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.fault_tolerance import post_failure_sigmas
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.studies.k_search import nelder_mead_candidates
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.classify import POSE_ANY
from ftrobot.workspace.options import VolumeOptions

#: Fixed histogram edges for K, in K's own units (1-2-5 steps). The first bin
#: ``[0, 1e-6)`` is "K = 0" (the default ``k_floor``); K above the last edge is
#: counted in the last bin.
K_BINS: tuple[float, ...] = (0.0, 1e-6, 1e-3, 2e-3, 5e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5)
TASKS: tuple[Task, ...] = ("pose", "position")


def min_joints(task: Task) -> int:
    """Fewest joints for which K can be non-zero: ``m + 1`` (7 in 6-D, 4 in 3-D)."""
    return 7 if task == "pose" else 4


def check_arm(arm: ArmModel, task: Task) -> None:
    """Refuse an arm whose K is zero by construction in ``task``.

    Raises:
        InvalidOptionError: Fewer than ``m + 1`` joints (with the fix in the message).
    """
    if arm.n >= min_joints(task):
        return
    if task == "pose":
        raise InvalidOptionError(
            f"{arm.name} has {arm.n} joints: a 6-D fault-tolerance measure needs at least 7 "
            f"(with one joint locked, {arm.n - 1} joints cannot span a 6-D task, so K = 0 "
            "everywhere); use --task position for the 3-D positioning task"
        )
    raise InvalidOptionError(
        f"{arm.name} has {arm.n} joints: a 3-D fault-tolerance measure needs at least 4"
    )


def scale_jacobians(jacobians: FloatArray, r_max: float) -> FloatArray:
    """``k x 6 x n`` Jacobians with their linear rows divided by ``r_max`` [m]."""
    out = np.array(jacobians, dtype=float, copy=True)
    out[:, :3, :] /= r_max
    return out


@dataclass(frozen=True)
class KHistogram:
    """Counts of K on :data:`K_BINS` (``len(counts) == len(bins) - 1``)."""

    bins: tuple[float, ...]
    counts: tuple[int, ...]

    @staticmethod
    def of(k: FloatArray, bins: Sequence[float] = K_BINS) -> KHistogram:
        """Histogram of the finite values of ``k`` (values above the last edge go last)."""
        vals = np.asarray(k, dtype=float)
        vals = np.clip(vals[np.isfinite(vals)], bins[0], bins[-1])
        counts, _ = np.histogram(vals, bins=np.asarray(bins, dtype=float))
        return KHistogram(tuple(float(b) for b in bins), tuple(int(c) for c in counts))

    @property
    def total(self) -> int:
        """Number of values counted."""
        return sum(self.counts)

    def fractions(self) -> FloatArray:
        """Counts over the total (zeros when empty)."""
        c = np.asarray(self.counts, dtype=float)
        return c / c.sum() if c.sum() > 0 else c

    def to_dict(self) -> dict[str, Any]:
        """``{"bins": [...], "counts": [...]}``."""
        return {"bins": list(self.bins), "counts": list(self.counts)}


@dataclass(frozen=True)
class CriticalJoint:
    """How often each joint's failure sets K, over uniform random configurations.

    Attributes:
        task: ``"pose"`` or ``"position"``.
        counts: Configurations at which joint ``i + 1`` is the worst.
    """

    task: Task
    counts: tuple[int, ...]

    @property
    def joint(self) -> int:
        """The most frequent worst joint (1-based)."""
        return int(np.argmax(self.counts)) + 1

    @property
    def share(self) -> float:
        """Fraction of the configurations at which :attr:`joint` is the worst."""
        return self.counts[self.joint - 1] / max(sum(self.counts), 1)


@dataclass(frozen=True)
class BestK:
    """The largest K found, plain and scale-free (``R_max = 1``).

    Attributes:
        k: Largest K [task units].
        q: Its configuration [rad].
        k_scaled: Largest scaled K.
        q_scaled: Its configuration [rad].
    """

    k: float
    q: tuple[float, ...]
    k_scaled: float
    q_scaled: tuple[float, ...]


def _k_of(engine: BatchEngine, task: Task, r_scale: float) -> Callable[[FloatArray], FloatArray]:
    def k(qs: FloatArray) -> FloatArray:
        _, _, jac = engine.fk_jacobian(qs)
        return engine.fault_tolerance_of(scale_jacobians(jac, r_scale), task)[0]

    return k


def maximize_k(
    engine: BatchEngine,
    task: Task,
    qs: FloatArray,
    r_scale: float = 1.0,
    starts: int = 3,
    maxiter: int = 600,
) -> tuple[FloatArray, float]:
    """Maximize K of ``diag(I3 / r_scale, I3) J`` over joint space within the limits.

    Nelder-Mead (K is not smooth) from the design point and from the ``starts``
    best of the configurations ``qs``, joint values clipped to the limits.
    Single configurations go through Pinocchio and NumPy's SVD (the threaded
    batch kernel costs more per call, and its K of a rank-deficient ``^f J``
    is ~1e-8 rather than ~1e-16). Returns the configuration [rad] and K.
    """
    arm = engine.arm
    rows = task_rows(task)
    weights = np.array([1 / r_scale] * 3 + [1.0] * 3)[rows, None]

    def negative_k(q: FloatArray) -> float:
        jac = arm.jacobian(np.clip(q, arm.lower, arm.upper))[rows] * weights
        return -float(post_failure_sigmas(jac).min())

    k0 = _k_of(engine, task, r_scale)(qs)
    candidates = [np.asarray(arm.design_q, dtype=float)]
    candidates += [qs[i] for i in np.argsort(k0)[::-1][:starts]]
    best_q, best_k = candidates[0], -math.inf
    for q in nelder_mead_candidates(negative_k, candidates, arm.lower, arm.upper, maxiter):
        k = -negative_k(q)
        if k > best_k:
            best_q, best_k = q, k
    return best_q, best_k


@dataclass(frozen=True)
class RobotProfile:
    """One arm's fault-tolerance profile (:func:`profile`).

    Attributes:
        analysis: The global analysis (volumes, R_max).
        n: Number of joints.
        k_histogram: K at the IK-reached configuration, over 6-D-reachable samples.
        k_histogram_random: K at uniform random joint configurations.
        critical: Task -> critical-joint counts over the random configurations.
        best: K at its best configuration, in the analysis task.
        joint_samples: Number of random configurations.
    """

    analysis: Analysis
    n: int
    k_histogram: KHistogram
    k_histogram_random: KHistogram
    critical: dict[str, CriticalJoint]
    best: BestK
    joint_samples: int

    @property
    def robot(self) -> str:
        """Robot name."""
        return self.analysis.robot

    @property
    def task(self) -> Task:
        """Task of K."""
        return self.analysis.options.task

    @property
    def critical_joint(self) -> int:
        """The critical joint (1-based) in the analysis task."""
        return self.critical[self.task].joint

    def to_json(self) -> dict[str, Any]:
        """``Analysis.to_json()`` plus the keys of ``ftrobot compare --json``."""
        out = self.analysis.to_json()
        out.update(
            {
                "joints": self.n,
                "critical_joint": self.critical_joint,
                "critical_joints": {
                    t: {"joint": c.joint, "share": c.share, "counts": list(c.counts)}
                    for t, c in self.critical.items()
                },
                "k_histogram": self.k_histogram.to_dict(),
                "k_histogram_random": self.k_histogram_random.to_dict(),
                "k_best": self.best.k,
                "k_best_q_rad": list(self.best.q),
                "k_best_scaled": self.best.k_scaled,
                "k_best_scaled_q_rad": list(self.best.q_scaled),
                "joint_samples": self.joint_samples,
            }
        )
        return out


def profile(
    arm: ArmModel,
    options: VolumeOptions | None = None,
    *,
    reach_samples: int = 100_000,
    joint_samples: int = 20_000,
    starts: int = 3,
    maxiter: int = 600,
    progress: Callable[[int], None] | None = None,
) -> RobotProfile:
    """The fault-tolerance profile of one arm (see the module docstring).

    Args:
        arm: The arm.
        options: Volume options (task, thresholds, samples, seed).
        reach_samples: Random joint vectors for R_max.
        joint_samples: Uniform random configurations for the second K view,
            the critical joint and the starts of the K maximization.
        starts: Best random configurations refined by Nelder-Mead.
        maxiter: Nelder-Mead iterations per start.
        progress: Passed to :func:`~ftrobot.workspace.analysis.analyze`.

    Raises:
        InvalidOptionError: Too few joints for the task, or bad counts.
    """
    opts = options or VolumeOptions()
    check_arm(arm, opts.task)
    if joint_samples < 1 or starts < 1 or maxiter < 1:
        raise InvalidOptionError(
            f"joint_samples, starts and maxiter must be >= 1, got {joint_samples}, "
            f"{starts}, {maxiter}"
        )
    result = analyze(arm, opts, reach_samples=reach_samples, progress=progress)
    reached = (result.results.flags & POSE_ANY) != 0
    engine = BatchEngine(arm)
    qs = arm.random_configurations(joint_samples, np.random.default_rng(opts.seed))
    critical: dict[str, CriticalJoint] = {}
    k_random = np.zeros(0)
    for task in TASKS:
        if arm.n < min_joints(task):
            continue
        k, worst, _ = engine.fault_tolerance(qs, task)
        counts = np.bincount(worst - 1, minlength=arm.n)
        critical[task] = CriticalJoint(task, tuple(int(c) for c in counts))
        if task == opts.task:
            k_random = k
    q_best, k_best = maximize_k(engine, opts.task, qs, 1.0, starts, maxiter)
    if opts.task == "position":
        q_scaled, k_scaled = q_best, k_best / result.r_max  # exact for the linear rows only
    else:
        q_scaled, k_scaled = maximize_k(engine, opts.task, qs, result.r_max, starts, maxiter)
    return RobotProfile(
        analysis=result,
        n=arm.n,
        k_histogram=KHistogram.of(result.results.k_design[reached]),
        k_histogram_random=KHistogram.of(k_random),
        critical=critical,
        best=BestK(
            k_best, tuple(float(x) for x in q_best), k_scaled, tuple(float(x) for x in q_scaled)
        ),
        joint_samples=joint_samples,
    )


def _cell(lo: float, value: float, hi: float) -> str:
    return f"{value:.2f} [{lo:.2f},{hi:.2f}]"


@dataclass(frozen=True)
class Comparison:
    """Profiles of several arms (:func:`compare`), in the order given."""

    profiles: tuple[RobotProfile, ...]

    def table(self) -> str:
        """One table: a column per robot, volumes in percent of the R_max sphere [95%]."""
        first = self.profiles[0].analysis
        task = first.options.task
        width = 22
        rows: list[tuple[str, list[str]]] = [
            ("joints", [str(p.n) for p in self.profiles]),
            ("R_max [m]", [f"{p.analysis.r_max:.3f}" for p in self.profiles]),
        ]
        for name in first.report.measures:
            cells = []
            for p in self.profiles:
                est = p.analysis.report.measures.get(name)
                cells.append("-" if est is None else _cell(*_ci(est)))
            rows.append((f"{name} [%]", cells))
        rows += [
            ("K at design point", [f"{p.analysis.k_design:.4f}" for p in self.profiles]),
            ("K best", [f"{p.best.k:.4f}" for p in self.profiles]),
            ("K best, R_max = 1", [f"{p.best.k_scaled:.4f}" for p in self.profiles]),
        ]
        for t in TASKS:
            label = "critical joint 6-D" if t == "pose" else "critical joint 3-D"
            rows.append(
                (
                    label,
                    [
                        f"{p.critical[t].joint} ({100 * p.critical[t].share:.0f}%)"
                        if t in p.critical
                        else "-"
                        for p in self.profiles
                    ],
                )
            )
        head = (
            f"Fault tolerance compared ({first.options.samples:,} workspace samples, seed "
            f"{first.options.seed}; K in the {'6-D' if task == 'pose' else '3-D positioning'} "
            f"task; volumes in % of the R_max sphere [95% interval]; critical joint over "
            f"{self.profiles[0].joint_samples:,} uniform joint configurations)"
        )
        lines = [head, f"{'':<22}" + "".join(f"{p.robot:>{width}}" for p in self.profiles)]
        lines += [f"{lab:<22}" + "".join(f"{c:>{width}}" for c in cells) for lab, cells in rows]
        return "\n".join(lines)

    def to_json(self) -> list[dict[str, Any]]:
        """One object per robot (:meth:`RobotProfile.to_json`)."""
        return [p.to_json() for p in self.profiles]


def _ci(est: Any) -> tuple[float, float, float]:
    lo, hi = est.ci95_percent()
    return lo, est.percent, hi


def compare(
    arms: Sequence[ArmModel],
    options: VolumeOptions | None = None,
    *,
    on_robot: Callable[[str], Callable[[int], None] | None] | None = None,
    **kwargs: Any,
) -> Comparison:
    """:func:`profile` of each arm, after checking every arm first.

    Args:
        arms: The arms; names must differ.
        options: Volume options shared by all.
        on_robot: Called with each robot's name before its profile; may return
            a progress callback for its samples.
        **kwargs: Passed to :func:`profile`.

    Raises:
        InvalidOptionError: No arm, a repeated name, or too few joints for the task.
    """
    opts = options or VolumeOptions()
    if not arms:
        raise InvalidOptionError("give at least one robot to compare")
    names = [a.name for a in arms]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InvalidOptionError(f"robot {repeated[0]!r} is given more than once")
    for arm in arms:
        check_arm(arm, opts.task)
    out = []
    for arm in arms:
        progress = on_robot(arm.name) if on_robot is not None else None
        out.append(profile(arm, opts, progress=progress, **kwargs))
    return Comparison(tuple(out))


def plot_comparison(comparison: Comparison, folder: str | Path) -> list[Path]:
    """Write ``compare_k_histograms.png``, ``compare_volumes.png`` and
    ``compare_critical_joints.png`` in ``folder`` (matplotlib Agg); returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(folder)
    out_dir.mkdir(parents=True, exist_ok=True)
    profs = comparison.profiles
    count = len(profs)
    paths = []

    fig, axes = plt.subplots(
        1, count, figsize=(3.3 * count, 3.6), sharey=True, squeeze=False, constrained_layout=True
    )
    labels = ["0"] + [f"{b:g}" for b in K_BINS[1:-1]]
    x = np.arange(len(K_BINS) - 1)
    for ax, p in zip(axes[0], profs, strict=True):
        ax.bar(x - 0.2, p.k_histogram.fractions(), 0.4, label="IK-reached, 6-D-reachable")
        ax.bar(x + 0.2, p.k_histogram_random.fractions(), 0.4, label="uniform random q")
        ax.set_xticks(x, labels, rotation=90, fontsize=7)
        ax.set_title(f"{p.robot} (R_max {p.analysis.r_max:.2f} m)", fontsize=9)
        ax.set_xlabel("K bin (lower edge)")
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("fraction")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Distribution of K ({'6-D' if profs[0].task == 'pose' else '3-D'} task)")
    paths.append(out_dir / "compare_k_histograms.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    names = list(profs[0].analysis.report.measures)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(names) * count / 3), 4))
    width = 0.8 / count
    for i, p in enumerate(profs):
        vals = [_ci(p.analysis.report.measures[n]) for n in names]
        mid = np.array([v[1] for v in vals])
        err = np.array([[v[1] - v[0] for v in vals], [v[2] - v[1] for v in vals]])
        xs = np.arange(len(names)) + (i - (count - 1) / 2) * width
        ax.bar(xs, mid, width, yerr=err, capsize=3, label=p.robot)
        for xi, v in zip(xs, vals, strict=True):
            if v[1] < 5:  # small volumes (K > 0.2) would not show: print them
                ax.text(xi, v[2] + 0.8, f"{v[1]:.2f}", ha="center", fontsize=7, rotation=90)
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("% of the R_max sphere (95% interval)")
    ax.set_title("Global volumes")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out_dir / "compare_volumes.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(
        1, count, figsize=(3.0 * count, 3.2), sharey=True, squeeze=False, constrained_layout=True
    )
    for ax, p in zip(axes[0], profs, strict=True):
        for j, t in enumerate(TASKS):
            if t not in p.critical:
                continue
            c = np.asarray(p.critical[t].counts, dtype=float)
            joints = np.arange(1, p.n + 1)
            ax.bar(joints + (j - 0.5) * 0.4, c / c.sum(), 0.4, label="6-D" if j == 0 else "3-D")
        ax.set_xticks(np.arange(1, p.n + 1))
        ax.set_title(p.robot, fontsize=9)
        ax.set_xlabel("worst (critical) joint")
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("fraction of random configurations")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Which joint's failure sets K")
    paths.append(out_dir / "compare_critical_joints.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def format_tool_offset_trend(study: Any) -> str:
    """The PA-10 tool-offset trend of a :class:`~ftrobot.studies.tool_offset.ToolOffsetStudy`."""
    lines = [
        f"PA-10-like arm against the tool offset ({study.samples:,} uniform samples, best of "
        f"{study.starts} Nelder-Mead starts; ratio = K / (sigma_1 sqrt((n-m)/n)), optimum 1)",
        f"{'offset [m]':>10} {'6-D K best':>11} {'6-D crit':>8} {'3-D K med':>10} "
        f"{'3-D K best':>11} {'3-D ratio':>9} {'3-D crit':>8}",
    ]
    for p in study.points:
        lines.append(
            f"{p.tool_offset:>10.2f} {p.pose.best_k:>11.2g} {p.pose.best_worst_joint:>8} "
            f"{p.position.k.median:>10.4f} {p.position.best_k:>11.4f} "
            f"{p.position.best_ratio:>9.3f} {p.position.best_worst_joint:>8}"
        )
    return "\n".join(lines)
