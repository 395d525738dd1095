"""The permutation sweep of Section IV and Fig. 3: every column order is a robot.

Each of the ``n!`` column orders of a Jacobian (``7! = 5040`` for Eq. (6))
is synthesized into a different arm with the same local optimum. For each
order the sweep records the DH table, K (Eq. (3)) of the realizable Jacobian
actually built, the maximum reach R_max (Section III-D) and, with
``measures="full"``, the global measures of :mod:`ftrobot.sweep.measures`:
the Monte Carlo volumes V_r, V_6d and V_FT (Eq. (11)-(13)) and the
post-failure workspaces (least retained fraction, guaranteed workspace), the
numbers ``ftrobot analyze`` and ``ftrobot failure`` give for the design's URDF.

With a screen (``screen_samples``), every order first gets the cheap screen
measures, and only the designs that the rule of :mod:`ftrobot.sweep.screen`
cannot prove off the Pareto front get the full ones, in rounds
(:func:`run_full_stage`).

Work runs on Dask distributed (:mod:`ftrobot.sweep.cluster`) in batches of
orders, and every finished design is committed to a SQLite store
(:mod:`ftrobot.sweep.store`) as it arrives, so an interrupted sweep resumes
with the same command. Design ``order`` uses the seed
:func:`design_seed` ``(base_seed, order)``, so its numbers do not depend on
batching, scheduling or the number of workers.

Stable JSON interface (``ftrobot sweep --json OUT``, :func:`export_json`): a
list, one object per design in lexicographic order, with

* ``order``: the column order as a string, e.g. ``"7642315"``;
* ``seed``: the design's seed (int);
* ``k_design``: K at the design point, of the realizable Jacobian built;
* ``r_max_m``: R_max [m]; ``r_best_sample_m``: the best random sample [m];
* ``dh``: the DH rows (``alpha_deg``, ``a_m``, ``d_m``, ``theta_deg``);
* ``measures`` (full sweeps only, else absent): ``V_r``, ``V_6d`` and
  ``V_FT(K>t)`` per threshold, each as ``ftrobot analyze --json`` has them
  (``value``, ``unit``, ``stderr``, ``percent``, ``percent_stderr``,
  ``ci95_percent``, ``count``, ``samples``, ...), ``V_FT_best(K>t)`` (null
  without ``--self-motion``; with it also ``V_FT_loop(K>t)``), ``failure`` and ``cost``
  (:mod:`ftrobot.sweep.measures`);
* ``screen`` (screened sweeps only): the screen measures, same layout;
* ``refine`` (sweeps with refining stages, once a design has had one): the
  list of its refining stages' measures, the screen's layout at each count;
* ``status``, ``dropped_by`` (screened sweeps) and ``pareto`` (with
  ``--pareto``): see :mod:`ftrobot.sweep.report`.
"""

from __future__ import annotations

import itertools
import math
import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ftrobot.exceptions import FileFormatError, InvalidOptionError, InvalidOrderError
from ftrobot.jacobian.matrix import FloatArray, all_orders, format_order, parse_order

Measures = Literal["rmax", "full"]

#: Default random joint vectors per design for R_max; chosen from
#: ``reproduce/sweep_reach_convergence.py`` (see ``docs/sweep.md``).
DEFAULT_REACH_SAMPLES = 20_000
#: Default L-BFGS ascents per design (the farthest samples).
DEFAULT_ASCENT_STARTS = 8
#: Default orders per Dask task.
DEFAULT_BATCH = 24
#: Default designs per round of the full stage of a screened sweep.
DEFAULT_ROUND = 48


def analysis_ascent_starts() -> int:
    """R_max ascents of :func:`~ftrobot.workspace.analysis.analyze` (``max_reach``'s default)."""
    import inspect

    from ftrobot.workspace.reach import max_reach

    return int(inspect.signature(max_reach).parameters["ascent_starts"].default)


