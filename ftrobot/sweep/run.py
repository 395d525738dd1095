"""The permutation sweep of Section IV and Fig. 3: every column order is a robot.

Each of the ``n!`` column orders of a Jacobian (``7! = 5040`` for Eq. (6))
is synthesized into a different arm with the same local optimum. For each
order the sweep records the DH table, K (Eq. (3)) of the realizable Jacobian
actually built, the maximum reach R_max (Section III-D) and, with
``measures="full"``, the Monte Carlo volumes V_r, V_6d and V_FT (Eq. (11)-(13)).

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
  ``ci95_percent``, ``count``, ``samples``, ...).
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ftrobot.exceptions import FileFormatError, InvalidOptionError, InvalidOrderError
from ftrobot.jacobian.matrix import FloatArray, all_orders, format_order, parse_order

Measures = Literal["rmax", "full"]

#: Default random joint vectors per design for R_max; chosen from
#: ``benchmarks/sweep_reach_convergence.py`` (see ``docs/sweep.md``).
DEFAULT_REACH_SAMPLES = 20_000
#: Default L-BFGS ascents per design (the farthest samples).
DEFAULT_ASCENT_STARTS = 8
#: Default orders per Dask task.
DEFAULT_BATCH = 24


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
    """

    jacobian_sha256: str
    measures: Measures
    reach_samples: int
    ascent_starts: int
    base_seed: int
    samples: int | None = None
    k_min: tuple[float, ...] = ()
    restarts: int | None = None

    def __post_init__(self) -> None:
        if self.measures not in ("rmax", "full"):
            raise InvalidOptionError(f"measures must be 'rmax' or 'full', got {self.measures!r}")
        if self.reach_samples < 1 or self.ascent_starts < 1:
            raise InvalidOptionError("reach samples and ascent starts must be >= 1")
        if self.measures == "full" and (self.samples is None or self.samples < 1):
            raise InvalidOptionError("a full sweep needs samples >= 1")

    def to_json(self) -> dict[str, Any]:
        """JSON form, compared key by key when a store is reopened."""
        out = asdict(self)
        out["k_min"] = list(self.k_min)
        return out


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
        items = [(f"order {i + 1}", t.strip()) for i, t in enumerate(spec.split(",")) if t.strip()]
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


def evaluate_design(
    jacobian: FloatArray, order: Sequence[int], params: SweepParams, workdir: str | Path
) -> dict[str, Any]:
    """DH table, K, R_max (and the volumes) of one order, as a store row.

    Args:
        jacobian: The 6 x n Jacobian (columns in their original order).
        order: The column order.
        params: Sweep parameters.
        workdir: Folder for the design's temporary URDF.
    """
    from ftrobot.arm.model import load_arm
    from ftrobot.design.synthesis import synthesize
    from ftrobot.design.urdf_export import dh_to_urdf
    from ftrobot.jacobian.fault_tolerance import fault_tolerance
    from ftrobot.kinematics.engine import BatchEngine
    from ftrobot.workspace.reach import max_reach

    t0 = time.perf_counter()
    syn = synthesize(jacobian, order)
    name = f"design_{syn.order_string.replace(',', '_')}"
    urdf = Path(workdir) / f"{name}.urdf"
    urdf.write_text(dh_to_urdf(syn.dh, name), encoding="utf-8")
    arm = load_arm(urdf, "tool", name=name)
    engine = BatchEngine(arm)
    seed = design_seed(params.base_seed, syn.order)
    reach = max_reach(engine, params.reach_samples, seed, params.ascent_starts)
    row: dict[str, Any] = {
        "order": syn.order_string,
        "seed": seed,
        "k_design": float(fault_tolerance(syn.jacobian).k),
        "r_max_m": reach.r_max,
        "r_best_sample_m": reach.r_best_sample,
        "dh": syn.dh.to_json_rows(),
        "measures": None,
    }
    if params.measures == "full":
        row["measures"] = _volumes(engine, reach.r_max, seed, params)
    row["seconds"] = time.perf_counter() - t0
    return row


