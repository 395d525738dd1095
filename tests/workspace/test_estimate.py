"""The estimates of Eq. (11)-(13) and the readings of the fault-tolerant count."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftrobot import InvalidOptionError
from ftrobot.workspace.classify import INSIDE, POS_ANY, POS_DESIGN, POSE_ANY, POSE_DESIGN, WRIST_CUT
from ftrobot.workspace.estimate import (
    READINGS,
    Thresholds,
    VolumeEstimate,
    estimate_volumes,
    fault_tolerant_mask,
)
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.results import SampleResults

REACHED = INSIDE | POS_ANY | POS_DESIGN | POSE_ANY | POSE_DESIGN
RESTART_ONLY = INSIDE | POS_ANY | POS_DESIGN | POSE_ANY


def _results() -> SampleResults:
    """Eight samples, one of each kind the counts distinguish."""
    res = SampleResults.empty(8)
    nan = np.nan
    res.flags[:] = [
        0,  # outside R_max
        INSIDE,  # position unreachable
        INSIDE | POS_ANY,  # position by a restart only, pose unreachable
        INSIDE | POS_ANY | POS_DESIGN | WRIST_CUT,  # pose cut by the wrist test
        REACHED,  # K 0.5 at the end, path above 0.3, no crossing
        REACHED,  # K 0.5 at the end, but the path crossed K = 0
        REACHED,  # K 0.1 at the end
        RESTART_ONLY,  # pose by a restart only, K 0.9 there
    ]
    res.k_design[:] = [nan, nan, nan, nan, 0.5, 0.5, 0.1, nan]
    res.k_any[:] = [nan, nan, nan, nan, 0.5, 0.5, 0.1, 0.9]
    res.kmin_path[:] = [nan, nan, nan, nan, 0.3, 0.0, 0.05, nan]
    res.crossed[:] = [-1, -1, -1, -1, 0, 1, 0, -1]
    res.iterations[:] = np.arange(8)
    return res


def test_estimate_arithmetic() -> None:
    est = VolumeEstimate("V", count=250, samples=1000, v_max=8.0, unit="m^3", percent_scale=133.1)
    assert est.value == pytest.approx(2.0)
    assert est.stderr == pytest.approx(math.sqrt(0.25 * 0.75 / 1000) * 8.0)
    assert est.percent == pytest.approx(0.25 * 133.1)
    lo, hi = est.interval()
    assert lo < 0.25 < hi and hi - lo == pytest.approx(
        2 * 1.96 * math.sqrt(0.25 * 0.75 / 1000), rel=0.05
    )
    zero = VolumeEstimate("V", count=0, samples=1000, v_max=1.0, unit="m^3", percent_scale=100)
    assert zero.interval()[0] == 0.0 and 0 < zero.interval()[1] < 0.004


def test_readings_of_the_fault_tolerant_count() -> None:
    res = _results()
    expected = {  # samples counted at K > 0.2 and at K > 0
        "endpoint": ([4, 5], [4, 5, 6]),
        "restarts": ([4, 5, 7], [4, 5, 6, 7]),
        "path": ([4], [4, 6]),
    }
    for reading, (at_02, at_0) in expected.items():
        assert np.flatnonzero(fault_tolerant_mask(res, 0.2, reading, 1e-6)).tolist() == at_02
        assert np.flatnonzero(fault_tolerant_mask(res, 0.0, reading, 1e-6)).tolist() == at_0
    with pytest.raises(InvalidOptionError, match="reading must be one of"):
        fault_tolerant_mask(res, 0.2, "worst", 1e-6)


def test_k_floor_is_the_least_threshold() -> None:
    res = _results()
    assert np.flatnonzero(fault_tolerant_mask(res, 0.0, "endpoint", 0.2)).tolist() == [4, 5]


def test_thresholds_keep_order_and_drop_repeats() -> None:
    options = VolumeOptions(k_min=(0.2, 0.0, 0.2), gamma=(0.5,))
    t = Thresholds.resolve(options, k_design=0.8)
    assert t.values == (0.2, 0.0, 0.4)
    assert t.labels == ("K>0.2", "K>0", "gamma=0.5 (K>0.4)")


def test_estimates_count_the_samples() -> None:
    """Counts of Eq. (11)-(13) on the eight samples; volumes are the fractions times V_max."""
    res = _results()
    r_max = 2.0
    options = VolumeOptions(k_min=(0.2, 0.0))
    report = estimate_volumes(res, r_max, options, Thresholds.resolve(options, 0.0))
    v3 = 4 / 3 * math.pi * (1.1 * r_max) ** 3
    counts = {name: est.count for name, est in report.measures.items()}
    assert counts == {"V_r": 6, "V_6d": 4, "V_FT(K>0.2)": 2, "V_FT(K>0)": 3}
    assert report.measures["V_r"].value == pytest.approx(6 / 8 * v3)
    assert report.measures["V_6d"].value == pytest.approx(4 / 8 * v3 * math.pi**2)
    assert report.measures["V_r"].percent == pytest.approx(6 / 8 * 100 * 1.1**3)
    assert set(report.readings) == set(READINGS)
    assert report.readings["endpoint"]["V_r"].count == 5  # from the design point
    assert report.readings["restarts"]["V_6d"].count == 4
    assert report.counts == {
        "samples": 8,
        "inside_r_max": 7,
        "reachable_3d": 6,
        "reachable_6d": 4,
        "only_restarts_3d": 1,
        "only_restarts_6d": 1,
        "path_crossed_k0": 1,
        "wrist_test_unreachable": 1,
        "ik_iterations": 28,
    }
    first = estimate_volumes(res, r_max, options, Thresholds.resolve(options, 0.0), upto=5)
    assert first.counts["samples"] == 5 and first.measures["V_6d"].count == 1


def test_path_reading_needs_the_watched_path() -> None:
    options = VolumeOptions(track_path=False)
    report = estimate_volumes(_results(), 2.0, options, Thresholds.resolve(options, 0.0))
    assert "path" not in report.readings
