"""Regenerate the bundled URDFs in ``urdf/``: ``python -m ftrobot.regenerate``."""

from __future__ import annotations

from pathlib import Path

from ftrobot.arm.robots import regenerate_bundled_urdfs


def main() -> None:
    """Write ``urdf/robot1.urdf`` and ``urdf/robot2.urdf`` (and any other generated arm)."""
    for written in regenerate_bundled_urdfs(Path(__file__).resolve().parents[1] / "urdf"):
        print(written)


if __name__ == "__main__":
    main()
