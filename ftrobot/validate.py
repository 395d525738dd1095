"""One validation layer for the numbers, paths and ids that users type.

Each check takes the value (a string from the command line or a Python
value) and the option's name, and returns the value converted, or raises
:class:`~ftrobot.exceptions.OptionValueError` (an
:class:`~ftrobot.exceptions.InvalidOptionError`) whose message names the
option, what it must be, with the limit, and the value given::

    --samples must be a positive integer in 1..1000000000; got '1e99'

The ``*_arg`` functions turn a check into an argparse ``type=``, so that a bad
value is a usage error (one line, exit status 2) before any work starts::

    p.add_argument("--samples", type=count_arg(), default=100_000)

The limits:

* :data:`MAX_SAMPLES`: sample counts;
* :data:`MAX_SEED`: seeds;
* :data:`MAX_RESTARTS`, :data:`MAX_WORKERS`, :data:`MAX_CHUNK`: IK restarts,
  threads or worker processes, samples per saved chunk;
* :data:`MAX_LENGTH`: lengths such as tool offsets [m];
* :data:`MAX_K_THRESHOLD`: absolute K thresholds when the arm is not known yet;
  :func:`k_ceiling` gives a bound for a given set of Jacobian columns and
  :func:`rotation_k_ceiling` one for every revolute arm in the 6-D task.
"""

from __future__ import annotations

import argparse
import math
import os
import stat
from collections.abc import Callable
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from ftrobot.exceptions import OptionValueError

T = TypeVar("T")

#: Largest sample count accepted: 1000 times the paper's 10^6. Its binomial
#: standard error is below 1.6e-5 of the sampled volume, finer than any
#: reading needs, and its per-sample results take tens of GB of memory.
MAX_SAMPLES = 10**9

#: Largest seed: ``2**63 - 1``. numpy's ``SeedSequence`` takes any
#: non-negative integer, but seeds are also stored in JSON read as int64 and
#: in SQLite ``INTEGER`` columns, which are signed 64-bit.
MAX_SEED = 2**63 - 1

#: Largest number of extra IK attempts per sample. The paper's budget is 10;
#: beyond a few tens V_6d no longer changes (``reproduce/restart_budget.py``).
MAX_RESTARTS = 1000

#: Largest number of threads or worker processes: more than any machine
#: ftrobot runs on has cores (threads are also capped at numba's count).
MAX_WORKERS = 1024

#: Largest number of samples per saved chunk: the per-sample arrays of one
#: chunk (six of them, 8 bytes a sample) stay below half a GB.
MAX_CHUNK = 10**7

#: Largest length accepted, such as a tool offset [m]: 100 m, the reach that
#: :data:`MAX_K_THRESHOLD` is justified with, 100 times a large industrial arm.
MAX_LENGTH = 100.0

#: Largest absolute K threshold accepted before the arm is known.
#: :func:`k_ceiling` bounds K by ``sqrt((n-1)/(n m)) ||J||_F`` (or less). A revolute
#: column ``(v, w)`` has ``|w| = 1`` and ``|v| = r``, the distance from the
#: joint's axis to the tool [m], so ``||J||_F^2 <= n (1 + r^2)``; with
#: ``m >= 3``, ``n <= 100`` joints and ``r <= 100`` m, K stays below 578 in the
#: pose and the position task. A threshold above 1000 can never be met.
MAX_K_THRESHOLD = 1000.0


def _fail(name: str, value: object, requirement: str) -> OptionValueError:
    return OptionValueError(name, value, requirement)


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _limits(minimum: float | None, maximum: float | None) -> str:
    if minimum is not None and maximum is not None:
        return f" in {_num(minimum)}..{_num(maximum)}"
    if minimum is not None:
        return f" >= {_num(minimum)}"
    if maximum is not None:
        return f" <= {_num(maximum)}"
    return ""


#: Decimal exponent above which a whole number is refused even without a maximum
#: (so that ``"1e999999999"`` is not expanded into a billion-digit integer).
_MAX_EXPONENT = 40


def _whole_number(text: str) -> int | Decimal | None:
    """``text`` as an exact whole number, or ``None`` if it is not one."""
    text = text.strip()
    try:
        return int(text)
    except ValueError:
        pass
    try:
        number = Decimal(text)
    except InvalidOperation:
        return None
    if not number.is_finite() or number.adjusted() > _MAX_EXPONENT:
        return None
    return number if number == number.to_integral_value() else None