@dataclass(frozen=True)
class SweepParams:
    """Everything a design's numbers depend on (stored in the store's ``meta``).

    Attributes:
        jacobian_sha256: Digest of the Jacobian's float64 bytes and shape.
        measures: ``"rmax"`` (DH, K, R_max) or ``"full"`` (plus the volumes).
        reach_samples: Random joint vectors for R_max.
        ascent_starts: Farthest samples ascended to the boundary.
        base_seed: Base seed; each design's seed derives from it and its order.
        samples: Workspace samples for the volumes (``None`` for ``rmax``).
        k_min: Absolute K thresholds of V_FT (``()`` for ``rmax``).
        restarts: Extra IK attempts per volume sample (``None`` for ``rmax``).
        failure_angles: Lock angles per joint of the failure grid, as
            ``ftrobot failure --angles`` (``None`` for ``rmax``).
        screen_samples: Samples of the screen stage (``None``: no screen).
        screen_angles: Grid angles per joint the screen locks, besides the design angle.
        alpha: The screen's family-wise error: the probability that it drops
            any design of the true Pareto front is at most ``alpha``.
        self_motion: Also trace every 6-D-reached sample's self-motion loop
            (``ftrobot analyze --self-motion``): the volumes gain
            ``V_FT_best(K>t)`` and ``V_FT_loop(K>t)`` (full sweeps; ``None``: off).
        failure_method: How the post-failure workspaces are measured: ``None``
            (the IK method of ``ftrobot failure``: one run of the locked arm
            per lock, both tasks) or ``"loops"`` (``ftrobot failure --method
            loops --task pose``: the 6-D task of every lock from the
            self-motion loops, with ``self_motion``; no position task; the
            screen then counts every lock of the grid, so ``screen_angles``
            is ``None``).
        refine_samples: Sample counts of the refining stages between the
            screen and the full stage, increasing, each above ``screen_samples``
            and below ``samples`` (``None``: none). A design the rule keeps
            after its screen gets the screen's measures again at each count in
            turn (:func:`~ftrobot.sweep.measures.screen_measures`), and its
            full measures only if it is still kept after the last.
    """

    jacobian_sha256: str
    measures: Measures
    reach_samples: int
    ascent_starts: int
    base_seed: int
    samples: int | None = None
    k_min: tuple[float, ...] = ()
    restarts: int | None = None
    failure_angles: int | None = None
    screen_samples: int | None = None
    screen_angles: int | None = None
    alpha: float | None = None
    self_motion: bool | None = None
    failure_method: str | None = None
    refine_samples: tuple[int, ...] | None = None

    @property
    def loops(self) -> bool:
        """Whether the post-failure 6-D workspaces come from the self-motion loops."""
        return self.failure_method == "loops"

    def __post_init__(self) -> None:
        if self.measures not in ("rmax", "full"):
            raise InvalidOptionError(f"measures must be 'rmax' or 'full', got {self.measures!r}")
        if self.reach_samples < 1 or self.ascent_starts < 1:
            raise InvalidOptionError("reach samples and ascent starts must be >= 1")
        screened: tuple[float | None, ...] = (self.screen_samples, self.screen_angles, self.alpha)
        if self.measures == "rmax":
            if self.failure_angles is not None or any(x is not None for x in screened):
                raise InvalidOptionError("a screen and a failure grid need --measures full")
            if self.self_motion:
                raise InvalidOptionError("--self-motion needs --measures full")
            if self.failure_method is not None:
                raise InvalidOptionError("--failure-method needs --measures full")
            return
        if self.failure_method not in (None, "loops"):
            raise InvalidOptionError(
                f"the failure method is 'ik' (the default) or 'loops', got {self.failure_method!r}"
            )
        if self.loops and not self.self_motion:
            raise InvalidOptionError(
                "--failure-method loops reads the post-failure workspaces off the self-motion "
                "loops: add --self-motion"
            )
        if self.samples is None or self.samples < 1:
            raise InvalidOptionError("a full sweep needs samples >= 1")
        if not self.k_min:
            raise InvalidOptionError("a full sweep needs at least one --k-min threshold")
        if self.failure_angles is None or self.failure_angles < 1:
            raise InvalidOptionError("a full sweep needs lock angles per joint >= 1")
        if self.ascent_starts != analysis_ascent_starts():
            raise InvalidOptionError(
                f"--measures full measures each design as `ftrobot analyze` does, whose R_max "
                f"ascends the {analysis_ascent_starts()} farthest samples; drop --ascent-starts "
                f"(or give {analysis_ascent_starts()})"
            )
        if self.loops and self.screen_angles is not None:
            raise InvalidOptionError(
                "with --failure-method loops the screen counts every lock of the grid: drop "
                "--screen-angles"
            )
        screened = (self.screen_samples, self.alpha) if self.loops else screened
        if any(x is None for x in screened) and any(x is not None for x in screened):
            raise InvalidOptionError("a screen needs its samples, lock angles and alpha")
        if self.screen_samples is not None:
            if not 1 <= self.screen_samples < self.samples:
                raise InvalidOptionError(
                    f"--screen-samples must be >= 1 and below --samples ({self.samples}), "
                    f"got {self.screen_samples}"
                )
            if not self.loops and (self.screen_angles is None or self.screen_angles < 0):
                raise InvalidOptionError("--screen-angles must be >= 0")
            if self.alpha is None or not 0.0 < self.alpha < 1.0:
                raise InvalidOptionError(f"--alpha must lie in (0, 1), got {self.alpha}")
        if self.refine_samples is not None:
            self._check_refine()

    def _check_refine(self) -> None:
        counts = self.refine_samples
        assert counts is not None
        if self.screen_samples is None or self.samples is None:
            raise InvalidOptionError("--refine-samples needs a screen (--screen-samples)")
        if not counts:
            raise InvalidOptionError("--refine-samples needs at least one sample count")
        steps = (self.screen_samples, *counts, self.samples)
        if any(b <= a for a, b in itertools.pairwise(steps)):
            raise InvalidOptionError(
                f"--refine-samples must increase strictly from --screen-samples "
                f"({self.screen_samples}) to --samples ({self.samples}), got "
                f"{','.join(map(str, counts))}"
            )

    @property
    def levels(self) -> int:
        """Screen-like stages before the full one: the screen and each refining stage."""
        return 1 + len(self.refine_samples or ())

    @property
    def screened(self) -> bool:
        """Whether the sweep screens its designs before the full measures."""
        return self.screen_samples is not None

    def to_json(self) -> dict[str, Any]:
        """JSON form, compared key by key when a store is reopened.

        Parameters added with the failure measures, the screen, the
        self-motion stage, the failure method and the refining stages appear only when set
        (``self_motion`` only when true),
        so that the parameters of an earlier sweep read as they always did.
        """
        out = asdict(self)
        out["k_min"] = list(self.k_min)
        keys = ("failure_angles", "screen_samples", "screen_angles", "alpha", "failure_method")
        for key in (*keys, "refine_samples"):
            if out[key] is None:
                del out[key]
        if self.refine_samples is not None:
            out["refine_samples"] = list(self.refine_samples)
        if not self.self_motion:
            del out["self_motion"]
        return out


