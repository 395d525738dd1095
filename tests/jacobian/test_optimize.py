"""ftrobot.jacobian.columns, ftrobot.jacobian.optimize and ``ftrobot optimize-jacobian``."""

from __future__ import annotations

import inspect
import json
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from threadpoolctl import threadpool_limits

from ftrobot import (
    InvalidJacobianError,
    InvalidOptionError,
    canonical_jacobian,
    dh_to_urdf,
    fault_tolerance,
    load_arm,
    load_jacobian,
    post_failure_sigmas,
    synthesize,
)
from ftrobot.cli import main
from ftrobot.commands import optimize_jacobian as command
from ftrobot.jacobian.columns import (
    column_angles,
    revolute_columns,
    revolute_columns_and_derivatives,
    revolute_residuals,
)
from ftrobot.jacobian.optimize import (
    JacobianOptimization,
    eq4_bound,
    first_column,
    jacobian_csv,
    optimize_jacobian,
    post_failure_sigmas_with_gradient,
)

from conftest import assert_nontrivial_png, seeds


def _random_angles(rng: np.random.Generator, k: int) -> np.ndarray:
    return np.column_stack(
        [rng.uniform(0.05, math.pi - 0.05, k), rng.uniform(-4, 4, k), rng.uniform(-4, 4, k)]
    )


@pytest.fixture(scope="module")
def result() -> Iterator[JacobianOptimization]:
    with threadpool_limits(limits=1, user_api="blas"):
        yield optimize_jacobian(starts=3, seed=0)


# --- columns -------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_columns_are_revolute_for_any_angles(seed: int) -> None:
    rng = np.random.default_rng(seed)
    length = float(rng.uniform(0.1, 5.0))
    angles = rng.uniform(-10, 10, size=(9, 3))
    res = revolute_residuals(
        np.column_stack([first_column(length), revolute_columns(angles, length)]), length
    )
    assert res.max_residual <= 1e-14 * max(1.0, length)


@settings(max_examples=40, deadline=None)
@given(seed=seeds)
def test_column_angles_invert_revolute_columns(seed: int) -> None:
    rng = np.random.default_rng(seed)
    length = float(rng.uniform(0.1, 5.0))
    cols = revolute_columns(_random_angles(rng, 7), length)
    back = revolute_columns(column_angles(cols), length)
    np.testing.assert_allclose(back, cols, atol=1e-13 * max(1.0, length))


def test_column_derivatives_equal_central_differences() -> None:
    rng = np.random.default_rng(3)
    angles, length, h = _random_angles(rng, 6), 1.7, 1e-6
    _, d = revolute_columns_and_derivatives(angles, length)
    for p in range(3):
        step = np.zeros_like(angles)
        step[:, p] = h
        numeric = (
            revolute_columns(angles + step, length) - revolute_columns(angles - step, length)
        ) / (2 * h)
        # Central differences of sines and cosines: error h^2 |f'''| / 6 <= 1e-12 * L.
        np.testing.assert_allclose(d[:, p, :], numeric.T, atol=1e-9)


def test_bad_columns_input_is_refused() -> None:
    with pytest.raises(InvalidOptionError, match="k x 3"):
        revolute_columns(np.zeros((4, 2)))
    with pytest.raises(InvalidOptionError, match="k x 3"):
        revolute_columns([[0.0, np.nan, 0.0]])
    for bad in (0.0, -1.0, math.inf, math.nan, "x"):
        with pytest.raises(InvalidOptionError, match="length"):
            revolute_columns(np.zeros((1, 3)), bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidJacobianError, match="w = 0"):
        column_angles(np.zeros((6, 2)))
    with pytest.raises(InvalidJacobianError, match="6 x k"):
        column_angles(np.zeros((5, 2)))


# --- post-failure sigmas and their gradient ----------------------------------------


