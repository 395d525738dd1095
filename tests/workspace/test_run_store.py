"""The on-disk store of a volume run: chunks, manifest, corrupt files, values read back."""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftrobot.exceptions import OutputPathError, StoreError
from ftrobot.workspace.reach import ReachResult
from ftrobot.workspace.results import SampleResults
from ftrobot.workspace.run_store import (
    FORMAT,
    RunStore,
    param_differences,
    params_digest,
    params_sha256,
)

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


def test_manifest_of_other_parameters_is_refused_naming_them(tmp_path: Path) -> None:
    RunStore(tmp_path / "run", PARAMS).write_manifest({})
    before = (tmp_path / "run" / "manifest.json").read_bytes()
    other = RunStore(tmp_path / "run", {**PARAMS, "seed": 4, "ik": {"tol_pos": 1e-7}})
    with pytest.raises(StoreError, match="other parameters") as e:
        other.read_manifest()
    assert "(ik.tol_pos: store 1e-06, now 1e-07; seed: store 3, now 4)" in str(e.value)
    assert len(str(e.value)) < 300  # the differences, not the whole dictionary
    assert (tmp_path / "run" / "manifest.json").read_bytes() == before


def test_param_differences_names_added_removed_and_nested_keys() -> None:
    have = {"seed": 0, "ik": {"tol": 1e-6, "steps": 3}, "old": 1, "q": list(range(40))}
    want = {"seed": 0, "ik": {"tol": 1e-6, "steps": 4}, "new": True, "q": list(range(40))}
    assert param_differences(have, want) == (
        "ik.steps: store 3, now 4; new: store (none), now true; old: store 1, now (none)"
    )
    long = param_differences({"q": list(range(40))}, {"q": list(range(41))})
    assert long.startswith("q: store [0, 1, 2") and "..." in long and len(long) < 140
    assert param_differences(have, have) == "unknown difference"


@pytest.mark.parametrize(
    "text,match",
    [
        ("{oops", "is corrupt"),
        ("\udcff\x00", "is corrupt"),
        ('{"format": 2}', "not an ftrobot run manifest"),
        ("[1]", "not an ftrobot run manifest"),
        ('{"format": "2", "params": {}}', 'run-store format "2", this ftrobot reads format 3'),
        ('{"format": 1, "params": {}}', "run-store format 1, this ftrobot reads format 3"),
        ('{"format": 2, "params": {}}', "run-store format 2, this ftrobot reads format 3"),
    ],
)
def test_corrupt_manifest_is_named_and_its_chunks_kept(
    tmp_path: Path, text: str, match: str
) -> None:
    store = RunStore(tmp_path, PARAMS)
    store.save_chunk(0, chunk(10, 1))
    (tmp_path / "manifest.json").write_text(text, errors="surrogateescape")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(StoreError, match=match) as e:
        store.read_manifest()
    assert "delete" not in str(e.value)  # the way out never throws the good chunks away
    assert "another --store folder" in str(e.value)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_chunks_without_a_manifest_are_not_used(tmp_path: Path) -> None:
    """A missing manifest: the chunks' parameters (seed, ...) are unknown; refused, kept."""
    RunStore(tmp_path, {**PARAMS, "seed": 5}).save_chunk(0, chunk(10, 1))
    before = (tmp_path / "chunk_0000000000.npz").read_bytes()
    store = RunStore(tmp_path, PARAMS)
    for check in (store.read_manifest, lambda: store.check(resume=True)):
        with pytest.raises(StoreError, match=r"holds 1 chunk files but no manifest\.json") as e:
            check()
        assert "restore" in str(e.value) and "another --store folder" in str(e.value)
    assert (tmp_path / "chunk_0000000000.npz").read_bytes() == before
    assert RunStore(tmp_path / "new", PARAMS).read_manifest() is None  # an empty store is new


