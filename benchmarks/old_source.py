"""A module of ftrobot as it was at a git revision, imported from a folder (for A/B benchmarks).

``python benchmarks/bench_k.py`` and ``python benchmarks/bench_tracer_ab.py``
time a kernel against the one of an older revision in one run; this loads
that older source as a module of its own, whose callees are today's.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parent.parent


def module_at(rev: str, source: str, folder: Path) -> ModuleType:
    """``source`` (a path in the repository, e.g. ``ftrobot/kinematics/k_kernel.py``) at
    git revision ``rev``, written into ``folder`` and imported from there."""
    text = subprocess.run(
        ["git", "show", f"{rev}:{source}"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout
    path = folder / f"{Path(source).stem}_{rev}.py"
    path.write_text(text, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module
