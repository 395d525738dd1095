"""Tests of ftrobot.studies.tool_offset: the PA-10-like elbow against the tool offset."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ftrobot.arm.pa10 import load_pa10, pa10_dh
from ftrobot.cli import main
from ftrobot.design.dh import dh_frames
from ftrobot.exceptions import InvalidOptionError
from ftrobot.jacobian.fault_tolerance import stacked_fault_tolerance
from ftrobot.studies.tool_offset import tool_offset_study

SQRT_4_7 = math.sqrt(4 / 7)  # Eq. (4) factor for m = 3, n = 7
SQRT_1_7 = math.sqrt(1 / 7)  # and for m = 6


def _sigmas(offset: float, count: int = 300, wrist_to_tool: float | None = None, seed: int = 0):  # type: ignore[no-untyped-def]
    arm = load_pa10(offset, wrist_to_tool=wrist_to_tool)
    qs = arm.random_configurations(count, np.random.default_rng(seed))
    jac = arm.jacobians(qs)
    three, six = stacked_fault_tolerance(jac[:, :3]), stacked_fault_tolerance(jac)
    return (
        qs,
        jac,
        (three.sigma_after_failure, three.singular_values),
        (six.sigma_after_failure, six.singular_values),
    )


@pytest.mark.parametrize("offset", [0.0, 0.2, 1.0])
def test_elbow_lock_is_singular_in_6d_for_every_tool_offset(offset: float) -> None:
    """|W - S| is fixed with joint 4 locked, so ^4 J (6 x 6) has rank 5 everywhere."""
    _, _, _, (after6, _) = _sigmas(offset)
    assert after6[:, 3].max() < 1e-12
    assert np.median(np.delete(after6, 3, axis=1).min(axis=1)) > 1e-3  # only the elbow


def test_elbow_lock_is_singular_in_3d_when_the_tool_point_is_the_wrist_centre() -> None:
    _, _, (after3, _), _ = _sigmas(0.0, wrist_to_tool=0.0)
    assert after3[:, 3].max() < 1e-12
    assert np.median(np.delete(after3, 3, axis=1).min(axis=1)) > 1e-2


@pytest.mark.parametrize("length", [0.07, 0.3, 1.0])
def test_3d_elbow_lock_sigma_is_bounded_by_the_wrist_lever(length: float) -> None:
    """^4 sigma_m <= L sin(z_7, P - S) with L the tool point's distance from W."""
    qs, _, (after3, _), _ = _sigmas(length, wrist_to_tool=0.0)
    dh = pa10_dh(length, wrist_to_tool=0.0)
    for q, s4 in zip(qs, after3[:, 3], strict=True):
        frames = dh_frames(dh, q)
        s, p, z7 = frames[1][:3, 3], frames[-1][:3, 3], frames[-1][:3, 2]
        u = (p - s) / np.linalg.norm(p - s)
        assert s4 <= length * np.linalg.norm(np.cross(z7, u)) + 1e-12
    if length <= 0.3:  # the bound is nearly reached while the wrist lever is short
        assert after3[:, 3].max() > 0.9 * length


def test_3d_elbow_lock_sigma_grows_with_the_tool_offset() -> None:
    medians = [np.median(_sigmas(t)[2][0][:, 3]) for t in (0.0, 0.1, 0.3, 0.6, 1.0)]
    assert np.all(np.diff(medians) > 0), medians
    assert medians[0] < 0.07 < medians[-1]


@pytest.mark.parametrize("offset", [0.0, 0.5, 1.0])
def test_k_stays_below_the_eq4_bound(offset: float) -> None:
    _, _, (after3, sv3), (after6, sv6) = _sigmas(offset)
    assert np.all(after3.min(axis=1) <= SQRT_4_7 * sv3[:, 0] + 1e-12)
    assert np.all(after6.min(axis=1) <= SQRT_1_7 * sv6[:, 0] + 1e-12)


@pytest.fixture(scope="module")
def small_study():  # type: ignore[no-untyped-def]
    return tool_offset_study((0.0, 0.5), samples=300, seed=1, starts=2, maxiter=150)


def test_study_runs_and_reports_the_structure(small_study) -> None:  # type: ignore[no-untyped-def]
    study = small_study
    assert study.samples == 300 and list(study.offsets) == [0.0, 0.5]
    for point in study.points:
        pose, pos = point.pose, point.position
        assert (pose.m, pos.m) == (6, 3)
        assert pose.k.max < 1e-12 and pose.elbow_sigma.max < 1e-12 and pose.best_k < 1e-9
        for r in (pose, pos):
            assert r.best_k >= r.k.max - 1e-9  # refinement never loses the best sample
            assert r.best_k <= r.best_bound + 1e-12 and 0.0 <= r.best_ratio <= 1.0
            assert r.k.median <= r.k.p90 <= r.k.max
            assert len(r.best_q) == 7
    first, last = study.points
    assert first.position.best_k <= 0.07 + 1e-12 and first.position.best_worst_joint == 4
    assert last.position.best_k > 3 * first.position.best_k
    assert last.position.elbow_sigma.median > first.position.elbow_sigma.median


def test_study_refuses_bad_options() -> None:
    with pytest.raises(InvalidOptionError):
        tool_offset_study((-0.1,), samples=10)
    with pytest.raises(InvalidOptionError):
        tool_offset_study((), samples=10)
    with pytest.raises(InvalidOptionError):
        tool_offset_study((0.0,), samples=0)


def test_cli_prints_table_and_writes_files(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out_csv, out_json = tmp_path / "t.csv", tmp_path / "t.json"
    argv = ["tool-offset", "--offsets", "0,1", "--samples", "100", "--starts", "1"]
    argv += ["--maxiter", "50", "--csv", str(out_csv), "--json", str(out_json)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "best K" in out and "1.00" in out
    assert len(out_csv.read_text().splitlines()) == 5
    assert json.loads(out_json.read_text())["rows"][3]["tool_offset_m"] == 1.0


@pytest.mark.parametrize("text", ["a,b", ",", "0,inf"])
def test_cli_bad_offsets_exit_2(text: str, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["tool-offset", f"--offsets={text}"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
