"""Tests of ftrobot.studies.k_search: the one K maximisation of the studies.

The known maximum comes from a "bump" arm: Robot 1's Pinocchio model with its
Jacobian replaced by ``J(q) = exp(-|q - q*|^2) C``, ``C`` the canonical
optimally fault-tolerant 6 x 7 Jacobian (Eq. (5)). K is positively
homogeneous, so ``K(q) = exp(-|q - q*|^2) sqrt(1/7)`` (Eq. (4) with equality):
the maximum is ``sqrt(1/7)`` at ``q*``, or, with ``q*`` outside the joint
limits, ``exp(-d^2) sqrt(1/7)`` at the point of the box nearest ``q*`` (``d``
its distance). Nelder-Mead stops at ``xatol = 1e-7``, so ``q`` is expected
within 1e-5 of the optimum and K, quadratic there, within 1e-9.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.typing import ArrayLike

from ftrobot import canonical_jacobian, fault_tolerance, load_pa10, load_robot
from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import InvalidOptionError
from ftrobot.studies.k_search import maximize_k

C = canonical_jacobian(6, 7)
K_OPT = math.sqrt(1 / 7)


@dataclasses.dataclass
class BumpArm(ArmModel):
    """Robot 1's joints and limits with ``J(q) = exp(-|q - peak|^2) C``."""

    peak: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(7))

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        d = self.check_q(q) - self.peak
        return math.exp(-float(d @ d)) * C


def _bump(peak: np.ndarray) -> BumpArm:
    base = load_robot("robot1")
    return BumpArm(model=base.model, tip=base.tip, name="bump", peak=peak)


def test_finds_the_known_maximum() -> None:
    rng = np.random.default_rng(0)
    peak = rng.uniform(-1.0, 1.0, 7)
    arm = _bump(peak)
    starts = peak + rng.uniform(-0.5, 0.5, size=(2, 7))
    best = maximize_k(arm, "pose", starts)
    assert np.abs(best.q - peak).max() < 1e-5
    assert best.k == pytest.approx(K_OPT, abs=1e-9)
    assert best.k <= K_OPT  # Eq. (4)


def test_result_is_clipped_to_the_limits() -> None:
    """The optimum beyond the upper limits: the search stops on the box, at its corner."""
    base = load_robot("robot1")
    peak = base.upper + 0.3
    arm = _bump(peak)
    best = maximize_k(arm, "pose", (base.upper - 0.2)[None])
    assert arm.within_limits(best.q, tol=0.0)
    np.testing.assert_allclose(best.q, base.upper, atol=1e-5)
    assert best.k == pytest.approx(K_OPT * math.exp(-7 * 0.3**2), abs=1e-9)


@pytest.mark.parametrize(("robot", "task"), [("robot1", "pose"), ("pa10", "position")])
def test_never_worse_than_its_best_start(robot: str, task: str) -> None:
    arm = load_robot(robot)
    starts = arm.random_configurations(3, np.random.default_rng(4))
    best = maximize_k(arm, task, starts, maxiter=80)  # type: ignore[arg-type]
    # The starts are candidates, evaluated by the same K: ">=" holds exactly.
    assert best.k >= max(arm.k(q, task) for q in starts)  # type: ignore[arg-type]
    assert arm.within_limits(best.q, tol=0.0)
    assert best.k == arm.k(best.q, task)  # type: ignore[arg-type]


def test_row_weights() -> None:
    """Weights of one change nothing, bit for bit; others weigh the rows of J."""
    arm = load_robot("robot1")
    starts = arm.random_configurations(2, np.random.default_rng(5))
    plain = maximize_k(arm, "pose", starts, maxiter=60)
    ones = maximize_k(arm, "pose", starts, row_weights=np.ones(6), maxiter=60)
    assert ones.k == plain.k and np.array_equal(ones.q, plain.q)
    w = np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])
    scaled = maximize_k(arm, "pose", starts, row_weights=w, maxiter=60)
    assert scaled.k == fault_tolerance(w[:, None] * arm.jacobian(scaled.q)).k
    assert scaled.k >= max(fault_tolerance(w[:, None] * arm.jacobian(q)).k for q in starts)


def test_tie_break_smallest_sigma_1_on_a_plateau() -> None:
    """With the tool point at the PA-10's wrist centre the 3-D K is 0 everywhere (the
    elbow lock, tests/studies/test_tool_offset.py): every candidate ties, so the one
    kept has a sigma_1 no larger than any start's."""
    arm = load_pa10(0.0, wrist_to_tool=0.0)
    starts = arm.random_configurations(3, np.random.default_rng(2))
    best = maximize_k(arm, "position", starts, tie_break="smallest_sigma_1", maxiter=60)
    assert best.k < 1e-9
    sigma_1 = fault_tolerance(arm.jacobian(best.q)[:3]).singular_values[0]
    assert all(sigma_1 <= fault_tolerance(arm.jacobian(q)[:3]).singular_values[0] for q in starts)
    first = maximize_k(arm, "position", starts, tie_break="first", maxiter=60)
    assert first.k < 1e-9


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"starts": np.zeros((0, 7))}, "k >= 1"),
        ({"starts": np.zeros((2, 6))}, "k x 7"),
        ({"maxiter": 0}, "maxiter"),
        ({"tie_break": "last"}, "first, smallest_sigma_1"),
        ({"row_weights": np.ones(3)}, "6 values"),
        ({"task": "orientation"}, "'pose' or 'position'"),
    ],
)
def test_bad_input(kwargs: dict, needle: str) -> None:  # type: ignore[type-arg]
    arm = load_robot("robot1")
    args = {"task": "pose", "starts": np.zeros((1, 7)), **kwargs}
    with pytest.raises(InvalidOptionError, match=needle):
        maximize_k(arm, args.pop("task"), args.pop("starts"), **args)
