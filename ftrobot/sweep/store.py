"""The SQLite result store of a sweep: one row per design, committed as it arrives.

Schema (``FORMAT`` 3)::

    meta(key TEXT PRIMARY KEY, value TEXT)        -- JSON values
        format        1
        code_version  {"ftrobot": __version__, "algorithm": ALGORITHM_VERSION}
        params        SweepParams.to_json(): jacobian digest, measures, samples,
                      reach samples, ascent starts, base seed, thresholds, restarts
    designs(order TEXT PRIMARY KEY,               -- "7642315"
            seed INTEGER, k_design REAL, r_max_m REAL, r_best_sample_m REAL,
            dh TEXT,                              -- JSON DH rows
            measures TEXT,                        -- JSON, NULL for rmax sweeps and
                                                  -- for screened designs not (yet) measured
            seconds REAL, worker TEXT, finished_at REAL,
            screen TEXT,                          -- JSON screen measures, NULL without a screen
            refine TEXT)                          -- JSON list of the refining stages' measures
                                                  -- (screen measures at each refine count
                                                  -- reached), NULL before the first

The database is in WAL mode and every design is its own transaction, so a
killed client or worker loses at most the designs still in flight. A screened
design is added with its screen measures and later gets its full measures in
the same row (:meth:`SweepStore.set_measures`, again one transaction). A store
is checked before anything is written to it, on a read-only connection: one
made with other parameters or another code version is refused with
:class:`~ftrobot.exceptions.StoreError`, naming what differs, and left byte
for byte as it was (its WAL is not checkpointed). Reports read it read-only.
A store of format 1 or 2 (no ``screen`` or ``refine`` column) is read as it
is; reopened with the same parameters to be resumed, it gains the columns.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import sqlite3
import stat
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from ftrobot.exceptions import StoreError
from ftrobot.files import check_output_file
from ftrobot.workspace.run_store import param_differences

FORMAT = 3

#: Formats this code reads (1: before the screen column, 2: before the refine column).
READABLE_FORMATS = (1, 2, 3)

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS designs (
    "order" TEXT PRIMARY KEY,
    seed INTEGER NOT NULL,
    k_design REAL NOT NULL,
    r_max_m REAL NOT NULL,
    r_best_sample_m REAL NOT NULL,
    dh TEXT NOT NULL,
    measures TEXT,
    seconds REAL,
    worker TEXT,
    finished_at REAL,
    screen TEXT,
    refine TEXT
);
"""

_COLUMNS = (
    "order", "seed", "k_design", "r_max_m", "r_best_sample_m", "dh", "measures", "screen", "refine",
)  # fmt: skip
#: Columns added after format 1, with the format that added each.
_ADDED = (("screen", 2), ("refine", 3))


def code_version() -> dict[str, str]:
    """The versions whose numbers a store holds."""
    from ftrobot import __version__
    from ftrobot.workspace.analysis import ALGORITHM_VERSION

    return {"ftrobot": __version__, "algorithm": ALGORITHM_VERSION}


def _connect(path: Path) -> sqlite3.Connection:
    try:
        conn = sqlite3.connect(str(path), timeout=30.0, isolation_level=None)
    except sqlite3.Error as e:
        raise StoreError(f"cannot open sweep store {path}: {e}") from e
    return conn


def _connect_read_only(path: Path) -> sqlite3.Connection:
    """A connection that cannot change the file: no write, no WAL checkpoint.

    Without a ``-wal`` file the store is complete in its main file and is
    opened ``immutable`` (no lock or ``-shm`` file is made either); with one,
    read-only, which reads the WAL but never checkpoints it into the file.
    """
    wal = Path(f"{path}-wal")
    query = "mode=ro" if wal.exists() and wal.stat().st_size > 0 else "mode=ro&immutable=1"
    try:
        return sqlite3.connect(
            f"{path.resolve().as_uri()}?{query}", timeout=30.0, isolation_level=None, uri=True
        )
    except sqlite3.Error as e:
        raise StoreError(f"cannot open sweep store {path}: {e}") from e