def params_from_json(data: dict[str, Any]) -> SweepParams:
    """:class:`SweepParams` from :meth:`SweepParams.to_json` (lists back to tuples)."""
    out: dict[str, Any] = {**data, "k_min": tuple(data["k_min"])}
    if data.get("refine_samples") is not None:
        out["refine_samples"] = tuple(int(x) for x in data["refine_samples"])
    return SweepParams(**out)


def jacobian_digest(jacobian: FloatArray) -> str:
    """SHA-256 of a Jacobian's shape and float64 bytes."""
    import hashlib

    arr = np.ascontiguousarray(jacobian, dtype=np.float64)
    h = hashlib.sha256(repr(arr.shape).encode())
    h.update(arr.tobytes())
    return h.hexdigest()


def design_seed(base_seed: int, order: Sequence[int]) -> int:
    """The seed of one design: ``SeedSequence(base_seed, spawn_key=(int("7642315"),))``.

    Orders with indices above 9 use the indices themselves as the spawn key.
    The result is below ``2**63`` (it fits an SQLite INTEGER).
    """
    key = (int(format_order(order)),) if max(order) <= 9 else tuple(int(o) for o in order)
    state = np.random.SeedSequence(base_seed, spawn_key=key).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


def parse_orders(spec: str, n: int) -> list[tuple[int, ...]]:
    """``all``, a file with one order per line, or ``7642315,1234567,...``.

    In a file, blank lines and ``#`` comments are skipped; an order is digits
    (``7642315``) or separated by commas or spaces. Repeats are dropped.

    Raises:
        InvalidOrderError: An order is not a permutation of ``1..n``.
        FileFormatError: The file is unreadable, not text, or empty.
    """
    if spec == "all":
        return all_orders(n)
    path = Path(spec)
    items: list[tuple[str, str]] = []  # (where, text)
    if path.is_file():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise FileFormatError(f"cannot read orders file {path}: {e}") from e
        for lineno, line in enumerate(text.splitlines(), start=1):
            body = line.split("#", 1)[0].strip()
            if body:
                items.append((f"{path}:{lineno}", body))
        if not items:
            raise FileFormatError(f"orders file {path} lists no orders (one per line)")
    elif n <= 9 and all(c.isdigit() or c in ", " for c in spec) and spec.strip():
        parts = [t.strip() for t in spec.split(",")]
        if not all(parts):
            raise FileFormatError(
                f"--orders {spec!r} has an empty item; give orders separated by single commas, "
                f"like {format_order(range(n, 0, -1))},{format_order(range(1, n + 1))}"
            )
        items = [(f"order {i + 1}", t) for i, t in enumerate(parts)]
    else:
        raise FileFormatError(
            f"--orders {spec!r} is neither 'all', an existing file, nor orders like "
            f"{format_order(range(n, 0, -1))},{format_order(range(1, n + 1))}"
        )
    out: list[tuple[int, ...]] = []
    seen: set[tuple[int, ...]] = set()
    for where, body in items:
        try:
            order = parse_order(body, n)
        except InvalidOrderError as e:
            raise InvalidOrderError(f"{where}: {e}") from e
        if order not in seen:
            seen.add(order)
            out.append(order)
    return out