def integer(
    value: object,
    name: str,
    *,
    minimum: int | None = None,
    maximum: int | None = None,
    what: str = "integer",
) -> int:
    """An integer: ``"12"``, ``"1e6"`` or ``"1_000"``, but not ``"2.5e0"``, ``2.5`` or ``True``.

    Text is read exactly (as a decimal), so ``"1e6"`` is 1000000 and
    ``"2.5e0"`` is refused instead of being cut to 2; a huge exponent is
    compared with ``maximum`` before it is expanded.

    Args:
        value: Text, an int or an integral float.
        name: The option's name, for the message.
        minimum: Smallest value accepted.
        maximum: Largest value accepted.
        what: What the value is, for the message.

    Raises:
        OptionValueError: Not a whole number, or out of range.
    """
    article = "an" if what[:1] in "aeiou" else "a"
    want = f"must be {article} {what}" + _limits(minimum, maximum)
    number: Decimal | int
    if isinstance(value, bool):
        raise _fail(name, value, want)
    if isinstance(value, (int, np.integer)):
        number = int(value)
    elif isinstance(value, (float, np.floating)):
        if not math.isfinite(value) or not float(value).is_integer():
            raise _fail(name, value, want)
        number = Decimal(float(value))
    elif isinstance(value, str):
        parsed = _whole_number(value)
        if parsed is None:
            raise _fail(name, value, want)
        number = parsed
    else:
        raise _fail(name, value, want)
    if minimum is not None and number < minimum:
        raise _fail(name, value, want)
    if maximum is not None and number > maximum:
        raise _fail(name, value, want)
    return int(number)


def count(
    value: object, name: str = "--samples", *, minimum: int = 1, maximum: int = MAX_SAMPLES
) -> int:
    """A count of samples, starts or workers: a whole number in ``minimum..maximum``.

    Raises:
        OptionValueError: Not a whole number, or out of range (the message
            gives the range, by default ``1..``:data:`MAX_SAMPLES`).
    """
    what = "positive integer" if minimum == 1 else "integer"
    return integer(value, name, minimum=minimum, maximum=maximum, what=what)


def seed(value: object, name: str = "--seed") -> int:
    """A random seed: a whole number in ``0..``:data:`MAX_SEED`.

    Raises:
        OptionValueError: Negative, too large or not a whole number.
    """
    return integer(value, name, minimum=0, maximum=MAX_SEED)


def port(value: object, name: str = "--port") -> int:
    """A TCP port: a whole number in 1..65535.

    Raises:
        OptionValueError: Not a whole number, or out of range.
    """
    return integer(value, name, minimum=1, maximum=65535)


def finite_float(
    value: object, name: str, *, minimum: float | None = None, maximum: float | None = None
) -> float:
    """A finite number (not NaN or infinite) in ``minimum..maximum``.

    Raises:
        OptionValueError: Not a number, not finite or out of range.
    """
    want = "must be a finite number" + _limits(minimum, maximum)
    if isinstance(value, bool):
        raise _fail(name, value, want)
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _fail(name, value, want) from None
    if not math.isfinite(number):
        raise _fail(name, value, want)
    if (minimum is not None and number < minimum) or (maximum is not None and number > maximum):
        raise _fail(name, value, want)
    return number


def fraction(value: object, name: str = "--gamma") -> float:
    """A fraction in [0, 1], such as a threshold relative to K at the design point.

    Raises:
        OptionValueError: Not a finite number in [0, 1].
    """
    return finite_float(value, name, minimum=0.0, maximum=1.0)


