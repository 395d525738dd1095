"""Archiving a sweep store as compressed parts and restoring it bit for bit."""

from __future__ import annotations

import hashlib
import json
import lzma
import sqlite3
from pathlib import Path
from typing import Any

import pytest

from ftrobot.cli import main
from ftrobot.exceptions import FileFormatError, OutputPathError
from ftrobot.sweep.archive import parts, restore, write_part
from ftrobot.sweep.store import SweepStore

from conftest import as_format_2_store

PARAMS = {"jacobian_sha256": "cd" * 32, "measures": "full", "reach_samples": 1000, "k_min": [0.2]}
DH = [{"alpha_deg": -98.0, "a_m": 0.17000000000000001, "d_m": 1e-17, "theta_deg": 0.1 + 0.2}]


def _row(order: str, r_max: float) -> dict[str, Any]:
    return {
        "order": order, "seed": 2**62 + int(order), "k_design": 0.515900000000001,
        "r_max_m": r_max, "r_best_sample_m": r_max / 3.0, "dh": DH, "measures": None,
        "screen": {"V_6d": {"count": 3, "samples": 10, "percent": 1 / 3}, "x": [None, 1e-300]},
        "seconds": 0.1, "worker": "w:1",
    }  # fmt: skip


def _table(path: Path) -> list[tuple[Any, ...]]:
    conn = sqlite3.connect(path)
    try:
        meta = sorted(conn.execute("SELECT * FROM meta").fetchall())
        return meta + conn.execute('SELECT * FROM designs ORDER BY "order"').fetchall()
    finally:
        conn.close()


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_parts_hold_what_changed_and_restore_bit_for_bit(tmp_path: Path) -> None:
    src, folder = tmp_path / "s.sqlite", tmp_path / "archive"
    with SweepStore.open(src, PARAMS) as s:
        s.add(_row("1234567", 9.407512345678901))
        s.add(_row("7654321", 7.1))
        first = write_part(s, folder)
        assert first is not None and first.name == "part-001.jsonl.xz"
        assert write_part(s, folder) is None  # nothing new
        s.set_measures({"order": "7654321", "measures": {"V_6d": {"count": 30}}, "seconds": 2.0})
        s.add(_row("2134567", 8.0))
        second = write_part(s, folder)
        assert second is not None and second.name == "part-002.jsonl.xz"
    assert parts(folder) == [first, second]
    head, *rows = lzma.decompress(second.read_bytes()).decode().splitlines()
    assert json.loads(head)["archive"] == 1
    assert sorted(json.loads(r)["order"] for r in rows) == ["2134567", "7654321"]
    before = _sha(first)
    restored = tmp_path / "r.sqlite"
    assert restore(folder, restored) == 3
    assert _table(restored) == _table(src)  # every column of every row, the text of the JSON
    with SweepStore.read(restored) as r, SweepStore.read(src) as s:
        assert r.designs() == s.designs() and r.meta == s.meta
        assert write_part(r, folder) is None  # the restored store is what the parts hold
    with SweepStore.open(restored, PARAMS) as r:  # it resumes like the original
        assert r.add(_row("3124567", 6.0)) == 1
    assert _sha(first) == before


def test_restore_never_overwrites_and_leaves_nothing_on_failure(tmp_path: Path) -> None:
    src, folder = tmp_path / "s.sqlite", tmp_path / "archive"
    with SweepStore.open(src, PARAMS) as s:
        s.add(_row("1234567", 9.4))
        write_part(s, folder)
    before = _sha(src)
    with pytest.raises(OutputPathError, match="exists"):
        restore(folder, src)
    assert _sha(src) == before
    with pytest.raises(FileFormatError, match="no part"):
        restore(tmp_path / "empty", tmp_path / "new.sqlite")
    (folder / "part-002.jsonl.xz").write_bytes(b"not lzma")
    with pytest.raises(FileFormatError, match="not a sweep archive part"):
        restore(folder, tmp_path / "new.sqlite")
    assert not (tmp_path / "new.sqlite").exists()
    assert not list(tmp_path.glob(".new.sqlite*"))  # no temporary file left


def test_parts_of_another_store_are_refused(tmp_path: Path) -> None:
    folder = tmp_path / "archive"
    with SweepStore.open(tmp_path / "a.sqlite", PARAMS) as a:
        a.add(_row("1234567", 9.4))
        write_part(a, folder)
    with SweepStore.open(tmp_path / "b.sqlite", {**PARAMS, "reach_samples": 2000}) as b:
        b.add(_row("1234567", 9.4))
        with pytest.raises(FileFormatError, match="another store's parts"):
            write_part(b, folder)
    assert len(parts(folder)) == 1