Stage = Literal["design", "screen", "refine", "full"]


def evaluate_design(
    jacobian: FloatArray,
    order: Sequence[int],
    params: SweepParams,
    workdir: str | Path,
    stage: Stage = "design",
    level: int = 0,
    loop_cache: str | Path | None = None,
) -> dict[str, Any]:
    """DH table, K, R_max (and the measures) of one order, as a store row.

    Args:
        jacobian: The 6 x n Jacobian (columns in their original order).
        order: The column order.
        params: Sweep parameters.
        workdir: Folder for the design's temporary URDF.
        stage: ``"design"``: the row of an unscreened sweep (R_max, and the
            full measures for ``measures="full"``); ``"screen"``: the row with
            the screen measures (:func:`~ftrobot.sweep.measures.screen_measures`);
            ``"refine"``: the screen measures at the refining stage
            ``level``'s samples (``params.refine_samples[level]``), for
            :meth:`~ftrobot.sweep.store.SweepStore.add_refine`;
            ``"full"``: the full measures of a screened design
            (:func:`~ftrobot.sweep.measures.full_measures`), for
            :meth:`~ftrobot.sweep.store.SweepStore.set_measures`.
        level: The refining stage (0-based), for ``stage="refine"``.
        loop_cache: Folder of the sweep's loop cache (:mod:`ftrobot.sweep.loop_cache`):
            in a screened sweep the screen keeps its volume run there and,
            with ``params.self_motion``, the screen-like stages their loops;
            the later stages reuse them (the same row). ``None``: every stage
            runs everything.
    """
    from ftrobot.arm.model import load_arm
    from ftrobot.design.synthesis import synthesize
    from ftrobot.design.urdf_export import dh_to_urdf
    from ftrobot.jacobian.fault_tolerance import fault_tolerance
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.sweep.measures import full_measures, screen_measures
    from ftrobot.workspace.reach import max_reach

    t0 = time.perf_counter()
    syn = synthesize(jacobian, order)
    name = f"design_{syn.order_string.replace(',', '_')}"
    urdf = Path(workdir) / f"{name}.urdf"
    urdf.write_text(dh_to_urdf(syn.dh, name), encoding="utf-8")
    arm = load_arm(urdf, "tool", name=name)
    seed = design_seed(params.base_seed, syn.order)
    loops = None
    if loop_cache is not None and params.screened and stage in ("screen", "refine", "full"):
        from ftrobot.sweep.loop_cache import DesignLoops, LoopCache

        loops = DesignLoops(LoopCache.of_sweep(loop_cache, params), syn.order_string)
    measures: dict[str, Any] | None = None
    screen: dict[str, Any] | None = None
    if stage == "full" or (stage == "design" and params.measures == "full"):
        reach, measures = full_measures(arm, seed, params, loops)
    elif stage == "screen":
        reach, screen = screen_measures(arm, seed, params, loops)
    elif stage == "refine":
        reach, screen = screen_measures(arm, seed, refining(params, level), loops)
        return {
            "order": syn.order_string,
            "r_max_m": reach.r_max,
            "level": level,
            "refine": screen,
            "seconds": time.perf_counter() - t0,
        }
    else:
        reach = max_reach(BatchEngine(arm), params.reach_samples, seed, params.ascent_starts)
    if stage == "full":
        return {
            "order": syn.order_string,
            "r_max_m": reach.r_max,
            "measures": measures,
            "seconds": time.perf_counter() - t0,
        }
    row: dict[str, Any] = {
        "order": syn.order_string,
        "seed": seed,
        "k_design": float(fault_tolerance(syn.jacobian).k),
        "r_max_m": reach.r_max,
        "r_best_sample_m": reach.r_best_sample,
        "dh": syn.dh.to_json_rows(),
        "measures": measures,
    }
    if screen is not None:
        row["screen"] = screen
    row["seconds"] = time.perf_counter() - t0
    return row


