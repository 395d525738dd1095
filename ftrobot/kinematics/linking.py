"""Link each compiled kernel into its callers as machine-ready code, not as code to optimise again.

numba compiles every ``@njit`` function (each kernel here is ``cache=True``)
into an LLVM library of its own. When a kernel calls another, numba links
the callee's *optimised* module into the caller's and then runs LLVM's full
``-O3`` pipeline over the whole linked module again, callees included, so a
kernel ``d`` levels above ``k_measure`` optimises ``k_measure`` ``d`` more
times. The tracer's kernels sit eight levels deep: most of a cold
``ftrobot compile`` went into optimising code that was already optimised
(measured by numba's compile events, ``docs/benchmarks.md``).

:func:`link_as_compiled` marks every function of a module numba hands out for
linking ``noinline optnone``: the caller's passes leave the callee's
already-optimised body as it is and call it. What is lost is inlining a
dispatcher into its caller, which matters only for tiny functions in hot
loops; those are ``inline="always"`` (numba inlines them in its own IR,
before LLVM, and this does not touch them). ``benchmarks/bench_compile.py``
measures the compile time and the kernels' speed with and without it.

The patch is to a private method of numba (``CPUCodeLibrary.
_get_module_for_linking``, numba 0.59 to 0.68); if a numba release renames
it, nothing is patched and the kernels compile as numba compiles them
(slower to compile, the same numbers).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

#: Set the environment variable to ``0`` to compile as numba does (for comparisons).
ENV_SWITCH = "FTROBOT_LINK_AS_COMPILED"

_original: Callable[[Any], Any] | None = None


def _as_compiled(module: Any) -> None:
    """Mark the functions a module defines ``noinline optnone`` (not ``alwaysinline`` ones)."""
    for fn in module.functions:
        if fn.is_declaration:
            continue
        attributes = [a if isinstance(a, bytes) else str(a).encode() for a in fn.attributes]
        if any(b"alwaysinline" in a for a in attributes):
            continue
        fn.add_function_attribute("noinline")
        fn.add_function_attribute("optnone")


def link_as_compiled() -> bool:
    """Install the linking of callees as compiled code (idempotent); False when not installed."""
    global _original
    import os

    if os.environ.get(ENV_SWITCH, "1") == "0":
        return False
    if _original is not None:
        return True
    from numba.core import codegen

    library = getattr(codegen, "CPUCodeLibrary", None)
    original = getattr(library, "_get_module_for_linking", None)
    if library is None or original is None:
        return False

    def module_for_linking(self: Any) -> Any:
        fresh = getattr(self, "_shared_module", None) is None
        module = original(self)
        if fresh:
            _as_compiled(module)
        return module

    module_for_linking.__doc__ = original.__doc__
    library._get_module_for_linking = module_for_linking
    _original = original
    return True
