from __future__ import annotations

import math

import numpy as np
import pytest

from ftrobot import PAPER_JACOBIAN, DHRow, DHTable, InvalidDHError, synthesize
from ftrobot.design.dh import dh_forward_kinematics, dh_transform, rows_close


def test_transform_is_rz_tz_tx_rx() -> None:
    def rz(t: float) -> np.ndarray:
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])

    def rx(t: float) -> np.ndarray:
        c, s = math.cos(t), math.sin(t)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    def tr(x: float, z: float) -> np.ndarray:
        t = np.eye(4)
        t[0, 3], t[2, 3] = x, z
        return t

    got = dh_transform(0.3, 1.2, -0.7, 2.1)
    np.testing.assert_allclose(got, rz(2.1) @ tr(0, -0.7) @ tr(1.2, 0) @ rx(0.3), atol=1e-15)


def test_csv_and_json_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    table = synthesize(PAPER_JACOBIAN).dh
    for name in ("t.csv", "t.json"):
        table.save(tmp_path / name)
        back = DHTable.load(tmp_path / name)
        assert rows_close(back.rows, table.rows, tol=1e-12)
    assert rows_close(DHTable.from_csv(table.to_csv()).rows, table.rows, tol=1e-12)


def test_format_is_table_i_layout() -> None:
    text = synthesize(PAPER_JACOBIAN).dh.format()
    lines = text.splitlines()
    assert len(lines) == 8
    assert "alpha_i [deg]" in lines[0] and "theta_i [deg]" in lines[0]
    assert lines[2].split() == ["2", "-114", "1.41", "1.67", "62"]


def test_bad_tables() -> None:
    with pytest.raises(InvalidDHError):
        DHRow(alpha=float("nan"), a=0, d=0, theta=0)
    with pytest.raises(InvalidDHError, match="lacks"):
        DHTable.from_csv("i,alpha_deg,a_m\n1,0,0\n")
    with pytest.raises(InvalidDHError):
        DHTable.from_json("{not json")
    with pytest.raises(InvalidDHError):
        DHTable(())
    with pytest.raises(InvalidDHError):
        dh_forward_kinematics(synthesize(PAPER_JACOBIAN).dh, np.zeros(3))