def k_ceiling(column_norms: ArrayLike, m: int) -> float:
    """An upper bound on K of Eq. (3) for any Jacobian whose columns are no longer than these.

    For every failed joint ``f`` the post-failure Jacobian ``^fJ`` (``J``
    without column ``f``) has ``^f sigma_m^2 <= ||^fJ||_F^2 / m``: its ``m``
    squared singular values sum to the squared Frobenius norm. K is the least
    ``^f sigma_m`` over ``f``, so with ``f`` the column of the largest bound,

    .. math::

        \\mathcal{K}^2 \\le \\frac{1}{m}\\Big(\\sum_j c_j^2 - \\max_j c_j^2\\Big)
        \\le \\frac{n-1}{n\\,m} \\sum_j c_j^2 .

    The bound is reached by a ``1 x n`` row of equal entries. For the exact K
    of one Jacobian see :func:`ftrobot.jacobian.fault_tolerance.fault_tolerance`;
    this bound holds for every configuration of an arm when ``c_j`` bounds
    column ``j`` there (``sqrt(1 + r_j^2)`` in the pose task, ``r_j`` in the
    position task, with ``r_j`` the largest distance from joint ``j``'s axis
    to the tool [m]); see also :func:`rotation_k_ceiling`.

    Args:
        column_norms: Upper bounds ``c_j`` on the ``n`` column norms.
        m: Task dimension (rows of J), ``1 <= m < n``.

    Returns:
        ``sqrt((sum c_j^2 - max c_j^2) / m)``.

    Raises:
        OptionValueError: Not ``n > m >= 1`` finite non-negative bounds.
    """
    c = np.asarray(column_norms, dtype=float).reshape(-1)
    n = len(c)
    if not 1 <= m < n or not np.all(np.isfinite(c)) or np.any(c < 0):
        raise _fail("column_norms", c.tolist(), f"must be n > m = {m} finite bounds >= 0")
    # The sum of the other squares, not the sum of all less the largest: a large column
    # beside small ones would cancel, and the bound could come out below K.
    rest = np.delete(c * c, int(np.argmax(c)))
    return float(np.sqrt(float(np.sum(rest)) / m))


