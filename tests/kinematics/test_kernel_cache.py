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
