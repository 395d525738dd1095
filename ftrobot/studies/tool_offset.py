"""The tool-offset study: how far a longer tool rescues the PA-10-like elbow.

Section IV of the paper: an arm built like a human arm is fault intolerant
because "the fourth joint, i.e., the elbow, is the only joint that can change
the distance from the spherical shoulder to the spherical wrist"; "a bigger
tool offset" helps but does not reach the optimum. For tool offsets along
joint 7's axis this module measures, over uniform samples of the joint
ranges and at the best configuration a local optimizer finds, K of Eq. (3)
and the elbow-lock value ``^4 sigma_m`` in the 6-D task and in the 3-D
positioning task (linear rows only), next to the Eq. (4) optimum.

Why the elbow is critical. Joints 1-3 meet at the shoulder point ``S`` and
joints 5-7 at the wrist centre ``W``; the tool point is ``P = W + L z_7`` with
``L = d_7 + tool_offset`` (``d_7 = 0.070`` m). With joint 4 locked the arm is
a rigid body ``S-W`` turned about ``S`` plus a wrist turning about ``W``:

* 6-D task: the wrist velocity is ``v_W = w_s x (W - S)``, never along
  ``W - S``, whatever the wrist does; so ``^4 J`` (6 x 6) has rank 5 at every
  configuration and ``^4 sigma_m = 0``, hence K = 0, *for every tool offset*:
  moving the tool point only changes the point at which the same rank-5 set
  of twists is expressed. A tool offset cannot help in 6-D.
* 3-D task: along ``u = (P - S) / |P - S|`` the shoulder joints give nothing
  (``w x (P - S)`` is normal to ``u``), joint 7 gives nothing (its axis holds
  ``P``), and joints 5 and 6 give ``L (z_i x z_7) . u``. Hence
  ``^4 sigma_m <= |u^T {}^4J| <= L sin(z_7, u) <= L``: exactly zero when the
  tool point is the wrist centre (``L = 0``); at most 0.07 m for the arm as
  given (not exactly zero: the flange is 0.07 m beyond the wrist centre); and
  growing with the offset, which lets the wrist swing the tool point radially.

Measured (docs/pa10.md): the 3-D K follows ``L`` while ``L`` is short (elbow
critical), then stays at 0.318 m = ``d_3 / sqrt(2)`` with joint 6 critical (found
numerically: with joint 6 locked, joints 4 and 5 meet at the elbow point);
the scale-free ratio below peaks near 0.7 at offsets 0.3-0.4 m and falls
after. A tool offset helps in 3-D but never reaches the optimum.

Eq. (4) needs a scale ``sigma``. With ``sigma`` the largest singular value of
``J`` at the same configuration, ``K <= sigma_1 sqrt((n - m) / n)`` holds for
every Jacobian, so the study reports ``K`` [m in 3-D; mixed units in 6-D] and
the scale-free ratio ``K / (sigma_1 sqrt((n - m) / n))``, whose optimum is 1.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, Task, task_rows
from ftrobot.arm.pa10 import ELBOW_JOINT, load_pa10
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.fault_tolerance import fault_tolerance, optimal_k, stacked_fault_tolerance
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.studies import tool_offset_report
from ftrobot.studies.k_search import maximize_k

#: Tool offsets [m] along joint 7's axis: 0, 0.1, ..., 1.
DEFAULT_OFFSETS: tuple[float, ...] = tuple(round(0.1 * i, 10) for i in range(11))


@dataclass(frozen=True)
class Summary:
    """Mean, median, 90th percentile and maximum of a sampled quantity."""

    mean: float
    median: float
    p90: float
    max: float

    @staticmethod
    def of(values: ArrayLike) -> Summary:
        """Summarize an array of samples."""
        v = np.asarray(values, dtype=float)
        return Summary(
            float(v.mean()), float(np.median(v)), float(np.percentile(v, 90)), float(v.max())
        )


@dataclass(frozen=True)
class TaskResult:
    """One task space at one tool offset.

    Attributes:
        task: ``"pose"`` (6-D) or ``"position"`` (3-D, linear rows).
        m: Task dimension.
        n: Number of joints.
        k: K (Eq. 3) over the samples.
        elbow_sigma: ``^4 sigma_m`` (joint 4 locked) over the samples.
        ratio: ``K / (sigma_1 sqrt((n - m) / n))`` over the samples.
        sigma_max: ``sigma_1`` of ``J`` over the samples (the arm's scale).
        best_k: The largest K found (samples refined by Nelder-Mead).
        best_q: Its configuration [rad].
        best_elbow_sigma: ``^4 sigma_m`` there.
        best_sigma_max: ``sigma_1`` of ``J`` there.
        best_worst_joint: The critical joint there (1-based).
    """

    task: Task
    m: int
    n: int
    k: Summary
    elbow_sigma: Summary
    ratio: Summary
    sigma_max: Summary
    best_k: float
    best_q: tuple[float, ...]
    best_elbow_sigma: float
    best_sigma_max: float
    best_worst_joint: int

    @property
    def best_bound(self) -> float:
        """Eq. (4) optimum at the best configuration, ``sigma_1 sqrt((n - m) / n)``."""
        return optimal_k(self.m, self.n, self.best_sigma_max)

    @property
    def best_ratio(self) -> float:
        """``best_k / best_bound`` (1 would be optimally fault tolerant)."""
        return self.best_k / self.best_bound if self.best_bound > 0 else 0.0


@dataclass(frozen=True)
class ToolOffsetPoint:
    """Both task spaces at one tool offset [m]."""

    tool_offset: float
    pose: TaskResult
    position: TaskResult

    def task(self, task: Task) -> TaskResult:
        """The result for ``"pose"`` or ``"position"``."""
        task_rows(task)
        return self.pose if task == "pose" else self.position


@dataclass(frozen=True)
class ToolOffsetStudy:
    """The study over tool offsets (:func:`tool_offset_study`).

    Attributes:
        points: One :class:`ToolOffsetPoint` per offset, in the order given.
        samples: Uniform configurations per offset (the same ones for each).
        seed: Seed of the sampler.
        starts: Best samples refined by Nelder-Mead per offset and task.
        maxiter: Nelder-Mead iterations per start.
        wrist_to_tool: ``d_7`` before the offset [m] (0.070 for the arm as given).
    """

    points: tuple[ToolOffsetPoint, ...]
    samples: int
    seed: int
    starts: int
    maxiter: int
    wrist_to_tool: float

    @property
    def offsets(self) -> FloatArray:
        """The tool offsets [m]."""
        return np.array([p.tool_offset for p in self.points])

    def rows(self) -> list[dict[str, Any]]:
        """One flat record per offset and task (:func:`.tool_offset_report.rows`)."""
        return tool_offset_report.rows(self)

    def to_csv(self) -> str:
        """CSV text, one line per offset and task (:func:`.tool_offset_report.to_csv`)."""
        return tool_offset_report.to_csv(self)

    def to_dict(self) -> dict[str, Any]:
        """The stable JSON form."""
        return {
            "robot": "pa10",
            "samples": self.samples,
            "seed": self.seed,
            "starts": self.starts,
            "maxiter": self.maxiter,
            "wrist_to_tool_m": self.wrist_to_tool,
            "sigma_for_eq4": "largest singular value of J at the same configuration",
            "rows": self.rows(),
        }

    def format(self) -> str:
        """A plain-text table (:func:`.tool_offset_report.format_table`)."""
        return tool_offset_report.format_table(self)


def _task_result(
    arm: ArmModel,
    task: Task,
    qs: FloatArray,
    jacobians: FloatArray,
    starts: int,
    maxiter: int,
) -> TaskResult:
    rows = task_rows(task)
    ft = stacked_fault_tolerance(jacobians[:, rows])
    m, n = ft.singular_values.shape[1], ft.sigma_after_failure.shape[1]
    ratio = np.divide(ft.k, ft.bound, out=np.zeros_like(ft.k), where=ft.bound > 0)
    top = np.argsort(ft.k)[::-1][:starts]
    q_best, k_best = maximize_k(arm, task, qs[top], tie_break="smallest_sigma_1", maxiter=maxiter)
    best = fault_tolerance(arm.jacobian(q_best)[rows])
    return TaskResult(
        task=task,
        m=m,
        n=n,
        k=Summary.of(ft.k),
        elbow_sigma=Summary.of(ft.sigma_after_failure[:, ELBOW_JOINT - 1]),
        ratio=Summary.of(ratio),
        sigma_max=Summary.of(ft.singular_values[:, 0]),
        best_k=k_best,
        best_q=tuple(float(x) for x in q_best),
        best_elbow_sigma=float(best.sigma_after_failure[ELBOW_JOINT - 1]),
        best_sigma_max=float(best.singular_values[0]),
        best_worst_joint=best.worst_joint,
    )


def tool_offset_study(
    offsets: Sequence[float] = DEFAULT_OFFSETS,
    samples: int = 20_000,
    seed: int = 0,
    *,
    starts: int = 5,
    maxiter: int = 600,
    wrist_to_tool: float | None = None,
    on_offset: Callable[[float], None] | None = None,
) -> ToolOffsetStudy:
    """K and the elbow-lock sigma of the PA-10-like arm for each tool offset.

    Args:
        offsets: Tool offsets in [m] along joint 7's axis (each >= 0).
        samples: Uniform configurations in the joint ranges; the same ones
            (one seed) are used at every offset.
        seed: Seed of ``numpy.random.default_rng``.
        starts: Best samples (by K) refined by Nelder-Mead, per offset and task.
        maxiter: Nelder-Mead iterations per start.
        wrist_to_tool: ``d_7`` before the offset [m]; ``None`` for the stock
            0.070 m, ``0`` to put the tool point at the wrist centre.
        on_offset: Called with each offset once it is done (progress).

    Raises:
        InvalidOptionError: No offsets, a negative offset, ``samples < 1`` or
            ``starts < 1``.
    """
    from ftrobot.arm.pa10 import PA10_D

    offs = [float(o) for o in offsets]
    if not offs:
        raise InvalidOptionError("give at least one tool offset")
    if samples < 1 or starts < 1 or maxiter < 1:
        raise InvalidOptionError(
            f"samples, starts and maxiter must be >= 1, got {samples}, {starts}, {maxiter}"
        )
    points = []
    qs: FloatArray | None = None
    for offset in offs:
        arm = load_pa10(offset, wrist_to_tool=wrist_to_tool)
        if qs is None:
            qs = arm.random_configurations(samples, np.random.default_rng(seed))
        jac = arm.jacobians(qs)
        n_starts = min(starts, samples)
        points.append(
            ToolOffsetPoint(
                tool_offset=offset,
                pose=_task_result(arm, "pose", qs, jac, n_starts, maxiter),
                position=_task_result(arm, "position", qs, jac, n_starts, maxiter),
            )
        )
        if on_offset is not None:
            on_offset(offset)
    return ToolOffsetStudy(
        points=tuple(points),
        samples=samples,
        seed=seed,
        starts=starts,
        maxiter=maxiter,
        wrist_to_tool=PA10_D[-1] if wrist_to_tool is None else float(wrist_to_tool),
    )
