"""``ftrobot limits --front STORE``: the limits study over a sweep's Pareto front (co-design).

The store is a part of the archived ranking (three of its designs, with their
full measures, bit for bit); the studies run at tiny counts.
"""

from __future__ import annotations

import json
import lzma
from pathlib import Path
from typing import Any

import pytest

from ftrobot.cli import main
from ftrobot.sweep.archive import parts
from ftrobot.sweep.store import SweepStore

from conftest import REPO

ARCHIVE = REPO / "docs" / "data" / "stores" / "ranking_paper"
#: Two front designs of the ranking (the recommended arm among them) and Robot 1's order.
ORDERS = ("4312657", "2541736", "1234567")
#: Tiny study counts (6-D task); the screen below them.
SMALL = [
    "--task", "pose", "--samples", "200", "--restarts", "1", "--reach-samples", "2000",
    "--resolution", "10", "--loop-points", "16", "--no-progress",
]  # fmt: skip


def archive_rows(orders: tuple[str, ...]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The archive's meta and the last row of each order (later parts replace earlier ones)."""
    meta: dict[str, Any] = {}
    rows: dict[str, dict[str, Any]] = {}
    for part in parts(ARCHIVE):
        lines = lzma.decompress(part.read_bytes()).decode("utf-8").splitlines()
        meta = json.loads(lines[0])["meta"]
        for line in lines[1:]:
            if any(f'"order":"{o}"' in line for o in orders):
                row = json.loads(line)
                rows[row["order"]] = row
    return meta, [rows[o] for o in sorted(rows)]


@pytest.fixture(scope="module")
def front_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    meta, rows = archive_rows(ORDERS)
    path = tmp_path_factory.mktemp("front") / "part.sqlite"
    SweepStore.create_from(path, meta, rows)
    return path


def without_seconds(data: Any) -> Any:
    """The JSON without its wall times (the numbers only)."""
    if isinstance(data, dict):
        return {k: without_seconds(v) for k, v in data.items() if k != "seconds"}
    if isinstance(data, list):
        return [without_seconds(v) for v in data]
    return data


@pytest.fixture(scope="module")
def screened(front_store: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A screen (100 samples, 1 start) then the top design refined at 200 samples, 2 starts."""
    tmp = tmp_path_factory.mktemp("screened")
    out = tmp / "front.json"
    argv = ["limits", "--front", str(front_store), *SMALL, "--starts", "2"]
    argv += ["--screen-samples", "100", "--screen-starts", "1", "--top", "1"]
    assert main([*argv, "--store", str(tmp / "units"), "--json", str(out)]) == 0
    return {"argv": argv, "tmp": tmp, "json": json.loads(out.read_text())}


def test_each_row_is_a_direct_limits_run(
    screened: dict[str, Any], front_store: Path, tmp_path: Path
) -> None:
    data = screened["json"]
    screen, refined = data["stages"]
    assert [s["stage"] for s in data["stages"]] == ["screen", "refined"]
    # every front design and Robot 1 screened; the screen's best, the recommended arm and Robot 1
    assert sorted(r["label"] for r in screen["rows"]) == sorted(["4312657", "2541736", "robot1"])
    best = screen["rows"][0]["label"]
    assert {r["label"] for r in refined["rows"]} == {best, "4312657", "robot1"}
    for stage in (screen, refined):
        ftw = [r["FTW_optimised"]["percent"] for r in stage["rows"]]
        ranks = [r["rank"] for r in stage["rows"]]
        assert ftw == sorted(ftw, reverse=True) and ranks == list(range(1, len(ranks) + 1))
    names = {r["label"]: r["names"] for r in screen["rows"]}
    assert "recommended" in names["4312657"] and "Robot 1" in names["robot1"]
    # the same URDFs `design --best` writes, run by `ftrobot limits` with the same options:
    # a front design of the refinement and Robot 1 of the screen
    folder = tmp_path / "urdf"
    assert main(["design", "--best", str(front_store), "--urdf", str(folder)]) == 0
    checks = (
        (screen, "robot1", ["--samples", "100", "--starts", "1"]),
        (refined, "4312657", ["--starts", "2"]),
    )
    for stage, label, extra in checks:
        for row in (r for r in stage["rows"] if r["label"] == label):
            robot = str(folder / row["robot"]) if row["on_front"] else row["robot"]
            out = tmp_path / f"{stage['stage']}-{row['label']}.json"
            assert main(["limits", robot, *SMALL, *extra, "--json", str(out)]) == 0
            direct = json.loads(out.read_text())
            assert without_seconds(row["limits"]) == without_seconds(direct)
            pose = direct["tasks"]["pose"]
            assert row["FTW_optimised"] == pose["optimised"]["FTW"]
            assert row["FTW_physical"] == pose["physical"]["FTW"]
            assert row["W_optimised"] == pose["optimised"]["W"]
    # the sweep measures beside each row are the store's
    with SweepStore.read(front_store) as s:
        stored = {d["order"]: d for d in s.designs()}
    row = next(r for r in screen["rows"] if r["label"] == "4312657")
    assert row["sweep"]["r_max_m"]["value"] == stored["4312657"]["r_max_m"]
    assert row["sweep"]["V_6d"]["value"] == stored["4312657"]["measures"]["V_6d"]["percent"]


def test_an_interrupted_run_resumes_to_the_same_numbers(
    screened: dict[str, Any],
    front_store: Path,
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    capsys: Any,
) -> None:
    """One stage at the screen's options, killed after one study, resumed: the screen's rows."""
    import ftrobot.sweep.codesign as codesign

    real = codesign.limits_study
    calls: list[str] = []
    resumed = False

    def interrupted(arm: Any, *args: Any, **kwargs: Any) -> Any:
        calls.append(arm.name)
        if len(calls) == 2 and not resumed:
            raise KeyboardInterrupt
        return real(arm, *args, **kwargs)

    monkeypatch.setattr(codesign, "limits_study", interrupted)
    store, out = tmp_path / "units", tmp_path / "front.json"
    argv = ["limits", "--front", str(front_store), *SMALL, "--samples", "100", "--starts", "1"]
    argv += ["--store", str(store), "--json", str(out)]
    assert main(argv) == 130 and not out.exists()
    assert len(list(store.glob("*.npz"))) == 1  # the study done before the interruption
    calls.clear()
    capsys.readouterr()
    resumed = True
    assert main([*argv, "--resume"]) == 0
    assert len(calls) == 2  # the one saved is read back
    (stage,) = json.loads(out.read_text())["stages"]
    screen = screened["json"]["stages"][0]
    assert stage["stage"] == "front" and stage["options"] == screen["options"]
    assert without_seconds(stage["rows"]) == without_seconds(screen["rows"])
    # a resume of the finished run computes nothing and gives the same numbers again
    calls.clear()
    assert main([*argv, "--resume"]) == 0 and calls == []
    (again,) = json.loads(out.read_text())["stages"]
    assert without_seconds(again["rows"]) == without_seconds(screen["rows"])


def _no_measures_store(tmp_path: Path) -> Path:
    meta, rows = archive_rows(ORDERS[:1])
    path = tmp_path / "bare.sqlite"
    SweepStore.create_from(path, meta, [{**r, "measures": None} for r in rows])
    return path


@pytest.mark.parametrize(
    "extra,match",
    [
        (["--front", "MISSING"], "does not exist"),
        (["--front", "BARE"], "no design with full measures"),
        (["--front", "STORE", "robot1"], "not both"),
        ([], "needs ROBOT, or --front STORE"),
        (["robot1", "--top", "3"], "go with --front STORE"),
        (["--front", "STORE", "--top", "3"], "go with --screen-samples"),
        (["--front", "STORE", "--screen-samples", "200"], "must be below --samples"),
        (["--front", "STORE", "--urdf", "OUT/x.urdf"], "drop --urdf"),
        (["--front", "STORE", "--failures", "2"], "drop --failures 2"),
        (["--front", "STORE", "--resume"], "--resume needs --store"),
        (["--front", "STORE", "--designs", "certified"], "no front design is certified"),
        (["--front", "STORE", "--jacobian", "JAC"], "another Jacobian"),
        (["--front", "STORE", "--store", "FOREIGN"], "not of a co-design store"),
    ],
)
def test_bad_input_one_line_exit_2(
    extra: list[str], match: str, front_store: Path, tmp_path: Path, capsys: Any
) -> None:
    import numpy as np

    from ftrobot import PAPER_JACOBIAN

    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    jac = tmp_path / "other.csv"
    np.savetxt(jac, PAPER_JACOBIAN[:, ::-1], delimiter=",")
    where = {
        "MISSING": str(tmp_path / "none.sqlite"),
        "BARE": str(_no_measures_store(tmp_path)) if "BARE" in extra else "",
        "STORE": str(front_store),
        "OUT/x.urdf": str(tmp_path / "x.urdf"),
        "JAC": str(jac),
        "FOREIGN": str(foreign),
    }
    out = tmp_path / "out.json"
    argv = ["limits", *(where.get(a, a) for a in extra), *SMALL, "--json", str(out)]
    if "--store" not in extra:
        argv += ["--store", str(tmp_path / "units")] if "--resume" not in extra else []
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and match in err, err
    assert not out.exists() and not (tmp_path / "units").exists()
    assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]
