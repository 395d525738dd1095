"""The certificate: front designs proven on the true Pareto front, on synthetic stores."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest

from ftrobot.exceptions import InvalidOptionError
from ftrobot.sweep.certificate import certificate_error, certify
from ftrobot.sweep.screen import Objectives, bounds_matrix, lower_bounds, upper_bounds

from conftest import FT, screen_block, screen_design, simulate_counts

ORDERS3 = ["".join(p) for p in itertools.permutations("123")]  # the M = 3! = 6 designs


def test_certificate_error_is_bonferroni_over_nine_bounds_per_design() -> None:
    assert certificate_error(0.05, 5040) == pytest.approx(0.05 / (9 * 5040))
    for alpha in (0.0, 1.0, -0.1):
        with pytest.raises(InvalidOptionError, match="alpha"):
            certificate_error(alpha, 10)
    with pytest.raises(InvalidOptionError, match="designs"):
        certificate_error(0.05, 0)


def test_vectorised_bounds_equal_the_screens_bounds() -> None:
    """The one-call bounds are the screen's scalar bounds exactly, edge counts included (the
    screen's drop decisions must not depend on which of the two computes them)."""
    rng = np.random.default_rng(5)
    obj = Objectives(FT)
    blocks = []
    for _ in range(60):
        n = int(rng.integers(1, 400))
        locks = []
        for _ in range(int(rng.integers(1, 6))):
            m = int(rng.integers(0, 60))
            locks.append((int(rng.choice([0, m, int(rng.integers(0, m + 1))])), m))
        c6 = int(rng.choice([0, n, int(rng.integers(0, n + 1))]))
        blocks.append(screen_block((c6, n), (int(rng.integers(0, n + 1)), n), locks))
    r = rng.uniform(5, 12, size=len(blocks)).tolist()
    for a in (1e-6, 0.01):
        up = bounds_matrix(blocks, r, obj, a, upper=True)
        lo = bounds_matrix(blocks, r, obj, a, upper=False)
        for i, b in enumerate(blocks):
            np.testing.assert_array_equal(up[i], upper_bounds(r[i], b, obj, a))
            np.testing.assert_array_equal(lo[i], lower_bounds(r[i], b, obj, a))
    assert bounds_matrix([], [], obj, 0.01, upper=True).shape == (0, 4)


def _full(p6: float, ft: float, least: float, n: int = 200_000) -> dict[str, Any]:
    """Full measures with large counts (tight bounds): one lock at ``least``, one at 0.95."""
    k6 = round(p6 * n)
    return screen_block(
        (k6, n), (round(ft * n), n), [(round(least * k6), k6), (round(0.95 * k6), k6)]
    )


def _screen(p6: float, ft: float, least: float, n: int = 500) -> dict[str, Any]:
    k6 = round(p6 * n)
    return screen_block((k6, n), (round(ft * n), n), [(round(least * k6), k6)])


def _store() -> list[dict[str, Any]]:
    """All six orders of a 3-joint sweep, where the answer is known."""
    return [
        # the longest reach: nothing can dominate it
        screen_design("123", 10.0, _screen(0.3, 0.02, 0.3), _full(0.30, 0.02, 0.30)),
        # the most V_6d by far: ruled out everyone on V_6d (the screen's are at most ~0.3)
        screen_design("132", 9.0, _screen(0.7, 0.02, 0.3), _full(0.70, 0.02, 0.30)),
        # beaten in truth by 123 on every objective: 123 is a rival, and so are the wide screens
        screen_design("213", 8.0, _screen(0.2, 0.01, 0.2), _full(0.20, 0.01, 0.20)),
        # screened only, at few samples: wide bounds, may dominate 213 but not 123 or 132
        screen_design("231", 8.5, _screen(0.25, 0.015, 0.25)),
        screen_design("312", 7.0, _screen(0.1, 0.005, 0.1)),
        screen_design("321", 9.5, _screen(0.18, 0.01, 0.25)),
    ]


def test_known_answer() -> None:
    cert = certify(_store(), alpha=0.05, n_joints=3)
    assert cert.designs == 6 and cert.unmeasured == 0
    assert cert.error == pytest.approx(0.05 / 54)
    assert set(cert.rivals) == {"123", "132", "213"}  # the designs with full measures
    assert cert.rivals["123"] == [] and cert.certified("123")
    assert cert.rivals["132"] == [] and cert.certified("132")
    # 213: 123 and 132 beat it everywhere; the wide screen bounds of 231 and 321 (more
    # reach) reach its lower bounds; 312 has less reach
    assert cert.rivals["213"] == ["123", "132", "231", "321"]
    assert not cert.certified("213") and cert.rival_count("213") == len(cert.rivals["213"])


