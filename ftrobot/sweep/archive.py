"""A sweep store as compressed text parts that a repository can keep, and back.

A ranking of 5040 designs takes many hours; a machine that is wiped between
sessions keeps only what is committed. A SQLite store is a binary file that
changes everywhere as it grows, so the store is archived instead as **parts**
in a folder: ``part-001.jsonl.xz``, ``part-002.jsonl.xz``, ... Each part is
LZMA-compressed JSON lines, the first the store's ``meta`` and then one line
per design row (every column, in lexicographic order of the orders). A new
part (:func:`write_part`) holds only the rows that are new or changed since
the parts already in the folder, so a part, once written, never changes and
the folder grows by what the sweep computed since. A row's line holds its
non-NULL columns; the parts of one sweep may differ in the store format (an
older store gains columns when it is resumed), and the last part's meta is
the restored store's.

:func:`restore` reads every part in order (a later line for an order replaces
an earlier one) into a new store, which resumes like the original: its
designs, meta and every number are the original's bit for bit (JSON floats
round-trip exactly), and archiving the restored store again writes nothing.

Files are written atomically (a temporary file, then a rename); a part never
overwrites another and a restore never overwrites a store.
"""

from __future__ import annotations

import json
import lzma
import os
import re
import sqlite3
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ftrobot.exceptions import FileFormatError, OutputPathError, StoreError
from ftrobot.files import atomic_write_bytes
from ftrobot.sweep.store import SweepStore, gc_paused

#: Format of the parts (the ``archive`` key of the first line).
ARCHIVE_FORMAT = 1
_PART = re.compile(r"^part-(\d{3,})\.jsonl\.xz$")


def parts(folder: str | Path) -> list[Path]:
    """The parts of an archive folder, in order (empty if the folder has none).

    Raises:
        FileFormatError: ``folder`` exists and is not a folder.
    """
    p = Path(folder)
    if not p.exists():
        return []
    if not p.is_dir():
        raise FileFormatError(f"archive {p} is not a folder; give the folder of part-*.jsonl.xz")
    return sorted((q for q in p.iterdir() if _PART.match(q.name)), key=_number)


def _number(part: Path) -> int:
    """The number of a part: 3 for ``part-003.jsonl.xz``."""
    m = _PART.match(part.name)
    assert m is not None
    return int(m.group(1))


def _line(data: Any) -> str:
    return json.dumps(data, separators=(",", ":"))  # key order kept: the stored text is rebuilt


def _row_line(row: dict[str, Any]) -> str:
    """A row's line: its non-NULL columns (a missing column restores as NULL), so that a
    row reads the same before and after its store gained a column."""
    return _line({k: v for k, v in row.items() if v is not None})


