"""The kernel cache stamp: an edit of one kernel source invalidates every cached kernel.

numba keys each cache on its own source file, so a kernel that inlines a
function of another file is loaded stale after that file changes. The test
builds a two-file package in a temporary folder (``outer`` calls ``inner``
from the other file, both cached), runs it in fresh processes, edits only
the inner file and runs it again: without the stamp the old value comes
back (the hazard, shown so that the test can fail), with
:func:`ftrobot.kinematics.kernel_cache.stamp_kernels` the new one.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numba as nb
import pytest

from ftrobot.kinematics import kernel_cache

INNER = """
import numba as nb

@nb.njit(cache=True)
def inner(x):
    return x + {value}
"""

OUTER = """
from pathlib import Path
import numba as nb
from kpkg.inner_mod import inner

@nb.njit(cache=True)
def outer(x):
    return inner(x) * 1
{stamp}
"""

STAMP = """
from ftrobot.kinematics.kernel_cache import stamp_kernels
stamp_kernels(globals(), package=Path(__file__).resolve().parent)
"""


def _package(root: Path, stamped: bool) -> Path:
    pkg = root / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "inner_mod.py").write_text(INNER.format(value=1))
    (pkg / "outer_mod.py").write_text(OUTER.format(stamp=STAMP if stamped else ""))
    return pkg


def _run(root: Path) -> int:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(root / "cache"), PYTHONPATH=str(root))
    code = "from kpkg.outer_mod import outer; print(outer(0))"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return int(out.stdout.strip())


@pytest.mark.parametrize("stamped", [False, True])
def test_editing_a_callee_file(tmp_path: Path, stamped: bool) -> None:
    pkg = _package(tmp_path, stamped)
    assert _run(tmp_path) == 1
    assert _run(tmp_path) == 1  # loaded from the cache
    (pkg / "inner_mod.py").write_text(INNER.format(value=20))  # another size and mtime
    got = _run(tmp_path)
    if stamped:
        assert got == 20
    else:
        assert got == 1, "numba now tracks callee files: the stamp may no longer be needed"


def test_digest_follows_the_sources(tmp_path: Path) -> None:
    pkg = _package(tmp_path, True)
    (pkg / "plain.py").write_text("x = 1\n")
    sources = kernel_cache.kernel_sources(pkg)
    assert [p.name for p in sources] == ["inner_mod.py", "outer_mod.py"]
    before = kernel_cache.sources_digest(pkg)
    (pkg / "inner_mod.py").write_text(INNER.format(value=2))
    kernel_cache.sources_digest.cache_clear()
    assert kernel_cache.sources_digest(pkg) != before
    (pkg / "plain.py").write_text("x = 2\n")  # not a kernel source
    after = kernel_cache.sources_digest(pkg)
    kernel_cache.sources_digest.cache_clear()
    assert kernel_cache.sources_digest(pkg) == after


def test_every_ftrobot_kernel_is_stamped() -> None:
    """Each module that defines cached kernels stamps all of them at import."""
    import importlib

    digest = kernel_cache.sources_digest()
    for path in kernel_cache.kernel_sources():
        if path.name in ("kernel_cache.py", "linking.py"):  # how kernels compile, no kernel
            continue
        rel = path.relative_to(kernel_cache.PACKAGE.parent).with_suffix("")
        module = importlib.import_module(".".join(rel.parts))
        dispatchers = kernel_cache.cached_dispatchers(vars(module))
        own = [d for d in dispatchers if d.__module__ == module.__name__]
        assert own, f"{module.__name__} defines no cached kernel"
        for d in own:
            stamp = d._cache._cache_file._source_stamp
            assert isinstance(stamp, tuple) and stamp[1] == digest, (module.__name__, d)


def test_a_kernel_without_reference_counting_may_not_return_an_array() -> None:
    """check_borrowing refuses an ``_nrt=False`` overload that returns an array, at compile time."""
    import numpy as np

    @nb.njit(_nrt=False)
    def returns_it(a):
        # numba refuses a new view here itself ("Only accept returning of array passed
        # into the function as argument"), but not the argument: with no reference taken
        return a

    @nb.njit(_nrt=False)
    def first(a):
        return a[0, 0]

    @nb.njit
    def counted(a):
        return a[0]

    assert kernel_cache.check_borrowing(returns_it)
    assert kernel_cache.check_borrowing(first)
    assert not kernel_cache.check_borrowing(counted)  # reference counted: nothing to check
    a = np.arange(6.0).reshape(2, 3)
    with pytest.raises(kernel_cache.BorrowingKernelError, match=r"returns_it.*_nrt=False.*array"):
        returns_it(a)
    assert first(a) == 0.0  # a scalar is fine
    assert counted(a).tolist() == [0.0, 1.0, 2.0]
    assert not returns_it.overloads  # refused, not kept


def test_every_borrowing_ftrobot_kernel_is_checked() -> None:
    """Each ``_nrt=False`` kernel of ftrobot has the return check installed at import."""
    import importlib

    borrowing = 0
    for path in kernel_cache.kernel_sources():
        if path.name in ("kernel_cache.py", "linking.py"):
            continue
        rel = path.relative_to(kernel_cache.PACKAGE.parent).with_suffix("")
        module = importlib.import_module(".".join(rel.parts))
        for d in kernel_cache.cached_dispatchers(vars(module)):
            if d.__module__ == module.__name__ and not d.targetoptions.get("_nrt", True):
                assert getattr(d, "_borrowing_checked", False), (module.__name__, d)
                borrowing += 1
    assert borrowing >= 50  # the tracer, K, the IK and the volume kernels