@settings(max_examples=30, deadline=None)
@given(seed=seeds)
def test_sigmas_equal_numpy_svd(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(7, 11))
    jac = rng.normal(size=(6, n))
    sigma, second, _ = post_failure_sigmas_with_gradient(jac)
    reference = post_failure_sigmas(jac)
    for f in range(n):
        sv = np.linalg.svd(np.delete(jac, f, axis=1), compute_uv=False)
        # sigma from the eigenvalue of ^fJ ^fJ^T: an absolute error of about eps sigma_1^2 in
        # the eigenvalue is an error of eps sigma_1^2 / (2 sigma) in sigma itself
        tol = 64 * np.finfo(float).eps * sv[0] ** 2 / sv[-1]
        assert abs(sigma[f] - reference[f]) <= max(tol, 1e-9 * reference[f])
        assert second[f] == pytest.approx(sv[-2], rel=1e-9)


def test_sigma_gradient_equals_central_differences() -> None:
    rng = np.random.default_rng(5)
    jac, h = rng.normal(size=(6, 7)), 1e-6
    sigma, second, grad = post_failure_sigmas_with_gradient(jac)
    assert np.all((second - sigma) / sigma > 1e-2)  # simple least eigenvalues: smooth here
    for r in range(6):
        for k in range(7):
            step = np.zeros_like(jac)
            step[r, k] = h
            plus = post_failure_sigmas(jac + step)
            minus = post_failure_sigmas(jac - step)
            np.testing.assert_allclose(grad[:, r, k], (plus - minus) / (2 * h), atol=1e-7)


# --- the Eq. (4) bound ---------------------------------------------------------------