def test_an_order_without_measures_blocks_every_certificate() -> None:
    designs = _store()[:-1]  # 321 has no row: it could dominate anything
    cert = certify(designs, alpha=0.05, n_joints=3)
    assert cert.unmeasured == 1
    assert not any(cert.certified(o) for o in cert.rivals)
    assert cert.rival_count("123") == 1  # the missing order, no design of the store
    # a row with neither screen nor full measures is as good as missing
    designs.append(screen_design("321", 9.5, None))
    assert certify(designs, alpha=0.05, n_joints=3).unmeasured == 1


def test_a_certificate_errs_at_most_alpha() -> None:
    """f0 is off the true front (d0 beats it by a hair on every objective). Comparing the
    estimates would often call f0 safe from d0; the certificate certifies it at most alpha of
    the time. A design ahead on V_6d by a wide margin is certified every time (power)."""
    rng = np.random.default_rng(11)
    f0 = (9.0, 0.300, 0.150, [0.200, 0.6])
    d0 = (9.0, 0.302, 0.151, [0.201, 0.6])  # same reach: R does not rule it out
    g0 = (8.0, 0.600, 0.150, [0.200, 0.6])  # far ahead on V_6d
    low = (7.0, 0.100, 0.050, [0.100, 0.6])
    alpha, reps, n0, n = 0.05, 300, 1000, 20_000
    wrong = naive = power = 0

    def sim(truth: tuple[float, float, float, list[float]], *n_: int) -> dict[str, Any]:
        return simulate_counts(rng, truth, *n_)

    for _ in range(reps):
        designs = (
            [
                screen_design(
                    "123", f0[0], simulate_counts(rng, f0, n, n0), simulate_counts(rng, f0, n)
                ),
                screen_design("132", d0[0], simulate_counts(rng, d0, n, n0)),  # screened only
                screen_design(
                    "213", g0[0], simulate_counts(rng, g0, n, n0), simulate_counts(rng, g0, n)
                ),
            ]
            + [screen_design(o, low[0], sim(low, n, n0)) for o in ORDERS3[3:]]
        )
        cert = certify(designs, alpha=alpha, n_joints=3)
        wrong += cert.certified("123")
        power += cert.certified("213")
        # the naive rule: d0 ruled out when its estimate is below f0's on some objective
        fe = _estimates(designs[0]["measures"])
        de = _estimates(designs[1]["screen"])
        naive += any(x < y for x, y in zip(de, fe, strict=True))
    assert wrong / reps <= alpha + 3 * math.sqrt(alpha * (1 - alpha) / reps)
    assert naive / reps > 0.5  # the check above can fail: estimates alone certify f0 often
    assert power == reps


def _estimates(block: dict[str, Any]) -> list[float]:
    least = min(c / m for *_, c, m in block["failure"]["retained"] if m)
    return [block[k]["count"] / block[k]["samples"] for k in ("V_6d", FT)] + [least]


def test_certify_needs_measures() -> None:
    with pytest.raises(InvalidOptionError, match="V_FT"):
        certify([screen_design("123", 1.0, None)], alpha=0.05, n_joints=3)


def _pooled(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{**d, "order": f"{name}:{d['order']}"} for name, s in (("a", a), ("b", b)) for d in s]


def test_two_jacobians_pooled() -> None:
    """Two 3-joint sweeps pooled span M = 12: each bound at alpha / (9 * 12); a design
    certified in the pool is certified in its own sweep (more rivals, wider bounds), and a
    design of one sweep can lose its certificate to the other's."""
    a = _store()
    # b: its 132 has more V_6d than anything of a and a's reach, its others are poor
    b = [
        screen_design(o, 6.0, _screen(0.1, 0.005, 0.1), _full(0.10, 0.005, 0.10))
        if o == "123"
        else screen_design(o, 6.0, _screen(0.1, 0.005, 0.1))
        for o in ORDERS3
    ]
    b[1] = screen_design("132", 10.0, _screen(0.8, 0.03, 0.35), _full(0.80, 0.03, 0.35))
    pooled = certify(_pooled(a, b), alpha=0.05, n_joints=3, space=12)
    assert pooled.designs == 12 and pooled.unmeasured == 0
    assert pooled.error == pytest.approx(0.05 / (9 * 12))
    own = {name: certify(s, alpha=0.05, n_joints=3) for name, s in (("a", a), ("b", b))}
    for order in pooled.rivals:
        name, o = order.split(":")
        if pooled.certified(order):
            assert own[name].certified(o)
    # b's 132 matches the reach of a's 123 (10) and beats it and a's 132 on all the rest
    assert own["a"].certified("123") and own["a"].certified("132")
    assert "b:132" in pooled.rivals["a:123"] and "b:132" in pooled.rivals["a:132"]
    assert pooled.certified("b:132")
    # the pool is counted against its space: without it the orders overflow 3!
    with pytest.raises(InvalidOptionError, match="space"):
        certify(_pooled(a, b), alpha=0.05, n_joints=3)
    # half the pool's orders unswept block every certificate
    half = certify(_pooled(a, b), alpha=0.05, n_joints=3, space=18)
    assert half.unmeasured == 6 and not any(half.certified(o) for o in half.rivals)
