"""The SQLite result store of a sweep: one row per design, committed as it arrives.

Schema (``FORMAT`` 1)::

    meta(key TEXT PRIMARY KEY, value TEXT)        -- JSON values
        format        1
        code_version  {"ftrobot": __version__, "algorithm": ALGORITHM_VERSION}
        params        SweepParams.to_json(): jacobian digest, measures, samples,
                      reach samples, ascent starts, base seed, thresholds, restarts
    designs(order TEXT PRIMARY KEY,               -- "7642315"
            seed INTEGER, k_design REAL, r_max_m REAL, r_best_sample_m REAL,
            dh TEXT,                              -- JSON DH rows
            measures TEXT,                        -- JSON, NULL for rmax sweeps
            seconds REAL, worker TEXT, finished_at REAL)

The database is in WAL mode and every design is its own transaction, so a
killed client or worker loses at most the designs still in flight. A store is
checked before anything is written to it: one made with other parameters or
another code version is refused with :class:`~ftrobot.exceptions.StoreError`
and left byte for byte as it was.
"""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path
from typing import Any

from ftrobot.exceptions import StoreError

FORMAT = 1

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
    finished_at REAL
);
"""

_COLUMNS = ("order", "seed", "k_design", "r_max_m", "r_best_sample_m", "dh", "measures")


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
    if meta.get("format") != FORMAT:
        raise StoreError(f"sweep store {path} has format {meta.get('format')!r}, not {FORMAT}")
    return meta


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
    def open(path: str | Path, params: dict[str, Any]) -> SweepStore:
        """Create the store, or reopen it if it was made with the same parameters and code.

        Raises:
            StoreError: Not a sweep store, corrupt, or other parameters/code version.
        """
        p = Path(path)
        wanted = {"format": FORMAT, "code_version": code_version(), "params": params}
        wanted = json.loads(json.dumps(wanted))
        if p.exists():
            conn = _connect(p)
            try:
                meta = _read_meta(conn, p)
                for key in ("code_version", "params"):
                    if meta.get(key) != wanted[key]:
                        diff = _differences(meta.get(key) or {}, wanted[key])
                        raise StoreError(
                            f"sweep store {p} was made with other {key.replace('_', ' ')} "
                            f"({diff}); use another --store path or the same options"
                        )
                conn.execute("PRAGMA journal_mode=WAL")
            except BaseException:
                conn.close()
                raise
            return SweepStore(p, conn, meta)
        p.parent.mkdir(parents=True, exist_ok=True)
        conn = _connect(p)
        try:
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("BEGIN IMMEDIATE")
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    conn.execute(statement)
            for key, value in wanted.items():
                conn.execute(
                    "INSERT OR IGNORE INTO meta (key, value) VALUES (?, ?)",
                    (key, json.dumps(value, sort_keys=True)),
                )
            conn.execute("COMMIT")
        except sqlite3.Error as e:
            conn.close()
            raise StoreError(f"cannot create sweep store {p}: {e}") from e
        return SweepStore(p, conn, _read_meta(conn, p))

    @staticmethod
    def read(path: str | Path) -> SweepStore:
        """Open an existing store for reading, whatever its parameters.

        Raises:
            StoreError: Missing, not a sweep store, or corrupt.
        """
        p = Path(path)
        if not p.is_file():
            raise StoreError(f"sweep store {p} does not exist")
        conn = _connect(p)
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

    def orders(self) -> set[str]:
        """Orders already in the store."""
        return {r[0] for r in self._conn.execute('SELECT "order" FROM designs')}

    def count(self) -> int:
        """Number of designs in the store."""
        return int(self._conn.execute("SELECT COUNT(*) FROM designs").fetchone()[0])

    def add(self, row: dict[str, Any]) -> int:
        """Commit one design in its own transaction; 1 if new, 0 if already there."""
        values = (
            row["order"],
            int(row["seed"]),
            float(row["k_design"]),
            float(row["r_max_m"]),
            float(row["r_best_sample_m"]),
            json.dumps(row["dh"]),
            None if row.get("measures") is None else json.dumps(row["measures"]),
            row.get("seconds"),
            row.get("worker"),
            time.time(),
        )
        try:  # one statement in autocommit mode: its own transaction
            cur = self._conn.execute(
                'INSERT OR IGNORE INTO designs ("order", seed, k_design, r_max_m, '
                "r_best_sample_m, dh, measures, seconds, worker, finished_at) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                values,
            )
        except sqlite3.Error as e:
            raise StoreError(f"cannot write to sweep store {self.path}: {e}") from e
        return int(cur.rowcount)

    def designs(self) -> list[dict[str, Any]]:
        """Every design in lexicographic order, in the stable JSON form."""
        cols = ", ".join(f'"{c}"' for c in _COLUMNS)
        out = []
        for r in self._conn.execute(f'SELECT {cols} FROM designs ORDER BY "order"'):
            item: dict[str, Any] = dict(zip(_COLUMNS, r, strict=True))
            item["dh"] = json.loads(item["dh"])
            if item["measures"] is None:
                del item["measures"]
            else:
                item["measures"] = json.loads(item["measures"])
            out.append(item)
        return out


def _differences(have: dict[str, Any], want: dict[str, Any]) -> str:
    keys = sorted(set(have) | set(want))
    diffs = [
        f"{k}: store {have.get(k)!r}, now {want.get(k)!r}"
        for k in keys
        if have.get(k) != want.get(k)
    ]
    return "; ".join(diffs) or "unknown difference"