@pytest.mark.parametrize("n", [7, 8, 10])
@pytest.mark.parametrize("length", [0.5, 1.0, 3.0])
def test_bound_is_k_of_the_scaled_canonical_jacobian(n: int, length: float) -> None:
    # Eq. (5)'s construction has column norm sqrt(m/n); scaled to norm c it is isotropic.
    c = math.sqrt(1.0 + length**2)
    jac = canonical_jacobian(6, n) * c / math.sqrt(6 / n)
    np.testing.assert_allclose(np.linalg.norm(jac, axis=0), c, rtol=1e-12)
    assert fault_tolerance(jac).k == pytest.approx(eq4_bound(n, length), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(seed=seeds)
def test_bound_holds_for_any_revolute_jacobian(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, length = int(rng.integers(7, 10)), float(rng.uniform(0.2, 3.0))
    jac = revolute_columns(rng.uniform(-4, 4, size=(n, 3)), length)
    assert fault_tolerance(jac).k <= eq4_bound(n, length) * (1 + 1e-12)


# --- the optimiser ---------------------------------------------------------------------


def test_acceptance_k_and_exact_revolute_columns(result: JacobianOptimization) -> None:
    assert result.k >= 0.57
    assert result.k <= result.bound
    assert result.bound == pytest.approx(math.sqrt(2 / 6), rel=1e-15)
    assert result.gap == pytest.approx(result.bound - result.k)
    j = result.jacobian
    assert j.shape == (6, 7)
    assert np.abs(np.linalg.norm(j[3:], axis=0) - 1).max() <= 1e-9
    assert np.abs(np.einsum("ij,ij->j", j[:3], j[3:])).max() <= 1e-9
    assert np.abs(np.linalg.norm(j[:3], axis=0) - 1).max() <= 1e-9
    assert result.residuals.max_residual <= 1e-9
    np.testing.assert_array_equal(j[:, 0], [1, 0, 0, 0, 1, 0])
    assert result.k == pytest.approx(fault_tolerance(j).k, abs=1e-15)
    # At the maximum every joint's failure is the worst one (the n constraints are active).
    np.testing.assert_allclose(result.sigma_after_failure, result.k, atol=1e-8)
    assert result.sigma_gap > 0.1  # the epigraph's constraints are smooth at the solution


def test_every_start_is_recorded_and_improves(result: JacobianOptimization) -> None:
    assert [s.index for s in result.starts] == [0, 1, 2]
    assert result.k == max(s.k for s in result.starts)
    for s in result.starts:
        assert s.history[0] == s.k_start
        assert s.history[s.warm_iterations] == pytest.approx(s.k_warm, abs=1e-12)
        assert len(s.history) == s.warm_iterations + s.iterations + 1
        assert s.k_start < s.k_warm <= s.k
        assert fault_tolerance(s.jacobian).k == pytest.approx(s.k, abs=1e-15)


def test_deterministic_and_start_streams_independent_of_the_count(
    result: JacobianOptimization,
) -> None:
    with threadpool_limits(limits=1, user_api="blas"):
        again = optimize_jacobian(starts=2, seed=0)
        other = optimize_jacobian(starts=1, seed=1)
    for a, b in zip(again.starts, result.starts[:2], strict=True):
        np.testing.assert_array_equal(a.jacobian, b.jacobian)
        np.testing.assert_array_equal(a.history, b.history)
    assert other.starts[0].k_start != result.starts[0].k_start


def test_other_length_scale_and_more_joints() -> None:
    with threadpool_limits(limits=1, user_api="blas"):
        scaled = optimize_jacobian(starts=1, seed=0, length=2.0)
        eight = optimize_jacobian(joints=8, starts=1, seed=0)
    assert np.abs(np.linalg.norm(scaled.jacobian[:3], axis=0) - 2.0).max() <= 1e-9
    assert scaled.residuals.max_residual <= 1e-9
    assert scaled.column_norm == pytest.approx(math.sqrt(5))
    assert 0 < scaled.k <= scaled.bound
    assert eight.jacobian.shape == (6, 8)
    assert 0 < eight.k <= eight.bound * (1 + 1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joints": 6}, r"number of joints must be in 7\.\.24 \(fault tolerance in the 6-D task"),
        ({"joints": 10**6}, r"number of joints must be in 7\.\.24"),
        ({"joints": 7.5}, "whole number"),
        ({"joints": True}, "whole number"),
        ({"starts": 0}, r"number of starts must be in 1\.\."),
        ({"seed": -1}, r"the seed must be in 0\.\."),
        ({"length": 0.0}, "finite length > 0"),
        ({"length": -1.0}, "finite length > 0"),
        ({"length": math.nan}, "finite length > 0"),
    ],
)
def test_bad_arguments_are_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(InvalidOptionError, match=match):
        optimize_jacobian(**kwargs)  # type: ignore[arg-type]


def test_csv_reads_back_bit_for_bit(result: JacobianOptimization, tmp_path: Path) -> None:
    path = tmp_path / "J.csv"
    path.write_text(jacobian_csv(result.jacobian))
    np.testing.assert_array_equal(load_jacobian(path), result.jacobian)


@pytest.mark.parametrize("order", [None, "7642315"])
def test_synthesized_robot_has_the_csv_k(
    result: JacobianOptimization, tmp_path: Path, order: str | None
) -> None:
    path = tmp_path / "J.csv"
    path.write_text(jacobian_csv(result.jacobian))
    syn = synthesize(load_jacobian(path), order, realize="check")
    assert syn.projection_change <= 1e-12
    projected = synthesize(load_jacobian(path), order)  # the default: project
    assert projected.projection_change <= 1e-12
    urdf = tmp_path / "opt.urdf"
    urdf.write_text(dh_to_urdf(syn.dh, "opt"))
    arm = load_arm(urdf)
    assert arm.k(arm.design_q) == pytest.approx(fault_tolerance(load_jacobian(path)).k, abs=1e-6)


def test_plot(result: JacobianOptimization, tmp_path: Path) -> None:
    from ftrobot.plots.optimize import plot_optimization

    assert_nontrivial_png(plot_optimization(result, tmp_path / "conv.png"))


# --- the command -------------------------------------------------------------------------


def test_command_defaults_are_the_library_defaults() -> None:
    from ftrobot.jacobian import optimize

    params = inspect.signature(optimize_jacobian).parameters
    assert command.DEFAULT_JOINTS == params["joints"].default == optimize.DEFAULT_JOINTS
    assert command.DEFAULT_STARTS == params["starts"].default == optimize.DEFAULT_STARTS
    assert command.DEFAULT_LENGTH == params["length"].default == optimize.DEFAULT_LENGTH
    assert command.MAX_STARTS == optimize.MAX_STARTS
    assert command.MAX_JOINTS == optimize.MAX_JOINTS


def test_command_writes_csv_json_plot_and_design_reads_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out1, out2, js = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "r.json"
    args = ["optimize-jacobian", "--starts", "2", "--seed", "4"]
    assert main([*args, "--out", str(out1), "--json", str(js), "--plot", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "K (Eq. 3):" in text and "Eq. (4) bound" in text and "residuals" in text
    assert main([*args, "--out", str(out2)]) == 0
    assert out1.read_bytes() == out2.read_bytes()  # deterministic for a seed
    data = json.loads(js.read_text())
    assert data["k"] >= 0.57 and data["joints"] == 7 and data["starts"] == 2
    assert (
        max(data["norm_residual"], data["orthogonality_residual"], data["length_residual"]) <= 1e-9
    )
    assert data["gap"] == pytest.approx(data["k_bound"] - data["k"])
    assert len(data["start_results"]) == 2 and data["start_results"][0]["history"]
    np.testing.assert_array_equal(np.array(data["jacobian"]), load_jacobian(out1))
    assert_nontrivial_png(tmp_path / command.PLOT_NAME)
    design_json = tmp_path / "d.json"
    assert main(["design", "--jacobian", str(out1), "--json", str(design_json)]) == 0
    design = json.loads(design_json.read_text())
    assert design["projection_change"] <= 1e-12
    assert design["k_design"] == pytest.approx(data["k"], abs=1e-12)


@pytest.mark.parametrize(
    "argv",
    [
        ["--joints", "6"],
        ["--joints", "1000"],
        ["--joints", "seven"],
        ["--length", "0"],
        ["--length", "-1"],
        ["--length", "nan"],
        ["--starts", "0"],
        ["--seed", "-3"],
    ],
)
def test_command_bad_options_exit_2_with_one_line(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["optimize-jacobian", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1


def test_command_refuses_bad_output_paths_before_optimising(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for argv in (
        ["--plot", str(a_file)],
        ["--out", str(tmp_path)],
        ["--out", str(tmp_path / "missing" / "J.csv")],
        ["--out", str(tmp_path / "J.csv"), "--json", str(tmp_path / "J.csv")],
    ):
        assert main(["optimize-jacobian", *argv]) == 2, argv
        captured = capsys.readouterr()
        assert captured.out == "" and len(captured.err.strip().splitlines()) == 1, argv
    assert a_file.read_text() == "x"


@pytest.mark.parametrize("shape", [(5, 7), (7, 6), (6, 6)])
def test_design_refuses_a_jacobian_file_that_is_not_6_by_n(
    shape: tuple[int, int], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(jacobian_csv(np.ones(shape)))
    assert main(["design", "--jacobian", str(path)]) == 2
    captured = capsys.readouterr()
    assert len(captured.err.strip().splitlines()) == 1
    assert "Jacobian" in captured.err


def test_the_committed_optimised_jacobian_meets_the_acceptance() -> None:
    """``docs/data/jacobian_optimized.csv``, the input of the optimised ranking: K >= 0.57 with
    |w_i| = 1, w_i . v_i = 0 and |v_i| = 1 m within 1e-9, and the robot synthesized from it
    has that K at its design point within 1e-6."""
    from conftest import REPO

    jac = load_jacobian(REPO / "docs" / "data" / "jacobian_optimized.csv")
    assert jac.shape == (6, 7)
    k = fault_tolerance(jac).k
    assert k >= 0.57
    res = revolute_residuals(jac)
    for name in ("norm", "orthogonality", "length"):
        assert np.max(getattr(res, name)) <= 1e-9, name
    syn = synthesize(jac, range(1, 8))
    assert abs(fault_tolerance(syn.jacobian).k - k) <= 1e-6
