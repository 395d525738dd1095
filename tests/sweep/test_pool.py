"""Rankings of two Jacobians pooled: `ftrobot sweep --report A --pool B --pareto`, and bad input.

The certificate's arithmetic over a pooled space is tested on synthetic stores in
test_certificate.py (test_two_jacobians_pooled); here the pool is built from real stores.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from pathlib import Path

import numpy as np
import pytest
from sweep_shared import ORDERS, paper_full_store

from ftrobot.cli import main
from ftrobot.exceptions import InvalidOptionError, StoreError
from ftrobot.jacobian.files import load_jacobian
from ftrobot.sweep.certificate import certificate_error, store_certificate
from ftrobot.sweep.pareto import front_mask, pareto_front, recommended_order
from ftrobot.sweep.pool import Ranking, arms_side_by_side, pool_rankings
from ftrobot.sweep.report import value_of
from ftrobot.sweep.run import evaluate_design, jacobian_digest
from ftrobot.sweep.screen import Objectives
from ftrobot.sweep.store import SweepStore

from conftest import REPO, assert_nontrivial_png, small_full_sweep_params

OPTIMIZED = load_jacobian(REPO / "docs" / "data" / "jacobian_optimized.csv")


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _sweep(path: Path, jacobian: np.ndarray, count: int = 3, **change: object) -> Path:
    """A full-measure store of the first ``count`` of :data:`ORDERS`."""
    p = dataclasses.replace(
        small_full_sweep_params(), jacobian_sha256=jacobian_digest(jacobian), **change
    )
    with SweepStore.open(path, p.to_json()) as s:
        for order in ORDERS[:count]:
            s.add(evaluate_design(jacobian, [int(c) for c in order], p, path.parent))
    return path


@pytest.fixture(scope="module")
def stores(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Full-measure stores of the paper's and the optimised Jacobian, three orders each (the
    paper's is test_pareto.py's store, computed once)."""
    tmp = tmp_path_factory.mktemp("pool")
    paper = paper_full_store(tmp_path_factory, tmp / "paper.sqlite")
    return paper, _sweep(tmp / "opt.sqlite", OPTIMIZED)


def _rankings(*paths: Path) -> list[Ranking]:
    out = []
    for path in paths:
        with SweepStore.read(path) as s:
            out.append(Ranking(path.stem, s.designs(), s.params))
    return out


def test_pool_is_the_front_of_both_stores(stores: tuple[Path, Path]) -> None:
    pool = pool_rankings(_rankings(*stores))
    assert pool.names == ("paper", "opt")
    assert sorted(pool.orders) == sorted(f"{n}:{o}" for n in pool.names for o in ORDERS)
    # the pooled front is the front of the two stores' objective values stacked
    values, labels = [], []
    for r in _rankings(*stores):
        _, done, v, _ = pareto_front(r.designs)
        values.append(v)
        labels += [f"{r.name}:{d['order']}" for d in done]
    stacked = np.vstack(values)
    expect = dict(zip(labels, front_mask(stacked), strict=True))
    assert {o: bool(m) for o, m in zip(pool.orders, pool.mask, strict=True)} == expect
    for o, v in zip(labels, stacked, strict=True):
        np.testing.assert_array_equal(pool.values[pool.index(o)], v)
    # the certificate spans both spaces: 2 x 7! orders, of which 6 are swept
    cert = pool.certificate
    assert cert.designs == 2 * 5040 and cert.unmeasured == 2 * 5040 - 6
    assert cert.error == pytest.approx(certificate_error(0.05, 2 * 5040, 1))
    # each store's own recommended arm is the one `sweep --report --pareto` marks
    for r in _rankings(*stores):
        cert = store_certificate(r.designs, {"params": r.params})
        assert pool.own_certificates[r.name] == cert
        assert pool.own[r.name] == f"{r.name}:{recommended_order(r.designs, certificate=cert)}"
    # the side-by-side table: each arm's numbers, and the difference with its error
    ft = Objectives.of(pool.designs).ft
    assert pool.objectives.ft == ft
    lines = arms_side_by_side(pool)
    a, b = (next(d for d in pool.designs if d["order"] == pool.own[n]) for n in pool.names)
    va, vb = value_of(a, "V_6d"), value_of(b, "V_6d")
    sa = a["measures"]["V_6d"]["percent_stderr"]
    sb = b["measures"]["V_6d"]["percent_stderr"]
    row = next(line for line in lines if line.startswith("V_6d"))
    assert f"{vb - va:+10.3f} ± {math.hypot(sa, sb):5.2f}" in row
    assert f"{(vb - va) / math.hypot(sa, sb):+7.1f}" in row
    assert next(line for line in lines if line.startswith("R_max")).endswith("exact")
    assert any(line.startswith(ft) for line in lines)


