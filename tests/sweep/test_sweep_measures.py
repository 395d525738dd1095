"""A design's full and screen measures equal `ftrobot analyze` and `ftrobot failure` of its URDF.

The fast case is Robot 2 with ``--self-motion`` (``V_FT_best``, ``V_FT_loop`` against
``ftrobot analyze --self-motion``); the slow one a second order without it (the best-K
places held as null).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from ftrobot import PAPER_JACOBIAN, load_robot
from ftrobot.cli import main
from ftrobot.failure.grid import lock_angles
from ftrobot.sweep.measures import rounding_only
from ftrobot.sweep.run import SweepParams, evaluate_design, jacobian_digest

SAMPLES, REACH, ANGLES = 300, 1000, 2


def params(**extra: Any) -> SweepParams:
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
        **extra,
    )


def cli_json(argv: list[str], out: Path) -> dict[str, Any]:
    assert main([*argv, "--json", str(out), "--no-progress", "--store", str(out) + ".d"]) == 0
    return dict(json.loads(out.read_text()))


@pytest.fixture(
    scope="module",
    params=[("7642315", True), pytest.param(("3157264", False), marks=pytest.mark.slow)],
    ids=["robot2-self-motion", "3157264"],
)
def measured(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    """A design's sweep row, `ftrobot analyze [--self-motion]` and `ftrobot failure` of its URDF."""
    order, self_motion = request.param
    tmp = tmp_path_factory.mktemp(f"design{order}")
    extra = {"self_motion": True} if self_motion else {}
    row = evaluate_design(PAPER_JACOBIAN, [int(c) for c in order], params(**extra), tmp)
    urdf = tmp / f"{order}.urdf"
    assert main(["design", "--order", order, "--urdf", str(urdf)]) == 0
    common = [str(urdf), "--samples", str(SAMPLES), "--seed", str(row["seed"])]
    common += ["--restarts", "2", "--reach-samples", str(REACH)]
    flag = ["--self-motion"] if self_motion else []
    analysis = cli_json(["analyze", *common, *flag], tmp / "analyze.json")
    failure = cli_json(["failure", *common, "--angles", str(ANGLES)], tmp / "failure.json")
    return order, row, analysis, failure, urdf, extra


def test_volumes_equal_analyze(measured) -> None:  # type: ignore[no-untyped-def]
    _, row, analysis, failure, _, extra = measured
    m = row["measures"]
    assert row["r_max_m"] == analysis["r_max_m"] == failure["r_max_m"]
    for name, est in analysis["measures"].items():
        assert m[name] == est, name
    assert m["V_6d"] == failure["pre"]["V_6d"] and m["V_r"] == failure["pre"]["V_r"]
    names = {k for k in m if k not in ("failure", "cost")}
    if extra:  # every self-motion measure of `analyze --self-motion`, and no other volume
        assert names == set(analysis["measures"])
        for t in ("K>0.2", "K>0"):
            loop, ft, best = (m[f"{n}({t})"]["count"] for n in ("V_FT_loop", "V_FT", "V_FT_best"))
            assert loop <= ft <= best <= m["V_6d"]["count"]
        assert m["V_FT_best(K>0.2)"]["count"] > 0  # a measured volume, not a placeholder
    else:
        assert m["V_FT_best(K>0.2)"] is None and m["V_FT_best(K>0)"] is None
        assert names == set(analysis["measures"]) | {"V_FT_best(K>0.2)", "V_FT_best(K>0)"}


def test_post_failure_measures_equal_failure(measured) -> None:  # type: ignore[no-untyped-def]
    _, row, _, failure, _, _ = measured
    f = row["measures"]["failure"]
    assert f["locks"] == len(failure["locks"]) and f["angles_per_joint"] == ANGLES
    for key, task in (("r", "retained_r"), ("6d", "retained_6d")):
        least = min(failure["locks"], key=lambda lk: lk[task]["fraction"])
        assert f[f"least_retained_{key}"] == least[task]
        assert f[f"least_retained_{key}_lock"] == {
            "joint": least["joint"],
            "angle_rad": least["angle_rad"],
        }
        assert f[f"guaranteed_retained_{key}"] == failure["guaranteed"][task]
    assert f["guaranteed_V_r"] == failure["guaranteed"]["V_r"]
    assert f["guaranteed_V_6d"] == failure["guaranteed"]["V_6d"]
    counts = [
        [lk["joint"], lk["angle_rad"], lk["retained_r"]["count"], lk["retained_r"]["of"],
         lk["retained_6d"]["count"], lk["retained_6d"]["of"]]
        for lk in failure["locks"]
    ]  # fmt: skip
    assert f["retained"] == counts


