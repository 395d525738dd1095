"""The SQLite store of a sweep: one row per design, refusal of other parameters."""

from __future__ import annotations

import hashlib
import json
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from ftrobot.exceptions import StoreError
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
    assert [d["order"] for d in designs] == ["1234567", "7642315"]  # lexicographic
    assert designs[1]["r_max_m"] == 7.9
    assert designs[0]["dh"] == DH
    assert "measures" not in designs[0]  # rmax sweeps have none
    assert set(designs[0]) == {"order", "seed", "k_design", "r_max_m", "r_best_sample_m", "dh"}
    conn = sqlite3.connect(path)
    assert conn.execute("SELECT COUNT(*) FROM designs").fetchone()[0] == 2
    conn.close()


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
