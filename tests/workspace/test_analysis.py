"""The analyze command: determinism, resume after interruption, bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ftrobot import IKOptions, StoreError, load_robot
from ftrobot.cli import main
from ftrobot.workspace.analysis import analyze
from ftrobot.workspace.options import VolumeOptions
from ftrobot.workspace.run_store import params_digest

from conftest import REPO

BASE = ["--samples", "3000", "--chunk", "1000", "--reach-samples", "20000", "--no-progress"]


def _measures(path: Path) -> dict:  # type: ignore[type-arg]
    data = json.loads(path.read_text())
    return {"r_max": data["r_max_m"], "measures": data["measures"], "counts": data["counts"]}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:  # type: ignore[type-arg]
    d = tmp_path_factory.mktemp("ref")
    out = d / "ref.json"
    assert (
        main(
            [
                "analyze",
                "robot1",
                *BASE,
                "--store",
                str(d / "s"),
                "--json",
                str(out),
                "--plot",
                str(d / "plots"),
            ]
        )
        == 0
    )
    assert (d / "plots" / "robot1_convergence.png").stat().st_size > 10_000
    assert "V_FT(K>0.2)" in (d / "plots" / "robot1_convergence.csv").read_text()
    return _measures(out)


def test_json_stable_interface(reference) -> None:  # type: ignore[no-untyped-def]
    for name in ("V_r", "V_6d", "V_FT(K>0.2)", "V_FT(K>0)"):
        m = reference["measures"][name]
        assert {"value", "unit", "percent", "percent_stderr", "ci95_percent"} <= set(m)
        lo, hi = m["ci95_percent"]
        assert lo <= m["percent"] <= hi
    assert reference["measures"]["V_r"]["unit"] == "m^3"
    assert reference["measures"]["V_6d"]["unit"] == "m^3 rad^3"


def test_resume_after_lost_chunk_gives_same_numbers(reference, tmp_path) -> None:  # type: ignore[no-untyped-def]
    store = tmp_path / "s"
    assert main(["analyze", "robot1", *BASE, "--store", str(store)]) == 0
    chunks = sorted(store.glob("chunk_*.npz"))
    assert len(chunks) == 3
    chunks[1].unlink()
    out = tmp_path / "resumed.json"
    assert (
        main(
            [
                "analyze",
                "robot1",
                *BASE,
                "--store",
                str(store),
                "--resume",
                "--json",
                str(out),
                "--workers",
                "1",
            ]
        )
        == 0
    )
    assert _measures(out) == reference


def test_interrupted_run_keeps_chunks_and_resumes(reference, tmp_path) -> None:  # type: ignore[no-untyped-def]
    arm = load_robot("robot1")
    options = VolumeOptions(samples=3000, chunk=1000)
    seen = []

    def interrupt(done: int) -> None:
        seen.append(done)
        if len(seen) == 3:  # the first report is 0, then one per chunk
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        analyze(arm, options, reach_samples=20_000, store=tmp_path, progress=interrupt)
    assert len(list(tmp_path.glob("chunk_*.npz"))) == 2
    result = analyze(arm, options, reach_samples=20_000, store=tmp_path, resume=True)
    got = {n: e.to_dict() for n, e in result.report.measures.items()}
    assert got == reference["measures"]


def test_ctrl_c_from_the_shell_then_resume(reference, tmp_path) -> None:  # type: ignore[no-untyped-def]
    store = tmp_path / "s"
    cmd = [
        sys.executable,
        "-m",
        "ftrobot.cli",
        "analyze",
        "robot1",
        "--samples",
        "60000",
        "--chunk",
        "1000",
        "--reach-samples",
        "20000",
        "--no-progress",
        "--store",
        str(store),
    ]
    # A background job of a non-interactive shell (as CI may be) inherits SIGINT ignored;
    # give the child the default disposition so that Python raises KeyboardInterrupt.
    proc = subprocess.Popen(
        cmd,
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.time() + 120
    while time.time() < deadline and len(list(store.glob("chunk_*.npz"))) < 3:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert b"saved" in err
    kept = len(list(store.glob("chunk_*.npz")))
    assert 3 <= kept < 60
    out = tmp_path / "r.json"
    assert (
        main(["analyze", "robot1", *BASE, "--store", str(store), "--resume", "--json", str(out)])
        == 0
    )
    assert _measures(out) == reference


def test_store_with_other_parameters_is_refused(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    store = tmp_path / "s"
    assert main(["analyze", "robot1", *BASE, "--store", str(store)]) == 0
    before = {p.name: p.read_bytes() for p in store.iterdir()}
    capsys.readouterr()
    assert main(["analyze", "robot1", *BASE, "--store", str(store), "--seed", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "other parameters" in err
    assert {p.name: p.read_bytes() for p in store.iterdir()} == before


def test_corrupt_resume_file(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    store = tmp_path / "s"
    assert main(["analyze", "robot1", *BASE, "--store", str(store)]) == 0
    chunk = sorted(store.glob("chunk_*.npz"))[0]
    chunk.write_bytes(b"not a zip file")
    capsys.readouterr()
    assert main(["analyze", "robot1", *BASE, "--store", str(store), "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "corrupt" in err
    assert chunk.read_bytes() == b"not a zip file"  # left for the user to inspect
    (store / "manifest.json").write_text("{oops")
    assert main(["analyze", "robot1", *BASE, "--store", str(store), "--resume"]) == 2
    with pytest.raises(StoreError):
        analyze(
            load_robot("robot1"),
            VolumeOptions(samples=10),
            reach_samples=100,
            store=store,
            resume=True,
        )


@pytest.mark.parametrize(
    "argv,match",
    [
        (["analyze", "robot1", "--samples", "0"], "positive"),
        (["analyze", "robot1", "--samples", "-5"], "positive"),
        (["analyze", "robot1", "--k-min", "-0.1"], "K threshold"),
        (["analyze", "robot1", "--k-min", "abc"], "K threshold"),
        (["analyze", "robot1", "--gamma", "1.5"], "gamma"),
        (["analyze", "robot9"], "robot1"),
        (["analyze", "robot1", "--tip", "hand"], "available frames"),
        (["analyze", "robot1", "--restarts", "-1"], "restarts"),
        (["analyze", "missing.urdf"], "does not exist"),
    ],
)
def test_bad_input(argv, match, capsys, tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--no-progress", "--reach-samples", "100"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err, err


def test_same_numbers_for_any_worker_count(tmp_path) -> None:  # type: ignore[no-untyped-def]
    arm = load_robot("robot2")
    a = analyze(arm, VolumeOptions(samples=2000, chunk=2000), reach_samples=5000)
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    out = tmp_path / "b.json"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "ftrobot.cli",
            "analyze",
            "robot2",
            "--samples",
            "2000",
            "--chunk",
            "333",
            "--reach-samples",
            "5000",
            "--no-progress",
            "--store",
            str(tmp_path / "s"),
            "--json",
            str(out),
        ],
        cwd=REPO,
        env=env,
        check=True,
        capture_output=True,
    )
    b = json.loads(out.read_text())
    assert b["r_max_m"] == a.r_max
    assert b["measures"] == {n: e.to_dict() for n, e in a.report.measures.items()}
    assert np.isfinite(b["k_design"])


SMALL = VolumeOptions(samples=400, chunk=200, restarts=2, seed=4)


def test_workspace_points_are_the_samples_positions() -> None:
    from ftrobot.workspace.classify import POS_ANY
    from ftrobot.workspace.sampling import workspace_samples

    arm = load_robot("robot1")
    result = analyze(arm, SMALL, reach_samples=2000)
    points = result.workspace_points(limit=50)
    keep = np.flatnonzero(result.results.flags & POS_ANY)[:50]
    assert len(points["position"]) == len(keep) > 0
    radius = SMALL.radius_factor * result.r_max
    lower, upper = arm.lower, arm.upper
    block = workspace_samples(SMALL.seed, 0, SMALL.samples, radius, lower, upper, SMALL.restarts)
    np.testing.assert_array_equal(points["position"], block.positions[keep].round(6))


def test_default_store_folder_and_params_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ftrobot.workspace import analysis as module

    monkeypatch.chdir(tmp_path)
    arm = load_robot("robot1")
    first = analyze(arm, SMALL, reach_samples=2000, store=True)
    params = module.run_params(arm, SMALL, IKOptions(), 2000)
    assert first.store == Path("results") / "runs" / f"robot1-{params_digest(params)}"
    assert len(list(first.store.glob("chunk_*.npz"))) == 2

    def no_reach(*args: object, **kwargs: object) -> None:
        raise AssertionError("R_max computed again")

    monkeypatch.setattr(module, "max_reach", no_reach)
    other = VolumeOptions(samples=400, chunk=200, restarts=3, seed=4)
    with pytest.raises(StoreError, match="other parameters"):
        analyze(arm, other, reach_samples=2000, store=first.store)
    resumed = analyze(arm, SMALL, reach_samples=2000, store=first.store, resume=True)
    assert resumed.reach.to_dict() == first.reach.to_dict()  # from the manifest
    got = {n: e.to_dict() for n, e in resumed.report.measures.items()}
    assert got == {n: e.to_dict() for n, e in first.report.measures.items()}


def test_wrist_reach_from_the_shared_sample_rule() -> None:
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.workspace.reach import wrist_reach, wrist_reach_samples

    arm = load_robot("robot2")
    result = analyze(arm, VolumeOptions(samples=50, restarts=0, seed=1), reach_samples=30_000)
    assert result.wrist == wrist_reach(BatchEngine(arm), wrist_reach_samples(30_000), seed=1)
    no_test = VolumeOptions(samples=50, restarts=0, seed=1, wrist_test=False)
    plain = analyze(arm, no_test, reach_samples=2000)
    assert plain.wrist is None


def test_resumed_json_is_bit_identical_at_float32_boundaries(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The whole JSON (workspace points and their K included), timing aside, and a K threshold
    chosen between a sample's K and its float32 rounding: a store that kept float32 would count
    that sample differently after a resume."""
    fresh = analyze(
        load_robot("robot1"), VolumeOptions(samples=2000, chunk=500), reach_samples=20_000
    )
    k = fresh.results.k_design[np.isfinite(fresh.results.k_design)]
    k = k[k.astype(np.float32).astype(float) != k]
    assert len(k) > 0
    rounded = float(np.float32(k[0]))
    threshold = float((k[0] + rounded) / 2)  # strictly between the two
    assert min(k[0], rounded) < threshold < max(k[0], rounded)
    argv = ["analyze", "robot1", "--samples", "2000", "--chunk", "500", "--reach-samples", "20000"]
    argv += ["--k-min", repr(threshold), "--no-progress", "--store", str(tmp_path / "s")]
    assert main([*argv, "--json", str(tmp_path / "a.json")]) == 0
    for chunk in sorted((tmp_path / "s").glob("chunk_*.npz"))[1::2]:
        chunk.unlink()  # an interrupted run: every other chunk lost
    assert main([*argv, "--resume", "--json", str(tmp_path / "b.json")]) == 0
    first, second = (json.loads((tmp_path / f"{n}.json").read_text()) for n in "ab")
    for data in (first, second):
        data.pop("seconds")
    assert first == second


