"""The ``ftrobot`` command line.

Subcommands live in :mod:`ftrobot.commands`, one module each, with
``add_parser(subparsers)`` and ``run(args) -> int``. Heavy imports happen
inside ``run``. Every :class:`~ftrobot.exceptions.FtrobotError` and every
usage error prints one line on stderr and exits with status 2; so do the
operating system's refusals that no check can foresee (a disk that fills, a
folder made read-only during the run) and running out of memory. Exit
statuses:

With an output at ``-`` (``--json -``, ``--csv -``, ...) that output is all
that goes to standard output; the command's table and messages go to stderr.

* 0: success;
* 1: standard output was closed early (``ftrobot ... | head``); nothing is
  printed, as CPython's documentation recommends for ``SIGPIPE``;
* 2: bad input, one line on stderr;
* 130: interrupted (Ctrl-C); finished work is kept.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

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
    "limits": "limits",
    "tool-offset": "tool_offset",
    "view": "view",
    "self-motion": "self_motion",
    "optimize-jacobian": "optimize_jacobian",
    "compile": "compile",
    "plan": "plan",
}


class UsageError(Exception):
    """Raised by the parser instead of printing usage and exiting."""


#: A value that starts with ``-`` but is a number or a comma-separated list of
#: numbers (``-1.2``, ``-1.2,0.3,-4e-1``): argparse's own pattern takes one
#: number only, so ``--q -1.2,0.3`` was read as an unknown option.
NEGATIVE_VALUE = re.compile(
    r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(\s*,\s*-?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)*$"
)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # No ftrobot option looks like a number, so such values are values.
        self._negative_number_matcher = NEGATIVE_VALUE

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


def _error(message: str) -> int:
    """Print ``ftrobot: error: <first line of message>`` on stderr; return 2."""
    lines = f"ftrobot: error: {message}".splitlines()
    print(lines[0] if lines else "ftrobot: error", file=sys.stderr)
    return 2


def _os_error(e: OSError) -> str:
    """One line for an operating-system error: what failed, on which file, and why."""
    where = " ".join(repr(str(f)) for f in (e.filename, e.filename2) if f is not None)
    why = e.strerror or str(e) or type(e).__name__
    return f"{why}{': ' + where if where else ''} (check the path, its permissions and free space)"


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the flush at exit raises no BrokenPipeError."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout without a file descriptor (tests)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (see the module docstring: 0, 1, 2 or 130)."""
    parser = get_argument_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        print(str(e).splitlines()[0] if str(e) else "ftrobot: usage error", file=sys.stderr)
        return 2
    from threadpoolctl import threadpool_limits

    from ftrobot.commands.common import data_to_stdout, stdout_outputs

    try:
        # Work is parallel over samples (numba threads, Dask workers); the small
        # matrices of each sample only lose time to a multi-threaded BLAS.
        # With an output at '-' only that output reaches stdout; tables go to stderr.
        to_stdout = bool(stdout_outputs(args))
        with threadpool_limits(limits=1, user_api="blas"), data_to_stdout(to_stdout):
            status = int(args.run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at exit
        return status
    except BrokenPipeError:
        _quiet_stdout()
        return 1
    except FtrobotError as e:
        return _error(str(e))
    except OSError as e:  # what the checks cannot foresee: a full disk, a lost mount, ...
        return _error(_os_error(e))
    except MemoryError:
        return _error("out of memory; use fewer --samples or a smaller --chunk")
    except KeyboardInterrupt:
        print("ftrobot: interrupted; completed work was saved", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
