"""Standard Denavit-Hartenberg tables: the value type, its I/O and a reference FK.

Row ``i`` maps frame ``i-1`` to frame ``i`` as

.. math:: {}^{i-1}T_i = R_z(\\theta_i)\\, T_z(d_i)\\, T_x(a_i)\\, R_x(\\alpha_i),

joint ``i`` turns about ``z_{i-1}`` and its coordinate is ``theta_i`` itself.
The last row ends at the tool frame (Table I's convention: ``alpha_n = 0``,
``a_n`` the distance from the last axis to the tool point).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import FileFormatError, InvalidDHError
from ftrobot.jacobian.matrix import FloatArray

CSV_HEADER = ("i", "alpha_deg", "a_m", "d_m", "theta_deg")


@dataclass(frozen=True)
class DHRow:
    """One standard DH row.

    Attributes:
        alpha: Link twist ``alpha_i`` in [rad].
        a: Link length ``a_i`` in [m].
        d: Link offset ``d_i`` in [m].
        theta: Joint angle ``theta_i`` at the design point in [rad].
    """

    alpha: float
    a: float
    d: float
    theta: float

    def __post_init__(self) -> None:
        for name in ("alpha", "a", "d", "theta"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidDHError(f"DH {name} must be a finite number, got {value!r}")

    def to_dict(self) -> dict[str, float]:
        """The row in the stable JSON form (degrees and metres)."""
        return {
            "alpha_deg": math.degrees(self.alpha),
            "a_m": self.a,
            "d_m": self.d,
            "theta_deg": math.degrees(self.theta),
        }

    @staticmethod
    def from_dict(data: dict[str, Any]) -> DHRow:
        """Inverse of :meth:`to_dict`."""
        try:
            return DHRow(
                alpha=math.radians(float(data["alpha_deg"])),
                a=float(data["a_m"]),
                d=float(data["d_m"]),
                theta=math.radians(float(data["theta_deg"])),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise InvalidDHError(
                f"a DH row needs numbers alpha_deg, a_m, d_m, theta_deg; got {data!r}"
            ) from e


@dataclass(frozen=True)
class DHTable:
    """An immutable standard DH table; ``theta`` of each row is the design angle.

    Attributes:
        rows: One :class:`DHRow` per joint, base to tool.
    """

    rows: tuple[DHRow, ...]

    def __post_init__(self) -> None:
        if len(self.rows) == 0:
            raise InvalidDHError("a DH table needs at least one row")
        if not all(isinstance(r, DHRow) for r in self.rows):
            raise InvalidDHError("DH table rows must be DHRow values")

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.rows)

    @property
    def design_angles(self) -> FloatArray:
        """Joint angles ``theta_i`` at the design point in [rad]."""
        return np.array([r.theta for r in self.rows])

    @property
    def array(self) -> FloatArray:
        """``n x 4`` array of ``(alpha, a, d, theta)`` in radians and metres."""
        return np.array([[r.alpha, r.a, r.d, r.theta] for r in self.rows])

    @staticmethod
    def from_array(array: ArrayLike) -> DHTable:
        """Build from an ``n x 4`` array of ``(alpha, a, d, theta)`` [rad, m, m, rad]."""
        arr = np.asarray(array, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 4:
            raise InvalidDHError(f"a DH array is n x 4 (alpha, a, d, theta), got {arr.shape}")
        return DHTable(tuple(DHRow(*map(float, row)) for row in arr))

    def format(self, decimals: int = 2) -> str:
        """The table in Table I's layout (degrees and metres)."""
        lines = [
            f"{'i':>2}  {'alpha_i [deg]':>13}  {'a_i [m]':>8}  {'d_i [m]':>8}  "
            f"{'theta_i [deg]':>13}"
        ]
        for i, r in enumerate(self.rows, start=1):
            lines.append(
                f"{i:>2}  {_deg(r.alpha, 0):>13}  {r.a:>8.{decimals}f}  {r.d:>8.{decimals}f}  "
                f"{_deg(r.theta, 0):>13}"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()

    # --- I/O -------------------------------------------------------------
    def to_json_rows(self) -> list[dict[str, float]]:
        """Rows in the stable JSON form: ``alpha_deg``, ``a_m``, ``d_m``, ``theta_deg``."""
        return [r.to_dict() for r in self.rows]

    def to_csv(self) -> str:
        """CSV text with header ``i,alpha_deg,a_m,d_m,theta_deg``."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(CSV_HEADER)
        for i, r in enumerate(self.rows, start=1):
            d = r.to_dict()
            writer.writerow([i] + [repr(d[k]) for k in CSV_HEADER[1:]])
        return buf.getvalue()

    @staticmethod
    def from_csv(text: str) -> DHTable:
        """Parse CSV text written by :meth:`to_csv` (the ``i`` column is optional)."""
        reader = csv.DictReader(io.StringIO(text))
        missing = set(CSV_HEADER[1:]) - set(reader.fieldnames or [])
        if missing:
            raise InvalidDHError(
                f"DH CSV lacks column(s) {', '.join(sorted(missing))}; "
                f"the header must be {','.join(CSV_HEADER)}"
            )
        return DHTable(tuple(DHRow.from_dict(row) for row in reader))

    def to_json(self) -> str:
        """JSON text: ``{"dh": [rows]}``."""
        return json.dumps({"dh": self.to_json_rows()}, indent=2)

    @staticmethod
    def from_json(text: str) -> DHTable:
        """Parse JSON written by :meth:`to_json` (or a bare list of rows)."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise InvalidDHError(f"DH JSON is malformed: {e}") from e
        rows = data.get("dh") if isinstance(data, dict) else data
        if not isinstance(rows, list):
            raise InvalidDHError('DH JSON must be a list of rows or {"dh": [rows]}')
        return DHTable(tuple(DHRow.from_dict(r) for r in rows))

    def save(self, path: str | Path) -> None:
        """Write as CSV or JSON by the file's suffix."""
        p = Path(path)
        text = self.to_json() if p.suffix.lower() == ".json" else self.to_csv()
        p.write_text(text)

    @staticmethod
    def load(path: str | Path) -> DHTable:
        """Read a CSV or JSON DH table by the file's suffix."""
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as e:
            raise FileFormatError(f"cannot read DH table {p}: {e.strerror}") from e
        return DHTable.from_json(text) if p.suffix.lower() == ".json" else DHTable.from_csv(text)


def _deg(angle: float, decimals: int) -> str:
    value = round(math.degrees(angle), decimals)
    return f"{value + 0.0:.{decimals}f}"  # + 0.0 turns -0 into 0


def dh_transform(alpha: float, a: float, d: float, theta: float) -> FloatArray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a 4 x 4 homogeneous matrix."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_frames(table: DHTable, q: ArrayLike | None = None) -> FloatArray:
    """Poses of frames ``0..n`` in frame 0, ``(n+1) x 4 x 4``; ``q`` replaces theta."""
    angles = table.design_angles if q is None else np.asarray(q, dtype=float)
    if angles.shape != (table.n,):
        raise InvalidDHError(f"q must have {table.n} entries, got shape {angles.shape}")
    frames = np.empty((table.n + 1, 4, 4))
    frames[0] = np.eye(4)
    for i, (r, th) in enumerate(zip(table.rows, angles, strict=True)):
        frames[i + 1] = frames[i] @ dh_transform(r.alpha, r.a, r.d, float(th))
    return frames


def dh_forward_kinematics(table: DHTable, q: ArrayLike | None = None) -> FloatArray:
    """Reference FK: the tool frame in the base frame 0 as a 4 x 4 matrix."""
    return dh_frames(table, q)[-1]


def dh_jacobian(table: DHTable, q: ArrayLike | None = None) -> FloatArray:
    """Reference 6 x n Jacobian ``[v; w]`` at the tool point, in frame 0's axes."""
    frames = dh_frames(table, q)
    tool = frames[-1][:3, 3]
    jac = np.empty((6, table.n))
    for i in range(table.n):
        z = frames[i][:3, 2]
        jac[:3, i] = np.cross(z, tool - frames[i][:3, 3])
        jac[3:, i] = z
    return jac


def rows_close(a: Sequence[DHRow], b: Sequence[DHRow], tol: float = 1e-9) -> bool:
    """True when two row sequences agree entry by entry (angles compared mod 2 pi)."""
    if len(a) != len(b):
        return False
    for ra, rb in zip(a, b, strict=True):
        for name in ("alpha", "theta"):
            diff = math.remainder(getattr(ra, name) - getattr(rb, name), 2 * math.pi)
            if abs(diff) > tol:
                return False
        if abs(ra.a - rb.a) > tol or abs(ra.d - rb.d) > tol:
            return False
    return True
