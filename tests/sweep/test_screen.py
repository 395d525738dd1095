"""The screen's bounds and its drop rule, on synthetic data where the answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binom

from ftrobot.exceptions import InvalidOptionError
from ftrobot.sweep.measures import screen_angles
from ftrobot.sweep.screen import (
    Objectives,
    dominance_counts,
    dominated_by,
    interval_error,
    lower_bound,
    lower_bounds,
    screen_state,
    upper_bound,
    upper_bounds,
)

from conftest import FT
from conftest import screen_block as block
from conftest import screen_design as design
from conftest import simulate_counts as simulate

# --- the one-sided Clopper-Pearson bounds -------------------------------------------------


def test_bounds_closed_form_at_the_ends() -> None:
    """0 successes: U = 1 - a^(1/n); n successes: L = a^(1/n)."""
    for n, a in ((10, 0.05), (500, 1e-6), (3, 0.3)):
        assert upper_bound(0, n, a) == pytest.approx(1 - a ** (1 / n), rel=1e-10)
        assert lower_bound(n, n, a) == pytest.approx(a ** (1 / n), rel=1e-10)
        assert upper_bound(n, n, a) == 1.0 and lower_bound(0, n, a) == 0.0
    assert upper_bound(0, 0, 0.1) == 1.0 and lower_bound(0, 0, 0.1) == 0.0


@pytest.mark.parametrize("n,a", [(20, 0.05), (60, 0.01)])
def test_bounds_cover_exactly(n: int, a: float) -> None:
    """For every p of a grid, P(U(k) < p) <= a and P(L(k) > p) <= a, summed over the pmf."""
    ks = np.arange(n + 1)
    u = np.array([upper_bound(int(k), n, a) for k in ks])
    lo = np.array([lower_bound(int(k), n, a) for k in ks])
    for p in np.linspace(0.001, 0.999, 199):
        pmf = binom.pmf(ks, n, p)
        assert pmf[u < p].sum() <= a + 1e-12
        assert pmf[lo > p].sum() <= a + 1e-12


def test_interval_error_is_bonferroni_over_the_designs() -> None:
    assert interval_error(0.05, 5040) == pytest.approx(0.05 / (6 * 5040))
    with pytest.raises(InvalidOptionError, match="alpha"):
        interval_error(1.0, 10)


# --- bounds of the least retained fraction --------------------------------------------------


def test_least_retained_upper_bound_needs_the_union_over_locks() -> None:
    """Ten locks, all rho = 0.5: P(U < min rho) <= a by the union bound (~0.6 without it)."""
    rng = np.random.default_rng(1)
    a, m, reps = 0.1, 50, 1000
    obj = Objectives(FT)
    misses = naive = 0
    for _ in range(reps):
        counts = rng.binomial(m, 0.5, size=10)
        screen = block((m, m), (1, m), [(int(c), m) for c in counts])
        misses += upper_bounds(1.0, screen, obj, a)[3] < 0.5
        naive += min(upper_bound(int(c), m, a) for c in counts) < 0.5
    se = math.sqrt(a * (1 - a) / reps)
    assert misses / reps <= a + 3 * se
    assert naive / reps > 3 * a  # the check above can fail: without the union it does


def test_least_retained_lower_bound_covers_the_least_lock() -> None:
    """One lock at rho = 0.2, nine at 0.8: P(min_s L_s > 0.2) <= a (no union needed)."""
    rng = np.random.default_rng(2)
    a, m, reps = 0.1, 80, 1000
    obj = Objectives(FT)
    misses = 0
    for _ in range(reps):
        rho = [0.2] + [0.8] * 9
        full = block((m, m), (1, m), [(int(rng.binomial(m, r)), m) for r in rho])
        misses += lower_bounds(1.0, full, obj, a)[3] > 0.2
    assert misses / reps <= a + 3 * math.sqrt(a * (1 - a) / reps)


# --- the rule -------------------------------------------------------------------------------


def test_dominated_by_needs_every_column() -> None:
    upper = np.array([[1.0, 0.2, 0.1], [1.0, 0.5, 0.1], [3.0, 0.1, 0.1]])
    lower = np.array([[0.5, 0.9, 0.9], [2.0, 0.3, 0.2], [2.0, 0.6, 0.2]])
    # row 0: lower row 1 beats it (2 > 1, 0.3 > 0.2, 0.2 > 0.1); row 1: only lower row 2;
    # row 2: nothing has R above 3.
    assert dominated_by(upper, lower, chunk=2).tolist() == [1, 2, -1]
    assert dominated_by(upper, lower[:0]).tolist() == [-1, -1, -1]


def test_dominance_counts() -> None:
    p = np.array([[1.0, 1.0], [2.0, 2.0], [2.0, 0.5], [0.5, 0.5], [2.0, 2.0]])
    # [1,1] by both [2,2]; [2,0.5] by both [2,2]; [0.5,0.5] by all four; the [2,2] tie: by none
    assert dominance_counts(p, chunk=2).tolist() == [2, 0, 2, 4, 0]


def test_rule_with_a_known_answer() -> None:
    """Exact counts: f beats d by a wide margin on all four objectives; e has more reach."""
    n, big = 500, 200_000
    f = design(
        "f",
        10.0,
        block((150, n), (5, n), [(75, 150)]),
        block((100_000, big), (4_000, big), [(30_000, 50_000), (40_000, 50_000)]),
    )
    d = design("d", 9.0, block((50, n), (0, n), [(5, 50), (40, 50)]))  # beaten everywhere
    e = design("e", 11.0, block((50, n), (0, n), [(5, 50)]))  # more reach: kept
    g = design("g", 9.0, block((50, n), (0, n), [(45, 50)]))  # retained 0.9 may beat 0.6: kept
    state = screen_state([f, d, e, g], alpha=0.05, n_joints=3)
    assert state.status == {"f": "full", "d": "dropped", "e": "pending", "g": "pending"}
    assert state.dropped_by == {"d": "f"}
    assert state.pending == ["e", "g"]  # nothing dominates either on the estimates; seed ties
    g["seed"] = -1
    assert screen_state([f, d, e, g], alpha=0.05, n_joints=3).pending == ["g", "e"]
    assert state.counts() == {"full": 1, "dropped": 1, "pending": 2}
    assert state.error == pytest.approx(0.05 / (6 * 6))


def test_rule_never_drops_a_true_front_design_more_than_alpha() -> None:
    """d0 is on the true front (it keeps more after a failure than f0, which beats it elsewhere
    by a hair). Comparing estimates drops it often; the rule drops it at most alpha of the time."""
    rng = np.random.default_rng(3)
    f0 = (10.0, 0.31, 0.011, [0.195, 0.6])
    d0 = (9.0, 0.30, 0.010, [0.20, 0.6])
    far = (8.0, 0.20, 0.001, [0.0, 0.3])  # dominated by f0 with a wide margin
    alpha, reps, n0, n = 0.05, 300, 1000, 20_000
    dropped_front = naive = dropped_far = 0
    for _ in range(reps):
        f = design("f0", f0[0], simulate(rng, f0, n0), simulate(rng, f0, n))
        d = design("d0", d0[0], simulate(rng, d0, n, n0))
        x = design("far", far[0], simulate(rng, far, n, n0))
        state = screen_state([f, d, x], alpha=alpha, n_joints=7)
        dropped_front += state.status["d0"] == "dropped"
        dropped_far += state.status["far"] == "dropped"
        obj = Objectives(FT)
        fe = [f["r_max_m"]] + [
            f["measures"][k]["count"] / f["measures"][k]["samples"] for k in ("V_6d", FT)
        ]
        de = [d["r_max_m"]] + [
            d["screen"][k]["count"] / d["screen"][k]["samples"] for k in ("V_6d", FT)
        ]
        fl = min(c / m for *_, c, m in f["measures"]["failure"]["retained"])
        dl = min(c / m for *_, c, m in d["screen"]["failure"]["retained"])
        naive += all(a > b for a, b in zip([*fe, fl], [*de, dl], strict=True))
        assert obj.ft == FT
    assert dropped_front / reps <= alpha + 3 * math.sqrt(alpha * (1 - alpha) / reps)
    assert naive / reps > 0.1  # estimate dominance would drop the front design
    assert dropped_far == reps  # a design beaten by a wide margin is always dropped


def test_fault_tolerant_objective_switches_to_best_when_measured() -> None:
    s = block((10, 100), (1, 100), [(5, 10)])
    designs = [design("a", 1.0, s)]
    assert Objectives.of(designs).ft == FT
    s2 = {**s, "V_FT_best(K>0.2)": {"count": 3, "samples": 100}}
    assert Objectives.of([design("a", 1.0, s2)]).ft == "V_FT_best(K>0.2)"
    assert Objectives.of([design("a", 1.0, s2), design("b", 1.0, s)]).ft == FT


# --- the screen's lock angles ---------------------------------------------------------------


def test_screen_angles_are_a_subset_of_the_grid_with_the_design_angle() -> None:
    grid = tuple(sorted([-math.pi + k * math.pi / 6 for k in range(12)] + [0.3]))
    design_index = grid.index(0.3)
    for count in range(0, 14):
        got = screen_angles(grid, design_index, count)
        assert set(got) <= set(grid) and 0.3 in got
        assert len(got) == min(count, 12) + 1
        assert list(got) == sorted(got)
    # four of the twelve, evenly spread: every third
    assert screen_angles(grid, design_index, 4) == tuple(
        sorted([0.3, grid[0], grid[3], grid[6], grid[10]])
    )
