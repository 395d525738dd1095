"""Tests of ftrobot.validate: numbers, paths and ids, and their argparse adapters."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ftrobot import validate as v
from ftrobot.exceptions import FtrobotError, InvalidOptionError, OptionValueError
from ftrobot.jacobian.fault_tolerance import fault_tolerance

from conftest import random_realizable_jacobian


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("12", 12),
        ("+4", 4),
        (" 7 ", 7),
        ("1e6", 10**6),
        ("1E6", 10**6),
        ("2.5e1", 25),
        ("1_000", 1000),
        ("9007199254740993", 2**53 + 1),  # exact: a float would round it
        ("9.007199254740993e15", 2**53 + 1),
        (3.0, 3),
        (np.int64(5), 5),
    ],
)
def test_integer_accepts_whole_numbers_exactly(text: object, expected: int) -> None:
    got = v.integer(text, "--n")
    assert got == expected and type(got) is int


@pytest.mark.parametrize(
    "text",
    [
        "2.5e0",
        "2.5",
        "1e-3",
        "abc",
        "",
        "nan",
        "inf",
        "-inf",
        "0x10",
        "1e999999999",
        True,
        None,
        2.5,
    ],
)
def test_integer_refuses_what_is_not_a_whole_number(text: object) -> None:
    with pytest.raises(OptionValueError, match=r"^--n must be an integer; got ") as e:
        v.integer(text, "--n")
    assert e.value.option == "--n" and e.value.value == text


def test_errors_are_invalid_option_errors_with_their_data() -> None:
    with pytest.raises(InvalidOptionError) as e:
        v.count("0", "--samples")
    assert isinstance(e.value, FtrobotError) and isinstance(e.value, ValueError)
    assert isinstance(e.value, OptionValueError)
    assert e.value.requirement == "must be a positive integer in 1..1000000000"


def test_count_has_an_upper_bound_in_the_message() -> None:
    assert v.count("1e9") == v.MAX_SAMPLES == 10**9
    for bad in ("1e99", "1000000001", "0", "-5"):
        with pytest.raises(OptionValueError, match=r"--samples must be .* in 1\.\.1000000000"):
            v.count(bad)
    assert v.count("0", "--restarts", minimum=0, maximum=10) == 0
    with pytest.raises(OptionValueError, match=r"--restarts .* in 0\.\.10; got '11'"):
        v.count("11", "--restarts", minimum=0, maximum=10)


def test_seeds_are_non_negative_and_fit_int64() -> None:
    assert v.seed("0") == 0
    assert v.seed(str(v.MAX_SEED)) == 2**63 - 1
    np.random.default_rng(v.seed(str(v.MAX_SEED)))  # numpy takes the largest one
    assert np.int64(v.MAX_SEED) == v.MAX_SEED
    for bad in ("-1", str(2**63), "1.5", "x"):
        with pytest.raises(
            OptionValueError, match=r"--seed must be .* in 0\.\.9223372036854775807"
        ):
            v.seed(bad)


def test_port_range() -> None:
    assert v.port("65535") == 65535 and v.port("1") == 1
    for bad in ("0", "65536", "-1", "80.5"):
        with pytest.raises(OptionValueError, match=r"--port must be an integer in 1\.\.65535"):
            v.port(bad)


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "1e400", "abc", "", None, True])
def test_finite_float_refuses_non_numbers(text: object) -> None:
    with pytest.raises(OptionValueError, match=r"^--x must be a finite number"):
        v.finite_float(text, "--x")


def test_finite_float_bounds() -> None:
    assert v.finite_float("-1.5e-3", "--x") == -1.5e-3
    assert v.finite_float("0.25", "--x", minimum=0.0, maximum=1.0) == 0.25
    with pytest.raises(OptionValueError, match=r"in 0\.\.1; got '1\.5'"):
        v.finite_float("1.5", "--x", minimum=0.0, maximum=1.0)
    assert v.fraction("1") == 1.0
    with pytest.raises(OptionValueError, match=r"^--gamma must be a finite number in 0\.\.1"):
        v.fraction("-0.1")


def test_k_threshold_range() -> None:
    assert v.k_threshold("0") == 0.0 and v.k_threshold("0.2") == 0.2
    assert v.k_threshold("1000") == v.MAX_K_THRESHOLD
    for bad in ("nan", "inf", "-0.1", "1001"):
        with pytest.raises(OptionValueError, match=r"^--k-min must be"):
            v.k_threshold(bad)
    with pytest.raises(OptionValueError, match=r"in 0\.\.1\.5 \(the largest K it can reach\)"):
        v.k_threshold("2", ceiling=1.5)


@settings(max_examples=200, deadline=None)
@given(
    m=st.integers(1, 6),
    extra=st.integers(1, 4),
    seed=st.integers(0, 2**32 - 1),
    scale=st.floats(1e-3, 1e3),
)
# A column 14,000 times shorter than the other: the sum of all squares less the largest
# cancelled, and the ceiling came out 5.6e-9 (relative) below K.
@example(m=1, extra=1, seed=117, scale=1.0)
def test_k_ceiling_bounds_k_of_any_jacobian(m: int, extra: int, seed: int, scale: float) -> None:
    rng = np.random.default_rng(seed)
    jac = scale * rng.normal(size=(m, m + extra)) * rng.uniform(0, 2, size=m + extra)
    k = fault_tolerance(jac).k
    # m = 1 reaches the bound: allow the rounding of the SVD against the sum of squares.
    assert k <= v.k_ceiling(np.linalg.norm(jac, axis=0), m) * (1 + 1e-9)
    # Looser column bounds give a looser ceiling, never a tighter one.
    assert v.k_ceiling(np.linalg.norm(jac, axis=0) * 1.5, m) >= v.k_ceiling(
        np.linalg.norm(jac, axis=0), m
    )


@pytest.mark.parametrize("n", [2, 3, 7])
def test_k_ceiling_is_reached_by_a_row_of_equal_entries(n: int) -> None:
    """m = 1, J = c [1 ... 1]: K^2 = (n-1) c^2 and the ceiling is the same."""
    c = 0.7
    jac = np.full((1, n), c)
    assert fault_tolerance(jac).k == pytest.approx(v.k_ceiling(np.full(n, c), 1), rel=1e-12)
    assert fault_tolerance(jac).k == pytest.approx(c * math.sqrt(n - 1), rel=1e-12)


def test_max_k_threshold_is_out_of_reach_of_large_arms() -> None:
    """The docstring's argument: 100 joints, 100 m from every axis to the tool."""
    pose = v.k_ceiling(np.full(100, math.sqrt(1 + 100.0**2)), 6)
    position = v.k_ceiling(np.full(100, 100.0), 3)
    pose_m3 = v.k_ceiling(np.full(100, math.sqrt(1 + 100.0**2)), 3)
    assert max(pose, position, pose_m3) < 578 < v.MAX_K_THRESHOLD