def test_screen_and_full_stage_agree_with_the_design_stage(measured, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """The full stage of a screened sweep gives the same numbers; the screen's volumes are the
    full stage's, its locks a subset of the full grid with the design angle of each joint."""
    order, row, _, _, urdf, extra = measured
    p = params(screen_samples=100, screen_angles=1, alpha=0.05, **extra)
    q = [int(c) for c in order]
    full = evaluate_design(PAPER_JACOBIAN, q, p, tmp_path, "full")
    strip = {k: v for k, v in row["measures"].items() if k != "cost"}
    assert {k: v for k, v in full["measures"].items() if k != "cost"} == strip
    assert full["r_max_m"] == row["r_max_m"]
    screen = evaluate_design(PAPER_JACOBIAN, q, p, tmp_path, "screen")
    assert screen["seed"] == row["seed"] and screen["r_max_m"] == row["r_max_m"]
    assert screen["measures"] is None
    s = screen["screen"]
    for name in ("V_r", "V_6d", "V_FT(K>0.2)", "V_FT(K>0)"):
        assert s[name] == row["measures"][name]
    if extra:  # the self-motion measures at the screen's samples: `analyze --self-motion` there
        common = [str(urdf), "--samples", "100", "--seed", str(row["seed"]), "--restarts", "2"]
        small = cli_json(["analyze", *common, "--reach-samples", str(REACH), "--self-motion"],
                         tmp_path / "small.json")  # fmt: skip
        for name in ("V_FT_best(K>0.2)", "V_FT_best(K>0)", "V_FT_loop(K>0.2)", "V_FT_loop(K>0)"):
            assert s[name] == small["measures"][name] and s[name]["samples"] == 100
    else:
        assert s["V_FT_best(K>0.2)"] is None and "V_FT_loop(K>0.2)" not in s
    arm = load_robot(str(urdf))
    locks = {(j, a) for j, a, *_ in row["measures"]["failure"]["retained"]}
    for joint in range(1, arm.n + 1):
        angles = [a for j, a, *_ in s["failure"]["retained"] if j == joint]
        grid, design = lock_angles(arm, joint, ANGLES)
        assert grid[design] in angles and len(angles) == 2
        assert {(joint, a) for a in angles} <= locks
    assert all(of <= SAMPLES for *_, of in s["failure"]["retained"])
    assert s["failure"]["samples"] == 100


def test_least_retained_is_the_least_lock(measured) -> None:  # type: ignore[no-untyped-def]
    _, row, _, _, _, _ = measured
    f = row["measures"]["failure"]
    fractions = [c / n for *_, c, n in f["retained"] if n]
    assert math.isclose(f["least_retained_6d"]["fraction"], min(fractions), rel_tol=0, abs_tol=0)


def test_rounding_only_tells_last_bits_from_changed_counts() -> None:
    """Floats off in their last bits are rounding; a count, a key or a length that moves is not."""
    a: dict[str, Any] = {"V_6d": {"percent": 33.8312, "count": 6766, "stderr": 0.3345}}
    a["loops"] = [1.0, 2.0]
    b = {**a, "V_6d": {**a["V_6d"], "percent": 33.8312 * (1 + 3e-16)}}
    exact, worst = rounding_only(a, b)
    assert exact and 0.0 < worst < 1e-15
    assert rounding_only(a, a) == (True, 0.0)
    moved = {**b, "V_6d": {**b["V_6d"], "count": 6767}}
    assert rounding_only(a, moved)[0] is False
    assert rounding_only(a, {**a, "extra": 1}) == (False, math.inf)
    assert rounding_only(a, {**a, "loops": [1.0]}) == (False, math.inf)
    assert rounding_only({"x": math.nan}, {"x": math.nan}) == (True, 0.0)
    assert rounding_only({"x": True}, {"x": 1})[0] is True  # equal as Python values
    assert rounding_only({"x": 1.0}, {"x": False})[0] is False
