"""Helpers shared by CLI subcommands."""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ftrobot.exceptions import InvalidOptionError
from ftrobot.validate import seed_arg

if TYPE_CHECKING:
    from ftrobot.workspace.options import VolumeOptions


def positive_int(text: str) -> int:
    """argparse type: an integer > 0 (``1e6`` is accepted)."""
    import argparse

    try:
        value = int(float(text)) if "e" in text.lower() else int(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from e
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def k_threshold(text: str) -> float:
    """argparse type: a K threshold (range checks happen in the options' constructors)."""
    import argparse

    try:
        return float(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(
            f"a K threshold must be a number >= 0, got {text!r}"
        ) from e


#: Options that several commands share: name -> the argparse keywords they
#: share (the flag is ``--`` + the name with ``-`` for ``_``). A ``help`` here
#: is the text of commands that give none (see :func:`add_options`).
SHARED_OPTIONS: dict[str, dict[str, Any]] = {
    "jacobian": {"default": "paper"},
    "samples": {"type": positive_int},
    "reach_samples": {"type": positive_int},
    "k_min": {
        "type": k_threshold,
        "action": "append",
        "default": None,
        "metavar": "K",
        "help": "absolute K threshold for V_FT, repeatable (default: 0.2 and 0)",
    },
    "task": {
        "choices": ("pose", "position"),
        "default": "pose",
        "help": "K in the 6-D task (default) or the 3-D positioning task",
    },
    "restarts": {"type": int},
    "seed": {"type": seed_arg(), "default": 0},
    "store": {},
    "json": {"default": None, "metavar": "OUT"},
    "plot": {"default": None, "metavar": "DIR"},
    "csv": {"default": None, "metavar": "OUT"},
    "no_progress": {"action": "store_true"},
}


def add_options(p: Any, **options: bool | str | tuple[Any, str]) -> None:
    """Add options of :data:`SHARED_OPTIONS` to the parser ``p``, in the order given.

    Each keyword names an option (``no_progress=...`` adds ``--no-progress``);
    its value is ``True`` for the shared help text, the command's own help
    text, or ``(default, help)`` where the command has its own default.

    Example::

        add_options(p, samples=(20_000, "workspace samples (default 20000)"), k_min=True)
    """
    for name, value in options.items():
        spec = dict(SHARED_OPTIONS[name])
        if isinstance(value, tuple):
            spec["default"], spec["help"] = value
        elif isinstance(value, str):
            spec["help"] = value
        elif value is not True or "help" not in spec:
            raise TypeError(f"option --{name.replace('_', '-')} needs its help text")
        p.add_argument("--" + name.replace("_", "-"), **spec)


def with_k_min(options: VolumeOptions, args: Any) -> VolumeOptions:
    """``options`` with the thresholds of ``--k-min`` if it was given.

    The default thresholds live in :class:`~ftrobot.workspace.volumes.VolumeOptions` alone.
    """
    if args.k_min is None:
        return options
    return dataclasses.replace(options, k_min=tuple(args.k_min))


def tool_offsets(text: str, option: str = "--offsets") -> tuple[float, ...]:
    """Parse comma-separated tool offsets in [m], each finite and >= 0.

    Raises:
        InvalidOptionError: Not numbers, none given, or one negative or infinite.
    """
    try:
        values = tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError as e:
        raise InvalidOptionError(
            f"{option} takes comma-separated lengths in metres, e.g. 0,0.5,1; got {text!r}"
        ) from e
    if not values:
        raise InvalidOptionError(f"{option} needs at least one tool offset")
    bad = [v for v in values if not 0.0 <= v < float("inf")]
    if bad:
        raise InvalidOptionError(
            f"tool offsets are lengths along joint 7's axis and must be >= 0, got {bad[0]!r}"
        )
    return values


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically, or to stdout when ``path`` is ``-``."""
    from ftrobot.files import atomic_write_json

    if str(path) == "-":
        json.dump(data, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        atomic_write_json(path, data)


def set_workers(workers: int | None) -> None:
    """Use ``workers`` numba threads (default: every core)."""
    import os

    import numba

    if workers is None:
        return
    if workers < 1:
        raise InvalidOptionError(f"--workers must be >= 1, got {workers}")
    numba.set_num_threads(min(workers, numba.config.NUMBA_NUM_THREADS, os.cpu_count() or 1))  # type: ignore[attr-defined]


#: Printed on stderr before numba compiles the kernels (then they are in its cache).
COMPILE_NOTICE = "compiling kernels (first run only; about 30 s)"


def compile_kernels(warm_up: Callable[[], object]) -> bool:
    """Run ``warm_up``; if numba compiles on the way, first say so once on stderr.

    Whether the kernels are in numba's on-disk cache is numba's to tell: a
    dispatcher broadcasts a ``numba:compile`` event (:mod:`numba.core.event`)
    only when its cache had no entry for the call, right before it compiles.
    :data:`COMPILE_NOTICE` is printed at the first such event; with the
    kernels cached there is none and nothing is printed.

    Args:
        warm_up: Calls the kernels on tiny inputs of the types of the real run.

    Returns:
        Whether anything was compiled.
    """
    from numba.core import event

    class Notice(event.Listener):
        compiled = False

        def on_start(self, ev: event.Event) -> None:
            if not self.compiled:
                self.compiled = True
                print(COMPILE_NOTICE, file=sys.stderr, flush=True)

        def on_end(self, ev: event.Event) -> None:
            pass

    notice = Notice()
    with event.install_listener("numba:compile", notice):
        warm_up()
    return notice.compiled


def progress_bar(total: int, unit: str, disable: bool = False) -> Any:
    """A tqdm bar on stderr with rate and ETA."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit=unit,
        unit_scale=True,
        disable=disable,
        dynamic_ncols=True,
        file=sys.stderr,
        smoothing=0.1,
    )
