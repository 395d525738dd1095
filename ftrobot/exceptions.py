"""Exceptions raised by ftrobot.

Every error that ftrobot raises on purpose derives from :class:`FtrobotError`,
so callers can catch the toolkit's errors with one ``except`` clause. Errors of
third-party libraries (Pinocchio, yourdfpy, Dask, ...) are caught at the
boundary and re-raised as one of these, chained with ``from``.
"""

from __future__ import annotations

from collections.abc import Sequence


class FtrobotError(Exception):
    """Root of all ftrobot exceptions."""


class InvalidJacobianError(FtrobotError, ValueError):
    """A Jacobian has the wrong shape, non-finite entries or m >= n."""


class NotRealizableError(FtrobotError, ValueError):
    """A Jacobian column cannot be produced by a revolute joint.

    Attributes:
        column: 1-based index of the first offending column.
        norm_residual: ``| |w| - 1 |`` of that column.
        orthogonality_residual: ``|v . w|`` of that column.
    """

    def __init__(
        self, column: int, norm_residual: float, orthogonality_residual: float, tol: float
    ) -> None:
        self.column = column
        self.norm_residual = norm_residual
        self.orthogonality_residual = orthogonality_residual
        super().__init__(
            f"column {column} is not a revolute joint column: ||w|-1| = {norm_residual:.3g}, "
            f"|v.w| = {orthogonality_residual:.3g} (tolerance {tol:.3g}); "
            "project it with ftrobot.project_realizable() or pass realize='project'"
        )


class InvalidOrderError(FtrobotError, ValueError):
    """A column order is not a permutation of 1..n."""


class InvalidDHError(FtrobotError, ValueError):
    """A DH table is malformed (wrong columns, non-finite values, bad file)."""


class FileFormatError(FtrobotError, ValueError):
    """An input file is missing, unreadable or malformed."""


class URDFError(FtrobotError, ValueError):
    """A URDF cannot be loaded or is not a serial revolute chain to the tip."""


class FrameNotFoundError(URDFError):
    """The requested tip (or base) frame is not in the model.

    Attributes:
        frame: The name that was asked for.
        available: Names of the frames the model has.
        candidates: Leaf links that end the longest revolute chain (tip candidates).
        option: The option that chooses the frame (``--tip`` or ``--base``).
    """

    def __init__(
        self,
        frame: str,
        available: Sequence[str],
        candidates: Sequence[str] = (),
        depth: int = 0,
        option: str = "--tip",
    ) -> None:
        self.frame = frame
        self.available = list(available)
        self.candidates = list(candidates)
        self.option = option
        shown = ", ".join(self.available[:40])
        more = "" if len(self.available) <= 40 else f", ... ({len(self.available)} in all)"
        hint = f"choose one with {option} FRAME"
        if self.candidates:
            chain = f" ({depth} joints)" if depth else ""
            hint += f"; the leaves that end the longest revolute chain{chain}: " + ", ".join(
                self.candidates[:20]
            )
        super().__init__(
            f"no frame named {frame!r} in the model: {hint}; available frames: {shown}{more}"
        )


class UnknownRobotError(FtrobotError, ValueError):
    """A robot name is neither bundled nor a URDF path.

    Attributes:
        name: The name that was asked for.
        available: The bundled robot names.
    """

    def __init__(self, name: str, available: Sequence[str]) -> None:
        self.name = name
        self.available = list(available)
        super().__init__(
            f"unknown robot {name!r}: give a URDF path or one of the bundled robots: "
            + ", ".join(self.available)
        )


class InvalidOptionError(FtrobotError, ValueError):
    """An option is out of range (sample count, threshold, tool offset, ...)."""


class StoreError(FtrobotError):
    """A result store or resume file is corrupt or belongs to other parameters."""


class SchedulerError(FtrobotError):
    """A Dask scheduler cannot be reached or started."""


class ViewerError(FtrobotError):
    """The meshcat viewer cannot be started or given what it was asked to show."""


class OptionValueError(InvalidOptionError):
    """An option's value is not of the kind or in the range it must be.

    Raised by :mod:`ftrobot.validate`; the message names the option, what it
    must be (with the limit) and the value given.

    Attributes:
        option: The option's name, such as ``--samples``.
        value: The value given.
        requirement: What the value must be, e.g. ``"must be a positive integer in 1..1000000000"``.
    """

    def __init__(self, option: str, value: object, requirement: str) -> None:
        self.option = option
        self.value = value
        self.requirement = requirement
        super().__init__(f"{option} {requirement}; got {value!r}")


class OutputPathError(FtrobotError, ValueError):
    """An output path cannot or must not be written.

    It is an existing directory, a device, FIFO or socket, a file that is
    also an input of the same command, or in a folder that does not exist.

    Attributes:
        path: The output path as given.
    """

    def __init__(self, path: object, message: str) -> None:
        self.path = path
        super().__init__(message)


class UnreachableWaypointError(FtrobotError, ValueError):
    """A waypoint of a task path that the arm does not reach (``ftrobot plan``).

    Attributes:
        index: The waypoint's index after resampling (0-based).
        waypoint: Its coordinates, ``x, y, z [m]`` and ``qw, qx, qy, qz`` for a pose.
    """

    def __init__(self, index: int, waypoint: Sequence[float], message: str) -> None:
        self.index = index
        self.waypoint = list(waypoint)
        super().__init__(message)


class InfeasiblePathError(FtrobotError, ValueError):
    """No motion follows a task path within the step bound (``ftrobot plan``).

    Attributes:
        step: The step bound [rad].
        waypoint: The first waypoint no candidate motion reaches within it.
    """

    def __init__(self, step: float, waypoint: int, message: str) -> None:
        self.step = step
        self.waypoint = waypoint
        super().__init__(message)