def _check_file(path: Path) -> None:
    """Refuse a store path that is not a regular file (reading a FIFO would block)."""
    try:
        mode = os.stat(path).st_mode
    except OSError as e:
        raise StoreError(f"cannot open sweep store {path}: {e.strerror or e}") from e
    if stat.S_ISDIR(mode):
        raise StoreError(f"sweep store {path} is a directory; give the path of a .sqlite file")
    if not stat.S_ISREG(mode):
        raise StoreError(
            f"sweep store {path} is not a regular file; give the path of a .sqlite file"
        )


def _read_meta(conn: sqlite3.Connection, path: Path) -> dict[str, Any]:
    try:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not {"meta", "designs"} <= tables:
            raise StoreError(
                f"{path} is not an ftrobot sweep store (no meta/designs tables); "
                "use another --store path"
            )
        meta = {k: json.loads(v) for k, v in conn.execute("SELECT key, value FROM meta")}
    except sqlite3.DatabaseError as e:
        raise StoreError(f"{path} is not a readable SQLite sweep store ({e})") from e
    except json.JSONDecodeError as e:
        raise StoreError(f"sweep store {path} has a corrupt meta table ({e})") from e
    if meta.get("format") not in READABLE_FORMATS:
        raise StoreError(
            f"sweep store {path} has format {meta.get('format')!r}, not one of "
            f"{', '.join(map(str, READABLE_FORMATS))}; use another --store path"
        )
    return meta


def _upgrade(conn: sqlite3.Connection, path: Path, meta: dict[str, Any]) -> dict[str, Any]:
    """Give an older store the columns it lacks (one transaction); the new meta."""
    if meta.get("format") == FORMAT:
        return meta
    try:
        conn.execute("BEGIN IMMEDIATE")
        for column, since in _ADDED:
            if int(meta.get("format") or 1) < since:
                conn.execute(f"ALTER TABLE designs ADD COLUMN {column} TEXT")
        conn.execute("UPDATE meta SET value = ? WHERE key = 'format'", (json.dumps(FORMAT),))
        conn.execute("COMMIT")
    except sqlite3.Error as e:
        conn.execute("ROLLBACK")
        raise StoreError(f"cannot upgrade sweep store {path} to format {FORMAT}: {e}") from e
    return {**meta, "format": FORMAT}


def _store_files(p: Path) -> list[Path]:
    """The store's file and SQLite's files beside it (``-wal``, ``-shm``, ``-journal``)."""
    return [p, *(p.with_name(p.name + suffix) for suffix in ("-wal", "-shm", "-journal"))]


def _never_created(p: Path) -> bool:
    """A regular, empty file with no write-ahead log: a store whose creation never began.

    SQLite itself reads a 0-byte file as an empty database; an older ftrobot
    that ran out of disk while making its store left one. It holds nothing, so
    it is made a store in place instead of being refused as another program's.
    """
    try:
        st = p.stat()
        wal = p.with_name(p.name + "-wal")
        logged = wal.exists() and wal.stat().st_size > 0
        return stat.S_ISREG(st.st_mode) and st.st_size == 0 and not logged
    except OSError:
        return False


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off in the block (and back on after, if it was on).

    A store's rows are thousands of parsed JSON objects held at once, and none
    holds a cycle; the collections that their containers, and everything made
    while they are held, set off would walk all of them again and again: a
    third of a restore's time, and 6-7 s against 4 s for ``ftrobot sweep
    --report`` of the 5040 designs of the paper's ranking.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


