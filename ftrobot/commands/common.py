"""Helpers shared by CLI subcommands."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ftrobot.exceptions import InvalidOptionError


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


def add_k_min_option(p: Any) -> None:
    """``--k-min K`` (repeatable): absolute K thresholds for V_FT."""
    p.add_argument(
        "--k-min",
        type=k_threshold,
        action="append",
        default=None,
        metavar="K",
        help="absolute K threshold for V_FT, repeatable (default: 0.2 and 0)",
    )


def add_task_option(p: Any) -> None:
    """``--task pose|position``: K in the 6-D or the 3-D positioning task."""
    p.add_argument(
        "--task",
        choices=("pose", "position"),
        default="pose",
        help="K in the 6-D task (default) or the 3-D positioning task",
    )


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
