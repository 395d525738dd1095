"""The failure-tolerant 6-D workspace FTW(B) of a box, from the traced self-motion loops.

For a 6-D pose ``x`` reached before any failure, its traced loops
``L_1 .. L_m`` (:mod:`ftrobot.failure.loop_points`) are configurations that
reach ``x`` inside the physical limits. With ``I_{x,f}`` the union over them
of joint ``f``'s intervals (as ``ftrobot failure --method loops``,
:mod:`ftrobot.failure.loops`):

.. math:: x \\in W(B) \\iff \\exists\\, \\ell, \\; q \\in L_\\ell : q \\in B,

.. math:: x \\in FTW(B) \\iff x \\in W(B) \\;\\wedge\\;
          \\forall f : [a_f, b_f] \\subseteq I_{x,f}

(the second: after the lock ``(f, theta)`` the other joints move in their
physical ranges, so ``x`` survives it exactly when some traced configuration
has ``q_f = theta``, for every ``theta`` of the continuum ``[a_f, b_f]``, not
a grid). The volumes are Eq. (12) of the samples counted,

.. math:: V(FTW(B)) \\approx \\frac{|FTW(B)|}{N} \\frac{4}{3}\\pi R^3 \\pi^2,

in % of the R_max sphere with binomial errors (:class:`VolumeEstimate`).

Both are lower bounds of the true sets on the same samples: the loops are the
ones the pre-failure IK attempts landed on (a pose may have more), and the
box test looks at the kept configurations only (a loop that enters ``B``
between two of them is missed). With ``B`` the physical limits, ``W(B)`` is
every traced sample and ``FTW(B)`` the samples whose intervals cover every
joint's whole range: the guaranteed workspace of ``failure --method loops``
over every lock angle (tested).

The per-sample data (merged pieces of every joint, the loops' first rows) are
built once (:class:`PoseFTW`); one box then costs a few vectorised comparisons
over the pieces and the compiled box test (:func:`~ftrobot.failure.box_kernel.in_box`)
of the loops of the samples whose pieces cover the box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ftrobot.arm.model import ArmModel
from ftrobot.failure.box import TWO_PI, JointBox
from ftrobot.failure.box_kernel import in_box
from ftrobot.failure.loop_points import LoopPoints
from ftrobot.failure.loops import joint_pieces, merge_pieces
from ftrobot.workspace.estimate import VolumeEstimate

#: Slack [rad] of the box test on the float32 configurations (about 2 ulp at pi).
POINT_SLACK = 1e-6


@dataclass(frozen=True)
class BoxCount:
    """The samples of a box: per traced sample, in ``W(B)`` and in ``FTW(B)``.

    Attributes:
        w: Bool per sample of the run.
        ftw: Bool per sample of the run (``ftw <= w``).
    """

    w: np.ndarray
    ftw: np.ndarray


class PoseFTW:
    """``W(B)`` and ``FTW(B)`` in the 6-D task for any box, on one run's traced loops.

    Args:
        arm: The arm (7 joints) the loops belong to.
        points: Its traced loops (:func:`~ftrobot.failure.loop_points.trace_loop_points`).
    """

    def __init__(self, arm: ArmModel, points: LoopPoints) -> None:
        self.arm = arm
        self.points = points
        self.samples = points.samples
        self.index = np.unique(points.sample)  # the traced samples, increasing
        rows = np.searchsorted(self.index, points.sample)
        self.loop_row = rows
        self.first = np.r_[0, np.flatnonzero(np.diff(rows)) + 1] if rows.size else rows
        per = np.bincount(rows, minlength=self.index.size) if rows.size else np.zeros(0, int)
        width = int(per.max()) if per.size else 1
        slot = np.arange(rows.size) - np.repeat(self.first, per)
        n = arm.n
        lo = np.full((self.index.size, width, n), np.nan)
        hi = np.full((self.index.size, width, n), np.nan)
        lo[rows, slot] = points.lo
        hi[rows, slot] = points.hi
        self.pieces: list[tuple[np.ndarray, np.ndarray]] = []
        for f in range(n):
            jp = joint_pieces(arm, lo, hi, f + 1)
            self.pieces.append(merge_pieces(jp.lo, jp.hi))
        self.wraps = arm.wraps.copy()
        self.domain_lower = arm.lower.copy()
        self.q = np.ascontiguousarray(points.q)
        self.count = np.ascontiguousarray(points.count)

    @property
    def traced(self) -> int:
        """Samples reached in 6-D before any failure (with at least one traced loop)."""
        return int(self.index.size)

    def covered(self, box: JointBox) -> np.ndarray:
        """Per traced sample: ``[a_f, b_f] in I_{x,f}`` for every joint (the continuum)."""
        return self.covered_joints(box) == self.arm.n

    def covered_joints(self, box: JointBox) -> np.ndarray:
        """Per traced sample: the number of joints ``f`` with ``[a_f, b_f] in I_{x,f}``."""
        total = np.zeros(self.index.size, np.int64)
        for f, (lo, hi) in enumerate(self.pieces):
            total += self._cover(box, f, lo, hi)
        return total

    def partial_score(self, box: JointBox) -> int:
        """The tie-break of a 0 count: how near the nearest sample is to ``FTW(B)``.

        Per sample reached in ``B``, its conditions are 1 plus the joints whose
        side its intervals cover (``n + 1`` puts it in ``FTW(B)``); the score is
        the most conditions any sample meets, then how many samples meet them,
        ``c_max (N + 1) + |{x : c(x) = c_max}|`` (0 when nothing is reached).
        """
        w = self.reached(box)
        return near_score(np.where(w, 1 + self.covered_joints(box), 0), self.samples)

    def _cover(self, box: JointBox, f: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Per traced sample: joint ``f``'s side is covered by its merged pieces."""
        ok = np.ones(self.index.size, bool)
        with np.errstate(invalid="ignore"):
            a, b = float(box.lower[f]), float(box.upper[f])
            if not self.wraps[f]:
                return np.any((lo <= a) & (hi >= b), axis=1)
            d0 = float(self.domain_lower[f])
            d1 = d0 + TWO_PI
            if b - a >= TWO_PI:
                ok &= np.any((lo <= d0) & (hi >= d1), axis=1)
            elif b <= d1:
                ok &= np.any((lo <= a) & (hi >= b), axis=1)
            else:  # the arc passes the seam: [a, d1] and [d0, b - 2 pi]
                ok &= np.any((lo <= a) & (hi >= d1), axis=1)
                ok &= np.any((lo <= d0) & (hi >= b - TWO_PI), axis=1)
        return ok

    def reached(self, box: JointBox, among: np.ndarray | None = None) -> np.ndarray:
        """Per traced sample: a kept configuration of one of its loops lies in ``box``.

        ``among``: test only these traced samples (the others get False).
        """
        active = np.ones(self.loop_row.size, bool) if among is None else among[self.loop_row]
        hit = in_box(self.q, self.count, active, box.lower, box.width, self.wraps, POINT_SLACK)
        if hit.size == 0:
            return np.zeros(self.index.size, bool)
        return np.logical_or.reduceat(hit, self.first)

    def count_box(self, box: JointBox, with_w: bool = True) -> BoxCount:
        """``W(B)`` (``with_w`` False: only inside the cover) and ``FTW(B)``, per sample."""
        cover = self.covered(box)
        w_t = self.reached(box, None if with_w else cover)
        ftw_t = w_t & cover
        w = np.zeros(self.samples, bool)
        ftw = np.zeros(self.samples, bool)
        w[self.index] = w_t
        ftw[self.index] = ftw_t
        return BoxCount(w, ftw)

    def ftw_count(self, box: JointBox) -> int:
        """``|FTW(B)|``, the optimiser's objective (no ``W(B)`` outside the cover)."""
        cover = self.covered(box)
        if not cover.any():
            return 0
        return int(np.count_nonzero(self.reached(box, cover) & cover))


def near_score(conditions: np.ndarray, samples: int) -> int:
    """``c_max (N + 1) + |{x : c(x) = c_max}|`` of per-sample condition counts (0: none)."""
    if conditions.size == 0:
        return 0
    top = int(conditions.max())
    if top == 0:
        return 0
    return top * (samples + 1) + int(np.count_nonzero(conditions == top))


def pose_volume(name: str, mask: np.ndarray, r_max: float, radius_factor: float) -> VolumeEstimate:
    """Eq. (12) of the samples in ``mask`` (m^3 rad^3, percent of the R_max sphere)."""
    radius = radius_factor * r_max
    v6 = 4.0 / 3.0 * math.pi * radius**3 * math.pi**2
    return VolumeEstimate(
        name, int(np.count_nonzero(mask)), len(mask), v6, "m^3 rad^3", 100.0 * radius_factor**3
    )


__all__ = ["POINT_SLACK", "BoxCount", "PoseFTW", "near_score", "pose_volume"]