def test_resumed_self_motion_reads_its_saved_loops(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The loops are saved with the chunks; a resumed run reads them instead of tracing again."""
    from ftrobot.workspace import analysis as module
    from ftrobot.workspace.run_store import RunStore

    arm = load_robot("robot1")
    options = VolumeOptions(samples=150, chunk=100, restarts=1, seed=4, self_motion=True)
    store = tmp_path / "s"
    first = analyze(arm, options, reach_samples=2000, store=store)
    assert first.self_motion is not None and first.self_motion.seconds > 0
    assert (store / "loops_values.npz").is_file()

    def no_trace(*args: object, **kwargs: object) -> None:
        raise AssertionError("loops traced again")

    real_trace = module.self_motion_volumes
    monkeypatch.setattr(module, "self_motion_volumes", no_trace)
    for exact in (True, False):  # the threshold mode may read the every-point loops
        again = analyze(
            arm, options, reach_samples=2000, store=store, resume=True, exact_loop_k=exact
        )
        assert again.self_motion is not None and again.self_motion.seconds == 0.0
        assert again.self_motion.exact_k
        for a, b in zip(first.self_motion.loops, again.self_motion.loops, strict=True):
            np.testing.assert_array_equal(a, b)
        assert again.to_json()["measures"] == first.to_json()["measures"]

    # a threshold-mode run saves its own file, which an every-point resume does not take
    monkeypatch.setattr(module, "self_motion_volumes", real_trace)
    banded_store = tmp_path / "b"
    banded = analyze(arm, options, reach_samples=2000, store=banded_store, exact_loop_k=False)
    assert sorted(p.name for p in banded_store.glob("loops_*")) == ["loops_bands.npz"]
    exact = analyze(arm, options, reach_samples=2000, store=banded_store, resume=True)
    assert exact.self_motion is not None and exact.self_motion.seconds > 0  # traced
    assert exact.to_json()["measures"] == banded.to_json()["measures"]

    # a damaged file is named, left in place, and the run refused
    params = module.run_params(arm, options, IKOptions(), 2000)
    saved = first.self_motion.loops._asdict()
    RunStore(store, params).save_arrays("loops_values", {**saved, "stop": saved["stop"][:-1]})
    with pytest.raises(StoreError, match=r"loops_values\.npz is corrupt \(stop is a"):
        analyze(arm, options, reach_samples=2000, store=store, resume=True)
    RunStore(store, {**params, "robot": "other"}).save_arrays("loops_values", saved)
    with pytest.raises(StoreError, match="other parameters"):
        analyze(arm, options, reach_samples=2000, store=store, resume=True)
    (store / "loops_values.npz").write_bytes(b"not a zip file")
    with pytest.raises(StoreError, match=r"loops_values\.npz is corrupt"):
        analyze(arm, options, reach_samples=2000, store=store, resume=True)
    assert (store / "loops_values.npz").read_bytes() == b"not a zip file"
