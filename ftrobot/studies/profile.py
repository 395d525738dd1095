"""The fault-tolerance profile of one arm, the unit of a comparison (issue 5).

:func:`profile` gathers:

* the global volumes of :func:`ftrobot.workspace.analysis.analyze` (Eq. (11)-(13)),
  as percentages of the ``R_max`` sphere with 95% (Clopper-Pearson) intervals;
* the distribution of K (Eq. (3)) over the reachable workspace: a histogram,
  on the fixed bins :data:`~ftrobot.studies.k_histogram.K_BINS`, of
  ``k_design`` (K at the configuration pose IK reached from the design point)
  over the 6-D-reachable samples of the analysis (``k_design`` is NaN, so not
  counted, for the samples that only a restart reached: the histogram counts
  exactly the samples V_FT is counted from); and, as a second view, of K at
  uniform random joint configurations within the limits;
* the critical joint: for each uniform random joint configuration (the same
  ones as above; the analysis does not keep the configurations IK reached) the
  joint whose locked failure sets K, recomputed with
  :meth:`ftrobot.kinematics.engine.BatchEngine.fault_tolerance_of`, counted in
  the 6-D and the 3-D positioning task; the critical joint is the most frequent one;
* K at its best configuration, plain and scale-free
  (:func:`ftrobot.studies.best_k.best_k`): the design point and the best
  random configurations refined by Nelder-Mead (K is not smooth) with joint
  values clipped to the limits.

The scale-free K is explained in :mod:`ftrobot.studies.best_k`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftrobot.arm.model import TASKS, ArmModel, Task
from ftrobot.exceptions import InvalidOptionError
from ftrobot.failure.grid import (
    TASK_KEY,
    TASK_MEASURE,
    FailureAnalysis,
    FailureOptions,
    failure_analysis,
)
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.studies.best_k import BestK, best_k
from ftrobot.studies.k_histogram import KHistogram
from ftrobot.workspace.analysis import Analysis, analyze
from ftrobot.workspace.classify import POSE_ANY
from ftrobot.workspace.options import VolumeOptions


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
        failure: The post-failure workspaces on the same samples (``None``: not run).
    """

    analysis: Analysis
    n: int
    k_histogram: KHistogram
    k_histogram_random: KHistogram
    critical: dict[str, CriticalJoint]
    best: BestK
    joint_samples: int
    failure: FailureAnalysis | None = None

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
                "failure": None if self.failure is None else failure_summary(self.failure),
            }
        )
        return out


def failure_summary(result: FailureAnalysis) -> dict[str, Any]:
    """The post-failure keys of ``ftrobot compare --json``: per task, the worst joint, the
    least retained fraction over every joint and lock angle, and the guaranteed workspace."""
    out: dict[str, Any] = {
        "angles_per_joint": result.options.angle_count,
        "locks": len(result.locks),
    }
    for task in result.tasks:
        key = TASK_KEY[task]
        volume, share = result.guaranteed(task)
        out[f"worst_joint_{key}"] = result.worst_joint(task)
        out[f"least_retained_{key}"] = result.least_retained(task).to_dict()
        out[f"guaranteed_{TASK_MEASURE[task]}"] = volume.to_dict()
        out[f"guaranteed_retained_{key}"] = share.to_dict()
    return out


@dataclass(frozen=True)
class ProfileOptions:
    """What a profile samples beyond the volume options.

    Attributes:
        reach_samples: Random joint vectors for R_max.
        joint_samples: Uniform random configurations for the second K view,
            the critical joint and the starts of the K maximization.
        starts: Best random configurations refined by Nelder-Mead.
        maxiter: Nelder-Mead iterations per start.
        failure_angles: Lock angles per joint for the post-failure workspaces
            (:func:`~ftrobot.failure.grid.lock_angles`, plus the design angle);
            0: none.

    Raises:
        InvalidOptionError: ``joint_samples``, ``starts`` or ``maxiter`` below 1, or
            ``failure_angles`` below 0.
    """

    reach_samples: int = 100_000
    joint_samples: int = 20_000
    starts: int = 3
    maxiter: int = 600
    failure_angles: int = 0

    def __post_init__(self) -> None:
        if self.joint_samples < 1 or self.starts < 1 or self.maxiter < 1:
            raise InvalidOptionError(
                f"joint_samples, starts and maxiter must be >= 1, got {self.joint_samples}, "
                f"{self.starts}, {self.maxiter}"
            )
        if self.failure_angles < 0:
            raise InvalidOptionError(
                f"failure_angles must be >= 0 (0: no post-failure workspaces), got "
                f"{self.failure_angles}"
            )


def profile(
    arm: ArmModel,
    options: VolumeOptions | None = None,
    *,
    reach_samples: int = ProfileOptions.reach_samples,
    joint_samples: int = ProfileOptions.joint_samples,
    starts: int = ProfileOptions.starts,
    maxiter: int = ProfileOptions.maxiter,
    failure_angles: int = ProfileOptions.failure_angles,
    progress: Callable[[int], None] | None = None,
) -> RobotProfile:
    """The fault-tolerance profile of one arm (see the module docstring).

    Args:
        arm: The arm.
        options: Volume options (task, thresholds, samples, seed).
        reach_samples: See :class:`ProfileOptions`, as are the next three.
        joint_samples: Uniform random configurations.
        starts: Best random configurations refined by Nelder-Mead.
        maxiter: Nelder-Mead iterations per start.
        failure_angles: Lock angles per joint for the post-failure columns (0: none).
        progress: Passed to :func:`~ftrobot.workspace.analysis.analyze`.

    Raises:
        InvalidOptionError: Too few joints for the task (:func:`check_arm`), or bad counts.
    """
    opts = options or VolumeOptions()
    check_arm(arm, opts.task)
    counts = ProfileOptions(reach_samples, joint_samples, starts, maxiter, failure_angles)
    return run_profile(arm, opts, counts, progress)


def run_profile(
    arm: ArmModel,
    options: VolumeOptions,
    counts: ProfileOptions,
    progress: Callable[[int], None] | None = None,
) -> RobotProfile:
    """:func:`profile` of an arm that :func:`check_arm` has accepted for ``options.task``.

    For callers that check every arm before profiling any
    (:func:`ftrobot.studies.compare.compare`).
    """
    result = analyze(arm, options, reach_samples=counts.reach_samples, progress=progress)
    reached = (result.results.flags & POSE_ANY) != 0
    engine = BatchEngine(arm)
    qs = arm.random_configurations(counts.joint_samples, np.random.default_rng(options.seed))
    _, _, jac = engine.fk_jacobian(qs)
    critical: dict[str, CriticalJoint] = {}
    k_random = np.zeros(0)
    for task in TASKS:
        if arm.n < min_joints(task):
            continue
        k, worst = engine.k_of(jac, task)
        critical[task] = CriticalJoint(
            task, tuple(int(c) for c in np.bincount(worst - 1, minlength=arm.n))
        )
        if task == options.task:
            k_random = k
    return RobotProfile(
        analysis=result,
        n=arm.n,
        k_histogram=KHistogram.of(result.results.k_design[reached]),
        k_histogram_random=KHistogram.of(k_random),
        critical=critical,
        best=best_k(engine, options.task, qs, jac, result.r_max, counts.starts, counts.maxiter),
        joint_samples=counts.joint_samples,
        failure=None
        if counts.failure_angles == 0
        else failure_analysis(
            arm,
            failure=FailureOptions(angle_count=counts.failure_angles),
            reach_samples=counts.reach_samples,
            pre=result,
        ),
    )