class SweepStore:
    """An open sweep store.

    Use :meth:`open` (create or resume, checking the parameters) or
    :meth:`read` (an existing store, any parameters, for reports).
    """

    def __init__(self, path: Path, conn: sqlite3.Connection, meta: dict[str, Any]) -> None:
        self.path = path
        self._conn = conn
        self.meta = meta

    @staticmethod
    def open(path: str | Path, params: dict[str, Any], *, make_parents: bool = False) -> SweepStore:
        """Create the store, or reopen it if it was made with the same parameters and code.

        An existing store is checked on a read-only connection first, so that
        a refused store keeps its bytes (its WAL is not checkpointed).

        Args:
            path: The ``.sqlite`` file.
            params: The sweep's parameters (:meth:`~ftrobot.sweep.run.SweepParams.to_json`).
            make_parents: Make a missing parent folder (only for the command's
                own default, ``results/sweep.sqlite``); otherwise it is an error.

        Raises:
            StoreError: Not a sweep store, corrupt, or other parameters/code
                version (the message names what differs).
            OutputPathError: A new store's folder does not exist.
        """
        p = Path(path)
        wanted = {"format": FORMAT, "code_version": code_version(), "params": params}
        wanted = json.loads(json.dumps(wanted))
        if (p.exists() or p.is_symlink()) and not _never_created(p):
            _check_file(p)
            check = _connect_read_only(p)
            try:
                meta = _read_meta(check, p)
            finally:
                check.close()
            for key in ("code_version", "params"):
                if meta.get(key) != wanted[key]:
                    diff = param_differences(meta.get(key) or {}, wanted[key])
                    raise StoreError(
                        f"sweep store {p} was made with other {key.replace('_', ' ')} "
                        f"({diff}); use another --store path or the same options"
                    )
            conn = _connect(p)
            try:
                meta = _read_meta(conn, p)
                conn.execute("PRAGMA journal_mode=WAL")
                meta = _upgrade(conn, p, meta)
            except BaseException:
                conn.close()
                raise
            return SweepStore(p, conn, meta)
        check_output_file(p, make_parents=make_parents)
        existed = {f for f in _store_files(p) if f.exists()}
        new: sqlite3.Connection | None = None
        try:
            new = _connect(p)
            new.execute("PRAGMA journal_mode=WAL")
            new.execute("BEGIN IMMEDIATE")
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    new.execute(statement)
            for key, value in wanted.items():
                new.execute(
                    "INSERT OR IGNORE INTO meta (key, value) VALUES (?, ?)",
                    (key, json.dumps(value, sort_keys=True)),
                )
            new.execute("COMMIT")
            return SweepStore(p, new, _read_meta(new, p))
        except (sqlite3.Error, OSError, StoreError) as e:
            # A store that could not be made (a full disk, say) leaves no file behind
            # that the next run would take for another program's.
            if new is not None:
                new.close()
            for f in _store_files(p):
                if f not in existed:
                    with contextlib.suppress(OSError):
                        f.unlink()
            if isinstance(e, StoreError):
                raise
            raise StoreError(
                f"cannot create sweep store {p}: {e}; check the folder's free space and "
                "permissions (nothing was left behind)"
            ) from e

    @staticmethod
    def create_from(path: Path, meta: dict[str, Any], rows: list[dict[str, Any]]) -> None:
        """Write a complete store at ``path`` (which must be new) with ``meta`` and ``rows``.

        For :func:`ftrobot.sweep.archive.restore`: the schema is that of the
        meta's format (the columns of later formats left out), the meta is
        stored as given and each row has every column of :meth:`rows`. One
        transaction, in rollback-journal mode, so the file alone is the store.
        """
        fmt = int(meta.get("format") or 1)
        if fmt not in READABLE_FORMATS:
            raise StoreError(f"cannot restore a store of format {fmt!r}")
        schema = _SCHEMA
        for column, since in _ADDED:
            if fmt < since:
                schema = schema.replace(f",\n    {column} TEXT", "")
        conn = sqlite3.connect(str(path), isolation_level=None)
        try:
            conn.execute("BEGIN IMMEDIATE")
            for statement in schema.split(";"):
                if statement.strip():
                    conn.execute(statement)
            conn.executemany(
                "INSERT INTO meta (key, value) VALUES (?, ?)",
                [(k, json.dumps(v, sort_keys=True)) for k, v in meta.items()],
            )
            names = [r[1] for r in conn.execute("PRAGMA table_info(designs)")]
            cols = ", ".join(f'"{c}"' for c in names)
            marks = ", ".join("?" * len(names))
            conn.executemany(
                f"INSERT INTO designs ({cols}) VALUES ({marks})",
                [tuple(_encode(c, r.get(c)) for c in names) for r in rows],
            )
            conn.execute("COMMIT")
        finally:
            conn.close()

    @staticmethod
    def read(path: str | Path) -> SweepStore:
        """Open an existing store for reading, whatever its parameters (read-only: no byte changes).

        Raises:
            StoreError: Missing, not a sweep store, or corrupt.
        """
        p = Path(path)
        if not p.exists():
            raise StoreError(f"sweep store {p} does not exist")
        _check_file(p)
        conn = _connect_read_only(p)
        try:
            meta = _read_meta(conn, p)
        except BaseException:
            conn.close()
            raise
        return SweepStore(p, conn, meta)

    def close(self) -> None:
        """Close the connection."""
        self._conn.close()

    def __enter__(self) -> SweepStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def params(self) -> dict[str, Any]:
        """The stored sweep parameters."""
        return dict(self.meta.get("params") or {})

    def _query(self, sql: str, args: Sequence[Any] = ()) -> list[Any]:
        try:
            return self._conn.execute(sql, args).fetchall()
        except sqlite3.DatabaseError as e:
            raise StoreError(f"sweep store {self.path} cannot be read ({e})") from e

    def orders(self) -> set[str]:
        """Orders already in the store."""
        return {r[0] for r in self._query('SELECT "order" FROM designs')}

    def r_max_by_order(self) -> dict[str, float]:
        """Each stored design's R_max [m], by order (no JSON column is read)."""
        return {r[0]: r[1] for r in self._query('SELECT "order", r_max_m FROM designs')}

    def count(self) -> int:
        """Number of designs in the store."""
        return int(self._query("SELECT COUNT(*) FROM designs")[0][0])

    def add(self, row: dict[str, Any]) -> int:
        """Commit one design in its own transaction; 1 if new, 0 if already there."""
        values: tuple[Any, ...] = (
            row["order"],
            int(row["seed"]),
            float(row["k_design"]),
            float(row["r_max_m"]),
            float(row["r_best_sample_m"]),
            json.dumps(row["dh"]),
            _json_or_null(row.get("measures")),
            row.get("seconds"),
            row.get("worker"),
            time.time(),
        )
        columns = '"order", seed, k_design, r_max_m, r_best_sample_m, dh, measures, '
        columns += "seconds, worker, finished_at"
        if row.get("screen") is not None:
            self._require_column("screen")
            values += (json.dumps(row["screen"]),)
            columns += ", screen"
        marks = ", ".join("?" * len(values))
        try:  # one statement in autocommit mode: its own transaction
            cur = self._conn.execute(
                f"INSERT OR IGNORE INTO designs ({columns}) VALUES ({marks})", values
            )
        except sqlite3.Error as e:
            raise StoreError(f"cannot write to sweep store {self.path}: {e}") from e
        return int(cur.rowcount)

    def set_measures(self, row: dict[str, Any]) -> int:
        """Commit the full measures of a design already in the store (one transaction).

        Args:
            row: ``order``, ``measures`` and ``seconds`` (added to the row's), ``worker``.

        Returns:
            1 if the row got its measures, 0 if it had them already or is absent.
        """
        try:
            cur = self._conn.execute(
                "UPDATE designs SET measures = ?, seconds = COALESCE(seconds, 0) + ?, "
                'worker = ?, finished_at = ? WHERE "order" = ? AND measures IS NULL',
                (
                    json.dumps(row["measures"]),
                    float(row.get("seconds") or 0.0),
                    row.get("worker"),
                    time.time(),
                    row["order"],
                ),
            )
        except sqlite3.Error as e:
            raise StoreError(f"cannot write to sweep store {self.path}: {e}") from e
        return int(cur.rowcount)

    def add_refine(self, row: dict[str, Any]) -> int:
        """Commit one refining stage's measures of a screened design (one transaction).

        Args:
            row: ``order``, ``level`` (0 for the first refining stage), ``refine``
                (the measures), ``seconds`` (added to the row's) and ``worker``.

        Returns:
            1 if the row got them, 0 if it is absent, has full measures or has
            not exactly ``level`` refining stages already (a repeat is a no-op).
        """
        self._require_column("refine")
        level = int(row["level"])
        try:
            self._conn.execute("BEGIN IMMEDIATE")
            got = self._conn.execute(
                'SELECT refine FROM designs WHERE "order" = ? AND measures IS NULL '
                "AND screen IS NOT NULL",
                (row["order"],),
            ).fetchone()
            done = json.loads(got[0]) if got is not None and got[0] is not None else []
            if got is None or len(done) != level:
                self._conn.execute("ROLLBACK")
                return 0
            self._conn.execute(
                "UPDATE designs SET refine = ?, seconds = COALESCE(seconds, 0) + ?, "
                'worker = ?, finished_at = ? WHERE "order" = ?',
                (
                    json.dumps([*done, row["refine"]]),
                    float(row.get("seconds") or 0.0),
                    row.get("worker"),
                    time.time(),
                    row["order"],
                ),
            )
            self._conn.execute("COMMIT")
        except sqlite3.Error as e:
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")
            raise StoreError(f"cannot write to sweep store {self.path}: {e}") from e
        return 1

    def _columns(self) -> list[str]:
        """The designs table's columns, in their order."""
        return [r[1] for r in self._conn.execute("PRAGMA table_info(designs)")]

    def _require_column(self, column: str) -> None:
        if column not in self._columns():
            raise StoreError(
                f"sweep store {self.path} has format {self.meta.get('format')} (no {column} "
                "column); open it with SweepStore.open to upgrade it"
            )

    def rows(self, orders: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Every row with every column (JSON columns decoded, NULL as ``None``), by order.

        Args:
            orders: Only the rows of these orders (those in the store), if given.
        """
        names = self._columns()
        cols = ", ".join(f'"{c}"' for c in names)
        out = []
        if orders is None:
            found = self._query(f'SELECT {cols} FROM designs ORDER BY "order"')
        else:
            wanted = sorted({str(o) for o in orders})
            found = []
            for i in range(0, len(wanted), 500):  # SQLite's limit on bound parameters
                chunk = wanted[i : i + 500]
                marks = ", ".join("?" * len(chunk))
                found += self._query(
                    f'SELECT {cols} FROM designs WHERE "order" IN ({marks}) ORDER BY "order"',
                    chunk,
                )
        for r in found:
            item = dict(zip(names, r, strict=True))
            for key in _JSON_COLUMNS:
                if item.get(key) is not None:
                    try:
                        item[key] = json.loads(item[key])
                    except (TypeError, ValueError, RecursionError) as e:
                        raise StoreError(
                            f"sweep store {self.path} has a corrupt row for order "
                            f"{item['order']!r} ({type(e).__name__}); use another --store path"
                        ) from e
            out.append(item)
        return out

    def designs(self, orders: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Every design in lexicographic order, in the stable JSON form.

        ``measures``, ``screen`` and ``refine`` are present only where the row has them.

        Args:
            orders: Only the designs of these orders (those in the store), if given.
        """
        out = []
        for row in self.rows(orders):
            item = {c: row[c] for c in _COLUMNS if c in row}
            for key in ("measures", "screen", "refine"):
                if item.get(key) is None:
                    item.pop(key, None)
            out.append(item)
        return out


#: Columns that hold JSON text.
_JSON_COLUMNS = ("dh", "measures", "screen", "refine")


def _encode(column: str, value: Any) -> Any:
    """A :meth:`SweepStore.rows` value as stored: JSON text for the JSON columns."""
    if column in _JSON_COLUMNS and value is not None:
        return json.dumps(value)
    return value


def _json_or_null(value: Any) -> str | None:
    return None if value is None else json.dumps(value)
