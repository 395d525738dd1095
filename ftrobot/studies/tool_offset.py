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

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ftrobot.arm.model import ArmModel, Task, task_rows
from ftrobot.arm.pa10 import ELBOW_JOINT, load_pa10
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.fault_tolerance import optimal_k
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.studies.k_search import nelder_mead_candidates

#: Tool offsets [m] along joint 7's axis: 0, 0.1, ..., 1.
DEFAULT_OFFSETS: tuple[float, ...] = tuple(round(0.1 * i, 10) for i in range(11))
TASKS: tuple[Task, ...] = ("pose", "position")


def batch_jacobians(arm: ArmModel, qs: ArrayLike) -> FloatArray:
    """``N x 6 x n`` tool-point Jacobians ``[v; w]`` (``LOCAL_WORLD_ALIGNED``)."""
    configs = np.asarray(qs, dtype=float).reshape(-1, arm.n)
    out = np.empty((configs.shape[0], 6, arm.n))
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for i, q in enumerate(configs):
        out[i] = pin.computeFrameJacobian(arm.model, arm.data, q, arm.tip_id, frame)
    return out


def batch_fault_tolerance(jacobians: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Eq. (2)-(3) for a stack of Jacobians.

    Args:
        jacobians: ``N x m x n`` Jacobians.

    Returns:
        ``^f sigma_m`` as ``N x n`` (column ``f - 1``) and the singular values
        of each ``J`` as ``N x m``, descending. K is the row minimum of the first.
    """
    jac = np.asarray(jacobians, dtype=float)
    n = jac.shape[2]
    stacked = np.stack([np.delete(jac, f, axis=2) for f in range(n)], axis=1)
    after = np.linalg.svd(stacked, compute_uv=False)[..., -1]
    return np.asarray(after, dtype=float), np.asarray(
        np.linalg.svd(jac, compute_uv=False), dtype=float
    )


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


CSV_COLUMNS = (
    "tool_offset_m",
    "task",
    "m",
    "k_mean",
    "k_median",
    "k_p90",
    "k_max",
    "elbow_sigma_mean",
    "elbow_sigma_median",
    "elbow_sigma_p90",
    "elbow_sigma_max",
    "ratio_median",
    "ratio_max",
    "sigma_max_median",
    "best_k",
    "best_elbow_sigma",
    "best_sigma_max",
    "best_bound",
    "best_ratio",
    "best_worst_joint",
    *(f"best_q{i}_deg" for i in range(1, 8)),
)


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
        """One flat record per offset and task, keyed by :data:`CSV_COLUMNS`."""
        out = []
        for p in self.points:
            for r in (p.pose, p.position):
                rec: dict[str, Any] = {
                    "tool_offset_m": p.tool_offset,
                    "task": r.task,
                    "m": r.m,
                    "k_mean": r.k.mean,
                    "k_median": r.k.median,
                    "k_p90": r.k.p90,
                    "k_max": r.k.max,
                    "elbow_sigma_mean": r.elbow_sigma.mean,
                    "elbow_sigma_median": r.elbow_sigma.median,
                    "elbow_sigma_p90": r.elbow_sigma.p90,
                    "elbow_sigma_max": r.elbow_sigma.max,
                    "ratio_median": r.ratio.median,
                    "ratio_max": r.ratio.max,
                    "sigma_max_median": r.sigma_max.median,
                    "best_k": r.best_k,
                    "best_elbow_sigma": r.best_elbow_sigma,
                    "best_sigma_max": r.best_sigma_max,
                    "best_bound": r.best_bound,
                    "best_ratio": r.best_ratio,
                    "best_worst_joint": r.best_worst_joint,
                }
                for i, qi in enumerate(r.best_q, start=1):
                    rec[f"best_q{i}_deg"] = math.degrees(qi)
                out.append(rec)
        return out

    def to_csv(self) -> str:
        """CSV text, header :data:`CSV_COLUMNS`, one line per offset and task."""
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows())
        return buf.getvalue()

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
        """A plain-text table: sampled median / p90 / max and best K per task."""
        lines = [
            f"PA-10-like arm, {self.samples} uniform samples (seed {self.seed}), best = "
            f"Nelder-Mead from the top {self.starts}; s4 = sigma_m with the elbow locked; "
            "r = K / (sigma_1 sqrt((n-m)/n)), 1 = Eq. (4) optimum; bound = "
            "sigma_1 sqrt((n-m)/n) at the best q",
            f"{'offset':>6} {'task':>4} {'K med':>8} {'K p90':>8} {'K max':>8} "
            f"{'s4 med':>8} {'s4 max':>8} {'r max':>6} {'best K':>8} {'s4@best':>8} "
            f"{'bound':>8} {'ratio':>6} {'worst':>5}",
        ]
        for p in self.points:
            for r in (p.pose, p.position):
                lines.append(
                    f"{p.tool_offset:>6.2f} {r.m:>3}D {r.k.median:>8.4f} {r.k.p90:>8.4f} "
                    f"{r.k.max:>8.4f} {r.elbow_sigma.median:>8.4f} {r.elbow_sigma.max:>8.4f} "
                    f"{r.ratio.max:>6.3f} {r.best_k:>8.4f} {r.best_elbow_sigma:>8.4f} "
                    f"{r.best_bound:>8.4f} {r.best_ratio:>6.3f} {r.best_worst_joint:>5}"
                )
        return "\n".join(lines)


def _k_objective(arm: ArmModel, rows: slice) -> Callable[[FloatArray], float]:
    lower, upper = arm.lower, arm.upper

    def negative_k(q: FloatArray) -> float:
        jac = batch_jacobians(arm, np.clip(q, lower, upper))[:, rows]
        return -float(batch_fault_tolerance(jac)[0].min())

    return negative_k


def best_configuration(
    arm: ArmModel, task: Task, starts: ArrayLike, maxiter: int = 600
) -> tuple[FloatArray, float]:
    """Maximize K(q) by Nelder-Mead from each start, within the joint limits.

    K is not smooth (a minimum of minimum singular values), hence a simplex
    search. Among results within 1e-9 of the largest K the one with the
    smallest ``sigma_1`` is kept. Returns the configuration [rad] and its K.
    """
    objective = _k_objective(arm, task_rows(task))
    rows = task_rows(task)
    candidates: list[tuple[float, float, FloatArray]] = []
    starts_2d = np.asarray(starts, dtype=float).reshape(-1, arm.n)
    for q in nelder_mead_candidates(objective, starts_2d, arm.lower, arm.upper, maxiter):
        after, sv = batch_fault_tolerance(batch_jacobians(arm, q)[:, rows])
        candidates.append((float(after.min()), float(sv[0, 0]), q))
    # K's maximum is often a plateau (one joint's structural limit): among ties
    # keep the smallest sigma_1, i.e. the best scale-free ratio.
    best_k = max(c[0] for c in candidates)
    tie = 1e-9 * max(1.0, abs(best_k))
    k, _, q = min((c for c in candidates if c[0] >= best_k - tie), key=lambda c: c[1])
    return q, k


def _task_result(
    arm: ArmModel,
    task: Task,
    qs: FloatArray,
    jacobians: FloatArray,
    starts: int,
    maxiter: int,
) -> TaskResult:
    rows = task_rows(task)
    after, sv = batch_fault_tolerance(jacobians[:, rows])
    m, n = sv.shape[1], after.shape[1]
    k = after.min(axis=1)
    scale = optimal_k(m, n, 1.0) * sv[:, 0]
    ratio = np.divide(k, scale, out=np.zeros_like(k), where=scale > 0)
    top = np.argsort(k)[::-1][:starts]
    q_best, k_best = best_configuration(arm, task, qs[top], maxiter)
    a_best, sv_best = batch_fault_tolerance(batch_jacobians(arm, q_best)[:, rows])
    return TaskResult(
        task=task,
        m=m,
        n=n,
        k=Summary.of(k),
        elbow_sigma=Summary.of(after[:, ELBOW_JOINT - 1]),
        ratio=Summary.of(ratio),
        sigma_max=Summary.of(sv[:, 0]),
        best_k=k_best,
        best_q=tuple(float(x) for x in q_best),
        best_elbow_sigma=float(a_best[0, ELBOW_JOINT - 1]),
        best_sigma_max=float(sv_best[0, 0]),
        best_worst_joint=int(np.argmin(a_best[0])) + 1,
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
        jac = batch_jacobians(arm, qs)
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


def plot_tool_offset(study: ToolOffsetStudy, path: str | Path) -> Path:
    """Draw K and the elbow-lock sigma against the tool offset, both task spaces.

    Top row: K and ``^4 sigma_m`` (sampled median and maximum, best found)
    with the Eq. (4) optimum ``sigma sqrt((n-m)/n)`` for ``sigma`` the median
    over the samples of ``sigma_1(J)`` (dashed) and ``sigma_1`` at the best
    configuration (dotted). Bottom row: the scale-free ratio, optimum 1. Written with
    matplotlib's Agg backend; the format follows the suffix (``.png``, ``.pdf``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = study.offsets
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True, constrained_layout=True)
    for col, task in enumerate(TASKS):
        res = [p.task(task) for p in study.points]
        m = res[0].m
        ax = axes[0, col]
        ax.plot(
            x,
            [optimal_k(m, r.n, r.sigma_max.median) for r in res],
            "k--",
            label="Eq. (4) optimum, sigma = median sigma_1",
        )
        ax.plot(x, [r.best_bound for r in res], "k:", lw=1, label="Eq. (4) optimum at best q")
        ax.plot(x, [r.best_k for r in res], "o-", color="C0", label="K, best found")
        ax.plot(x, [r.k.max for r in res], "s:", color="C0", label="K, sampled max")
        ax.plot(x, [r.k.median for r in res], "^-", color="C2", label="K, sampled median")
        ax.plot(x, [r.best_elbow_sigma for r in res], "x-", color="C3", label="sigma_4 at best q")
        ax.plot(x, [r.elbow_sigma.median for r in res], "v:", color="C3", label="sigma_4, median")
        ax.set_title(f"{m}-D {'pose' if m == 6 else 'positioning'} task")
        ax.set_ylabel("K, sigma" + (" [m]" if m == 3 else ""))
        ax.set_ylim(bottom=0.0)
        if max(r.k.max for r in res) < 1e-9:
            ax.text(
                0.5,
                0.45,
                "joint 4 locked: rank 5 at every q,\nso K = sigma_4 = 0 for every tool offset",
                transform=ax.transAxes,
                ha="center",
            )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax = axes[1, col]
        ax.axhline(1.0, color="k", ls="--", label="Eq. (4) optimum")
        ax.plot(x, [r.best_ratio for r in res], "o-", color="C0", label="best found")
        ax.plot(x, [r.ratio.max for r in res], "s:", color="C0", label="sampled max")
        ax.plot(x, [r.ratio.median for r in res], "^-", color="C2", label="sampled median")
        ax.set_ylim(0.0, 1.05)
        ax.set_xlabel("tool offset along joint 7 [m]")
        ax.set_ylabel("K / (sigma_1 sqrt((n-m)/n))")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(
        f"PA-10-like arm: fault tolerance vs tool offset ({study.samples} samples, "
        f"seed {study.seed})"
    )
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