def test_k_ceiling_holds_over_an_arms_configurations(robot1: Any) -> None:
    """Column j is at most sqrt(1 + r_j^2) with r_j the chain's length from joint j to the tool."""
    model = robot1.model
    lengths = [np.linalg.norm(model.jointPlacements[i].translation) for i in range(1, robot1.n + 1)]
    tool = np.linalg.norm(model.frames[robot1.tip_id].placement.translation)
    r = np.array([sum(lengths[j + 1 :]) + tool for j in range(robot1.n)])
    ceiling = v.k_ceiling(np.sqrt(1 + r**2), 6)
    rng = np.random.default_rng(3)
    for q in robot1.random_configurations(200, rng):
        jac = robot1.jacobian(q)
        assert np.all(np.linalg.norm(jac, axis=0) <= np.sqrt(1 + r**2) + 1e-9)
        assert robot1.k(q) <= ceiling


@settings(max_examples=200, deadline=None)
@given(n=st.integers(7, 12), seed=st.integers(0, 2**32 - 1), scale=st.floats(1e-3, 1e3))
def test_rotation_k_ceiling_bounds_k_of_revolute_jacobians(n: int, seed: int, scale: float) -> None:
    """Columns [p x w; w] with unit w: K <= sqrt((n-1)/3), whatever the lengths."""
    jac = random_realizable_jacobian(np.random.default_rng(seed), n, scale)
    assert fault_tolerance(jac).k <= v.rotation_k_ceiling(n) * (1 + 1e-12)


def test_rotation_k_ceiling_needs_a_redundant_arm() -> None:
    assert v.rotation_k_ceiling(7) == pytest.approx(math.sqrt(2), rel=1e-15)
    for bad in (6, 7.0, True):
        with pytest.raises(OptionValueError, match="joints >= 7"):
            v.rotation_k_ceiling(bad)  # type: ignore[arg-type]


def test_k_ceiling_refuses_bad_shapes() -> None:
    for norms, m in (([1.0, 1.0], 2), ([1.0, np.nan, 1.0], 1), ([1.0, -1.0], 1), ([1.0], 0)):
        with pytest.raises(OptionValueError):
            v.k_ceiling(norms, m)


def test_csv_list() -> None:
    assert v.csv_list("1, 2,3", "--orders", int) == [1, 2, 3]
    assert v.csv_list("robot1", "--robots") == ["robot1"]
    for bad in (",", "", " ", "1,,2", "1,", ",1"):
        with pytest.raises(OptionValueError, match=r"^--orders must be a comma-separated list"):
            v.csv_list(bad, "--orders", int, what="order")
    with pytest.raises(
        OptionValueError,
        match=r"item 'a' of the comma-separated list is not a valid order; got '1,a'",
    ):
        v.csv_list("1,a", "--orders", int, what="order")

    def sample_count(text: str) -> int:
        return v.count(text, "item")

    with pytest.raises(
        OptionValueError,
        match=r"item '2\.5' of the comma-separated list must be a positive integer in 1\.\.",
    ):
        v.csv_list("1,2.5", "--samples", sample_count)


