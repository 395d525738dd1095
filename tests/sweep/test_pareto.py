"""The Pareto front, its report, plot and JSON marks, `ftrobot design --best`, and bad input."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sweep_shared import paper_full_store, shared_scheduler

from ftrobot import PAPER_JACOBIAN, load_robot
from ftrobot.cli import main
from ftrobot.exceptions import StoreError
from ftrobot.jacobian.matrix import ROBOT1_ORDER, ROBOT2_ORDER, format_order
from ftrobot.sweep.pareto import (
    best_certified_index,
    front_mask,
    front_orders,
    front_table,
    pareto_front,
    recommended_index,
)
from ftrobot.sweep.report import named_designs, ranking_csv
from ftrobot.sweep.run import SweepParams, evaluate_design, jacobian_digest
from ftrobot.sweep.store import SweepStore

from conftest import assert_nontrivial_png

#: Keys of the JSON export that the store does not hold.
EXPORT_ONLY = ("status", "dropped_by", "pareto", "certified", "rivals")


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_front_mask_known_points() -> None:
    p = np.array([[1, 5], [2, 4], [2, 4], [1.5, 3], [3, 1], [0, 0]], dtype=float)
    # [1.5, 3] is dominated by [2, 4]; [0, 0] by everything; the tie [2, 4] twice stays
    assert front_mask(p).tolist() == [True, True, True, False, True, False]


def test_recommended_is_the_maximin_of_the_scaled_objectives() -> None:
    values = np.array([[10.0, 0.0], [0.0, 10.0], [6.0, 6.0], [5.0, 7.0], [1.0, 1.0]])
    mask = front_mask(values)
    assert mask.tolist() == [True, True, True, True, False]
    # scaled worst objective: 0, 0, 0.6, 0.5 -> the balanced [6, 6]
    assert recommended_index(values, mask, ["a", "b", "c", "d", "e"]) == 2


def test_best_certified_is_the_maximin_over_the_certified_front() -> None:
    from ftrobot.sweep.certificate import Certificate

    values = np.array([[10.0, 0.0], [0.0, 10.0], [6.0, 6.0], [5.0, 7.0], [1.0, 1.0]])
    orders = ["a", "b", "c", "d", "e"]
    mask = front_mask(values)

    def cert(proven: set[str]) -> Certificate:
        rivals = {o: ([] if o in proven else ["x"]) for o in orders}
        return Certificate(0.05, 1e-6, 5, 0, rivals)

    # c (the recommended arm) is not proven; of a, b and d, d gives up least (scaled 0.5)
    assert best_certified_index(values, mask, orders, cert({"a", "b", "d"})) == 3
    assert best_certified_index(values, mask, orders, cert({"a", "c"})) == 2
    # e is certified but not on the front of the estimates: not a candidate
    assert best_certified_index(values, mask, orders, cert({"e"})) is None
    assert best_certified_index(values, mask, orders, cert(set())) is None


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A full-measure store of three designs at small counts, written without Dask (the
    designs of test_pool.py's store of Eq. (6), computed once)."""
    return paper_full_store(tmp_path_factory, tmp_path_factory.mktemp("pareto") / "full.sqlite")


