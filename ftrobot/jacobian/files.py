"""Reading Jacobians from the command line: ``paper``, CSV or ``.npy`` files."""

from __future__ import annotations

import os
import stat
import warnings
from pathlib import Path

import numpy as np

from ftrobot.exceptions import FileFormatError
from ftrobot.jacobian.matrix import PAPER_JACOBIAN, FloatArray, as_jacobian

#: Largest Jacobian file accepted [bytes]: a 6 x 100 matrix in text takes
#: about 15 kB; anything this large is not a Jacobian.
MAX_FILE_BYTES = 16 * 2**20


def load_jacobian(source: str | Path) -> FloatArray:
    """``"paper"`` for Eq. (6), or a ``.csv`` (comma separated, no header) / ``.npy`` file.

    numpy's warnings (an empty text file) and casts (a complex ``.npy``) are
    not let through: such a file is refused with one message.

    Raises:
        FileFormatError: Missing, not a regular file, larger than
            :data:`MAX_FILE_BYTES`, unreadable, empty or malformed.
        InvalidJacobianError: The matrix is malformed (shape, NaN, complex,
            huge entries, m >= n).
    """
    if str(source) == "paper":
        return PAPER_JACOBIAN.copy()
    path = Path(source)
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        st = None
    if st is None or not stat.S_ISREG(st.st_mode):
        what = (
            "is a directory"
            if st is not None and stat.S_ISDIR(st.st_mode)
            else ("does not exist" if st is None else "is not a regular file")
        )
        raise FileFormatError(f"Jacobian file {path} {what} (give 'paper', a .csv or a .npy file)")
    if st.st_size > MAX_FILE_BYTES:
        raise FileFormatError(
            f"Jacobian file {path} has {st.st_size} bytes, more than the {MAX_FILE_BYTES} "
            "a Jacobian file may have; give a small m x n matrix"
        )
    suffix = path.suffix.lower()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # "input contained no data" becomes an error here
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
    except UserWarning as e:
        raise FileFormatError(f"Jacobian file {path} holds no numbers ({e})") from e
    except (OSError, ValueError, EOFError, UnicodeDecodeError) as e:
        raise FileFormatError(f"cannot read Jacobian from {path}: {e}") from e
    return as_jacobian(data)
