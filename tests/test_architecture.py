"""The layout of docs/architecture.md holds in the code: layers import only downwards.

Every ``import`` and ``from ... import`` of every module of ftrobot (including
the ones inside functions, which is where the heavy imports live) is read with
``ast`` and mapped to its layer; a module may import its own layer and the
layers below it, never one above. Every module is named in docs/architecture.md.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from conftest import REPO

PACKAGE = REPO / "ftrobot"

#: Layer of each top-level part of the package, bottom (0) to top, as docs/architecture.md draws it.
LAYERS: dict[str, int] = {
    "_version": 0,
    "exceptions": 0,
    "files": 0,
    "validate": 0,
    "jacobian": 1,
    "design": 2,
    "arm": 3,
    "kinematics": 4,
    "workspace": 5,
    "failure": 6,
    "planning": 6,
    "studies": 7,
    "sweep": 7,
    "plots": 8,
    "viewer": 8,
    "commands": 9,
    "cli": 9,
    "regenerate": 9,
    "__init__": 10,
}


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _part(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _package(path: Path) -> str:
    return ".".join(("ftrobot", *path.relative_to(PACKAGE).parent.parts))


def _imported_parts(source: str, package: str) -> set[tuple[str, int]]:
    """``(part, line)`` of every ftrobot part a module of ``package`` imports."""
    tree = ast.parse(source)
    out = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the module's package
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                names = [".".join([*base, node.module] if node.module else base)]
            elif node.module:
                names = [node.module]
            if names == ["ftrobot"]:  # from ftrobot import x: x is a part (or a flat name)
                names = [f"ftrobot.{a.name}" for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "ftrobot" and len(parts) > 1 and parts[1] in LAYERS:
                out.add((parts[1], node.lineno))
    return out


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_layers_import_only_downwards(path: Path) -> None:
    part = _part(path)
    assert part in LAYERS, f"{path}: {part!r} has no layer in LAYERS and docs/architecture.md"
    if part == "__init__":
        return
    above = sorted(
        (line, other)
        for other, line in _imported_parts(path.read_text(encoding="utf-8"), _package(path))
        if LAYERS[other] > LAYERS[part]
    )
    assert not above, f"{path.relative_to(REPO)} (layer {part}) imports upwards: {above}"


def test_every_module_is_named_in_the_architecture_page() -> None:
    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    missing = [
        str(p.relative_to(PACKAGE))
        for p in _modules()
        if p.name != "__init__.py" and p.stem not in text
    ]
    assert not missing, f"docs/architecture.md does not name {missing}"


def test_the_checker_sees_upward_imports() -> None:
    """The import reader sees function-level, relative and flat upward imports."""
    source = (
        "from ftrobot.exceptions import FtrobotError\n"
        "def f():\n"
        "    from ftrobot.workspace import analysis\n"
        "    from ..studies.compare import compare\n"
        "    from ftrobot import viewer\n"
    )
    found = _imported_parts(source, "ftrobot.jacobian")
    assert found == {("exceptions", 1), ("workspace", 3), ("studies", 4), ("viewer", 5)}
