"""Reading Jacobians from the command line: ``paper``, CSV or ``.npy`` files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ftrobot.exceptions import FileFormatError
from ftrobot.jacobian.matrix import PAPER_JACOBIAN, FloatArray, as_jacobian


def load_jacobian(source: str | Path) -> FloatArray:
    """``"paper"`` for Eq. (6), or a ``.csv`` (comma separated, no header) / ``.npy`` file.

    Raises:
        FileFormatError: Missing, unreadable or malformed file.
        InvalidJacobianError: The matrix is malformed (shape, NaN, m >= n).
    """
    if str(source) == "paper":
        return PAPER_JACOBIAN.copy()
    path = Path(source)
    if not path.is_file():
        raise FileFormatError(
            f"Jacobian file {path} does not exist (give 'paper', a .csv or a .npy file)"
        )
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            data = np.load(path, allow_pickle=False)
        elif suffix in (".csv", ".txt"):
            data = np.loadtxt(path, delimiter="," if suffix == ".csv" else None, ndmin=2)
        else:
            raise FileFormatError(
                f"Jacobian file {path} has suffix {suffix!r}; use .csv, .txt or .npy"
            )
    except FileFormatError:
        raise
    except (OSError, ValueError) as e:
        raise FileFormatError(f"cannot read Jacobian from {path}: {e}") from e
    return as_jacobian(data)
