"""The SQLite store of a sweep: one row per design, refusal of other parameters."""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from ftrobot.exceptions import OutputPathError, StoreError
from ftrobot.sweep.store import SweepStore, code_version

PARAMS = {"jacobian_sha256": "ab" * 32, "measures": "rmax", "reach_samples": 1000, "k_min": []}
DH = [{"alpha_deg": -98.0, "a_m": 0.17, "d_m": 0.0, "theta_deg": 0.0}]


def row(order: str, r_max: float, measures: dict[str, Any] | None = None) -> dict[str, Any]:
    return {
        "order": order,
        "seed": int(order),
        "k_design": 0.5159,
        "r_max_m": r_max,
        "r_best_sample_m": r_max - 0.01,
        "dh": DH,
        "measures": measures,
        "seconds": 0.1,
        "worker": "here:1",
    }


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_one_row_per_design(tmp_path: Path) -> None:
    path = tmp_path / "sweep.sqlite"
    with SweepStore.open(path, PARAMS) as store:
        assert store.add(row("7642315", 7.9)) == 1
        assert store.add(row("1234567", 9.4)) == 1
        assert store.add(row("7642315", 123.0)) == 0  # already there: kept as first written
        assert store.count() == 2
        assert store.orders() == {"1234567", "7642315"}
        designs = store.designs()
        assert store.r_max_by_order() == {d["order"]: d["r_max_m"] for d in designs}
    assert [d["order"] for d in designs] == ["1234567", "7642315"]  # lexicographic
    assert designs[1]["r_max_m"] == 7.9
    assert designs[0]["dh"] == DH
    assert "measures" not in designs[0]  # rmax sweeps have none
    assert set(designs[0]) == {"order", "seed", "k_design", "r_max_m", "r_best_sample_m", "dh"}
    conn = sqlite3.connect(path)
    assert conn.execute("SELECT COUNT(*) FROM designs").fetchone()[0] == 2
    conn.close()


def test_designs_of_some_orders_are_those_rows_of_all(tmp_path: Path) -> None:
    with SweepStore.open(tmp_path / "s.sqlite", PARAMS) as store:
        orders = [f"{i:07d}" for i in range(1200)]  # more than one chunk of bound parameters
        for i, o in enumerate(orders):
            store.add(row(o, 1.0 + i))
        every = {d["order"]: d for d in store.designs()}
        wanted = [orders[1100], orders[3], orders[600], "9999999", orders[3]]  # not there, twice
        some = store.designs(wanted)
        assert [d["order"] for d in some] == sorted({orders[3], orders[600], orders[1100]})
        assert some == [every[d["order"]] for d in some]
        assert store.designs(orders) == list(every.values())
        assert store.designs([]) == []


def test_measures_are_stored_as_json(tmp_path: Path) -> None:
    measures = {"V_r": {"value": 1.5, "count": 3}, "V_FT(K>0)": {"value": 0.0, "count": 0}}
    with SweepStore.open(tmp_path / "s.sqlite", {**PARAMS, "measures": "full"}) as store:
        store.add(row("1234567", 9.4, measures))
        assert store.designs()[0]["measures"] == measures