def _volumes(engine: Any, r_max: float, seed: int, params: SweepParams) -> dict[str, Any]:
    from ftrobot.workspace.estimate import Thresholds, estimate_volumes
    from ftrobot.workspace.options import VolumeOptions
    from ftrobot.workspace.reach import wrist_reach, wrist_reach_samples
    from ftrobot.workspace.volumes import run_volumes

    assert params.samples is not None and params.restarts is not None
    opts = VolumeOptions(
        samples=params.samples, seed=seed, restarts=params.restarts, k_min=params.k_min
    )
    # The wrist reach from a fixed count, not from params.reach_samples.
    wrist = wrist_reach(engine, wrist_reach_samples(None), seed)
    results = run_volumes(engine, r_max, opts, wrist=wrist)
    k_design = engine.arm.k(engine.arm.design_q, opts.task)
    report = estimate_volumes(results, r_max, opts, Thresholds.resolve(opts, k_design))
    return {name: est.to_dict() for name, est in report.measures.items()}


def warm_up(jacobian: FloatArray, order: Sequence[int], params: SweepParams) -> None:
    """Compile the kernels of :func:`evaluate_design`, or load them from numba's cache.

    One design at the smallest counts (one reach sample and ascent, one volume
    sample): the kernels see the argument types of the sweep, so that workers
    sharing this machine's numba cache find them compiled. Nothing is stored.
    """
    tiny = replace(
        params,
        reach_samples=1,
        ascent_starts=1,
        samples=1 if params.measures == "full" else None,
    )
    with tempfile.TemporaryDirectory(prefix="ftrobot-warm-up-") as tmp:
        evaluate_design(jacobian, order, tiny, tmp)


def evaluate_batch(
    jacobian: list[list[float]], orders: list[str], params: dict[str, Any]
) -> list[dict[str, Any]]:
    """The Dask task: :func:`evaluate_design` for each order of a batch.

    Arguments are plain data so that any worker can run it. Numba uses one
    thread per task (the worker process is one Dask thread).
    """
    import numba

    numba.set_num_threads(1)
    j = np.array(jacobian, dtype=float)
    p = SweepParams(**{**params, "k_min": tuple(params["k_min"])})
    worker = f"{os.uname().nodename}:{os.getpid()}"
    with tempfile.TemporaryDirectory(prefix="ftrobot-sweep-") as tmp:
        rows = []
        for text in orders:
            row = evaluate_design(j, parse_order(text, j.shape[1]), p, tmp)
            row["worker"] = worker
            rows.append(row)
    return rows


def batches(orders: Sequence[tuple[int, ...]], size: int) -> list[list[str]]:
    """Orders as strings, ``size`` per batch."""
    if size < 1:
        raise InvalidOptionError(f"batch size must be >= 1, got {size}")
    texts = [format_order(o) for o in orders]
    return [texts[i : i + size] for i in range(0, len(texts), size)]


def run_sweep(
    jacobian: FloatArray,
    orders: Sequence[tuple[int, ...]],
    params: SweepParams,
    store: Any,
    client: Any,
    *,
    batch_size: int = DEFAULT_BATCH,
    progress: Callable[[int], None] | None = None,
) -> tuple[int, list[str]]:
    """Compute the orders missing from ``store`` on a Dask ``client``.

    Each finished design is committed as its batch arrives
    (``distributed.as_completed``).

    Args:
        jacobian: The Jacobian.
        orders: Orders to have in the store when done.
        params: Sweep parameters (the store was opened with them).
        store: An open :class:`~ftrobot.sweep.store.SweepStore`.
        client: A ``distributed.Client``.
        batch_size: Orders per task.
        progress: Called with the number of designs each batch added.

    Returns:
        ``(designs computed, error messages of failed batches)``.
    """
    from distributed import as_completed

    have = store.orders()
    missing = [o for o in orders if format_order(o) not in have]
    jac = np.asarray(jacobian, dtype=float).tolist()
    pj = params.to_json()
    futures = [
        client.submit(evaluate_batch, jac, b, pj, pure=False) for b in batches(missing, batch_size)
    ]
    computed = 0
    errors: list[str] = []
    try:
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as e:  # a killed worker, a lost scheduler, ...
                errors.append(f"{type(e).__name__}: {e}".splitlines()[0])
                continue
            for row in rows:
                computed += store.add(row)
            if progress is not None:
                progress(len(rows))
    finally:
        for fut in futures:
            fut.release()
    return computed, errors