def same_sweep(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two stores' meta are of one sweep: equal but for the store format (an
    older store gains columns when it is resumed, :func:`ftrobot.sweep.store._upgrade`)."""
    return {**a, "format": None} == {**b, "format": None}


def read_part(path: Path) -> tuple[dict[str, Any], dict[str, str]]:
    """``(meta, order -> row line)`` of one part (the lines as :func:`_row_line` has them).

    Raises:
        FileFormatError: Not an LZMA file of the archive's JSON lines.
    """
    meta, rows = _read_rows(path)
    return meta, {o: _row_line(r) for o, r in rows.items()}


def _read_rows(path: Path) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """``(meta, order -> row)`` of one part, each row its line parsed (once: a restore
    encodes its columns for the store from it, :func:`write_part` its line to compare).

    Raises:
        FileFormatError: Not an LZMA file of the archive's JSON lines.
    """
    try:
        text = lzma.decompress(path.read_bytes()).decode("utf-8")
        lines = text.splitlines()
        head = json.loads(lines[0]) if lines else None
        if not isinstance(head, dict) or head.get("archive") != ARCHIVE_FORMAT:
            raise ValueError(f"the first line is not an archive header of format {ARCHIVE_FORMAT}")
        rows: dict[str, dict[str, Any]] = {str(r["order"]): r for r in map(json.loads, lines[1:])}
    except (OSError, lzma.LZMAError, UnicodeDecodeError, ValueError, KeyError, TypeError) as e:
        raise FileFormatError(f"{path} is not a sweep archive part ({e})") from e
    return dict(head["meta"]), rows


def _read_all(paths: Iterable[Path]) -> tuple[dict[str, Any] | None, dict[str, dict[str, Any]]]:
    """The meta of the last part (its store's format is the newest) and every row, parsed."""
    meta: dict[str, Any] | None = None
    rows: dict[str, dict[str, Any]] = {}
    for path in paths:
        m, r = _read_rows(path)
        if meta is not None and not same_sweep(m, meta):
            raise FileFormatError(
                f"{path} was archived from another sweep than the parts before it (other "
                "parameters or code version); keep one store's parts per folder"
            )
        meta = m
        rows.update(r)
    return meta, rows


def write_part(store: SweepStore, folder: str | Path) -> Path | None:
    """Archive the rows of ``store`` not yet in ``folder``'s parts as its next part.

    Args:
        store: An open store (read-only is enough).
        folder: The archive folder (made if missing; its parent must exist).

    Returns:
        The part written, or ``None`` when every row is already archived.

    Raises:
        FileFormatError: A part is unreadable, or the folder's parts come from
            a store with other meta (another sweep).
        OutputPathError: The folder cannot be made or written.
    """
    out = Path(folder)
    existing = parts(out)
    with gc_paused():
        meta, archived = _read_all(existing)
        if meta is not None and not same_sweep(meta, store.meta):
            raise FileFormatError(
                f"archive {out} holds another store's parts (other parameters or code version); "
                "archive this store into another folder"
            )
        have = {o: _row_line(r) for o, r in archived.items()}
        del archived
        lines = [(str(r["order"]), _row_line(r)) for r in store.rows()]
    new = [line for o, line in lines if have.get(o) != line]
    if not new and (meta is None or meta == store.meta):
        return None
    if not out.exists():
        try:
            out.mkdir()
        except OSError as e:
            raise OutputPathError(out, f"cannot make archive folder {out}: {e.strerror}") from e
    number = _number(existing[-1]) + 1 if existing else 1
    path = out / f"part-{number:03d}.jsonl.xz"
    head = _line({"archive": ARCHIVE_FORMAT, "meta": store.meta})
    text = "\n".join([head, *new]) + "\n"
    atomic_write_bytes(path, lzma.compress(text.encode("utf-8"), preset=9))
    return path


def restore(folder: str | Path, store_path: str | Path) -> int:
    """Build a new store at ``store_path`` from the parts in ``folder``; the design count.

    The store is written to a temporary file and renamed into place, so an
    interrupted restore leaves nothing behind.

    Raises:
        FileFormatError: The folder has no parts, or an unreadable one.
        OutputPathError: ``store_path`` exists (a restore never overwrites a store).
        StoreError: The rows do not fit the store's schema.
    """
    from ftrobot.files import check_output_file

    target = Path(store_path)
    if target.exists() or target.is_symlink():
        raise OutputPathError(
            target, f"{target} exists; restore into a new store path (nothing is overwritten)"
        )
    check_output_file(target)
    found = parts(folder)
    if not found:
        raise FileFormatError(f"archive {folder} has no part-*.jsonl.xz to restore")
    with gc_paused():
        meta, rows = _read_all(found)
        assert meta is not None
        _create(target, folder, meta, [rows[o] for o in sorted(rows)])
    return len(rows)


def _create(
    target: Path, folder: str | Path, meta: dict[str, Any], rows: list[dict[str, Any]]
) -> None:
    """The store of ``meta`` and ``rows`` at ``target``, written beside it and renamed there."""
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        SweepStore.create_from(Path(tmp), meta, rows)
        os.replace(tmp, target)
    except (sqlite3.Error, KeyError, TypeError) as e:
        raise StoreError(f"cannot restore {folder} into {target}: {e}") from e
    finally:
        for leftover in (tmp, f"{tmp}-wal", f"{tmp}-shm"):
            if os.path.exists(leftover):
                os.unlink(leftover)
