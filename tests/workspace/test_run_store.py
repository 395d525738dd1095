"""The on-disk store of a volume run: chunks, manifest, corrupt files."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ftrobot.exceptions import StoreError
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.run_store import FORMAT, RunStore, params_digest

PARAMS = {"robot": "robot1", "seed": 3, "ik": {"tol_pos": 1e-6}, "k": [0.2, 0.0]}


def chunk(count: int, seed: int) -> SampleResults:
    """Random results in the ranges the kernel writes (K representable in float32)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(0, 1, size=(3, count)).astype(np.float32).astype(float)
    k[:, rng.uniform(size=count) < 0.3] = np.nan  # not reached
    return SampleResults(
        flags=rng.integers(0, 64, size=count),
        k_design=k[0],
        k_any=k[1],
        kmin_path=k[2],
        crossed=rng.integers(-1, 2, size=count),
        iterations=rng.integers(0, 2000, size=count),
    )


def assert_same(a: SampleResults, b: SampleResults) -> None:
    for name in ("flags", "k_design", "k_any", "kmin_path", "crossed", "iterations"):
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_array_equal(x, y)
        assert x.dtype == y.dtype, name


def test_chunks_round_trip(tmp_path: Path) -> None:
    store = RunStore(tmp_path / "run", PARAMS)
    parts = {0: chunk(100, 1), 100: chunk(100, 2), 200: chunk(37, 3)}
    for start, part in parts.items():
        store.save_chunk(start, part)
    loaded = store.load_chunks()
    assert sorted(loaded) == [0, 100, 200]
    for start, part in parts.items():
        assert_same(loaded[start], part)
    assert not list(store.folder.glob("*.tmp"))  # atomic writes leave no temporary files


def test_no_manifest_then_written_then_read(tmp_path: Path) -> None:
    store = RunStore(tmp_path / "run", PARAMS)
    assert store.read_manifest() is None
    written = store.write_manifest({"reach": {"r_max": 9.4}})
    assert written == {"format": FORMAT, "params": PARAMS, "reach": {"r_max": 9.4}}
    assert RunStore(tmp_path / "run", dict(PARAMS)).read_manifest() == written


def test_manifest_of_other_parameters_is_refused(tmp_path: Path) -> None:
    RunStore(tmp_path / "run", PARAMS).write_manifest({})
    before = (tmp_path / "run" / "manifest.json").read_bytes()
    other = RunStore(tmp_path / "run", {**PARAMS, "seed": 4})
    with pytest.raises(StoreError, match="other parameters"):
        other.read_manifest()
    assert (tmp_path / "run" / "manifest.json").read_bytes() == before


@pytest.mark.parametrize(
    "text,match",
    [("{oops", "corrupt"), ('{"format": 99}', "has format 99"), ("[1]", "not an")],
)
def test_corrupt_manifest(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "manifest.json").write_text(text)
    with pytest.raises(StoreError, match=match):
        RunStore(tmp_path, PARAMS).read_manifest()


@pytest.mark.parametrize("content", [b"not a zip file", b""])
def test_corrupt_chunk_is_named_and_kept(tmp_path: Path, content: bytes) -> None:
    store = RunStore(tmp_path, PARAMS)
    store.save_chunk(0, chunk(10, 1))
    bad = store.chunk_path(10)
    bad.write_bytes(content)
    with pytest.raises(StoreError, match=re.escape(bad.name)) as info:
        store.load_chunks()
    assert "delete that file" in str(info.value)
    assert bad.read_bytes() == content
    assert store.chunk_path(0).is_file()


def test_chunk_missing_an_array_is_corrupt(tmp_path: Path) -> None:
    store = RunStore(tmp_path, PARAMS)
    arrays = chunk(5, 1).to_arrays()
    del arrays["k_any"]
    np.savez_compressed(store.chunk_path(0), start=np.int64(0), **arrays)  # type: ignore[arg-type]
    with pytest.raises(StoreError, match=re.escape("chunk_0000000000.npz")):
        store.load_chunks()


def test_params_digest_is_stable_and_order_free() -> None:
    a = params_digest(PARAMS)
    assert a == params_digest(dict(reversed(list(PARAMS.items()))))
    assert a != params_digest({**PARAMS, "seed": 4})
    assert len(a) == 12 and set(a) <= set("0123456789abcdef")
