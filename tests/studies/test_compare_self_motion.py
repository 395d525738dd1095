"""``ftrobot compare``'s self-motion columns: K on the design loop, V_FT_best and V_FT_loop.

One small comparison of Robot 1 and the PA-10-like arm with ``--self-motion``
(300 workspace samples) is run once per module; the values checked are
orderings and agreements with the functions the columns come from, not
numbers copied from a run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from ftrobot.arm.robots import load_robot
from ftrobot.kinematics.self_motion import maximize_k
from ftrobot.studies.compare import design_loop, no_loop_reason

from conftest import run_cli, table_i_urdf

SMALL = ["--samples", "300", "--reach-samples", "2000", "--joint-samples", "300"]
QUICK = [*SMALL, "--failure-angles", "0", "--no-progress"]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, list[dict[str, Any]]]:
    folder = tmp_path_factory.mktemp("compare_sm")
    path = folder / "c.json"
    code, out, err = run_cli(
        ["compare", "robot1", "pa10", "--self-motion", *QUICK, "--json", str(path)]
    )
    assert code == 0, err
    return out, json.loads(path.read_text())


def test_volume_columns_keep_the_ordering(run: Any) -> None:
    """Per robot and threshold: V_FT_loop <= V_FT <= V_FT_best, over the same samples."""
    out, data = run
    for label in ("V_FT_best(K>0.2) [%]", "V_FT_loop(K>0.2) [%]", "K best on design loop"):
        assert label in out
    for d in data:
        m = d["measures"]
        for t in ("K>0.2", "K>0"):
            best, ft, loop = m[f"V_FT_best({t})"], m[f"V_FT({t})"], m[f"V_FT_loop({t})"]
            assert loop["count"] <= ft["count"] <= best["count"]
            assert best["samples"] == ft["samples"] == 300
            assert best["percent_stderr"] >= 0
        assert m["V_FT_best(K>0)"]["count"] <= m["V_6d"]["count"]
        sm = d["self_motion"]
        assert sum(sm["loops_per_pose"].values()) == sm["distribution"]["traced"]
    robot1, pa10 = data
    assert robot1["measures"]["V_FT_best(K>0.2)"]["count"] > 0
    assert pa10["measures"]["V_FT_best(K>0)"]["count"] == 0  # K = 0 identically in 6-D


def test_design_loop_is_maximize_k(run: Any) -> None:
    """The design-loop K is maximize_k's on the design point's loop, at least K there."""
    _out, data = run
    for d in data:
        arm = load_robot(d["robot"])
        loop = d["design_loop"]
        best = maximize_k(arm, arm.design_q)
        assert loop["k_best"] == best.k
        assert loop["q_rad"] == best.q.tolist()
        assert loop["k_best"] >= loop["k_design"]
        # The tracer's K is the compiled k_measure (eigenvalues of J J^T), compare's the SVD.
        # They agree to 1e-12 where K > 0; where K = 0 in exact arithmetic (the PA-10), a
        # singular value from an eigenvalue carries an absolute error of order
        # sqrt(eps) sigma_max, about 1e-8: the bound test_k_kernel.py uses for a zero K.
        zero = d["k_design"] < 1e-6
        assert loop["k_design"] == pytest.approx(d["k_design"], abs=1e-7 if zero else 1e-12)
        assert math.isfinite(loop["length_rad"]) and loop["length_rad"] > 0
    assert data[0]["design_loop"]["closed"]


def test_without_self_motion_no_volume_columns(tmp_path: Path) -> None:
    """Without --self-motion: no V_FT_best rows or keys; the design-loop K is there."""
    path = tmp_path / "c.json"
    code, out, err = run_cli(["compare", "robot1", *QUICK, "--json", str(path)])
    assert code == 0, err
    assert "V_FT_best" not in out and "K best on design loop" in out
    (d,) = json.loads(path.read_text())
    assert "self_motion" not in d and not any(n.startswith("V_FT_best") for n in d["measures"])
    assert d["design_loop"]["k_best"] >= d["design_loop"]["k_design"]


def test_arms_without_a_loop_get_na(tmp_path: Path) -> None:
    """A 6-joint arm (or the 3-D task) has no one-dimensional loop: n/a with the reason."""
    six = load_robot(str(table_i_urdf(tmp_path, "six_joint", joints=6)))
    assert "6 joints" in no_loop_reason(six, "pose") and "n = m + 1 = 7" in no_loop_reason(
        six, "pose"
    )
    d = design_loop(six, "pose")
    assert not d.applies and d.note == "n/a (6 joints)" and math.isnan(d.k)
    assert d.to_json() == {"n/a": no_loop_reason(six, "pose")}
    assert no_loop_reason(load_robot("robot1"), "pose") == ""
    assert design_loop(load_robot("robot1"), "position").note == "n/a (3-D task)"
    path = tmp_path / "six.json"
    argv = ["compare", str(tmp_path / "six_joint.urdf"), "--task", "position", *QUICK]
    code, out, err = run_cli([*argv, "--json", str(path)])
    assert code == 0, err
    assert "n/a (3-D task)" in out
    (obj,) = json.loads(path.read_text())
    assert "6-D task" in obj["design_loop"]["n/a"]


def test_self_motion_in_the_3d_task_is_refused() -> None:
    code, out, err = run_cli(["compare", "robot1", "--self-motion", "--task", "position", *QUICK])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "6-D task" in err
