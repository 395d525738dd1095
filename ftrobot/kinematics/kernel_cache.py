"""One freshness stamp for every compiled kernel of ftrobot.

numba's ``cache=True`` keys each function's on-disk cache on the modification
time and size of the one source file that defines it. A kernel in
``workspace/classify.py`` that calls ``kinematics/fk.fk_jac`` inlines the
callee's machine code, so after an edit of ``fk.py`` alone (a ``git pull``
into an editable install, a branch switch) numba would load the old compiled
``classify`` kernel, with the old ``fk_jac`` inside it, and give silently old
numbers.

:func:`stamp_kernels` closes that hole: each kernel module calls it once, at
the end of its import, and it makes the freshness stamp of every cached
dispatcher in the module the pair (numba's own stamp, :func:`sources_digest`),
the SHA-256 of the sources of **all** of ftrobot's kernel modules. Any edit of
any kernel source then makes every ftrobot cache index stale, and numba
recompiles (once) instead of loading old code. An installed (non-editable)
package is unaffected: its sources do not change under it.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ftrobot.exceptions import FtrobotError

#: The package's root folder (``ftrobot/``).
PACKAGE = Path(__file__).resolve().parent.parent
#: A module is a kernel module when its source holds one of these texts (numba's
#: on-disk cache, or the stamp call itself, whatever way it passes the cache flag).
CACHE_MARKS = ("cache=True", "stamp_kernels(globals())")
#: numba options of a kernel that borrows its arrays: no reference counting
#: (module docstring). ``@nb.njit(cache=True, ..., **BORROW)``.
BORROW: dict[str, Any] = {"_nrt": False}


def kernel_sources(package: Path = PACKAGE) -> list[Path]:
    """The source files of ``package`` that define cached numba kernels, sorted."""
    out = []
    for path in sorted(package.rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        text = path.read_text(encoding="utf-8")
        if any(mark in text for mark in CACHE_MARKS):
            out.append(path)
    return out


@functools.lru_cache(maxsize=4)
def sources_digest(package: Path = PACKAGE) -> str:
    """SHA-256 over the relative paths and bytes of :func:`kernel_sources` (hex)."""
    h = hashlib.sha256()
    for path in kernel_sources(package):
        h.update(path.relative_to(package).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def cached_dispatchers(namespace: Mapping[str, Any]) -> list[Any]:
    """The numba dispatchers of a module's namespace that cache to disk."""
    out = []
    for value in namespace.values():
        cache = getattr(value, "_cache", None)
        if cache is not None and hasattr(getattr(cache, "_cache_file", None), "_source_stamp"):
            out.append(value)
    return out


class BorrowingKernelError(FtrobotError, TypeError):
    """A kernel compiled without reference counting (``_nrt=False``) returns an array."""


def check_borrowing(dispatcher: Any) -> bool:
    """Refuse overloads of a ``_nrt=False`` kernel whose return type holds an array.

    Such a kernel takes no reference to what it returns, so its caller would
    release one it never had (a use after free). Wraps the dispatcher's
    ``add_overload``, which every compile and every cache load goes through.
    Returns whether the dispatcher is a ``_nrt=False`` kernel. Idempotent.
    """
    if dispatcher.targetoptions.get("_nrt", True):
        return False
    if getattr(dispatcher, "_borrowing_checked", False):
        return True
    add = dispatcher.add_overload
    models = dispatcher.targetctx.data_model_manager

    def add_overload(cres: Any) -> None:
        returned = cres.signature.return_type
        if models[returned].contains_nrt_meminfo():
            raise BorrowingKernelError(
                f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__name__} is compiled "
                f"with _nrt=False but returns {returned}, which holds an array: return "
                "scalars, write into an array argument, or compile it with reference counting"
            )
        add(cres)

    dispatcher.add_overload = add_overload
    dispatcher._borrowing_checked = True
    return True


def stamp_kernels(namespace: Mapping[str, Any], package: Path = PACKAGE) -> int:
    """Tie the cache of every kernel in ``namespace`` to the sources of all kernel modules.

    Call it at the end of a kernel module: ``stamp_kernels(globals())``.
    It also installs :func:`~ftrobot.kinematics.linking.link_as_compiled` if asked,
    and :func:`check_borrowing` on every kernel compiled with ``_nrt=False``.
    Idempotent. Returns the number of dispatchers stamped. It uses numba's
    cache index internals (``Dispatcher._cache._cache_file._source_stamp``,
    numba 0.5x-0.6x); a dispatcher without them is left as it is.

    Args:
        namespace: The module's globals.
        package: Root folder whose kernel sources make the digest.
    """
    from ftrobot.kinematics.linking import link_as_compiled

    # before any kernel of the module compiles (numba compiles on first call);
    # the two ways of linking make different machine code: each has its own stamp
    linked = link_as_compiled()
    digest = sources_digest(package) + ("+linked-as-compiled" if linked else "")
    count = 0
    for dispatcher in cached_dispatchers(namespace):
        check_borrowing(dispatcher)
        cache_file = dispatcher._cache._cache_file
        stamp = cache_file._source_stamp
        if isinstance(stamp, tuple) and len(stamp) == 2 and stamp[1] == digest:
            count += 1
            continue
        base = dispatcher._cache._impl.locator.get_source_stamp()
        cache_file._source_stamp = (base, digest)
        count += 1
    return count


__all__ = [
    "BORROW",
    "BorrowingKernelError",
    "cached_dispatchers",
    "check_borrowing",
    "kernel_sources",
    "sources_digest",
    "stamp_kernels",
]
