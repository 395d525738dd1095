"""Helpers shared by CLI subcommands."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from ftrobot import validate
from ftrobot.exceptions import OutputPathError
from ftrobot.files import PathLike

if TYPE_CHECKING:
    from ftrobot.workspace.options import VolumeOptions


#: argparse types of :mod:`ftrobot.validate` under the names the commands used first.
positive_int = validate.count_arg()
k_threshold = validate.k_threshold_arg()

#: Options that several commands share: name -> the argparse keywords they
#: share (the flag is ``--`` + the name with ``-`` for ``_``). A ``help`` here
#: is the text of commands that give none (see :func:`add_options`). Every
#: number goes through :mod:`ftrobot.validate` (whole numbers only where they
#: are meant, upper bounds in the message).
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
    "restarts": {"type": validate.count_arg(minimum=0, maximum=validate.MAX_RESTARTS)},
    "seed": {"type": validate.seed_arg(), "default": 0},
    "store": {},
    "resume": {"action": "store_true", "help": "continue from saved chunks"},
    "scheduler": {
        "default": None,
        "metavar": "tcp://HOST:PORT",
        "help": "run the work on this existing Dask scheduler (docs/cluster.md)",
    },
    "workers": {"type": validate.count_arg(maximum=validate.MAX_WORKERS), "default": None},
    "chunk": {
        "type": validate.count_arg(maximum=validate.MAX_CHUNK),
        "default": 16384,
        "help": "samples per saved chunk (default 16384)",
    },
    "json": {"default": None, "metavar": "OUT"},
    "plot": {"default": None, "metavar": "DIR"},
    "csv": {"default": None, "metavar": "OUT"},
    "no_progress": {"action": "store_true"},
}

#: Output options for which ``-`` means standard output (their ``args`` names).
#: With one of them at ``-``, the command's data is all that goes to standard
#: output: its table and messages go to stderr (:func:`data_to_stdout`), so
#: that ``ftrobot ... --json - | jq`` reads JSON. Any other output refuses ``-``.
STDOUT_OUTPUTS: tuple[str, ...] = ("json", "csv", "dh_csv", "out")

#: The same as options: ``--json``, ``--csv``, ``--dh-csv``, ``--out``.
STDOUT_OPTIONS: tuple[str, ...] = tuple("--" + name.replace("_", "-") for name in STDOUT_OUTPUTS)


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


def robot_file(name: str, option: str = "ROBOT") -> Path | None:
    """The URDF file a robot argument names, checked; ``None`` for a bundled or unknown name.

    An argument that exists, ends in ``.urdf`` or contains a path separator is a
    file path: it must be a readable regular file (a directory is "a directory,
    not a URDF file", a FIFO is refused before anything reads it).

    Raises:
        OptionValueError: The path is not a readable regular file.
    """
    from ftrobot.arm.robots import BUNDLED

    if name in BUNDLED:
        return None
    looks_like_a_path = name.lower().endswith(".urdf") or os.sep in name or "/" in name
    if not name or looks_like_a_path or os.path.lexists(name):
        return validate.input_file(name, option, "URDF file")
    return None


def jacobian_file(source: str, option: str = "--jacobian") -> Path | None:
    """The Jacobian file ``source`` names, checked; ``None`` for ``paper`` (Eq. (6)).

    Raises:
        OptionValueError: Not a readable regular file (a directory, a FIFO, ...).
    """
    if source == "paper":
        return None
    return validate.input_file(source, option, "Jacobian file")


def add_robot_options(p: Any, several: bool = False) -> None:
    """``--tip``, ``--base`` and ``--design-q``: the options of every command that takes ROBOT.

    With ``several`` (``compare``) they apply to the robots given as URDF
    files; the bundled robots keep their own.
    """
    scope = " of the URDF files among the robots (bundled robots keep their own)" if several else ""
    p.add_argument(
        "--tip",
        default=None,
        metavar="FRAME",
        help=f"tip frame{scope} (default: the robot's own; for a URDF file 'tool', else the one "
        "leaf link that ends the longest revolute chain)",
    )
    p.add_argument(
        "--base",
        default=None,
        metavar="FRAME",
        help=f"base frame{scope}: the chain, the R_max sphere and the task are expressed in it "
        "(default: the parent link of the chain's first joint); joints before it are locked",
    )
    p.add_argument(
        "--design-q",
        default=None,
        metavar="J1,...,Jn",
        help=f"design point{scope} [rad], comma separated, negative values allowed after a "
        "space (default: the robot's own, the URDF's <!-- ftrobot:design_q J1 ... Jn --> "
        "comment, else the middle of the joint ranges)",
    )


def robot_options(args: Any) -> dict[str, Any]:
    """The keywords of :func:`~ftrobot.arm.robots.load_robot` from the robot options of ``args``.

    Raises:
        OptionValueError: ``--design-q`` is not a list of finite angles.
    """
    design_q = getattr(args, "design_q", None)
    return {
        "tip": getattr(args, "tip", None),
        "base": getattr(args, "base", None),
        "design_q": None
        if design_q is None
        else validate.number_list(
            design_q,
            "--design-q",
            minimum=-validate.MAX_ANGLE,
            maximum=validate.MAX_ANGLE,
            what="joint angle [rad]",
        ),
        "package_dirs": tuple(getattr(args, "package_dir", None) or ()),
    }


def load_robots(
    names: Sequence[str],
    tip: str | None = None,
    option: str = "ROBOT",
    *,
    args: Any = None,
    files_only: bool = False,
) -> list[Any]:
    """:func:`~ftrobot.arm.robots.load_robot` of each name, after :func:`robot_file` checks.

    Args:
        names: Robot names or URDF paths.
        tip: Tip frame (when ``args`` has no robot options).
        option: The argument's name, for messages.
        args: Parsed arguments with the robot options (:func:`add_robot_options`).
        files_only: The robot options apply to URDF files only (``compare``).
    """
    from ftrobot.arm.robots import load_robot

    files = [robot_file(name, option) for name in names]
    given = robot_options(args) if args is not None else {"tip": tip}
    arms = []
    for name, file in zip(names, files, strict=True):
        kwargs = given if file is not None or not files_only else {}
        arms.append(load_robot(name, **kwargs))
    return arms


def announce(arm: Any, task: str | None = "pose") -> None:
    """Print the chain (joint count and names, base, tip), the notes and a singular design point.

    ``task`` is the task the design point is checked in (``None``: not checked).
    A singular design point's warning says what to do
    (:func:`~ftrobot.arm.scale.design_advice`): give ``--design-q``, or, when
    no configuration of a bounded search has ``K_s >= K_S_MIN``, that no
    design point makes the arm fault tolerant in the task.
    """
    from ftrobot.arm.scale import design_advice, design_singularity

    print(arm.chain_line())
    for note in arm.notes:
        print(f"note: {note}")
    if task is not None and (task == "position" or arm.n >= 7):
        checked: Literal["pose", "position"] = "position" if task == "position" else "pose"
        why = design_singularity(arm, checked)
        if why:  # the advice's bounded K search (about 20 ms) runs only then
            angles = ",".join(f"{v:.3f}" for v in arm.design_q)
            print(
                f"warning: the design point of {arm.name} ({angles} rad) is singular in the "
                f"{task} task ({why}); {design_advice(arm, checked)}"
            )


def chain_reach(arm: Any) -> Any:
    """``r_j``: the length of the chain from joint ``j``'s origin to the tool [m], per joint.

    No configuration puts the tool farther than ``r_j`` from joint ``j``'s axis
    (which passes through its origin): the distances between consecutive joint
    origins, and from the last one to the tool, are fixed by the model.
    """
    import numpy as np

    model = arm.model
    links = [np.linalg.norm(model.jointPlacements[i].translation) for i in range(2, arm.n + 1)]
    links.append(np.linalg.norm(model.frames[arm.tip_id].placement.translation))
    return np.cumsum(np.asarray(links, dtype=float)[::-1])[::-1]


def arm_k_ceiling(arm: Any, task: str) -> tuple[float, str]:
    """The best bound this module knows on K of ``arm`` in ``task``, with what it is.

    In the pose task the least of :func:`ftrobot.validate.rotation_k_ceiling`
    and :func:`ftrobot.validate.k_ceiling` of the columns ``sqrt(1 + r_j^2)``;
    in the position task :func:`~ftrobot.validate.k_ceiling` of ``r_j``, with
    ``r_j`` from :func:`chain_reach`.

    Returns:
        ``(ceiling, description)``; the description says which bound it is.
    """
    import numpy as np

    r = chain_reach(arm)
    if task == "position":
        if arm.n <= 3:
            return 0.0, f"{arm.name} has no redundant joint in the position task"
        value = validate.k_ceiling(r, 3)
        return value, f"k_ceiling of {arm.name}'s link lengths in the position task"
    by_length = validate.k_ceiling(np.sqrt(1.0 + r * r), 6) if arm.n > 6 else 0.0
    if arm.n >= 7 and validate.rotation_k_ceiling(arm.n) < by_length:
        return (
            validate.rotation_k_ceiling(arm.n),
            f"no arm of {arm.n} revolute joints has a larger K in the pose task: "
            "sqrt((n-1)/3), rotation_k_ceiling",
        )
    return by_length, f"k_ceiling of {arm.name}'s link lengths in the pose task"


def check_k_min(thresholds: Sequence[float] | None, arms: Sequence[Any], task: str) -> None:
    """Refuse a ``--k-min`` that no configuration of one of ``arms`` can reach.

    Raises:
        OptionValueError: A threshold above :func:`arm_k_ceiling`, naming the bound.
    """
    for arm in arms:
        ceiling, bound = arm_k_ceiling(arm, task)
        for k in thresholds or ():
            validate.k_threshold(k, "--k-min", ceiling=ceiling, bound=bound)


def check_paths(
    outputs: Mapping[str, PathLike | None],
    inputs: Mapping[str, PathLike | None] | None = None,
    *,
    folders: Mapping[str, tuple[PathLike | None, Sequence[str]]] | None = None,
    stdout: Sequence[str] = STDOUT_OPTIONS,
    stores: Mapping[str, PathLike | None] | None = None,
) -> None:
    """Check every output of a command before it starts its work.

    Each output must be writable (:func:`ftrobot.files.check_output_file`) and
    none may be one of the command's inputs (its store among them) or another
    output (:func:`ftrobot.files.check_outputs`); folders of several outputs
    are checked with :func:`ftrobot.files.check_output_folder`.

    Args:
        outputs: Option -> output file (``None``: not given).
        inputs: Option -> file the command reads (a store folder's files
            included; ``None``: not given).
        folders: Option -> ``(folder, names of the files written in it)``,
            such as ``{"--plot": (args.plot, ["sweep_rmax.png"])}``.
        stdout: Options for which ``-`` means standard output (default
            :data:`STDOUT_OUTPUTS`); ``-`` for any other output is refused.
        stores: Option -> a folder the command keeps its data in (a run
            store, a loop cache; ``None``: not given): no output may lie in
            it (:func:`check_not_in_folder`).

    Raises:
        OutputPathError: An output cannot or must not be written.
    """
    from ftrobot.files import check_output_file, check_output_folder, check_outputs, same_file

    files: dict[str, PathLike | None] = {}
    for option, path in outputs.items():
        if path is not None and os.fspath(path) == "-":
            if option in stdout:
                continue
            raise OutputPathError(
                path,
                f"{option} - : this output cannot go to standard output ('-' is standard "
                f"output for {', '.join(stdout)} only); give a file name",
            )
        files[option] = path
    made_later: set[str] = set()
    for option, (folder, names) in (folders or {}).items():
        if folder is None:
            continue
        for other, path in files.items():
            if path is not None and same_file(path, folder):
                raise OutputPathError(
                    path,
                    f"{other} {os.fspath(path)} is also the {option} folder; "
                    "give the file and the folder different paths",
                )
        exists = os.path.isdir(check_output_folder(folder))
        for name in names:
            key = f"{option} ({name})"
            files[key] = Path(folder) / name
            if not exists:
                made_later.add(key)
    check_outputs(files, inputs or {})
    for store_option, store in (stores or {}).items():
        folder_outputs = {o: f for o, (f, _) in (folders or {}).items()}
        check_not_in_folder({**files, **folder_outputs}, store, store_option)
    for option, path in files.items():
        if path is not None and option not in made_later:
            check_output_file(path)


def store_files(store: PathLike | None) -> dict[str, Path | None]:
    """The files of a SQLite store (and its ``-wal``, ``-shm``, ``-journal``) as inputs."""
    if store is None:
        return {}
    base = os.fspath(store)
    out: dict[str, Path | None] = {"--store": Path(base)}
    for suffix in ("-wal", "-shm", "-journal"):
        out[f"--store (its {suffix} file)"] = Path(base + suffix)
    return out


def inside(path: PathLike, folder: PathLike) -> bool:
    """Whether ``path`` is ``folder`` or lies anywhere below it (links resolved)."""
    root = os.path.realpath(folder)
    where = os.path.realpath(path)
    try:
        return os.path.commonpath([root, where]) == root
    except ValueError:  # different drives
        return False


def check_not_in_folder(
    outputs: Mapping[str, PathLike | None], folder: PathLike | None, option: str
) -> None:
    """Refuse an output in ``folder`` or below it (a store, whose files it could replace).

    A run store, a failure store's ``pre/`` and lock folders, a sweep's loop
    cache: a file written there could replace a manifest or a chunk, or be
    removed with the cache.

    Raises:
        OutputPathError: An output lies in ``folder`` (or is ``folder``).
    """
    if folder is None or not os.fspath(folder):
        return
    for name, path in outputs.items():
        if path is None or os.fspath(path) in ("", "-"):
            continue
        if inside(path, folder):
            raise OutputPathError(
                path,
                f"{name} {os.fspath(path)} is inside the {option} folder {os.fspath(folder)}, "
                "whose files it could replace; choose another path",
            )


def with_k_min(options: VolumeOptions, args: Any) -> VolumeOptions:
    """``options`` with the thresholds of ``--k-min`` if it was given.

    The default thresholds live in :class:`~ftrobot.workspace.volumes.VolumeOptions` alone.
    """
    if args.k_min is None:
        return options
    return dataclasses.replace(options, k_min=tuple(args.k_min))


#: Where :func:`write_json` and :func:`write_text` send ``-`` (set by :func:`data_to_stdout`).
_DATA_STREAM: list[Any] = []


def stdout_outputs(args: Any) -> list[str]:
    """The options of ``args`` that are ``-`` (standard output), as ``--json``.

    Raises:
        OutputPathError: More than one output is ``-``: they would interleave.
    """
    given = [
        option
        for name, option in zip(STDOUT_OUTPUTS, STDOUT_OPTIONS, strict=True)
        if getattr(args, name, None) == "-"
    ]
    if len(given) > 1:
        raise OutputPathError(
            "-",
            f"{' and '.join(given)} are each '-' (standard output); send one there and give "
            "the others file names",
        )
    return given


@contextlib.contextmanager
def data_to_stdout(active: bool) -> Iterator[None]:
    """While ``active``: the data outputs ``-`` go to standard output, ``print`` to stderr.

    Commands print their tables with ``print``; inside this block those lines
    go to stderr and only what :func:`write_json` or :func:`write_text` writes
    to ``-`` reaches standard output.
    """
    if not active:
        yield
        return
    _DATA_STREAM.append(sys.stdout)
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        _DATA_STREAM.pop()


def _data_stream() -> Any:
    return _DATA_STREAM[-1] if _DATA_STREAM else sys.stdout


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically, or to standard output when ``path`` is ``-``.

    Raises:
        OutputPathError: ``data`` holds a number that is not finite (``NaN``,
            ``inf`` are not JSON; see :func:`ftrobot.files.json_text`).
    """
    from ftrobot.files import atomic_write_json, json_text

    if str(path) == "-":
        text = json_text(data, path)  # refused before anything is written
        stream = _data_stream()
        stream.write(text)
        stream.flush()
    else:
        atomic_write_json(path, data)


def write_text(path: str | Path, text: str) -> None:
    """Write text (a CSV) atomically, or to standard output when ``path`` is ``-``."""
    from ftrobot.files import atomic_write_text

    if str(path) == "-":
        stream = _data_stream()
        stream.write(text)
        stream.flush()
    else:
        atomic_write_text(path, text)


def wrote(path: str | Path) -> None:
    """Say ``wrote PATH`` (nothing for ``-``: the data itself is on standard output)."""
    if str(path) != "-":
        print(f"wrote {path}")


def set_workers(workers: int | None) -> None:
    """Use ``workers`` numba threads (default: every core)."""
    import os

    import numba

    if workers is None:
        return
    validate.count(workers, "--workers", maximum=validate.MAX_WORKERS)
    numba.set_num_threads(min(workers, numba.config.NUMBA_NUM_THREADS, os.cpu_count() or 1))  # type: ignore[attr-defined]


#: Printed on stderr before numba compiles the kernels (then they are in its cache).
COMPILE_NOTICE = "compiling kernels (first run only; a few minutes)"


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


#: Samples of the scale-free reading of ``analyze`` (the first ones of the run's stream).
SCALE_FREE_SAMPLES = 20_000


def scale_free_reading(arm: Any, result: Any, options: Any, ik: Any, samples: int) -> Any:
    """The scale-free reading of a finished :func:`~ftrobot.workspace.analysis.analyze`.

    The same analysis on :func:`~ftrobot.arm.scale.scaled_arm` (every length over
    the arm's characteristic length ``L``), whose K is the scale-free ``K_s``,
    counted at ``K_s > K_S_MIN``, on the first ``samples`` samples of the same
    seed (the same points, scaled), the R_max of ``result`` scaled (no second
    reach search) and the IK's position tolerance scaled with the lengths.

    Returns:
        ``(length, estimate)``: ``L`` [m] and the :class:`VolumeEstimate` of
        ``V_FT(K_s > K_S_MIN)`` in percent of the R_max sphere.
    """
    from ftrobot.arm.scale import K_S_MIN, characteristic_length, scaled_arm
    from ftrobot.workspace.analysis import analyze
    from ftrobot.workspace.estimate import threshold_label

    length = characteristic_length(arm)
    scaled = scaled_arm(arm, length)
    reach = dataclasses.replace(
        result.reach,
        r_max=result.reach.r_max / length,
        r_best_sample=result.reach.r_best_sample / length,
    )
    opts = dataclasses.replace(
        options,
        samples=min(samples, options.samples),
        k_min=(K_S_MIN,),
        gamma=(),
        track_path=False,
        self_motion=False,
    )
    ik_scaled = dataclasses.replace(ik, tol_pos=ik.tol_pos / length)
    run = analyze(scaled, opts, reach_samples=result.reach.samples, ik=ik_scaled, reach=reach)
    return length, run.report.measures[f"V_FT({threshold_label(K_S_MIN)})"]


#: The paper's V_FT(K>0) "rests on its floor" when the median K it counts is within
#: this factor of ``VolumeOptions.k_floor`` (three orders of magnitude).
FLOOR_FACTOR = 1e3


def scale_free_lines(result: Any, length: float, estimate: Any) -> list[str]:
    """The scale-free reading beside the paper's, and the warning when the paper's is fragile.

    The warning: the median K of the samples that the paper's ``V_FT(K>0)``
    counts (design-point IK, K above ``k_floor``) is within :data:`FLOOR_FACTOR`
    of ``k_floor``, or the scale-free reading keeps less than half of it (3
    standard errors apart): what K > 0 counts is then a modelling detail's
    K (a sub-millimetre offset), not the arm's.
    """
    from ftrobot.arm.scale import K_S_MIN

    lo, hi = estimate.ci95_percent()
    lines = [
        f"scale-free reading (lengths over L = {length:.4g} m, the chain's length from its "
        f"first joint to the tip; {estimate.samples} samples): V_FT(K_s > {K_S_MIN:g}) = "
        f"{estimate.percent:.2f} ± {estimate.percent_stderr:.2f} % [{lo:.2f}, {hi:.2f}]"
    ]
    warning = scale_free_warning(result, estimate)
    if warning:
        lines.append(warning)
    return lines


def scale_free_warning(result: Any, estimate: Any) -> str:
    """The warning of :func:`scale_free_lines` (``""``: none), for ``analyze`` and ``compare``.

    :func:`floor_warning` of ``result``, forced when the scale-free reading
    ``estimate`` keeps less than half of the paper's ``V_FT(K>0)`` (3 standard
    errors apart), with the scale-free count appended.
    """
    import numpy as np

    paper = result.report.measures.get("V_FT(K>0)")
    if paper is None or paper.count == 0:
        return ""
    spread = 3 * float(np.hypot(paper.percent_stderr, estimate.percent_stderr))
    parted = paper.percent - estimate.percent > spread and estimate.percent < 0.5 * paper.percent
    warning = floor_warning(result, force=parted)
    if not warning:
        return ""
    return f"{warning}; the scale-free reading counts {estimate.percent:.2f} %"


def floor_warning(result: Any, force: bool = False) -> str:
    """A warning when the paper's ``V_FT(K>0)`` of ``result`` rests on K near its floor.

    Near: the median K of the samples it counts (design-point IK, K above
    ``k_floor``) is within :data:`FLOOR_FACTOR` of ``k_floor``. ``force``
    warns whatever the median (the scale-free reading disagrees). ``""``: no warning.
    """
    import numpy as np

    from ftrobot.workspace.estimate import fault_tolerant_mask

    paper = result.report.measures.get("V_FT(K>0)")
    if paper is None or paper.count == 0:
        return ""
    floor = result.options.k_floor
    counted = fault_tolerant_mask(result.results, 0.0, "endpoint", floor)
    k = np.asarray(result.results.k_design, dtype=float)[counted]
    median = float(np.median(k)) if k.size else float("inf")
    if not (force or median < FLOOR_FACTOR * floor):
        return ""
    return (
        f"warning: {result.robot}'s V_FT(K>0) = {paper.percent:.2f} % (the paper's reading) rests "
        f"on small K (median {median:.2g}, K > 0 meaning K > {floor:g}): K > 0 may count a "
        "sub-millimetre modelling detail, such as a tiny offset between joint axes "
        "(docs/own_arm.md)"
    )