def test_reopened_with_the_same_parameters(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with SweepStore.open(path, PARAMS) as store:
        store.add(row("1234567", 9.4))
    with SweepStore.open(path, json.loads(json.dumps(PARAMS))) as store:
        assert store.count() == 1
        assert store.params == PARAMS
        assert store.meta["code_version"] == code_version()


def test_store_with_other_parameters_is_refused_untouched(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with SweepStore.open(path, PARAMS) as store:
        store.add(row("1234567", 9.4))
    before = sha(path)
    with pytest.raises(StoreError, match="reach_samples: store 1000, now 2000"):
        SweepStore.open(path, {**PARAMS, "reach_samples": 2000})
    assert sha(path) == before
    with SweepStore.read(path) as store:  # a report reads it whatever the parameters
        assert store.count() == 1


def test_store_of_another_code_version_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    SweepStore.open(path, PARAMS).close()
    conn = sqlite3.connect(path)
    with conn:
        conn.execute(
            "UPDATE meta SET value = ? WHERE key = 'code_version'",
            (json.dumps({"ftrobot": "0.0.1", "algorithm": "1"}),),
        )
    conn.close()
    before = sha(path)
    with pytest.raises(StoreError, match="other code version"):
        SweepStore.open(path, PARAMS)
    assert sha(path) == before


def test_not_a_store(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="does not exist"):
        SweepStore.read(tmp_path / "missing.sqlite")
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"not a database" * 100)
    with pytest.raises(StoreError, match="not a readable SQLite"):
        SweepStore.open(junk, PARAMS)
    other = tmp_path / "other.sqlite"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE t (x)")
    conn.close()
    with pytest.raises(StoreError, match="not an ftrobot sweep store"):
        SweepStore.read(other)


def test_screen_then_full_measures_in_the_same_row(tmp_path: Path) -> None:
    """A screened design: added with its screen measures, later given its full ones (once)."""
    path = tmp_path / "s.sqlite"
    screen = {"V_6d": {"count": 3, "samples": 10}, "cost": {"cpu_seconds": 0.5, "seconds": 0.6}}
    full = {"V_6d": {"count": 30, "samples": 100}, "cost": {"cpu_seconds": 5.0, "seconds": 6.0}}
    with SweepStore.open(path, {**PARAMS, "measures": "full"}) as store:
        store.add({**row("1234567", 9.4), "screen": screen})
        store.add(row("7642315", 7.9))
        (d,) = [x for x in store.designs() if x["order"] == "1234567"]
        assert d["screen"] == screen and "measures" not in d
        assert store.set_measures({"order": "1234567", "measures": full, "seconds": 2.0}) == 1
        assert store.set_measures({"order": "1234567", "measures": {}, "seconds": 1.0}) == 0
        assert store.set_measures({"order": "2143567", "measures": full}) == 0  # not there
        (d,) = [x for x in store.designs() if x["order"] == "1234567"]
        assert d["measures"] == full and d["screen"] == screen
        assert store.count() == 2
    conn = sqlite3.connect(path)
    seconds = conn.execute("SELECT seconds FROM designs WHERE \"order\" = '1234567'").fetchone()
    conn.close()
    assert seconds[0] == pytest.approx(0.1 + 2.0)


def test_format_1_store_is_read_and_upgraded_on_resume(tmp_path: Path) -> None:
    """A store written before the screen column: reports read it untouched; resuming it with the
    same parameters adds the column and keeps every row."""
    path = tmp_path / "old.sqlite"
    conn = sqlite3.connect(path)
    conn.executescript(
        """
        CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
        CREATE TABLE designs ("order" TEXT PRIMARY KEY, seed INTEGER NOT NULL,
            k_design REAL NOT NULL, r_max_m REAL NOT NULL, r_best_sample_m REAL NOT NULL,
            dh TEXT NOT NULL, measures TEXT, seconds REAL, worker TEXT, finished_at REAL);
        """
    )
    meta = {"format": 1, "code_version": code_version(), "params": PARAMS}
    conn.executemany(
        "INSERT INTO meta VALUES (?, ?)", [(k, json.dumps(v)) for k, v in meta.items()]
    )
    conn.execute(
        "INSERT INTO designs VALUES ('1234567', 1, 0.5159, 9.4, 9.39, ?, NULL, 0.1, 'w', 0)",
        (json.dumps(DH),),
    )
    conn.commit()
    conn.close()
    before = sha(path)
    with SweepStore.read(path) as store:
        assert [d["order"] for d in store.designs()] == ["1234567"]
        assert "screen" not in store.designs()[0]
        with pytest.raises(StoreError, match="format 1"):
            store.add({**row("7642315", 7.9), "screen": {"x": 1}})
    assert sha(path) == before
    with SweepStore.open(path, PARAMS) as store:
        assert store.meta["format"] == 3
        store.add({**row("7642315", 7.9), "screen": {"x": 1}})
        assert [d.get("screen") for d in store.designs()] == [None, {"x": 1}]


def files_of(folder: Path) -> dict[str, str]:
    """Name -> SHA-256 of every file in ``folder``."""
    return {p.name: sha(p) for p in sorted(folder.iterdir())}


def test_a_refused_store_keeps_its_wal_uncheckpointed(tmp_path: Path) -> None:
    """A store left by a killed sweep (rows still in its -wal file) keeps every byte when refused.

    The copy is taken while the writer's connection is open, as a kill would leave it.
    """
    live = tmp_path / "live" / "s.sqlite"
    live.parent.mkdir()
    store = SweepStore.open(live, PARAMS)
    for order in ("1234567", "7654321", "7642315"):
        store.add(row(order, 9.0))
    killed = tmp_path / "killed"
    killed.mkdir()
    for suffix in ("", "-wal", "-shm"):
        (killed / f"s.sqlite{suffix}").write_bytes(Path(f"{live}{suffix}").read_bytes())
    store.close()
    path = killed / "s.sqlite"
    assert Path(f"{path}-wal").stat().st_size > 0  # the rows are in the WAL, not the file
    before = files_of(killed)
    with pytest.raises(StoreError, match="reach_samples: store 1000, now 2000"):
        SweepStore.open(path, {**PARAMS, "reach_samples": 2000})
    after = files_of(killed)
    assert (
        after["s.sqlite"] == before["s.sqlite"] and after["s.sqlite-wal"] == before["s.sqlite-wal"]
    )
    with SweepStore.read(path) as report:  # a report reads the WAL without checkpointing it
        assert report.count() == 3
    assert files_of(killed)["s.sqlite"] == before["s.sqlite"]
    with SweepStore.open(path, PARAMS) as resumed:  # the same parameters: resumed, rows all there
        assert resumed.orders() == {"1234567", "7654321", "7642315"}


def test_refusing_or_reading_a_closed_store_makes_no_file(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with SweepStore.open(path, PARAMS) as store:
        store.add(row("1234567", 9.4))
    before = files_of(tmp_path)
    assert list(before) == ["s.sqlite"]
    with pytest.raises(StoreError, match="other params"):
        SweepStore.open(path, {**PARAMS, "measures": "full"})
    with SweepStore.read(path) as store:
        assert store.count() == 1
    assert files_of(tmp_path) == before  # no -wal, -shm or journal left behind


def test_a_store_path_that_is_not_a_file(tmp_path: Path) -> None:
    (tmp_path / "dir.sqlite").mkdir()
    os.mkfifo(tmp_path / "fifo.sqlite")  # sqlite would block reading it
    for name, match in (("dir.sqlite", "is a directory"), ("fifo.sqlite", "not a regular file")):
        with pytest.raises(StoreError, match=match):
            SweepStore.open(tmp_path / name, PARAMS)
        with pytest.raises(StoreError, match=match):
            SweepStore.read(tmp_path / name)


def test_a_new_store_needs_its_folder_unless_it_is_the_default(tmp_path: Path) -> None:
    far = tmp_path / "no" / "such" / "s.sqlite"
    with pytest.raises(OutputPathError, match="does not exist; create it first"):
        SweepStore.open(far, PARAMS)
    assert not (tmp_path / "no").exists()
    SweepStore.open(far, PARAMS, make_parents=True).close()
    assert far.is_file()


def test_a_corrupt_row_is_one_store_error(tmp_path: Path) -> None:
    path = tmp_path / "s.sqlite"
    with SweepStore.open(path, PARAMS) as store:
        store.add(row("1234567", 9.4))
    conn = sqlite3.connect(path)
    with conn:
        conn.execute("UPDATE designs SET dh = '{oops'")
    conn.close()
    with SweepStore.read(path) as store, pytest.raises(StoreError, match="corrupt row for order"):
        store.designs()


def test_gc_paused_restores_the_collector_as_it_was() -> None:
    """Off inside the block, back on after it (also after an error), and left off if it was."""
    import gc

    from ftrobot.sweep.store import gc_paused

    assert gc.isenabled()
    with pytest.raises(RuntimeError), gc_paused():
        assert not gc.isenabled()
        raise RuntimeError("inside")
    assert gc.isenabled()
    gc.disable()
    try:
        with gc_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()
