"""``ftrobot robots``: list the bundled robots."""

from __future__ import annotations

import argparse
from typing import Any


def add_parser(sub: Any) -> None:
    p = sub.add_parser("robots", help="list the bundled robots")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ftrobot.arm.robots import BUNDLED

    for robot in BUNDLED.values():
        print(f"{robot.name:<8} tip {robot.tip:<16} {robot.description}")
    return 0
