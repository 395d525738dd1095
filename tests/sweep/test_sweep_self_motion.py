"""`ftrobot sweep --self-motion`: V_FT_best on the front, its report and reproduction, bad input.

That the measures equal `ftrobot analyze --self-motion` of the design's URDF is
tested in test_sweep_measures.py.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftrobot import PAPER_JACOBIAN
from ftrobot.cli import main
from ftrobot.sweep.pareto import pareto_front
from ftrobot.sweep.run import SweepParams, evaluate_design
from ftrobot.sweep.store import SweepStore

from conftest import small_full_sweep_params

ORDERS = ["1234567", "7642315"]


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def params(self_motion: bool) -> SweepParams:
    return small_full_sweep_params(self_motion)


def sweep_argv(store: Path, self_motion: bool) -> list[str]:
    argv = ["sweep", "--measures", "full", "--samples", "300", "--reach-samples", "1000"]
    argv += ["--failure-angles", "1", "--orders", ",".join(ORDERS), "--store", str(store)]
    argv += ["--workers", "1", "--no-progress"]
    return argv + (["--self-motion"] if self_motion else [])


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A full-measure store with the self-motion stage, two designs at small counts (no Dask)."""
    tmp = tmp_path_factory.mktemp("self_motion")
    p = params(True)
    path = tmp / "loops.sqlite"
    with SweepStore.open(path, p.to_json()) as s:
        for order in ORDERS:
            s.add(evaluate_design(PAPER_JACOBIAN, [int(c) for c in order], p, tmp))
    return path


def test_params_json_names_the_stage_only_when_on() -> None:
    assert params(True).to_json()["self_motion"] is True
    assert "self_motion" not in params(False).to_json()
    off = SweepParams(**{**params(False).__dict__, "self_motion": False})
    assert off.to_json() == params(False).to_json()  # False and None: the same store


def test_the_front_uses_v_ft_best_and_says_so(store: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "s.json"
    assert main(["sweep", "--report", str(store), "--pareto", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "self-motion loops (V_FT_best, V_FT_loop)" in text.splitlines()[0]
    assert "V_FT_best(K>0.2), the best K on each pose's self-motion loop, in place of" in text
    assert "stands in" not in text
    with SweepStore.read(store) as s:
        designs = s.designs()
    objectives, done, values, _ = pareto_front(designs)
    assert objectives.ft == "V_FT_best(K>0.2)"
    best = [d["measures"]["V_FT_best(K>0.2)"]["percent"] for d in done]
    assert values[:, 2].tolist() == best
    ft = [d["measures"]["V_FT(K>0.2)"]["percent"] for d in done]
    assert np.all(np.array(best) >= np.array(ft))  # sample by sample V_FT <= V_FT_best
    data = json.loads(out.read_text())
    assert all("V_FT_loop(K>0.2)" in d["measures"] for d in data)


def test_ranking_csv_has_the_self_motion_columns(store: Path, tmp_path: Path) -> None:
    out = tmp_path / "s.csv"
    assert main(["sweep", "--report", str(store), "--csv", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    for name in ("V_FT_best(K>0.2)", "V_FT_loop(K>0.2)", "V_FT_best(K>0)", "V_FT_loop(K>0)"):
        assert f"{name}_percent" in header and f"{name}_percent_stderr" in header


def test_design_best_reproduces_with_self_motion(store: Path, tmp_path: Path) -> None:
    folder, js = tmp_path / "front", tmp_path / "front.json"
    assert main(["design", "--best", str(store), "--urdf", str(folder), "--json", str(js)]) == 0
    records: list[dict[str, Any]] = json.loads(js.read_text())
    assert records and all(r["reproduce"]["analyze"][-1] == "--self-motion" for r in records)
    assert all("--self-motion" not in r["reproduce"]["failure"] for r in records)


@pytest.mark.parametrize("made_with", [False, True], ids=["made-without", "made-with"])
def test_a_store_of_the_other_kind_is_refused_untouched(
    made_with: bool, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A store made without --self-motion and resumed with it (or the reverse): one line, exit 2."""
    path = tmp_path / "s.sqlite"
    with SweepStore.open(path, params(made_with).to_json()):
        pass
    before = sha(path)
    assert main(sweep_argv(path, not made_with)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "self_motion" in err and "other params" in err
    assert sha(path) == before


@pytest.mark.parametrize(
    "extra, says",
    [
        (["--measures", "rmax"], "--self-motion needs --measures full"),
        (["--measures", "full", "--jacobian", "J8"], "the Jacobian has 8 columns"),
    ],
    ids=["rmax", "eight-joints"],
)
def test_bad_self_motion_options_exit_2(
    extra: list[str], says: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    j8 = tmp_path / "j8.csv"
    np.savetxt(j8, np.hstack([PAPER_JACOBIAN, PAPER_JACOBIAN[:, :1]]), delimiter=",")
    extra = [str(j8) if a == "J8" else a for a in extra]
    store = tmp_path / "s.sqlite"
    argv = ["sweep", *extra, "--self-motion", "--store", str(store), "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err
    assert not store.exists()
