"""Name numba's compiled functions for ``perf``: a ``/tmp/perf-<pid>.map`` of this process.

``perf record`` sees numba's kernels as ``[unknown]`` addresses: they are
machine code that LLVM's JIT put in memory, not in a file with a symbol table.
``perf report`` also reads ``/tmp/perf-<pid>.map`` (``start size name`` per
line, hexadecimal) for such code. :func:`write_perf_map` writes it from every
compiled overload in the process: the object code numba keeps for its cache
(:meth:`CodeLibrary._get_compiled_object`), whose ELF symbol table gives each
function's offset and size in its text section, and the address the JIT loaded
that section at (one global symbol's address less its offset).

A kernel that calls another holds its own copy of the callee (numba links the
callee's module into the caller's), so the map names the copy a sample fell
in, and a function that LLVM inlined counts as its caller. numba drops the
object code of a kernel loaded from its cache once the JIT has it, so import
this module before the kernels first run (importing it keeps a copy:
:func:`keep_objects`).
Use it as::

    perf record -F 2000 -g -o /tmp/perf.data python benchmarks/profile_tracer.py
    perf report -i /tmp/perf.data --no-children --sort symbol
"""

from __future__ import annotations

import gc
import os
import struct
from pathlib import Path
from typing import Any

_SHT_SYMTAB = 2
_STT_FUNC = 2


def keep_objects() -> None:
    """Keep the object code of every kernel loaded from numba's cache from now on."""
    from numba.core.codegen import CodeLibrary

    if getattr(CodeLibrary, "_perf_map_kept", False):
        return
    original = CodeLibrary._set_compiled_object

    def _set(self: CodeLibrary, value: bytes) -> None:
        original(self, value)
        self._perf_map_object = value  # type: ignore[attr-defined]

    CodeLibrary._set_compiled_object = _set  # type: ignore[method-assign]
    CodeLibrary._perf_map_kept = True  # type: ignore[attr-defined]


keep_objects()


def elf_functions(obj: bytes) -> list[tuple[str, int, int, int, bool]]:
    """The functions of an ELF64 object: ``(name, section index, offset, size, global)``."""
    if obj[:4] != b"\x7fELF" or obj[4] != 2:
        raise ValueError("not an ELF64 object")
    (shoff,) = struct.unpack_from("<Q", obj, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", obj, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + i * shentsize) for i in range(shnum)]
    out = []
    for sh in sections:
        if sh[1] != _SHT_SYMTAB:
            continue
        strtab = sections[sh[6]]
        for off in range(sh[4], sh[4] + sh[5], sh[9]):
            st_name, st_info, _other, st_shndx, st_value, st_size = struct.unpack_from(
                "<IBBHQQ", obj, off
            )
            if st_info & 0xF != _STT_FUNC or st_shndx == 0 or st_size == 0:
                continue
            start = strtab[4] + st_name
            name = obj[start : obj.index(b"\0", start)].decode()
            out.append((name, st_shndx, st_value, st_size, (st_info >> 4) != 0))
    return out


def _short(name: str) -> str:
    """A readable name: numba's mangled ``_ZN...`` names to ``module.function``."""
    if not name.startswith("_ZN"):
        return name
    parts, i = [], 3
    while i < len(name) and name[i].isdigit():
        j = i
        while name[j].isdigit():
            j += 1
        size = int(name[i:j])
        parts.append(name[j : j + size])
        i = j + size
    words = [p for p in parts if not p.startswith("_3c") and p != "ftrobot"]
    return ".".join(words[-2:]) if len(words) >= 2 else ".".join(parts)


def write_perf_map(path: Path | None = None) -> Path:
    """Write the perf map of every compiled numba overload in this process; returns its path."""
    from numba.core.registry import CPUDispatcher

    path = path or Path(f"/tmp/perf-{os.getpid()}.map")
    rows = []
    # type(), not isinstance(): isinstance() of a dead weak proxy raises ReferenceError
    for disp in [o for o in gc.get_objects() if issubclass(type(o), CPUDispatcher)]:
        cres: Any
        for cres in list(disp.overloads.values()):
            lib = cres.library
            obj = getattr(lib, "_perf_map_object", None) or getattr(lib, "_compiled_object", None)
            if not obj:  # loaded before keep_objects, or not compiled to an object
                continue
            funcs = elf_functions(obj)
            # the overload's own entry point is unique to its library (its callees'
            # copies are not: the JIT resolves their names to one library's copy)
            entry = cres.fndesc.llvm_func_name
            addr = lib.get_pointer_to_function(entry)
            bases = {shndx: addr - off for name, shndx, off, _s, _g in funcs if name == entry}
            for name, shndx, off, size, _glob in funcs:
                if shndx in bases:
                    rows.append((bases[shndx] + off, size, _short(name)))
    rows.sort()
    path.write_text("".join(f"{a:x} {s:x} {n}\n" for a, s, n in rows))
    return path
