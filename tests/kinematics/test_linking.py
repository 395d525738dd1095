"""Callees linked into their callers as compiled code (ftrobot.kinematics.linking), on request."""

from __future__ import annotations

import os
import subprocess
import sys

from ftrobot.kinematics import linking

from conftest import REPO

TOY = """
import numba as nb
from ftrobot.kinematics import k_kernel, kernel_cache, linking

@nb.njit
def _callee(x):
    return x * 2.0 + 1.0

@nb.njit
def _caller(x):
    return _callee(x) - 1.0

stamp = k_kernel.k_measure._cache._cache_file._source_stamp[1]
print(linking.link_as_compiled(), stamp == kernel_cache.sources_digest(), _caller(3.0))
print(_caller.inspect_llvm(_caller.signatures[0]))
"""


def _toy(switch: str | None) -> tuple[list[str], str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop(linking.ENV_SWITCH, None)
    if switch is not None:
        env[linking.ENV_SWITCH] = switch
    out = subprocess.run(
        [sys.executable, "-c", TOY], env=env, capture_output=True, text=True, check=True
    ).stdout
    first, ir = out.split("\n", 1)
    return first.split(), ir


def _callee_is_called_as_compiled(ir: str) -> bool:
    defines = [line for line in ir.splitlines() if line.startswith("define")]
    callee = next((line for line in defines if "_callee" in line), None)
    if callee is None:  # inlined into the caller and its own copy dropped
        return False
    name = callee.split("@", 1)[1].split("(", 1)[0]
    caller = next(line for line in defines if "_caller" in line)
    body = ir.split(caller, 1)[1].split("\n}\n", 1)[0]
    group = callee.rsplit("#", 1)[1].split()[0]
    attrs = next(line for line in ir.splitlines() if line.startswith(f"attributes #{group} "))
    return f"@{name}(" in body and "noinline" in attrs and "optnone" in attrs


def test_off_by_default_numba_inlines_the_callee() -> None:
    (installed, plain_stamp, value), ir = _toy(None)
    assert (installed, plain_stamp, value) == ("False", "True", "6.0")
    assert not _callee_is_called_as_compiled(ir)


def test_on_request_the_callee_is_called_as_compiled_with_its_own_stamp() -> None:
    (installed, plain_stamp, value), ir = _toy("1")
    assert (installed, plain_stamp, value) == ("True", "False", "6.0")
    assert _callee_is_called_as_compiled(ir)