def test_cli_archive_and_restore(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    src, folder, new = tmp_path / "s.sqlite", tmp_path / "archive", tmp_path / "n.sqlite"
    with SweepStore.open(src, {**PARAMS, "measures": "rmax", "k_min": []}) as s:
        s.add({**_row("1234567", 9.4), "screen": None})
    assert main(["sweep", "--report", str(src), "--archive", str(folder)]) == 0
    assert "part-001.jsonl.xz" in capsys.readouterr().out
    assert main(["sweep", "--restore", str(folder), "--store", str(new)]) == 0
    assert "restored 1 designs" in capsys.readouterr().out
    assert _table(new) == _table(src)
    for argv in (
        ["sweep", "--restore", str(folder), "--store", str(new)],  # exists
        ["sweep", "--archive", str(folder)],  # without --report
        ["sweep", "--restore", str(tmp_path / "none"), "--store", str(tmp_path / "x.sqlite")],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("ftrobot") and len(err.splitlines()) == 1


@pytest.mark.parametrize(
    ("name", "jacobian"),
    [
        ("ranking_paper", None),
        ("named_paper", None),
        ("ranking_optimized", "docs/data/jacobian_optimized.csv"),
    ],
)
def test_the_committed_archives_restore_into_stores_of_the_documented_rankings(
    name: str, jacobian: str | None, tmp_path: Path
) -> None:
    """The archives in docs/data restore; their rows are their Jacobian's designs (Eq. (6),
    or the committed optimised one), each with its own seed and DH table, at the parameters
    of the documented ranking command."""
    from ftrobot import PAPER_JACOBIAN
    from ftrobot.design.synthesis import synthesize
    from ftrobot.jacobian.files import load_jacobian
    from ftrobot.sweep.run import design_seed, jacobian_digest, params_from_json, same_dh

    from conftest import REPO

    folder = REPO / "docs" / "data" / "stores" / name
    jac = PAPER_JACOBIAN if jacobian is None else load_jacobian(REPO / jacobian)
    store = tmp_path / f"{name}.sqlite"
    count = restore(folder, store)
    with SweepStore.read(store) as s:
        params = params_from_json(s.params)
    # the columns checked, read straight from the table: decoding every row's measures and
    # screens (s.designs()) was a fifth of the test's time, and none of them is checked here
    conn = sqlite3.connect(store)
    try:
        rows = conn.execute('SELECT "order", seed, dh FROM designs ORDER BY "order"').fetchall()
    finally:
        conn.close()
    designs = [{"order": o, "seed": seed, "dh": dh} for o, seed, dh in rows]
    assert count == len(designs) >= 2
    assert params.jacobian_sha256 == jacobian_digest(jac)
    assert (params.samples, params.screen_samples, params.refine_samples) == (20000, 1000, (4000,))
    assert params.failure_method == "loops" and params.self_motion
    for d in designs[:: max(1, len(designs) // 20)]:
        assert d["seed"] == design_seed(params.base_seed, [int(c) for c in d["order"]])
        here = synthesize(jac, d["order"]).dh.to_json_rows()
        # equal on the machine that ran the ranking; on a CPU whose BLAS kernels round
        # otherwise, the synthesis differs in the last bits only (the check design --best makes)
        assert same_dh(json.loads(d["dh"]), here)


def test_a_store_upgraded_while_archived_keeps_one_archive(tmp_path: Path) -> None:
    """A format-2 store archived, then resumed (it gains the refine column) and refined: the
    next part holds the changed row only, under the new meta, and the restore is the
    upgraded store bit for bit."""
    src, folder = tmp_path / "s.sqlite", tmp_path / "archive"
    with SweepStore.open(src, PARAMS) as s:
        s.add(_row("1234567", 9.4))
        s.add(_row("7654321", 7.1))
    as_format_2_store(src)
    with SweepStore.read(src) as s:
        write_part(s, folder)
    with SweepStore.open(src, PARAMS) as s:  # resumed: upgraded to format 3
        assert s.meta["format"] == 3
        s.add_refine({"order": "7654321", "level": 0, "refine": {"r": 1}})
        second = write_part(s, folder)
    assert second is not None
    head, *rows = lzma.decompress(second.read_bytes()).decode().splitlines()
    assert json.loads(head)["meta"]["format"] == 3
    assert [json.loads(r)["order"] for r in rows] == ["7654321"]
    restored = tmp_path / "r.sqlite"
    restore(folder, restored)
    assert _table(restored) == _table(src)
    with SweepStore.read(restored) as r:
        assert r.meta["format"] == 3 and write_part(r, folder) is None