def refining(params: SweepParams, level: int) -> SweepParams:
    """The parameters of refining stage ``level``: the screen's, at that stage's samples.

    Raises:
        InvalidOptionError: The sweep has no such refining stage.
    """
    counts = params.refine_samples or ()
    if not 0 <= level < len(counts):
        raise InvalidOptionError(
            f"refining stage {level} does not exist: the sweep has {len(counts)} (--refine-samples)"
        )
    return replace(params, screen_samples=counts[level], refine_samples=None)


def warm_up(jacobian: FloatArray, order: Sequence[int], params: SweepParams) -> None:
    """Compile the kernels of :func:`evaluate_design`, or load them from numba's cache.

    One design at the smallest counts (one reach sample and ascent, one volume
    sample, one lock angle per joint): the kernels see the argument types of
    the sweep, so that workers sharing this machine's numba cache find them
    compiled. Nothing is stored.
    """
    full = params.measures == "full"
    tiny = replace(
        params,
        reach_samples=1,
        ascent_starts=1 if not full else params.ascent_starts,
        samples=2 if full else None,
        failure_angles=1 if full else None,
        screen_samples=1 if params.screened else None,
        refine_samples=None,
    )
    with tempfile.TemporaryDirectory(prefix="ftrobot-warm-up-") as tmp:
        evaluate_design(jacobian, order, tiny, tmp, "screen" if params.screened else "design")


def evaluate_batch(
    jacobian: list[list[float]],
    orders: list[str],
    params: dict[str, Any],
    stage: Stage = "design",
    level: int = 0,
    loop_cache: str | None = None,
) -> list[dict[str, Any]]:
    """The Dask task: :func:`evaluate_design` for each order of a batch.

    Arguments are plain data so that any worker can run it. Numba uses one
    thread per task (the worker process is one Dask thread).
    """
    import numba

    numba.set_num_threads(1)
    j = np.array(jacobian, dtype=float)
    p = params_from_json(params)
    worker = f"{os.uname().nodename}:{os.getpid()}"
    with tempfile.TemporaryDirectory(prefix="ftrobot-sweep-") as tmp:
        rows = []
        for text in orders:
            order = parse_order(text, j.shape[1])
            row = evaluate_design(j, order, p, tmp, stage, level, loop_cache)
            row["worker"] = worker
            rows.append(row)
    return rows


def run_sweep(
    jacobian: FloatArray,
    orders: Sequence[tuple[int, ...]],
    params: SweepParams,
    store: Any,
    client: Any,
    *,
    batch_size: int = DEFAULT_BATCH,
    progress: Callable[[int], None] | None = None,
    loop_cache: str | Path | None = None,
) -> tuple[int, list[str]]:
    """Compute the orders missing from ``store`` on a Dask ``client``.

    Each finished design is committed as its batch arrives
    (``distributed.as_completed``). In a screened sweep this is the screen
    stage (the rows get their screen measures); :func:`run_full_stage` follows.

    Args:
        jacobian: The Jacobian.
        orders: Orders to have in the store when done.
        params: Sweep parameters (the store was opened with them).
        store: An open :class:`~ftrobot.sweep.store.SweepStore`.
        client: A ``distributed.Client``.
        batch_size: Orders per task.
        progress: Called with the number of designs each batch added.
        loop_cache: Folder of the loop cache the screen writes for the later
            stages (:mod:`ftrobot.sweep.loop_cache`; ``None``: none).

    Returns:
        ``(designs computed, error messages of failed batches)``.
    """
    have = store.orders()
    missing = [format_order(o) for o in orders if format_order(o) not in have]
    stage: Stage = "screen" if params.screened else "design"
    return _compute_jobs(jacobian, [(missing, stage, 0)], params, store, client, batch_size,
                         progress, loop_cache)  # fmt: skip


