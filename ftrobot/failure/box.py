"""Artificial joint limits: a box of joint values inside the physical limits.

A box is

.. math:: B = \\prod_{f=1}^{n} [a_f, b_f], \\qquad
          \\text{lower}_f \\le a_f \\le b_f \\le \\text{upper}_f

for a limited joint, and for a full-turn joint (range ``2 pi``) any arc of the
circle, ``a_f`` in ``[lower_f, lower_f + 2 pi)`` and ``0 <= b_f - a_f <= 2 pi``
(``b_f`` may pass ``lower_f + 2 pi``: the arc goes round the seam). Before a
failure the arm's configurations are kept in ``B``; a joint that fails locks
at an angle inside its side ``[a_f, b_f]``; after the failure the healthy
joints get their physical range back (:mod:`ftrobot.failure.limits`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError

TWO_PI = 2.0 * math.pi
#: Slack [rad] when a box is checked against the physical limits (rounding of degrees).
LIMIT_SLACK = 1e-9


@dataclass(frozen=True)
class JointBox:
    """A box of artificial joint limits (module docstring).

    Attributes:
        lower: ``a_f`` [rad], per joint.
        upper: ``b_f`` [rad], per joint (``>= a_f``; ``a_f + 2 pi`` at most).
        wraps: The joint turns fully (its side is an arc of the circle).
        domain_lower: The physical lower limits [rad] (start of a full-turn joint's domain).
        domain_upper: The physical upper limits [rad].
    """

    lower: np.ndarray
    upper: np.ndarray
    wraps: np.ndarray
    domain_lower: np.ndarray
    domain_upper: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.lower.shape[0])

    @property
    def width(self) -> np.ndarray:
        """``b_f - a_f`` [rad]."""
        return self.upper - self.lower

    @property
    def centre(self) -> np.ndarray:
        """``(a_f + b_f) / 2`` [rad] (for an arc, its middle; may pass the seam)."""
        return 0.5 * (self.lower + self.upper)

    def is_physical(self) -> bool:
        """Whether every side is the joint's whole physical range."""
        full = np.where(
            self.wraps,
            self.width >= TWO_PI - LIMIT_SLACK,
            (np.abs(self.lower - self.domain_lower) <= LIMIT_SLACK)
            & (np.abs(self.upper - self.domain_upper) <= LIMIT_SLACK),
        )
        return bool(np.all(full))

    def with_sides(self, lower: np.ndarray, upper: np.ndarray) -> JointBox:
        """The same joints with other sides (not checked; :func:`make_box` checks)."""
        return JointBox(
            np.asarray(lower, float).copy(),
            np.asarray(upper, float).copy(),
            self.wraps,
            self.domain_lower,
            self.domain_upper,
        )

    def contains(self, q: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Per row of ``q`` (``... x n`` [rad]): it lies in the box (full turns modulo 2 pi)."""
        arr = np.asarray(q, float)
        d = arr - self.lower
        d = np.where(self.wraps, np.mod(d, TWO_PI), d)
        inside = (d >= -tol) & (d <= self.width + tol)
        inside |= self.wraps & (self.width >= TWO_PI)
        return np.all(inside, axis=-1)

    def scaled(self, scale: float, centre: np.ndarray | None = None) -> JointBox:
        """The box ``centre + scale (B - centre)`` (``centre``: this box's by default).

        ``scale`` 0 is the point ``centre``, 1 this box; each side is cut to the
        physical limits (an arc to one turn).
        """
        c = self.centre if centre is None else np.asarray(centre, float)
        lo = c + scale * (self.lower - c)
        hi = c + scale * (self.upper - c)
        lo = np.where(self.wraps, lo, np.maximum(lo, self.domain_lower))
        hi = np.where(self.wraps, hi, np.minimum(hi, self.domain_upper))
        over = self.wraps & (hi - lo > TWO_PI)
        mid = 0.5 * (lo + hi)
        lo = np.where(over, mid - math.pi, lo)
        hi = np.where(over, mid + math.pi, hi)
        return self.with_sides(lo, hi).normalised()

    def toward(self, other: JointBox, t: float) -> JointBox:
        """The box whose sides are ``(1 - t)`` this box's plus ``t`` ``other``'s (``0 <= t <= 1``).

        For a full-turn joint the arcs are matched by their starts taken
        within half a turn of each other.
        """
        a0, b0 = self.lower, self.upper
        shift = np.where(self.wraps, TWO_PI * np.round((other.lower - a0) / TWO_PI), 0.0)
        a1, b1 = other.lower - shift, other.upper - shift
        return self.with_sides((1 - t) * a0 + t * a1, (1 - t) * b0 + t * b1).normalised()

    def normalised(self) -> JointBox:
        """The same box with each arc's start in the joint's domain."""
        lo = self.lower.copy()
        hi = self.upper.copy()
        start = self.domain_lower + np.mod(lo - self.domain_lower, TWO_PI)
        start = np.where(start >= self.domain_lower + TWO_PI, self.domain_lower, start)
        shift = np.where(self.wraps, start - lo, 0.0)
        return JointBox(lo + shift, hi + shift, self.wraps, self.domain_lower, self.domain_upper)

    def sides(self) -> list[dict[str, Any]]:
        """``[{"joint" (1-based), "lower_rad", "upper_rad"}]`` (the JSON form of the issue)."""
        return [
            {"joint": f + 1, "lower_rad": float(self.lower[f]), "upper_rad": float(self.upper[f])}
            for f in range(self.n)
        ]

    def line(self) -> str:
        """The sides in degrees, one line."""
        parts = [
            f"{f + 1}: [{math.degrees(self.lower[f]):.1f}, {math.degrees(self.upper[f]):.1f}]"
            for f in range(self.n)
        ]
        return "; ".join(parts)


def physical_box(arm: ArmModel) -> JointBox:
    """The box of the physical limits (a full-turn joint: the whole circle from its lower limit)."""
    lower = arm.lower.copy()
    wraps = arm.wraps.copy()
    upper = np.where(wraps, lower + TWO_PI, arm.upper)
    return JointBox(lower, upper, wraps, arm.lower.copy(), upper.copy())


def make_box(
    arm: ArmModel, lower: Sequence[float] | np.ndarray, upper: Sequence[float] | np.ndarray
) -> JointBox:
    """A checked box of ``arm`` from its sides [rad].

    Raises:
        InvalidOptionError: Wrong length, not finite, ``b_f < a_f``, a side outside
            a limited joint's physical limits, or an arc longer than a turn.
    """
    base = physical_box(arm)
    lo = np.asarray(lower, float)
    hi = np.asarray(upper, float)
    if lo.shape != (arm.n,) or hi.shape != (arm.n,):
        raise InvalidOptionError(
            f"a box of {arm.name} needs {arm.n} lower and {arm.n} upper sides, "
            f"got {lo.size} and {hi.size}"
        )
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InvalidOptionError("box sides must be finite numbers")
    for f in range(arm.n):
        a, b = math.degrees(lo[f]), math.degrees(hi[f])
        if hi[f] < lo[f] - LIMIT_SLACK:
            raise InvalidOptionError(
                f"joint {f + 1}: the box's upper side {b:.6g} deg is below its lower side "
                f"{a:.6g} deg"
            )
        if base.wraps[f]:
            if hi[f] - lo[f] > TWO_PI + LIMIT_SLACK:
                raise InvalidOptionError(
                    f"joint {f + 1} turns fully: its box side is an arc of at most 360 deg, "
                    f"got [{a:.6g}, {b:.6g}] deg"
                )
        elif lo[f] < base.lower[f] - LIMIT_SLACK or hi[f] > base.upper[f] + LIMIT_SLACK:
            raise InvalidOptionError(
                f"joint {f + 1}: the box side [{a:.6g}, {b:.6g}] deg leaves its physical limits "
                f"[{math.degrees(base.lower[f]):.6g}, {math.degrees(base.upper[f]):.6g}] deg"
            )
    lo_c = np.where(base.wraps, lo, np.maximum(lo, base.lower))
    hi_c = np.where(base.wraps, np.minimum(hi, lo + TWO_PI), np.minimum(hi, base.upper))
    return base.with_sides(lo_c, np.maximum(hi_c, lo_c)).normalised()


def box_from_sides(arm: ArmModel, sides: Sequence[dict[str, Any]]) -> JointBox:
    """:func:`make_box` from the JSON form (:meth:`JointBox.sides`).

    Raises:
        InvalidOptionError: Missing joints or keys, or a bad box.
    """
    try:
        by_joint = {int(s["joint"]): (float(s["lower_rad"]), float(s["upper_rad"])) for s in sides}
    except (KeyError, TypeError, ValueError) as e:
        raise InvalidOptionError(f"a box side needs joint, lower_rad and upper_rad: {e}") from e
    if sorted(by_joint) != list(range(1, arm.n + 1)):
        raise InvalidOptionError(f"a box of {arm.name} needs joints 1..{arm.n} once each")
    lo = [by_joint[j][0] for j in range(1, arm.n + 1)]
    hi = [by_joint[j][1] for j in range(1, arm.n + 1)]
    return make_box(arm, lo, hi)


__all__ = ["JointBox", "box_from_sides", "make_box", "physical_box"]