def test_pool_cli(stores: tuple[Path, Path], tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    a, b = stores
    before = (sha(a), sha(b))
    plots = tmp_path / "plots"
    argv = ["sweep", "--report", str(a), "--pool", str(b), "--pareto", "--plot", str(plots)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.startswith("2 rankings pooled: 6 designs of 10080 orders, 6 with full measures")
    assert "None certified on the true front: 10074 of the 10080 orders" in text
    assert "paper's own recommended arm: paper:" in text and "opt's own recommended arm" in text
    assert "paper:1234567" in text and "(paper Robot 1" in text  # the paper's robots are named
    assert_nontrivial_png(plots / "sweep_pooled_pareto.png")
    assert (sha(a), sha(b)) == before


def _refused(argv: list[str], capsys, match: str) -> None:  # type: ignore[no-untyped-def]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and match in err, err


def test_pool_bad_input(stores: tuple[Path, Path], tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    a, b = (str(p) for p in stores)
    before = tuple(sha(p) for p in stores)
    _refused(["sweep", "--report", a, "--pool", b], capsys, "--report STORE --pareto")
    _refused(["sweep", "--pool", b, "--pareto"], capsys, "--report STORE --pareto")
    out = tmp_path / "x.json"
    _refused(
        ["sweep", "--report", a, "--pool", b, "--pareto", "--json", str(out)], capsys, "--json"
    )
    assert not out.exists()
    _refused(["sweep", "--report", a, "--pool", a, "--pareto"], capsys, "same store twice")
    _refused(["sweep", "--report", a, "--pool", str(tmp_path / "no.sqlite"), "--pareto"], capsys,
             "does not exist")  # fmt: skip
    # the same Jacobian in two stores is no pool
    twin = tmp_path / "twin.sqlite"
    twin.write_bytes(Path(a).read_bytes())
    _refused(["sweep", "--report", a, "--pool", str(twin), "--pareto"], capsys, "same Jacobian")
    # other counts are not comparable (one design is enough to be compared)
    other = _sweep(tmp_path / "other.sqlite", OPTIMIZED, count=1, samples=200)
    _refused(
        ["sweep", "--report", a, "--pool", str(other), "--pareto"], capsys, "differ in samples"
    )
    # a store with no designs yet
    empty = tmp_path / "empty.sqlite"
    p = dataclasses.replace(small_full_sweep_params(), jacobian_sha256=jacobian_digest(OPTIMIZED))
    SweepStore.open(empty, p.to_json()).close()
    _refused(["sweep", "--report", a, "--pool", str(empty), "--pareto"], capsys, "no designs")
    assert tuple(sha(p) for p in stores) == before
    with pytest.raises(InvalidOptionError, match="at least two"):
        pool_rankings(_rankings(stores[0]))
    with pytest.raises(InvalidOptionError, match="repeat"):
        pool_rankings(
            [*_rankings(stores[0]), dataclasses.replace(_rankings(stores[1])[0], name="paper")]
        )
    with pytest.raises(StoreError, match="same Jacobian"):
        pool_rankings(
            [*_rankings(stores[0]), dataclasses.replace(_rankings(stores[0])[0], name="b")]
        )