def test_the_store_folder_is_made_but_not_its_parents(tmp_path: Path) -> None:
    far = RunStore(tmp_path / "no" / "such" / "run", PARAMS)
    with pytest.raises(OutputPathError, match=r"folder .*such does not exist"):
        far.write_manifest({})
    with pytest.raises(OutputPathError, match=r"folder .*such does not exist"):
        far.save_chunk(0, chunk(3, 1))
    assert not (tmp_path / "no").exists()
    RunStore(tmp_path / "run", PARAMS).save_chunk(0, chunk(3, 1))  # the folder itself: made
    own = RunStore(tmp_path / "results" / "runs" / "r1", PARAMS, make_parents=True)
    own.write_manifest({})
    assert own.read_manifest() is not None


def test_a_store_that_is_a_file_is_refused(tmp_path: Path) -> None:
    (tmp_path / "run").write_text("x")
    with pytest.raises(StoreError, match="is a file, not a folder"):
        RunStore(tmp_path / "run", PARAMS).read_manifest()


def reach_of(n: int = 3, **changes: Any) -> dict[str, Any]:
    """A stored R_max of a 3-joint arm whose tool is at q (as many metres as |q|)."""
    data = {
        "r_max": 2.0,
        "r_best_sample": 1.5,
        "samples": 100,
        "seed": 3,
        "q_max": [2.0] + [0.0] * (n - 1),
        "ascent_starts": 8,
    }
    return {**data, **changes}


ARM_PARAMS = {**PARAMS, "reach_samples": 100, "design_q": [0.0, 0.0, 0.0]}


def tool_at(q: Any) -> np.ndarray:
    return np.asarray(q, dtype=float)


def test_stored_reach_is_read_back_exactly(tmp_path: Path) -> None:
    store = RunStore(tmp_path, ARM_PARAMS)
    assert store.stored_reach(tool_at) is None  # no manifest
    store.write_manifest({})
    assert store.stored_reach(tool_at) is None  # no reach in it
    store.write_manifest({"reach": reach_of()})
    reach = store.stored_reach(tool_at)
    assert isinstance(reach, ReachResult) and reach.to_dict() == reach_of()


@pytest.mark.parametrize(
    "changes,match",
    [
        ({"r_max": "9.4"}, r"malformed R_max entry \(r_max is \"9\.4\", not a number\)"),
        ({"r_max": True}, "r_max is true, not a number"),
        ({"samples": 100.0}, "samples is 100.0, not a whole number"),
        ({"seed": None}, "seed is null, not a whole number"),
        ({"q_max": [2.0, "x", 0.0]}, "q_max is .*, not a list of angles"),
        ({"q_max": 2.0}, "q_max is 2.0, not a list of angles"),
        ({"r_max": 2.5}, r"the arm \(r_max 2\.5 m, but the tool is 2\.0 m from the base"),
        ({"r_max": 1.0}, r"r_best_sample 1\.5 > r_max 1\.0"),
        ({"samples": 50}, r"the parameters \(samples 50, reach_samples 100\)"),
        ({"seed": 4}, r"the parameters \(seed 4, seed 3\)"),
        ({"q_max": [2.0, 0.0]}, r"q_max has 2 angles, the arm 3 joints"),
        ({"r_max": float("nan")}, "must be finite"),
    ],
)
def test_stored_reach_is_checked(tmp_path: Path, changes: dict[str, Any], match: str) -> None:
    """Types, consistency with the parameters and with the arm (an edited r_max)."""
    store = RunStore(tmp_path, ARM_PARAMS)
    manifest = {"format": FORMAT, "params": ARM_PARAMS, "reach": reach_of(**changes)}
    store.manifest_path.write_text(json.dumps(manifest))  # edited by hand (NaN: not by ftrobot)
    before = store.manifest_path.read_bytes()
    with pytest.raises(StoreError, match=match) as e:
        store.stored_reach(tool_at)
    assert "its chunks are kept" in str(e.value)
    assert store.manifest_path.read_bytes() == before


