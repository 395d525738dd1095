"""R_max and the wrist reach against arms whose reach is known in closed form."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ftrobot import DHRow, DHTable, dh_to_urdf, load_arm
from ftrobot.arm.model import ArmModel
from ftrobot.exceptions import FileFormatError, InvalidOptionError
from ftrobot.kinematics.engine import BatchEngine
from ftrobot.workspace.options import WRIST_MARGIN
from ftrobot.workspace.reach import (
    WRIST_REACH_SAMPLES,
    ReachResult,
    WristReach,
    max_reach,
    wrist_reach,
    wrist_reach_samples,
)
from ftrobot.workspace.volumes import wrist_cuts

#: The ascent stops when |p| changes by less than ftol = 1e-15 of itself; a
#: thousand times that still separates a converged ascent from the best random
#: sample, which falls short by 1e-3 m or more here.
ASCENT_RTOL = 1e-12

HALF_PI = math.pi / 2
#: Twisted (spatial) chain without offsets: at theta = 0 every common normal
#: lies along x_0, so it stretches straight and R_max = sum of a_i = 2.4 m
#: (the triangle inequality makes that the most any configuration reaches).
SPATIAL = [(HALF_PI, 1.0, 0.0, 0.0), (-HALF_PI, 0.7, 0.0, 0.3), (HALF_PI, 0.4, 0.0, -0.5)]
SPATIAL += [(0.0, 0.3, 0.0, 1.0)]
#: Planar chain lifted by d_1 = 0.5 m: R_max = sqrt(2.1^2 + 0.5^2).
PLANAR = [(0.0, 1.0, 0.5, 0.0), (0.0, 0.7, 0.0, 0.2), (0.0, 0.4, 0.0, 0.1)]


def dh_arm(tmp_path: Path, rows: list[tuple[float, float, float, float]], name: str) -> ArmModel:
    table = DHTable(tuple(DHRow(*row) for row in rows))
    path = tmp_path / f"{name}.urdf"
    path.write_text(dh_to_urdf(table, name))
    return load_arm(path)


@pytest.mark.parametrize(
    "rows,r_true",
    [(SPATIAL, 2.4), (PLANAR, math.hypot(2.1, 0.5))],
    ids=["spatial", "planar"],
)
def test_r_max_of_a_chain_that_stretches_straight(
    tmp_path: Path, rows: list[tuple[float, float, float, float]], r_true: float
) -> None:
    engine = BatchEngine(dh_arm(tmp_path, rows, "stretch"))
    reach = max_reach(engine, 500, seed=3, ascent_starts=4)
    assert reach.r_max == pytest.approx(r_true, rel=ASCENT_RTOL, abs=0)
    assert reach.r_best_sample < reach.r_max - 1e-6  # the ascent, not the samples, got there
    assert reach.gain == reach.r_max - reach.r_best_sample
    p = engine.positions(reach.q_max[None, :])[0]
    assert np.linalg.norm(p) == pytest.approx(reach.r_max, rel=1e-12)
    assert (reach.samples, reach.seed, reach.ascent_starts) == (500, 3, 4)


def test_wrist_reach_is_the_reach_of_the_last_joint_origins(tmp_path: Path) -> None:
    spatial = wrist_reach(BatchEngine(dh_arm(tmp_path, SPATIAL, "s")), 2000, seed=1)
    assert spatial.last == pytest.approx(1.0 + 0.7 + 0.4, rel=ASCENT_RTOL)
    assert spatial.second_last == pytest.approx(1.0 + 0.7, rel=ASCENT_RTOL)
    planar = wrist_reach(BatchEngine(dh_arm(tmp_path, PLANAR, "p")), 2000, seed=1)
    assert planar.last == pytest.approx(math.hypot(1.7, 0.5), rel=ASCENT_RTOL)
    # Joint 2's origin turns on a circle about joint 1's axis: every sample is the answer.
    assert planar.second_last == pytest.approx(math.hypot(1.0, 0.5), rel=1e-14)


def test_wrist_cuts_add_the_margin_and_none_is_no_test() -> None:
    cuts = wrist_cuts(WristReach(2.0, 1.5))
    np.testing.assert_array_equal(cuts, np.array([2.0, 1.5]) * (1.0 + WRIST_MARGIN))
    assert np.all(np.isinf(wrist_cuts(None)))


def test_wrist_reach_samples_rules() -> None:
    # With R_max's count: a tenth, at least 20,000, never more than R_max's own.
    assert wrist_reach_samples(1_000_000) == 100_000
    assert wrist_reach_samples(100_000) == 20_000
    assert wrist_reach_samples(5_000) == 5_000
    # Without it (the sweep's volumes): the fixed count, also wrist_reach's default.
    assert wrist_reach_samples(None) == WRIST_REACH_SAMPLES
    assert wrist_reach.__defaults__ is not None
    assert wrist_reach.__defaults__[0] == WRIST_REACH_SAMPLES


def test_reach_result_round_trip_through_json(tmp_path: Path) -> None:
    engine = BatchEngine(dh_arm(tmp_path, SPATIAL, "s"))
    reach = max_reach(engine, 300, seed=5, ascent_starts=2)
    back = ReachResult.from_dict(json.loads(json.dumps(reach.to_dict())))
    for name in ("r_max", "r_best_sample", "samples", "seed", "ascent_starts"):
        assert getattr(back, name) == getattr(reach, name)
        assert type(getattr(back, name)) is type(getattr(reach, name))
    np.testing.assert_array_equal(back.q_max, reach.q_max)
    assert back.q_max.dtype == np.float64


GOOD = {"r_max": 1, "r_best_sample": 1, "samples": 1, "seed": 0, "q_max": [0.5], "ascent_starts": 1}


@pytest.mark.parametrize(
    "broken",
    [{"r_max": 1.0}, {**GOOD, "r_max": "x"}, {**GOOD, "q_max": None}, {**GOOD, "seed": None}],
)
def test_reach_result_from_bad_dict(broken: dict[str, object]) -> None:
    assert ReachResult.from_dict(GOOD).q_max.tolist() == [0.5]
    with pytest.raises(FileFormatError, match="r_max, r_best_sample"):
        ReachResult.from_dict(broken)


def test_max_reach_refuses_no_samples(tmp_path: Path) -> None:
    engine = BatchEngine(dh_arm(tmp_path, PLANAR, "p"))
    with pytest.raises(InvalidOptionError):
        max_reach(engine, 0)
    with pytest.raises(InvalidOptionError):
        max_reach(engine, 10, ascent_starts=0)