def run_full_stage(
    jacobian: FloatArray,
    params: SweepParams,
    store: Any,
    client: Any,
    *,
    batch_size: int = DEFAULT_BATCH,
    round_size: int = DEFAULT_ROUND,
    progress: Callable[[int], None] | None = None,
    on_round: Callable[[Any], None] | None = None,
    loop_cache: str | Path | None = None,
) -> tuple[int, list[str]]:
    """The full measures of the screened designs the screen cannot drop, in rounds.

    Each round applies the rule of :mod:`ftrobot.sweep.screen` to the store,
    takes the ``round_size`` most promising pending designs and gives each its
    next stage: the next refining stage it has not had (``refine_samples``),
    else its full measures; the designs measured so far may then drop more.
    It ends when nothing is pending (or a batch fails: rerun to go on). The
    designs measured depend on ``round_size`` but not on the workers or the
    scheduling; no design's numbers depend on either.

    Args:
        jacobian: The Jacobian.
        params: Sweep parameters of a screened sweep.
        store: The open store, holding the screen rows.
        client: A ``distributed.Client``.
        batch_size: Orders per task.
        round_size: Designs measured per round.
        progress: Called with the number of designs each batch measured in full.
        on_round: Called with the :class:`~ftrobot.sweep.screen.ScreenState`
            before each round (and once at the end).
        loop_cache: Folder of the sweep's loop cache (:mod:`ftrobot.sweep.loop_cache`):
            each stage reuses the volume run and the loops of the design's
            previous ones. Before
            each round the files of designs no longer pending are removed,
            and the folder once nothing is pending.

    Returns:
        ``(designs measured in full, error messages of failed batches)``.
    """
    from ftrobot.sweep.screen import refine_level, screen_state

    if not params.screened or params.alpha is None:
        raise InvalidOptionError("run_full_stage needs a screened sweep (screen_samples set)")
    if round_size < 1:
        raise InvalidOptionError(f"round size must be >= 1, got {round_size}")
    n = np.asarray(jacobian).shape[1]
    computed = 0
    cache = None
    if loop_cache is not None:
        from ftrobot.sweep.loop_cache import LoopCache

        cache = LoopCache.of_sweep(loop_cache, params)
    # the designs as the store holds them, read once and then only the rows a round
    # wrote (JSON decoding every row took 4-6 s a round at 5040 designs, with the
    # workers idle); read again in full if the store gained or lost a row
    known = {d["order"]: d for d in store.designs()}
    todo: list[str] = []
    while True:
        if todo and store.count() == len(known):
            for d in store.designs(todo):
                known[d["order"]] = d
        elif todo:
            known = {d["order"]: d for d in store.designs()}
        designs = list(known.values())
        if not designs:
            return computed, []
        state = screen_state(designs, params.alpha, n, params.levels)
        if on_round is not None:
            on_round(state)
        if cache is not None:  # no batch is out between rounds
            cache.prune(set(state.pending))
            if not state.pending:
                cache.clear()
        if not state.pending:
            return computed, []
        todo = state.pending[:round_size]
        done = {d["order"]: refine_level(d) for d in designs}
        jobs = round_jobs(todo, done, params.levels)
        measured, errors = _compute_jobs(
            jacobian, jobs, params, store, client, batch_size, progress, loop_cache
        )
        computed += measured
        if errors:
            return computed, errors


#: Largest relative difference between the R_max of a design's stages that is
#: taken as one design on two machines (:func:`same_reach`).
REACH_RTOL = 1e-12


def same_reach(later: float, screen: float | None) -> bool:
    """Whether a later stage's R_max is the screen's: equal, or equal to :data:`REACH_RTOL`.

    On one machine the stages of a design give the same R_max bit for bit.
    A ranking resumed on another machine is not bit-identical: the BLAS
    kernels OpenBLAS picks for its CPU round the synthesis's dot products
    differently (the DH table differs in its last bits, and so does every
    number after it, by about 1e-16 relative). Such a design is the same
    design; a stage of another design, Jacobian or reach would differ by far
    more than 1e-12.
    """
    return screen is not None and abs(later - screen) <= REACH_RTOL * abs(screen)