def test_reach_equal_to_the_best_sample_is_accepted(tmp_path: Path) -> None:
    """``max_reach`` keeps the best sample when no ascent went beyond it."""
    store = RunStore(tmp_path, ARM_PARAMS)
    store.write_manifest({"reach": reach_of(r_max=2.5, r_best_sample=2.5)})
    assert store.stored_reach(tool_at) is not None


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


def write_chunk(store: RunStore, at: int, **arrays: Any) -> Path:
    """A chunk file written by hand: ``arrays`` replace (or, as ``None``, drop) the real ones."""
    data: dict[str, Any] = {
        "start": np.int64(at),
        "params_sha256": np.array(params_sha256(store.params)),
        **chunk(5, 1).to_arrays(),
    }
    for name, value in arrays.items():
        if value is None:
            del data[name]
        else:
            data[name] = value
    path = store.chunk_path(at)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **data)
    return path


@pytest.mark.parametrize(
    "arrays,match",
    [
        ({"k_any": None}, "no array k_any"),
        ({"params_sha256": None}, "no array params_sha256"),
        ({"k_any": np.zeros(4)}, "different lengths: flags 5, k_design 5, k_any 4"),
        ({"flags": np.zeros((5, 1), dtype=np.int8)}, r"flags is a int8 array of shape \(5, 1\)"),
        ({"k_design": np.array(["a"] * 5)}, "k_design is a <U1 array"),
        ({"flags": np.full(5, 64, dtype=np.int8)}, r"flags outside 0\.\.63"),
        ({"crossed": np.full(5, 2, dtype=np.int8)}, r"crossed outside -1\.\.1"),
        ({"iterations": np.full(5, -1, dtype=np.int32)}, "negative iteration counts"),
        ({"k_any": np.full(5, -0.5)}, r"k_any values outside 0\.\.1000"),
        ({"kmin_path": np.full(5, np.inf)}, r"kmin_path values outside 0\.\.1000"),
        ({"start": np.int64(7)}, "its start 7 is not the 0000000000 of its name"),
        ({"start": np.float64(0)}, "its start 0.0 is not the 0000000000"),
        ({"params_sha256": np.array("0" * 64)}, "made with other parameters than its store"),
    ],
)
def test_malformed_chunk_is_named_and_kept(
    tmp_path: Path, arrays: dict[str, Any], match: str
) -> None:
    store = RunStore(tmp_path, PARAMS)
    store.write_manifest({})
    store.save_chunk(5, chunk(5, 2))
    bad = write_chunk(store, 0, **arrays)
    before = bad.read_bytes()
    with pytest.raises(StoreError, match=re.escape(bad.name)) as e:
        store.load_chunks()
    assert re.search(match, str(e.value)), str(e.value)
    assert "delete that file to recompute its chunk" in str(e.value)
    assert bad.read_bytes() == before and store.chunk_path(5).is_file()
    with pytest.raises(StoreError, match=re.escape(bad.name)):
        store.check(resume=True)


def test_a_chunk_that_is_not_a_regular_file_is_refused_without_reading_it(
    tmp_path: Path,
) -> None:
    store = RunStore(tmp_path, PARAMS)
    os.mkfifo(store.chunk_path(0))  # np.load would block on it forever
    with pytest.raises(StoreError, match="not a regular file"):
        store.load_chunks()


def test_every_chunk_carries_the_parameters_digest(tmp_path: Path) -> None:
    store = RunStore(tmp_path, PARAMS)
    store.save_chunk(0, chunk(4, 1))
    with np.load(store.chunk_path(0)) as data:
        digest = str(data["params_sha256"])
    text = json.dumps(PARAMS, sort_keys=True)
    assert digest == hashlib.sha256(text.encode()).hexdigest() == params_sha256(PARAMS)


def test_params_digest_is_stable_and_order_free() -> None:
    a = params_digest(PARAMS)
    assert a == params_digest(dict(reversed(list(PARAMS.items()))))
    assert a != params_digest({**PARAMS, "seed": 4})
    assert len(a) == 12 and set(a) <= set("0123456789abcdef")