def rotation_k_ceiling(n: int) -> float:
    """``sqrt((n-1)/3)``: no arm of ``n`` revolute joints has a larger K in the 6-D task.

    The angular rows of a revolute column are a unit axis ``w_j``. For a unit
    direction ``e`` and ``u = (0, e)``, ``^f sigma_6^2 <= |^fJ^T u|^2 =
    sum_{j != f} (w_j . e)^2``; averaged over three orthogonal ``e`` the sum
    is ``(n-1)/3``, so some ``e`` gives at most that:

    .. math::

        \\mathcal{K}^2 \\le \\frac{n-1}{3} .

    It does not depend on the arm's lengths; for long arms it is far below
    :func:`k_ceiling` of their columns (for 7 joints, K <= 1.414).

    Args:
        n: Number of revolute joints, ``n >= 7``.

    Raises:
        OptionValueError: ``n < 7`` (no fault-tolerant 6-D task).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 7:
        raise _fail("n", n, "must be a number of joints >= 7 for the 6-D task")
    return math.sqrt((int(n) - 1) / 3)


def k_threshold(
    value: object,
    name: str = "--k-min",
    *,
    ceiling: float | None = None,
    bound: str = "the largest K it can reach",
) -> float:
    """An absolute K threshold: finite, ``>= 0`` and at most what K can reach.

    Args:
        value: The threshold.
        name: The option's name.
        ceiling: The largest K possible, e.g. :func:`k_ceiling` of an arm's
            columns or :func:`rotation_k_ceiling`; default :data:`MAX_K_THRESHOLD`.
        bound: What ``ceiling`` is, for the message (which bound, of what arm).

    Raises:
        OptionValueError: Not a finite number in ``0..ceiling``.
    """
    top = MAX_K_THRESHOLD if ceiling is None else float(ceiling)
    try:
        number = finite_float(value, name, minimum=0.0)
    except OptionValueError:
        raise _fail(name, value, "must be a K threshold: a finite number >= 0") from None
    if number > top:
        what = "" if ceiling is None else f" ({bound})"
        raise _fail(name, value, f"must be a K threshold in 0..{top:.6g}{what}")
    return number


def length(value: object, name: str, *, maximum: float = MAX_LENGTH) -> float:
    """A length [m]: a finite number in ``0..maximum`` (default :data:`MAX_LENGTH`).

    Raises:
        OptionValueError: Not a finite number in range.
    """
    try:
        return finite_float(value, name, minimum=0.0, maximum=maximum)
    except OptionValueError:
        raise _fail(name, value, f"must be >= 0 and <= {maximum:g} (a length in metres)") from None


def csv_list(
    text: object,
    name: str,
    item: Callable[[str], T] = str,  # type: ignore[assignment]
    *,
    what: str = "value",
) -> list[T]:
    """A comma-separated list with at least one item and no empty item.

    ``","``, ``""`` and ``"1,,2"`` are refused; spaces around items are dropped.

    Args:
        text: The list as typed.
        name: The option's name.
        item: Converts one item (its ``ValueError`` or ``OptionValueError``
            becomes this option's error).
        what: What one item is, for the message.

    Raises:
        OptionValueError: Empty, an empty item, or an item ``item`` refuses.
    """
    if not isinstance(text, str):
        raise _fail(name, text, f"must be a comma-separated list of {what}s")
    parts = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in parts):
        raise _fail(name, text, f"must be a comma-separated list of {what}s, none of them empty")
    out = []
    for part in parts:
        try:
            out.append(item(part))
        except (ValueError, TypeError) as e:
            detail = e.requirement if isinstance(e, OptionValueError) else f"is not a valid {what}"
            raise _fail(name, text, f"item {part!r} of the comma-separated list {detail}") from e
    return out


#: Largest joint angle a command takes [rad] (``--q``, ``--design-q``, URDF limits): 1000 turns.
MAX_ANGLE = 2000 * math.pi


def number_list(
    text: object,
    name: str,
    *,
    count: int | None = None,
    minimum: float | None = None,
    maximum: float | None = None,
    what: str = "number",
) -> list[float]:
    """A comma-separated list of finite numbers (``-1.2, 0, 3e-1``), none of them empty.

    Negative numbers may follow the option after a space (``--q -1.2,0.3``):
    the CLI's parser reads such a list as a value, not as an option.

    Args:
        text: The list as typed.
        name: The option's name.
        count: How many numbers there must be (``None``: any number, at least one).
        minimum: Least allowed value.
        maximum: Largest allowed value.
        what: What one number is, for the message (``"joint angle [rad]"``).

    Raises:
        OptionValueError: Empty, an empty item (``1,,2``), an item that is not a
            finite number in range, or not ``count`` items.
    """

    def item(part: str) -> float:
        return finite_float(part, name, minimum=minimum, maximum=maximum)

    values = csv_list(text, name, item, what=what)
    if count is not None and len(values) != count:
        raise _fail(name, text, f"must be {count} comma-separated {what}s; got {len(values)}")
    return values


def joint_list(text: object, name: str, n: int) -> tuple[int, ...]:
    """A comma-separated list of distinct joint numbers in ``1..n`` (``1,4,7``).

    Raises:
        OptionValueError: Empty, an empty item, not whole numbers in ``1..n``,
            or a joint listed twice.
    """

    def item(part: str) -> int:
        return joint(part, n, name)

    joints = tuple(csv_list(text, name, item, what="joint number"))
    twice = sorted({j for j in joints if joints.count(j) > 1})
    if twice:
        raise _fail(name, text, f"lists joint {twice[0]} twice; give each joint once")
    return joints


def input_file(path: object, name: str, kind: str = "file") -> Path:
    """An existing regular file to read (a directory or device is refused).

    Args:
        path: The path given.
        name: The option's name.
        kind: What the file is, for the message (``"URDF file"``).

    Raises:
        OptionValueError: Missing, a directory (``"a directory, not a URDF
            file"``), not a regular file, or unreadable.
    """
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise _fail(name, path, f"must be the path of a {kind}")
    p = Path(path)
    try:
        st = os.stat(p)
    except ValueError as e:  # an embedded NUL byte
        raise _fail(name, os.fspath(p), f"must be the path of a {kind} ({e})") from None
    except FileNotFoundError:
        raise _fail(
            name, os.fspath(p), f"must be an existing {kind} (this one does not exist)"
        ) from None
    except OSError as e:
        raise _fail(name, os.fspath(p), f"must be a readable {kind} ({e.strerror})") from e
    if stat.S_ISDIR(st.st_mode):
        raise _fail(name, os.fspath(p), f"is a directory, not a {kind}")
    if not stat.S_ISREG(st.st_mode):
        raise _fail(name, os.fspath(p), f"is not a regular file; give a {kind}")
    if not os.access(p, os.R_OK):
        raise _fail(name, os.fspath(p), f"must be a readable {kind} (permission denied)")
    return p


def identifier(text: object, name: str, *, max_length: int = 64) -> str:
    """A name that is safe as a file stem: letters, digits, ``_``, ``-`` and ``.``.

    It must start with a letter or digit and be at most ``max_length`` long
    (robot names, for example, become URDF and result file names).

    Raises:
        OptionValueError: Empty, too long, or with another character.
    """
    want = (
        f"must be 1..{max_length} letters, digits, '_', '-' or '.', starting with a letter or digit"
    )
    if not isinstance(text, str) or not 1 <= len(text) <= max_length:
        raise _fail(name, text, want)
    allowed = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")
    if not text[0].isascii() or not text[0].isalnum() or not set(text) <= allowed:
        raise _fail(name, text, want)
    return text


def joint(value: object, n: int, name: str = "--lock") -> int:
    """A joint number, 1-based, in ``1..n``.

    Raises:
        OptionValueError: Not a whole number in ``1..n``.
    """
    return integer(value, name, minimum=1, maximum=n)


# --- argparse adapters ---------------------------------------------------------------


def as_argtype(check: Callable[..., T], type_name: str, **limits: Any) -> Callable[[str], T]:
    """An argparse ``type=`` from a check of this module.

    argparse prefixes the option's name (``argument --samples: must be ...``),
    so the message gives what the value must be and the value given.

    Args:
        check: A check such as :func:`count`; called as ``check(text, name, **limits)``.
        type_name: Name argparse shows for the type.
        limits: Keyword arguments of ``check`` (``minimum=``, ``ceiling=``, ...).
    """

    def convert(text: str) -> T:
        try:
            return check(text, "value", **limits)
        except OptionValueError as e:
            raise argparse.ArgumentTypeError(f"{e.requirement}; got {e.value!r}") from e

    convert.__name__ = type_name
    return convert


def integer_arg(*, minimum: int | None = None, maximum: int | None = None) -> Callable[[str], int]:
    """argparse ``type=`` for :func:`integer`."""
    return as_argtype(integer, "integer", minimum=minimum, maximum=maximum)


def count_arg(*, minimum: int = 1, maximum: int = MAX_SAMPLES) -> Callable[[str], int]:
    """argparse ``type=`` for :func:`count` (sample counts, starts, workers)."""
    return as_argtype(count, "count", minimum=minimum, maximum=maximum)


def seed_arg() -> Callable[[str], int]:
    """argparse ``type=`` for :func:`seed`."""
    return as_argtype(seed, "seed")


def port_arg() -> Callable[[str], int]:
    """argparse ``type=`` for :func:`port`."""
    return as_argtype(port, "port")


def float_arg(
    *, minimum: float | None = None, maximum: float | None = None
) -> Callable[[str], float]:
    """argparse ``type=`` for :func:`finite_float`."""
    return as_argtype(finite_float, "number", minimum=minimum, maximum=maximum)


def fraction_arg() -> Callable[[str], float]:
    """argparse ``type=`` for :func:`fraction`."""
    return as_argtype(fraction, "fraction")


def k_threshold_arg(*, ceiling: float | None = None) -> Callable[[str], float]:
    """argparse ``type=`` for :func:`k_threshold` (default ceiling :data:`MAX_K_THRESHOLD`)."""
    return as_argtype(k_threshold, "K threshold", ceiling=ceiling)


def csv_list_arg(item: Callable[[str], T] = str, what: str = "value") -> Callable[[str], list[T]]:  # type: ignore[assignment]
    """argparse ``type=`` for :func:`csv_list`."""
    return as_argtype(csv_list, "list", item=item, what=what)


def input_file_arg(kind: str = "file") -> Callable[[str], Path]:
    """argparse ``type=`` for :func:`input_file`."""
    return as_argtype(input_file, "file", kind=kind)


def length_list_arg(*, maximum: float = MAX_LENGTH) -> Callable[[str], list[float]]:
    """argparse ``type=`` for a :func:`csv_list` of :func:`length` values [m] (tool offsets)."""

    def item(text: str) -> float:
        return length(text, "value", maximum=maximum)

    return as_argtype(csv_list, "lengths", item=item, what="length")


def identifier_arg(*, max_length: int = 64) -> Callable[[str], str]:
    """argparse ``type=`` for :func:`identifier`."""
    return as_argtype(identifier, "name", max_length=max_length)


__all__ = [
    "MAX_ANGLE",
    "MAX_CHUNK",
    "MAX_K_THRESHOLD",
    "MAX_LENGTH",
    "MAX_RESTARTS",
    "MAX_SAMPLES",
    "MAX_SEED",
    "MAX_WORKERS",
    "as_argtype",
    "count",
    "count_arg",
    "csv_list",
    "csv_list_arg",
    "finite_float",
    "float_arg",
    "fraction",
    "fraction_arg",
    "identifier",
    "identifier_arg",
    "input_file",
    "input_file_arg",
    "integer",
    "integer_arg",
    "joint",
    "joint_list",
    "k_ceiling",
    "k_threshold",
    "k_threshold_arg",
    "length",
    "length_list_arg",
    "number_list",
    "port",
    "port_arg",
    "rotation_k_ceiling",
    "seed",
    "seed_arg",
]