def test_report_pareto_json_and_plot(store: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out, plots = tmp_path / "s.json", tmp_path / "plots"
    argv = ["sweep", "--report", str(store), "--pareto", "--json", str(out), "--plot", str(plots)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "Pareto front of 3 designs with full measures" in text
    assert "V_FT(K>0.2) stands in for V_FT_best" in text and "recommended" in text
    data = json.loads(out.read_text())
    with SweepStore.read(store) as s:
        _, done, _, mask = pareto_front(s.designs())
    front = {d["order"] for d, m in zip(done, mask, strict=True) if m}
    assert {d["order"] for d in data if d["pareto"]} == front
    assert all(isinstance(d["pareto"], bool) for d in data)
    # three of the 5040 orders measured: the other 5037 could dominate any of them
    assert "None certified on the true front: 5037 of the 5040 orders" in text
    assert "is not certified: " in text and "designs may dominate it" in text
    assert all(d["certified"] is False and d["rivals"] >= 5037 for d in data)
    assert_nontrivial_png(plots / "sweep_pareto.png")
    # without --pareto the JSON keeps its keys
    assert main(["sweep", "--report", str(store), "--json", str(out)]) == 0
    assert all("pareto" not in d for d in json.loads(out.read_text()))


def test_design_best_writes_the_front(store: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    folder, js = tmp_path / "front", tmp_path / "front.json"
    assert main(["design", "--best", str(store), "--urdf", str(folder), "--json", str(js)]) == 0
    records = json.loads(js.read_text())
    with SweepStore.read(store) as s:
        designs = {d["order"]: d for d in s.designs()}
    assert sum(r["recommended"] for r in records) == 1
    assert all(r["certified"] is False and r["rivals"] >= 5037 for r in records)
    assert not any(r["best_certified"] for r in records)
    for r in records:
        arm = load_robot(r["urdf"])
        assert arm.n == 7 and Path(r["dh_csv"]).read_text().startswith("i,alpha_deg")
        assert r["dh"] == designs[r["order"]]["dh"]
        assert r["reproduce"]["failure"][-2:] == ["--angles", "1"]
        assert str(designs[r["order"]]["seed"]) in r["reproduce"]["analyze"]
    # the URDF is the one `ftrobot design --order` writes (same bytes, same name)
    r0 = records[0]
    again = tmp_path / f"design_{r0['order']}.urdf"
    assert main(["design", "--order", r0["order"], "--urdf", str(again)]) == 0
    assert again.read_bytes() == Path(r0["urdf"]).read_bytes()
    # an existing folder, written as the README does (`--urdf front/`): its files replaced
    assert main(["design", "--best", str(store), "--urdf", f"{folder}/"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        name for r in records for name in (Path(r["urdf"]).name, Path(r["dh_csv"]).name)
    )


def test_the_recommended_arm_is_the_best_certified_design(store: Path, tmp_path: Path) -> None:
    """With a front design proven on the true front, the recommended arm is the best certified
    one, in the report, the records of `design --best` and the plot; the maximin pick over the
    whole front, when it is another design, is named as such; with none proven, it is the
    maximin pick."""
    from ftrobot.plots.pareto import plot_pareto
    from ftrobot.sweep.certificate import Certificate
    from ftrobot.sweep.pareto import maximin_index, recommended_order, write_front

    with SweepStore.read(store) as s:
        designs, meta = s.designs(), s.meta
    _, done, values, mask = pareto_front(designs)
    orders = [d["order"] for d in done]
    maximin = orders[maximin_index(values, mask, orders)]
    others = [o for o in front_orders(designs) if o != maximin]
    assert others, "the fixture's front has one design"

    def cert(proven: set[str]) -> Certificate:
        return Certificate(0.05, 1e-6, 3, 0, {o: [] if o in proven else ["x"] for o in orders})

    proven = cert({others[0]})
    assert recommended_order(designs, certificate=proven) == others[0]
    assert recommended_order(designs, certificate=cert(set())) == maximin
    assert recommended_order(designs) == maximin
    text = front_table(designs, certificate=proven)
    line = {ln.split()[0]: ln for ln in text.splitlines() if ln.split()[0] in orders}
    assert "recommended," in line[others[0]] and "best certified" in line[others[0]]
    assert "maximin pick" in line[maximin] and "recommended" not in line[maximin]
    assert f"The recommended arm is {others[0]}, the best certified design" in text
    assert f"the maximin pick over the whole front, {maximin}, is not certified" in text
    records = write_front(designs, meta, PAPER_JACOBIAN, tmp_path / "front", certificate=proven)
    by = {r["order"]: r for r in records}
    assert by[others[0]]["recommended"] and by[others[0]]["best_certified"]
    assert by[maximin]["maximin"] and not by[maximin]["recommended"]
    assert sum(r["recommended"] for r in records) == sum(r["maximin"] for r in records) == 1
    # none proven: the maximin pick is recommended, and the report says it is not certified
    text = front_table(designs, certificate=cert(set()))
    assert f"The recommended {maximin}, the maximin pick, is not certified" in text
    assert_nontrivial_png(plot_pareto(designs, tmp_path / "front.png", certificate=proven))


def _with_stored_dh(store: Path, copy: Path, change: Any) -> str:
    """``store`` copied to ``copy`` with its first front design's stored DH table changed."""
    import shutil
    import sqlite3

    shutil.copyfile(store, copy)
    with SweepStore.read(copy) as s:
        order = front_orders(s.designs())[0]
    con = sqlite3.connect(copy)
    with con:
        (dh,) = con.execute("SELECT dh FROM designs WHERE `order` = ?", (order,)).fetchone()
        rows = json.loads(dh)
        rows[2]["d_m"] = change(rows[2]["d_m"])
        con.execute("UPDATE designs SET dh = ? WHERE `order` = ?", (json.dumps(rows), order))
    con.close()
    return order


def test_design_best_takes_other_last_bits_only(store: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """A stored DH table that differs from this machine's synthesis in its last bits (another
    CPU's BLAS kernels) is the same design; one that differs by more is refused, one line."""
    from ftrobot.sweep.run import same_dh

    rows = [{"alpha_deg": -90.0, "a_m": 1.0, "d_m": 0.0, "theta_deg": 12.5}]
    assert same_dh(rows, [dict(rows[0], theta_deg=float(np.nextafter(12.5, 13.0)))])
    assert not same_dh(rows, [dict(rows[0], d_m=1e-9)])
    assert not same_dh(rows, [dict(rows[0], theta_deg=12.5 + 1e-9)])
    assert not same_dh(rows, [{"alpha_deg": -90.0, "a_m": 1.0, "d_m": 0.0}])
    assert not same_dh(rows, rows + rows)

    ulps = tmp_path / "ulps.sqlite"
    order = _with_stored_dh(store, ulps, lambda v: float(np.nextafter(np.nextafter(v, 9), 9)))
    folder = tmp_path / "front"
    assert main(["design", "--best", str(ulps), "--urdf", str(folder)]) == 0
    assert (folder / f"design_{order}.urdf").exists()
    capsys.readouterr()

    changed = tmp_path / "changed.sqlite"
    order = _with_stored_dh(store, changed, lambda v: v + 1e-6)
    before, folder = sha(changed), tmp_path / "front2"
    assert main(["design", "--best", str(changed), "--urdf", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"design {order} does not synthesize" in err
    assert sha(changed) == before and not folder.exists()


def _rmax_store(tmp_path: Path) -> Path:
    p = SweepParams(jacobian_digest(PAPER_JACOBIAN), "rmax", 1000, 8, 0)
    path = tmp_path / "rmax.sqlite"
    with SweepStore.open(path, p.to_json()) as s:
        s.add(evaluate_design(PAPER_JACOBIAN, [1, 2, 3, 4, 5, 6, 7], p, tmp_path))
    return path


def test_pareto_needs_full_measures(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    path = _rmax_store(tmp_path)
    before = sha(path)
    for argv in (["sweep", "--report", str(path), "--pareto"], ["design", "--best", str(path)]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "no design with full measures" in err
    assert sha(path) == before
    with pytest.raises(StoreError):
        pareto_front([])


def bad_jacobian(tmp_path: Path) -> str:
    path = tmp_path / "j3x7.csv"
    np.savetxt(path, PAPER_JACOBIAN[:3], delimiter=",")
    return str(path)


@pytest.mark.parametrize(
    "extra,match",
    [
        (["--measures", "full", "--ascent-starts", "4"], "drop --ascent-starts"),
        (["--screen-samples", "100"], "need --measures full"),
        (["--measures", "full", "--screen-samples", "20000"], "below --samples"),
        (["--measures", "full", "--screen-angles", "2"], "need --screen-samples"),
        (["--measures", "full", "--screen-samples", "10", "--alpha", "1.5"], "--alpha"),
        (["--measures", "full", "--screen-samples", "10", "--screen-angles", "-1"], "angles"),
        (["--jacobian", "BAD3x7"], "has 6 rows"),
        (["--round", "0"], "positive integer"),
        (["--measures", "full", "--screen-only"], "needs --screen-samples"),
    ],
)
def test_bad_input_one_line_exit_2(extra: list[str], match: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    extra = [bad_jacobian(tmp_path) if a == "BAD3x7" else a for a in extra]
    store = tmp_path / "never.sqlite"
    argv = ["sweep", "--orders", "1234567", "--store", str(store), "--no-progress", *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and match in err, err
    assert not store.exists()


def test_design_best_refuses_another_jacobian(store: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    other = tmp_path / "other.csv"
    j = PAPER_JACOBIAN.copy()
    j[:, [0, 1]] = j[:, [1, 0]]
    np.savetxt(other, j, delimiter=",")
    folder = tmp_path / "front"
    argv = ["design", "--best", str(store), "--jacobian", str(other), "--urdf", str(folder)]
    assert main(argv) == 2
    assert "another Jacobian" in capsys.readouterr().err
    assert not any(folder.glob("*.urdf"))


def test_screened_store_from_other_parameters_is_refused_untouched(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    store = tmp_path / "screen.sqlite"
    common = ["sweep", "--orders", "1234567", "--store", str(store), "--no-progress"]
    common += ["--measures", "full", "--samples", "300", "--screen-samples", "100"]
    p: dict[str, Any] = SweepParams(
        jacobian_digest(PAPER_JACOBIAN), "full", 20000, 8, 0, samples=300, k_min=(0.2, 0.0),
        restarts=2, failure_angles=12, screen_samples=100, screen_angles=2, alpha=0.05,
    ).to_json()  # fmt: skip
    with SweepStore.open(store, p):
        pass
    before = sha(store)
    assert main([*common, "--screen-angles", "3"]) == 2
    err = capsys.readouterr().err
    assert "screen_angles: store 2, now 3" in err
    assert sha(store) == before


@pytest.fixture(scope="module")
def scheduler(pytestconfig: pytest.Config) -> str:
    """One worker as `--workers 1` starts for each command, for all of them (and others')."""
    return shared_scheduler(pytestconfig)


@pytest.mark.slow
def test_screened_sweep_end_to_end(scheduler: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Screen every order, measure the kept ones in rounds; the rerun computes nothing and the
    report accounts for every design (full + dropped + pending = all, nothing pending)."""
    store, out = tmp_path / "screen.sqlite", tmp_path / "s.json"
    orders = "1234567,7642315,2654137,6127543,5127463,3157264"
    argv = ["sweep", "--measures", "full", "--orders", orders, "--store", str(store)]
    argv += ["--samples", "300", "--screen-samples", "100", "--failure-angles", "1"]
    argv += ["--screen-angles", "1", "--reach-samples", "1000", "--round", "2"]
    argv += ["--batch-size", "1", "--scheduler", scheduler, "--loop-cache", f"{store}.loops"]
    argv += ["--no-progress"]
    # --screen-only: every design screened, none measured in full; the same store goes on
    assert main([*argv, "--screen-only"]) == 0
    assert "full measures of" not in capsys.readouterr().out
    with SweepStore.read(store) as s:
        screened = s.designs()
    assert len(screened) == 6 and not any(d.get("measures") for d in screened)
    assert main(argv) == 0
    assert "full measures of" in capsys.readouterr().out
    with SweepStore.read(store) as s:
        designs = s.designs()
    assert [d["screen"] for d in designs] == [d["screen"] for d in screened]
    assert len(designs) == 6 and all("screen" in d for d in designs)
    assert main([*argv, "--json", str(out), "--pareto"]) == 0
    text = capsys.readouterr().out
    assert "all 6 designs already in" in text and "Pareto front of" in text
    data = json.loads(out.read_text())
    status = [d["status"] for d in data]
    assert set(status) <= {"full", "dropped"}
    assert all((d["status"] == "full") == ("measures" in d) for d in data)
    assert all(d["dropped_by"] in {e["order"] for e in data if e["status"] == "full"}
               for d in data if d["status"] == "dropped")  # fmt: skip
    with SweepStore.read(store) as s:
        assert s.designs() == designs[:0] + [
            {k: v for k, v in d.items() if k not in EXPORT_ONLY} for d in data
        ]


def test_the_papers_names_only_for_the_papers_jacobian(store: Path) -> None:
    """Orders 1234567 and 7642315 are Robot 1 and 2 of Eq. (6) only; another Jacobian's are
    other robots, and the reports must not name them so."""
    with SweepStore.read(store) as s:
        designs, params = s.designs(), s.meta["params"]
    assert named_designs(params) == {format_order(ROBOT1_ORDER): "Robot 1",
                                     format_order(ROBOT2_ORDER): "Robot 2"}  # fmt: skip
    other = dict(params, jacobian_sha256=jacobian_digest(PAPER_JACOBIAN[:, ::-1].copy()))
    assert named_designs(other) == {}

    def names(named: dict[str, str]) -> dict[str, str]:
        rows = ranking_csv(designs, named).splitlines()[1:]
        return {r.split(",")[0]: r.split(",")[1] for r in rows}

    assert names(named_designs(params))[format_order(ROBOT1_ORDER)] == "Robot 1"
    assert set(names(named_designs(other)).values()) == {""}
    assert "Robot" not in front_table(designs, named=named_designs(other))


def test_plot_rings_the_certified_designs(store: Path, tmp_path: Path) -> None:
    """A certificate with one design certified: the plot draws its ring without error."""
    from ftrobot.plots.pareto import plot_pareto
    from ftrobot.sweep.certificate import Certificate

    with SweepStore.read(store) as s:
        designs = s.designs()
    front = [d["order"] for d, m in zip(*pareto_front(designs)[1::2], strict=True) if m]
    rivals = {d["order"]: ([] if d["order"] == front[0] else [front[0]]) for d in designs}
    cert = Certificate(0.05, 1e-6, len(designs), 0, rivals)
    assert cert.certified(front[0]) and not any(cert.certified(o) for o in rivals if o != front[0])
    png = plot_pareto(designs, tmp_path / "p.png", certificate=cert)
    assert_nontrivial_png(png)
