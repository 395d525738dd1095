"""The documentation builds with ``mkdocs build --strict`` (warnings fail), offline."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("mkdocs") is None,
    reason="mkdocs is not installed (pip install -e '.[test]' installs it)",
)


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    assert "WARNING" not in proc.stderr, proc.stderr
    assert (site / "index.html").is_file()
    for page in ("concepts", "tutorial", "cli", "api", "reproduction", "benchmarks"):
        assert (site / page / "index.html").is_file(), page
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    for module in (
        "ftrobot.jacobian.fault_tolerance",
        "ftrobot.design.synthesis",
        "ftrobot.workspace.volumes",
    ):
        assert f'id="{module}"' in api, module
    concepts = (site / "concepts" / "index.html").read_text(encoding="utf-8")
    assert concepts.count('class="arithmatex"') >= 13  # Eq. (1)-(13)
