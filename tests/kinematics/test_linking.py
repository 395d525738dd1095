"""Callees linked into their callers as compiled code (ftrobot.kinematics.linking)."""

from __future__ import annotations

import os
import subprocess
import sys

import numba as nb

from ftrobot.kinematics import kernel_cache, linking

from conftest import REPO


@nb.njit
def _callee(x):
    return x * 2.0 + 1.0


@nb.njit
def _caller(x):
    return _callee(x) - 1.0


def test_a_caller_calls_its_callee_as_compiled_and_gets_the_same_number() -> None:
    assert linking.link_as_compiled()  # installed (the kernel modules' import did it already)
    assert _caller(3.0) == 6.0
    ir = _caller.inspect_llvm(_caller.signatures[0])
    defines = [line for line in ir.splitlines() if line.startswith("define")]
    callee = next(line for line in defines if "_callee" in line)
    name = callee.split("@", 1)[1].split("(", 1)[0]
    caller = next(line for line in defines if "_caller" in line)
    assert name not in caller
    body = ir.split(caller, 1)[1].split("\n}\n", 1)[0]
    assert f"@{name}(" in body, "the callee was inlined into the caller"
    # the callee's attributes (by group number) hold noinline and optnone
    group = callee.rsplit("#", 1)[1].split()[0]
    attrs = next(line for line in ir.splitlines() if line.startswith(f"attributes #{group} "))
    assert "noinline" in attrs and "optnone" in attrs


def test_the_switch_turns_it_off_and_gives_the_kernels_another_stamp() -> None:
    code = (
        "from ftrobot.kinematics import k_kernel, linking, kernel_cache\n"
        "stamp = k_kernel.k_measure._cache._cache_file._source_stamp[1]\n"
        "print(linking.link_as_compiled(), stamp == kernel_cache.sources_digest())\n"
    )
    env = {**os.environ, linking.ENV_SWITCH: "0", "PYTHONPATH": str(REPO)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["False", "False"]
    assert kernel_cache.sources_digest()  # and in this process the plain digest is the stamp
