from __future__ import annotations

import json

import numpy as np
import pytest

from ftrobot import PAPER_JACOBIAN, load_arm
from ftrobot.cli import main


def test_design_default_prints_table_and_k(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["design"]) == 0
    out = capsys.readouterr().out
    assert "alpha_i [deg]" in out and "0.5180" in out and "0.5159" in out


def test_design_writes_urdf_and_json(tmp_path) -> None:  # type: ignore[no-untyped-def]
    urdf, js = tmp_path / "r2.urdf", tmp_path / "r2.json"
    assert main(["design", "--order", "7642315", "--urdf", str(urdf), "--json", str(js)]) == 0
    data = json.loads(js.read_text())
    assert data["order"] == "7642315"
    assert set(data["dh"][0]) == {"alpha_deg", "a_m", "d_m", "theta_deg"}
    arm = load_arm(urdf)
    assert arm.k(arm.design_q) == pytest.approx(data["k_design"], abs=1e-9)


def test_design_from_csv_and_npy(tmp_path) -> None:  # type: ignore[no-untyped-def]
    np.savetxt(tmp_path / "j.csv", PAPER_JACOBIAN, delimiter=",")
    np.save(tmp_path / "j.npy", PAPER_JACOBIAN)
    assert main(["design", "--jacobian", str(tmp_path / "j.csv")]) == 0
    assert main(["design", "--jacobian", str(tmp_path / "j.npy")]) == 0


def test_fault_tolerance_command(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["fault-tolerance", "paper"]) == 0
    out = capsys.readouterr().out
    assert "worst joint 1" in out and out.count("\n") > 8


@pytest.mark.parametrize(
    "argv_tail,match",
    [
        (["design", "--order", "1234566"], "not a permutation"),
        (["design", "--jacobian", "missing.csv"], "does not exist"),
        (["design", "--jacobian", "BAD"], "does not exist"),
        (["design", "--jacobian", "T.csv"], "m < n"),
        (["design", "--jacobian", "NAN.csv"], "non-finite"),
        (["design", "--jacobian", "NR.csv"], "column 2"),
        (["design", "--jacobian", "GARBAGE.csv"], "cannot read"),
        (["fault-tolerance", "missing.npy"], "does not exist"),
        (["design", "--bogus"], "unrecognized"),
    ],
)
def test_bad_input_one_line_exit_2(argv_tail, match, tmp_path, capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.chdir(tmp_path)
    np.savetxt("T.csv", PAPER_JACOBIAN.T, delimiter=",")
    bad = PAPER_JACOBIAN.copy()
    bad[0, 0] = np.nan
    np.savetxt("NAN.csv", bad, delimiter=",")
    nr = PAPER_JACOBIAN.copy()
    nr[3:, 1] *= 3
    np.savetxt("NR.csv", nr, delimiter=",")
    (tmp_path / "GARBAGE.csv").write_text("1,2,x\n")
    assert main(argv_tail) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err
