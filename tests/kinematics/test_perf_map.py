"""``benchmarks/perf_map.py``: the perf map names numba's compiled functions at their addresses."""

from __future__ import annotations

import itertools
import sys
import weakref
from pathlib import Path

import numba as nb
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import perf_map


def test_the_map_covers_a_kernel_entry_point_with_its_name(tmp_path: Path) -> None:
    """A freshly compiled kernel's entry address lies in a row of the map that names it."""

    @nb.njit(cache=False)
    def scaled_sum_for_the_map(a):
        s = 0.0
        for x in a:
            s += 2.0 * x
        return s

    class Gone:
        pass

    gone = Gone()
    dead = weakref.proxy(gone)  # among the objects the map walks, as other tests leave them
    del gone
    assert scaled_sum_for_the_map(np.arange(4.0)) == 12.0
    cres = next(iter(scaled_sum_for_the_map.overloads.values()))
    entry = cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name)
    path = perf_map.write_perf_map(tmp_path / "perf-test.map")
    rows = []
    for line in path.read_text().splitlines():
        start, size, name = line.split(" ", 2)
        rows.append((int(start, 16), int(size, 16), name))
    hit = [name for start, size, name in rows if start <= entry < start + size]
    assert len(hit) == 1 and "scaled_sum_for_the_map" in hit[0], hit
    assert dead is not None
    # rows do not overlap (each address names one function)
    rows.sort()
    assert all(a[0] + a[1] <= b[0] for a, b in itertools.pairwise(rows))


def test_elf_functions_refuses_what_is_not_an_elf_object() -> None:
    import pytest

    with pytest.raises(ValueError, match="ELF64"):
        perf_map.elf_functions(b"not an object file")
