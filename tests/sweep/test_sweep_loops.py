"""A sweep with ``--failure-method loops``: its numbers are `ftrobot failure --method loops`'s.

The full stage's post-failure measures of Robot 2 equal `ftrobot failure URDF
--method loops --task pose` of its URDF with the same samples and seed (and its
volumes `ftrobot analyze --self-motion`'s); the screen counts every lock of the
grid from the loops of its own samples, which `ftrobot failure --method loops`
at the screen's samples gives too; and the options that do not fit are refused.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from ftrobot import PAPER_JACOBIAN
from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError
from ftrobot.sweep.run import SweepParams, evaluate_design, jacobian_digest
from ftrobot.sweep.screen import Objectives, interval_error, upper_bounds

from conftest import run_cli

SAMPLES, REACH, ANGLES, SCREEN = 300, 1000, 2, 100
ORDER = "7642315"


def params(**extra: Any) -> SweepParams:
    given: dict[str, Any] = {"self_motion": True, "failure_method": "loops", **extra}
    return SweepParams(
        jacobian_sha256=jacobian_digest(PAPER_JACOBIAN),
        measures="full",
        reach_samples=REACH,
        ascent_starts=8,
        base_seed=5,
        samples=SAMPLES,
        k_min=(0.2, 0.0),
        restarts=2,
        failure_angles=ANGLES,
        **given,
    )


def cli_json(argv: list[str], out: Path) -> dict[str, Any]:
    assert main([*argv, "--json", str(out), "--no-progress", "--store", str(out) + ".d"]) == 0
    return dict(json.loads(out.read_text()))


@pytest.fixture(scope="module")
def measured(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """Robot 2's row with the loop method, its URDF and the failure command's JSON."""
    tmp = tmp_path_factory.mktemp("loops")
    row = evaluate_design(PAPER_JACOBIAN, [int(c) for c in ORDER], params(), tmp)
    urdf = tmp / f"{ORDER}.urdf"
    assert main(["design", "--order", ORDER, "--urdf", str(urdf)]) == 0
    common = [str(urdf), "--seed", str(row["seed"]), "--restarts", "2"]
    common += ["--reach-samples", str(REACH), "--angles", str(ANGLES)]
    loops = ["--method", "loops", "--task", "pose"]
    failure = cli_json(["failure", *common, "--samples", str(SAMPLES), *loops], tmp / "f.json")
    small = cli_json(["failure", *common, "--samples", str(SCREEN), *loops], tmp / "s.json")
    return row, failure, small, tmp


def test_full_stage_equals_failure_by_loops(measured) -> None:  # type: ignore[no-untyped-def]
    row, failure, _, _ = measured
    f = row["measures"]["failure"]
    assert f["method"] == "loops" and failure["methods"] == {"pose": "loops"}
    least = min(failure["locks"], key=lambda lk: lk["retained_6d"]["fraction"])
    assert f["least_retained_6d"] == least["retained_6d"]
    assert f["least_retained_6d_lock"] == {"joint": least["joint"], "angle_rad": least["angle_rad"]}
    assert f["guaranteed_V_6d"] == failure["guaranteed"]["V_6d"]
    assert f["guaranteed_retained_6d"] == failure["guaranteed"]["retained_6d"]
    assert f["continuum_6d"] == failure["continuum_6d"]
    rows = [
        [lk["joint"], lk["angle_rad"], None, None, lk["retained_6d"]["count"],
         lk["retained_6d"]["of"]]
        for lk in failure["locks"]
    ]  # fmt: skip
    assert f["retained"] == rows
    assert "least_retained_r" not in f and "guaranteed_V_r" not in f  # no position task
    assert row["measures"]["V_6d"] == failure["pre"]["V_6d"]
    # the continuum's least is at most the grid's (the grid's angles are in the continuum)
    for c in f["continuum_6d"]:
        on_grid = [r[4] for r in rows if r[0] == c["joint"]]
        assert c["retained_6d"]["count"] <= min(on_grid)


def test_screen_counts_every_lock_from_its_loops(measured, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    row, _, small, _ = measured
    p = params(screen_samples=SCREEN, alpha=0.05)
    q = [int(c) for c in ORDER]
    screen = evaluate_design(PAPER_JACOBIAN, q, p, tmp_path, "screen")["screen"]
    assert screen["failure"]["method"] == "loops" and screen["failure"]["samples"] == SCREEN
    rows = [
        [lk["joint"], lk["angle_rad"], None, None, lk["retained_6d"]["count"],
         lk["retained_6d"]["of"]]
        for lk in small["locks"]
    ]  # fmt: skip
    assert screen["failure"]["retained"] == rows
    assert [r[:2] for r in rows] == [r[:2] for r in row["measures"]["failure"]["retained"]]
    full = evaluate_design(PAPER_JACOBIAN, q, p, tmp_path, "full")
    strip = {k: v for k, v in row["measures"].items() if k != "cost"}
    assert {k: v for k, v in full["measures"].items() if k != "cost"} == strip
    # the screen's bounds read these rows (the position columns are not used)
    u = upper_bounds(
        row["r_max_m"], screen, Objectives("V_FT_best(K>0.2)"), interval_error(0.05, 5040)
    )
    fractions = [c / n for *_, c, n in rows if n]
    assert u[3] >= min(fractions)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ({"self_motion": None}, "add --self-motion"),
        ({"screen_samples": SCREEN, "screen_angles": 2, "alpha": 0.05}, "drop --screen-angles"),
        ({"failure_method": "grid"}, "'ik' (the default) or 'loops'"),
    ],
)
def test_params_refused(extra: dict[str, Any], message: str) -> None:
    with pytest.raises(InvalidOptionError, match=message.replace("(", r"\(").replace(")", r"\)")):
        params(**extra)


@pytest.mark.parametrize(
    "argv",
    [
        ["--measures", "full", "--failure-method", "loops"],  # no --self-motion
        ["--failure-method", "loops"],  # R_max only
        [
            "--measures",
            "full",
            "--self-motion",
            "--failure-method",
            "loops",
            "--screen-samples",
            "10",
            "--screen-angles",
            "1",
        ],
    ],
)
def test_cli_refuses(argv: list[str], tmp_path: Path) -> None:
    store = tmp_path / "s.sqlite"
    code, out, err = run_cli(["sweep", *argv, "--orders", ORDER, "--store", str(store)])
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert not store.exists()


def test_stored_parameters() -> None:
    """The method is a stored parameter, absent for the IK method as in earlier stores, so a
    store of one method is refused by the other (``SweepStore.open`` compares them)."""
    assert params().to_json()["failure_method"] == "loops"
    assert "failure_method" not in params(failure_method=None).to_json()


def test_reproduce_arguments(measured) -> None:  # type: ignore[no-untyped-def]
    """`design --best` gives the failure command of the loop method, which repeats the row."""
    from ftrobot.sweep.pareto import reproduce_args

    row, _, _, tmp = measured
    urdf = str(tmp / f"{ORDER}.urdf")
    args = reproduce_args(row, params().to_json(), urdf)["failure"]
    assert args[-4:] == ["--method", "loops", "--task", "pose"]
    again = cli_json(args, tmp / "again.json")
    least = min(again["locks"], key=lambda lk: lk["retained_6d"]["fraction"])
    assert row["measures"]["failure"]["least_retained_6d"] == least["retained_6d"]


def test_unreachable_scheduler_makes_no_store(tmp_path: Path) -> None:
    """A sweep refused for an unreachable scheduler writes no store (found by the CLI
    property test: the store file used to be made before the scheduler was asked)."""
    store = tmp_path / "fresh.sqlite"
    argv = ["sweep", "--reach-samples=10", "--orders=1234567", f"--store={store}"]
    code, _, err = run_cli([*argv, "--scheduler=tcp://127.0.0.1:1"])
    assert code == 2 and "cannot reach Dask scheduler" in err
    assert not store.exists()