def test_input_file(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("<robot/>")
    assert v.input_file(str(urdf), "ROBOT", "URDF file") == urdf
    with pytest.raises(OptionValueError, match=r"ROBOT is a directory, not a URDF file; got '"):
        v.input_file(str(tmp_path), "ROBOT", "URDF file")
    with pytest.raises(
        OptionValueError, match=r"must be an existing URDF file \(this one does not exist\)"
    ):
        v.input_file(str(tmp_path / "none.urdf"), "ROBOT", "URDF file")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OptionValueError, match=r"is not a regular file; give a URDF file"):
        v.input_file(fifo, "ROBOT", "URDF file")
    with pytest.raises(OptionValueError, match=r"character device|not a regular file"):
        v.input_file("/dev/null", "--workspace", "workspace result file")
    with pytest.raises(OptionValueError, match="must be the path of a"):
        v.input_file("", "ROBOT")


@pytest.mark.parametrize("name", ["robot1", "design_7_6_4", "arm-2.v1", "A"])
def test_identifier_accepts_file_safe_names(name: str) -> None:
    assert v.identifier(name, "--name") == name


@pytest.mark.parametrize(
    "name", ["", "../x", "a/b", "-x", ".hidden", "x" * 65, "bra\u00e7o", "a b"]
)
def test_identifier_refuses_others(name: str) -> None:
    with pytest.raises(OptionValueError, match=r"^--name must be 1\.\.64 letters"):
        v.identifier(name, "--name")


def test_joint() -> None:
    assert v.joint("7", 7) == 7
    with pytest.raises(OptionValueError, match=r"^--lock must be an integer in 1\.\.7"):
        v.joint("8", 7)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise ValueError(message)


def parser() -> _Parser:
    p = _Parser(prog="t")
    p.add_argument("--samples", type=v.count_arg(), default=100)
    p.add_argument("--seed", type=v.seed_arg(), default=0)
    p.add_argument("--port", type=v.port_arg())
    p.add_argument("--k-min", type=v.k_threshold_arg())
    p.add_argument("--gamma", type=v.fraction_arg())
    p.add_argument("--offset", type=v.float_arg(minimum=0.0))
    p.add_argument("--restarts", type=v.integer_arg(minimum=0))
    p.add_argument("--orders", type=v.csv_list_arg(int, "order"))
    p.add_argument("--urdf", type=v.input_file_arg("URDF file"))
    p.add_argument("--name", type=v.identifier_arg())
    return p


def test_argparse_adapters_convert(tmp_path: Path) -> None:
    (tmp_path / "a.urdf").write_text("<robot/>")
    argv = ["--samples", "1e6", "--seed", "5", "--port", "7000", "--k-min", "0.2"]
    argv += ["--gamma", "0.5", "--offset", "0.1", "--restarts", "0"]
    argv += ["--orders", "7642315,1234567", "--urdf", str(tmp_path / "a.urdf"), "--name", "robot1"]
    args = parser().parse_args(argv)
    assert (args.samples, args.seed, args.port, args.k_min) == (10**6, 5, 7000, 0.2)
    assert (args.gamma, args.offset, args.restarts) == (0.5, 0.1, 0)
    assert args.orders == [7642315, 1234567] and args.urdf == tmp_path / "a.urdf"
    assert parser().parse_args([]).samples == 100


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--samples", "2.5e0"],
            "argument --samples: must be a positive integer in 1..1000000000; ",
        ),
        (
            ["--samples", "1e99"],
            "argument --samples: must be a positive integer in 1..1000000000; ",
        ),
        (["--seed", "-1"], "argument --seed: must be an integer in 0..9223372036854775807"),
        (["--port", "65536"], "argument --port: must be an integer in 1..65535"),
        (["--k-min", "nan"], "argument --k-min: must be a K threshold: a finite number >= 0"),
        (["--k-min", "1e4"], "argument --k-min: must be a K threshold in 0..1000"),
        (["--gamma", "2"], "argument --gamma: must be a finite number in 0..1"),
        (["--orders", ","], "argument --orders: must be a comma-separated list of orders"),
        (["--urdf", "."], "argument --urdf: is a directory, not a URDF file"),
        (["--name", "../x"], "argument --name: must be 1..64 letters"),
    ],
)
def test_argparse_adapters_give_one_line_with_the_limit(argv: list[str], message: str) -> None:
    with pytest.raises(ValueError) as e:
        parser().parse_args(argv)
    text = str(e.value)
    assert text.startswith(message) and "\n" not in text
    assert f"got {argv[1]!r}" in text
