"""Maximum reach R_max (Section III-D).

Uniform random joint vectors (1,000,000 by default; ``0 <= theta < 2 pi``
is the same as the ``[-pi, pi]`` range modulo ``2 pi``) go through FK; the
farthest tip points are then driven to the workspace boundary by an ascent
on ``|p(q)|`` (L-BFGS-B with the analytic gradient ``J_v^T p / |p|``, joint
limits as bounds), the equivalent of IK on the linear-velocity part of the
Jacobian until it is singular in the radial direction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.jacobian.matrix import FloatArray
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.sampling import block_rng

_REACH_STREAM = 1
_REACH_BLOCK = 65536

#: Random joint vectors of the wrist reach when it does not follow R_max's
#: sample count (:func:`wrist_reach_samples` with ``reach_samples=None``).
WRIST_REACH_SAMPLES = 100_000


@dataclass(frozen=True)
class ReachResult:
    """Maximum reach of an arm.

    Attributes:
        r_max: Estimated maximum reach [m] (after the ascent).
        r_best_sample: Largest ``|p|`` over the random samples [m].
        samples: Number of random joint vectors.
        seed: Seed of the joint-space samples.
        q_max: Configuration at the maximum [rad].
        ascent_starts: How many of the farthest samples were ascended.
    """

    r_max: float
    r_best_sample: float
    samples: int
    seed: int
    q_max: FloatArray
    ascent_starts: int

    @property
    def gain(self) -> float:
        """What the ascent added to the best sample [m]."""
        return self.r_max - self.r_best_sample

    def to_dict(self) -> dict[str, Any]:
        """JSON form (a run's manifest keeps it); :meth:`from_dict` reads it back exactly."""
        return {
            "r_max": self.r_max,
            "r_best_sample": self.r_best_sample,
            "samples": self.samples,
            "seed": self.seed,
            "q_max": [float(x) for x in self.q_max],
            "ascent_starts": self.ascent_starts,
        }

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> ReachResult:
        """Inverse of :meth:`to_dict`.

        Raises:
            FileFormatError: A key is missing or a value has the wrong type.
        """
        try:
            q_max = np.array(data["q_max"], dtype=float)
            if q_max.ndim != 1:
                raise ValueError(f"q_max must be a list of joint angles, got {data['q_max']!r}")
            return ReachResult(
                r_max=float(data["r_max"]),
                r_best_sample=float(data["r_best_sample"]),
                samples=int(data["samples"]),
                seed=int(data["seed"]),
                q_max=q_max,
                ascent_starts=int(data["ascent_starts"]),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise FileFormatError(
                f"not a stored R_max result ({type(e).__name__}: {e}); expected the keys "
                "r_max, r_best_sample, samples, seed, q_max, ascent_starts"
            ) from e


def sample_reach(
    engine: BatchEngine, samples: int, seed: int, keep: int = 8
) -> tuple[FloatArray, FloatArray]:
    """The ``keep`` farthest of ``samples`` random joint vectors: ``(q, |p|)``, farthest first."""
    lower, upper = engine.chain.lower, engine.chain.upper
    best_q = np.empty((0, engine.n))
    best_r = np.empty(0)
    done = 0
    block = 0
    while done < samples:
        count = min(_REACH_BLOCK, samples - done)
        rng = block_rng(seed, block, stream=_REACH_STREAM)
        qs = rng.uniform(lower, upper, size=(_REACH_BLOCK, engine.n))[:count]
        radii = np.linalg.norm(engine.positions(qs), axis=1)
        top = np.argsort(radii)[-keep:]
        best_q = np.concatenate([best_q, qs[top]])
        best_r = np.concatenate([best_r, radii[top]])
        order = np.argsort(best_r)[::-1][:keep]
        best_q, best_r = best_q[order], best_r[order]
        done += count
        block += 1
    return best_q, best_r


def ascend_reach(engine: BatchEngine, q0: FloatArray) -> tuple[float, FloatArray]:
    """Drive ``q0`` to a local maximum of ``|p(q)|``: ``(radius [m], q)``."""
    from scipy.optimize import minimize

    wraps = engine.chain.wraps.astype(bool)
    bounds = [
        (None, None) if w else (float(lo), float(hi))
        for w, lo, hi in zip(wraps, engine.chain.lower, engine.chain.upper, strict=True)
    ]

    def negative_reach(q: FloatArray) -> tuple[float, FloatArray]:
        _, pos, jac = engine.fk_jacobian(q[None, :])
        p = pos[0]
        r = float(np.linalg.norm(p))
        grad = jac[0, :3].T @ (p / max(r, 1e-300))
        return -r, -grad

    res = minimize(
        negative_reach,
        q0,
        jac=True,
        method="L-BFGS-B",
        bounds=bounds,
        options={"maxiter": 500, "ftol": 1e-15, "gtol": 1e-12},
    )
    return float(-res.fun), np.asarray(res.x, dtype=float)


def max_reach(
    engine: BatchEngine, samples: int = 1_000_000, seed: int = 0, ascent_starts: int = 8
) -> ReachResult:
    """R_max: the farthest of ``samples`` random tip points, ascended to the boundary.

    Raises:
        InvalidOptionError: ``samples`` or ``ascent_starts`` below 1.
    """
    if samples < 1 or ascent_starts < 1:
        raise InvalidOptionError("max_reach needs samples >= 1 and ascent_starts >= 1")
    qs, radii = sample_reach(engine, samples, seed, keep=ascent_starts)
    best_r, best_q = -math.inf, qs[0]
    # L-BFGS-B works on 7-vectors: a multi-threaded BLAS only adds overhead (5-10x).
    with threadpool_limits(limits=1, user_api="blas"):
        for q in qs:
            r, q_end = ascend_reach(engine, q)
            if r > best_r:
                best_r, best_q = r, q_end
    best_r = max(best_r, float(radii[0]))
    return ReachResult(
        r_max=best_r,
        r_best_sample=float(radii[0]),
        samples=samples,
        seed=seed,
        q_max=best_q,
        ascent_starts=len(qs),
    )


@dataclass(frozen=True)
class WristReach:
    """Reach of the origins of the last two joints, for the wrist test of the volumes.

    Attributes:
        last: Largest distance of joint n's origin from the base origin [m].
        second_last: The same for joint n - 1's origin [m] (``inf`` if n < 3).
    """

    last: float
    second_last: float


def wrist_reach_samples(reach_samples: int | None) -> int:
    """Random joint vectors for :func:`wrist_reach`.

    Its ascents, not its samples, decide the reach, as for R_max. With the
    sample count of R_max: a tenth of it, at least 20,000 (but no more than
    R_max's own); the analysis uses this. With ``None``:
    :data:`WRIST_REACH_SAMPLES`, whatever R_max used; the sweep's volumes use
    this (and :func:`wrist_reach` by default).

    Args:
        reach_samples: Random joint vectors of R_max, or ``None``.
    """
    if reach_samples is None:
        return WRIST_REACH_SAMPLES
    return max(reach_samples // 10, min(reach_samples, 20_000))


def wrist_reach(
    engine: BatchEngine,
    samples: int = WRIST_REACH_SAMPLES,
    seed: int = 0,
    ascent_starts: int = 8,
) -> WristReach:
    """:func:`max_reach` of the chains that end at the origins of joints n and n - 1."""
    n = engine.n
    if n < 2:
        return WristReach(math.inf, math.inf)
    last = max_reach(engine.truncated(n - 1), samples, seed, ascent_starts).r_max
    if n < 3:
        return WristReach(last, math.inf)
    second = max_reach(engine.truncated(n - 2), samples, seed, ascent_starts).r_max
    return WristReach(last, second)
