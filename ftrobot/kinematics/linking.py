"""Link each compiled kernel into its callers as machine-ready code, not as code to optimise again.

numba compiles every ``@njit`` function (each kernel here is ``cache=True``)
into an LLVM library of its own. When a kernel calls another, numba links
the callee's *optimised* module into the caller's and then runs LLVM's full
``-O3`` pipeline over the whole linked module again, callees included, so a
kernel ``d`` levels above ``k_measure`` optimises ``k_measure`` ``d`` more
times. The tracer's kernels sit eight levels deep: most of a cold
``ftrobot compile`` went into optimising code that was already optimised
(measured by numba's compile events, ``docs/benchmarks.md``).

:func:`link_as_compiled` marks every function of a module numba hands out
for linking ``noinline optnone``: the caller's passes leave the callee's
already-optimised body as it is and call it (``inline="always"`` functions
are inlined by numba in its own IR, before LLVM, and are not touched).

**It is off by default** (``FTROBOT_LINK_AS_COMPILED=1`` turns it on): it
halves the tracer's cold compile (``ftrobot compile``'s ``analyze
--self-motion`` 407 s against 835 s, ``analyze`` 190 s against 278 s, both at
load 8-10) but the kernels lose the inlining of small callees (FK, the
tracer's helpers) into their hot loops, and the tracer ran 1.1-1.3 times
slower per step in ``benchmarks/bench_self_motion.py``. Keeping only the
large callees as compiled (1,500 LLVM instructions or more) kept that
slowdown and lost most of the compile's gain. A cold compile is paid once
per machine; the tracer on every run. ``benchmarks/bench_compile.py``
times a cold ``ftrobot compile`` both ways.

The patch is to a private method of numba (``CPUCodeLibrary.
_get_module_for_linking``, numba 0.59 to 0.68); if a numba release renames
it, nothing is patched and the kernels compile as numba compiles them
(slower to compile, the same numbers).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

#: Set the environment variable to ``1`` to link callees as compiled (a faster cold compile).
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
    """With ``FTROBOT_LINK_AS_COMPILED=1``, link callees as compiled (idempotent); False if not."""
    global _original
    import os

    if os.environ.get(ENV_SWITCH, "0") != "1":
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