def same_dh(stored: Sequence[Mapping[str, float]], here: Sequence[Mapping[str, float]]) -> bool:
    """Whether a stored DH table (``to_json_rows``) is the one synthesized here.

    Equal rows and keys, and every value equal to :data:`REACH_RTOL` relative (or
    1e-12 absolute, for the zeros of Table I's layout): on another machine's BLAS
    kernels the synthesis differs in the last bits only (:func:`same_reach`), while
    another order or Jacobian gives another table.
    """
    return len(stored) == len(here) and all(
        sorted(a) == sorted(b)
        and all(math.isclose(a[k], b[k], rel_tol=REACH_RTOL, abs_tol=1e-12) for k in a)
        for a, b in zip(stored, here, strict=False)
    )


#: One group of work: orders, their stage and refining stage (``level``).
Job = tuple[list[str], Stage, int]


def round_jobs(todo: Sequence[str], done: Mapping[str, int], levels: int) -> list[Job]:
    """The jobs of one round: each design's next stage, the longest stages first.

    A design with ``done[o]`` refining stages gets refining stage ``done[o]``,
    or its full measures once it has had all ``levels - 1``. The jobs come out
    in the order they are submitted: the full measures first (about five times
    a refining stage's time in the ranking), then the refining stages from the
    last (the most new samples) to the first, each with its orders in
    ``todo``'s order. Dask runs tasks in the order they were submitted, so the
    round's last tasks are its shortest, and a worker that finishes early
    waits for a short refining batch at the end of the round rather than a long
    full one (the longest-first rule of scheduling). The order changes when
    each row arrives, not the rows, nor which designs the next round takes:
    the rule runs on the store between rounds.

    Args:
        todo: The round's orders, most promising first.
        done: Order -> refining stages it has had.
        levels: Screen-like stages of the sweep (``SweepParams.levels``).
    """
    last = levels - 1  # refining stages 0 .. last - 1, then the full measures
    jobs: list[Job] = [
        ([o for o in todo if min(done[o], last) == k], "refine" if k < last else "full", k)
        for k in reversed(range(levels))
    ]
    return [job for job in jobs if job[0]]


def _compute_jobs(
    jacobian: FloatArray,
    jobs: Sequence[Job],
    params: SweepParams,
    store: Any,
    client: Any,
    batch_size: int,
    progress: Callable[[int], None] | None,
    loop_cache: str | Path | None = None,
) -> tuple[int, list[str]]:
    """Submit every job's batches at once; commit each row as its batch arrives.

    Returns ``(designs computed, errors)``; ``progress`` counts the designs of
    the stages other than ``"refine"``, and so does the first number.
    """
    from distributed import as_completed

    jac = np.asarray(jacobian, dtype=float).tolist()
    pj = params.to_json()
    cache = None if loop_cache is None else str(loop_cache)
    if batch_size < 1:
        raise InvalidOptionError(f"batch size must be >= 1, got {batch_size}")
    # the jobs' order is their priority: the first job's batches run first (round_jobs)
    futures = {
        client.submit(evaluate_batch, jac, orders[i : i + batch_size], pj, stage, level, cache,
                      pure=False, priority=len(jobs) - j): stage
        for j, (orders, stage, level) in enumerate(jobs)
        for i in range(0, len(orders), batch_size)
    }  # fmt: skip
    later = any(stage in ("full", "refine") for _o, stage, _l in jobs)
    screened = store.r_max_by_order() if later else {}
    computed = 0
    errors: list[str] = []
    try:
        for fut in as_completed(list(futures)):
            stage = futures[fut]
            try:
                rows = fut.result()
            except Exception as e:  # a killed worker, a lost scheduler, ...
                errors.append(f"{type(e).__name__}: {e}".splitlines()[0])
                continue
            for row in rows:
                if stage not in ("full", "refine"):
                    computed += store.add(row)
                elif not same_reach(row["r_max_m"], screened.get(row["order"])):
                    errors.append(
                        f"StoreError: design {row['order']}: R_max {row['r_max_m']!r} in the "
                        f"{stage} stage, {screened.get(row['order'])!r} in the screen"
                    )
                elif stage == "refine":
                    store.add_refine(row)
                else:
                    computed += store.set_measures(row)
            if progress is not None and stage != "refine":
                progress(len(rows))
    finally:
        for fut in futures:
            fut.release()
    return computed, errors
