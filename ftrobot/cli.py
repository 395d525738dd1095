"""The ``ftrobot`` command line.

Subcommands live in :mod:`ftrobot.commands`, one module each, with
``add_parser(subparsers)`` and ``run(args) -> int``. Heavy imports happen
inside ``run``. Every :class:`~ftrobot.exceptions.FtrobotError` and every
usage error prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from ftrobot.exceptions import FtrobotError

#: Subcommand name -> module in ftrobot.commands.
COMMANDS: dict[str, str] = {
    "design": "design",
    "fault-tolerance": "fault_tolerance",
    "robots": "robots",
    "analyze": "analyze",
    "sweep": "sweep",
    "compare": "compare",
    "failure": "failure",
    "tool-offset": "tool_offset",
    "view": "view",
    "self-motion": "self_motion",
    "optimize-jacobian": "optimize_jacobian",
}


class UsageError(Exception):
    """Raised by the parser instead of printing usage and exiting."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def get_argument_parser() -> argparse.ArgumentParser:
    """The parser with every available subcommand."""
    from ftrobot import __version__

    parser = _Parser(
        prog="ftrobot",
        description="Design and measure kinematically fault-tolerant redundant arms.",
    )
    parser.add_argument("--version", action="version", version=f"ftrobot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for module_name in COMMANDS.values():
        importlib.import_module(f"ftrobot.commands.{module_name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 2 bad input, 130 interrupted)."""
    parser = get_argument_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        print(str(e), file=sys.stderr)
        return 2
    from threadpoolctl import threadpool_limits

    try:
        # Work is parallel over samples (numba threads, Dask workers); the small
        # matrices of each sample only lose time to a multi-threaded BLAS.
        with threadpool_limits(limits=1, user_api="blas"):
            return int(args.run(args) or 0)
    except FtrobotError as e:
        print(f"ftrobot: error: {e}".splitlines()[0], file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ftrobot: interrupted; completed work was saved", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
