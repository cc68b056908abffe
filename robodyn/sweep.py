"""Parameter sweeps: :func:`sweep` (``rd.sweep``, this module, callable); the robustness study
of ``robodyn sweep`` lives in :mod:`robodyn.robustness` and is re-exported here.

``rd.sweep(function, grid)`` evaluates ``function(**point)`` at every point of ``grid`` (a dict
of name -> values, whose product is taken, or a list of dicts) and returns a pandas DataFrame,
one row per point in grid order: the point's parameters, then the metrics ``function``
returned (a dict). A point that raises records ``"<Type>: <message>"`` in an ``error`` column;
the others go on. A grid holds at most :data:`MAX_POINTS` points (refused before any is built).

Where the points run:

- A plain function runs on a Dask distributed cluster: a LocalCluster of processes on this
  machine, or the given client or scheduler address. Points travel in chunks, each sized to
  run about a second (a Dask task costs ~50 ms here), so short simulations do not drown in
  scheduling; the function and the grid's values must be picklable (they travel to the
  workers), and are checked before a cluster starts.
- A function carrying ``rows`` (``function.rows(points) -> [metrics, ...]``, one dict per point
  of a list, in order, an error as ``{"error": "<Type>: <message>"}``) evaluates many points
  in one call, a batch: :func:`robustness` does, running the payloads of a study as one
  ``rd.simulate_batch`` of payload variants. With ``client=None`` its points run here, in
  this process, in chunks of ``chunk`` points (default :data:`ROWS_CHUNK`), with no cluster
  (one batch beats processes on one machine, ``benchmarks/bench_sweep.py``); with a client or
  address, the chunks go to Dask and each runs as one ``rows`` call (a machine's batch).

Needs the ``distributed`` extra (``pip install robodyn[distributed]``: dask.distributed, pandas),
imported only here.
"""

from __future__ import annotations

import itertools
import math
import os
import pickle
import re
import sys
import time
import types
from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np

from robodyn.checks import check_bool, check_int, refused
from robodyn.errors import MissingDependencyError, RobodynError
from robodyn.optional import require
from robodyn.robustness import BATCH_VALUES as BATCH_VALUES
from robodyn.robustness import BOUNDARY_LAYER as BOUNDARY_LAYER
from robodyn.robustness import CONTROLLERS as CONTROLLERS
from robodyn.robustness import MAX_BITS as MAX_BITS
from robodyn.robustness import PASSIVITY as PASSIVITY
from robodyn.robustness import SAMPLE as SAMPLE
from robodyn.robustness import Study as Study
from robodyn.robustness import check_controller as check_controller
from robodyn.robustness import check_delay as check_delay
from robodyn.robustness import encoder_resolution as encoder_resolution
from robodyn.robustness import robustness as robustness
from robodyn.robustness import robustness_rows as robustness_rows
from robodyn.robustness import sample_period as sample_period

#: The seconds of work one Dask task should carry at least.
TASK_SECONDS = 1.0
#: Points per ``rows`` call of a function that carries rows, run here (a batch of 256 runs
#: costs about what 256 such runs cost in larger batches, and bounds a batch's memory).
ROWS_CHUNK = 256
#: Most points of one sweep (a grid's product is counted before a point is built).
MAX_POINTS = 1_000_000
#: A Dask scheduler address: ``[scheme://]host:port``.
_ADDRESS = re.compile(r"((tcp|tls|ws|wss|ucx)://)?([A-Za-z0-9._\-]+|\[[0-9A-Fa-f:.]+\]):(\d{1,5})")


def extras(feature: str = "rd.sweep") -> tuple[Any, Any]:
    """dask.distributed and pandas, imported (``feature`` names what needs them).

    Raises:
        MissingDependencyError: either is missing; the message names both packages and the
            ``distributed`` extra (dask alone is not enough: dask.distributed is the
            ``distributed`` package).
    """
    try:
        return require("dask.distributed", feature), require("pandas", feature)
    except MissingDependencyError as err:
        raise MissingDependencyError(
            f"{feature} needs dask.distributed and pandas, and {err.module} is not installed; "
            'install both by `pip install "robodyn[distributed]"` (or `pip install distributed '
            "pandas`)",
            module=err.module,
            extra="distributed",
        ) from err


def points(grid: Any) -> list[dict[str, Any]]:
    """The points of a grid: the product of a dict's value lists (in its key order, the last
    key varying fastest), or a list of dicts as given.

    Raises:
        InputError: neither, empty, or more than MAX_POINTS points.
    """
    if isinstance(grid, dict) and grid:
        names = list(grid)
        values = [
            v if isinstance(v, (list, tuple, np.ndarray, range)) else [v] for v in grid.values()
        ]
        _check_count(math.prod(len(v) for v in values))
        found = [dict(zip(names, combo)) for combo in itertools.product(*values)]
    elif isinstance(grid, (list, tuple)) and all(isinstance(p, dict) for p in grid):
        _check_count(len(grid))
        found = [dict(p) for p in grid]
    else:
        found = []
    if not found or not all(isinstance(k, str) for p in found for k in p):
        raise refused(
            "grid",
            "dict of lists | list of dicts",
            repr(grid)[:80],
            f"grid must be a dict of name -> values or a list of dicts of parameters, got "
            f"{grid!r:.80}",
        )
    return found


def _check_count(count: int) -> None:
    if count > MAX_POINTS:
        raise refused(
            "grid",
            f"at most {MAX_POINTS} points",
            f"{count} points",
            f"grid has {count:,} points; a sweep takes at most {MAX_POINTS:,}: sweep a "
            "coarser grid, or split it into several sweeps",
        )


def _check_picklable(value: Any, what: str) -> None:
    """Refuse what cannot travel to a Dask worker (a lock, an open file, a generator...)."""
    try:
        pickle_module = require("cloudpickle", "rd.sweep", extra="distributed")
        pickle_module.dumps(value)
    except (TypeError, AttributeError, pickle.PicklingError, RecursionError) as err:
        raise refused(
            what.split()[0],
            "picklable",
            f"{type(err).__name__}: {err}"[:80],
            f"{what} must be picklable to travel to the Dask workers: {err}",
        ) from err


def _client(distributed: Any, client: Any) -> tuple[Any, bool]:
    """The Client to run on, and whether this sweep owns it (and closes it after).

    Raises:
        InputError: neither None, a Client nor an address ``[scheme://]host:port``.
        RobodynError: no scheduler answers at the address within 10 s.
    """
    if isinstance(client, distributed.Client):
        return client, False
    match = _ADDRESS.fullmatch(client) if isinstance(client, str) else None
    if client is not None and (match is None or not 0 < int(match.group(4)) < 65536):
        got = repr(client)[:80] if isinstance(client, str) else type(client).__name__
        raise refused(
            "client",
            "None | Client | '[tcp|tls|ws|wss|ucx://]host:port'",
            got,
            f"client must be None, a dask.distributed.Client or a scheduler address such as "
            f"'tcp://127.0.0.1:8786' (port 1..65535), got {got}",
        )
    if client is None:
        cluster = distributed.LocalCluster(
            n_workers=os.cpu_count() or 2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
        return distributed.Client(cluster), True
    try:
        return distributed.Client(client, timeout="10s"), True
    except (OSError, TimeoutError) as err:
        raise RobodynError(f"cannot reach the Dask scheduler at {client!r}: {err}") from err


def run_chunk(
    function: Callable[..., dict[str, Any]], chunk: Sequence[dict[str, Any]]
) -> list[dict[str, Any]]:
    """``function(**point)`` for each point of a chunk; an exception becomes an ``error`` entry
    (the sweep goes on)."""
    results = []
    for point in chunk:
        try:
            metrics = function(**point)
            if not isinstance(metrics, dict):
                raise TypeError(f"the function returned {type(metrics).__name__}, expected a dict")
            results.append(dict(metrics))
        except Exception as err:  # noqa: BLE001 - the user's function: its error is a result
            results.append({"error": f"{type(err).__name__}: {err}"})
    return results


def run_rows(
    function: Callable[..., dict[str, Any]], chunk: Sequence[dict[str, Any]]
) -> list[dict[str, Any]]:
    """A chunk's results: one ``function.rows(chunk)`` call when the function carries ``rows``
    (a batch), else :func:`run_chunk`. A rows call that raises is retried point by point
    (:func:`run_chunk`: each point its own result or error); one that returns other than a
    list of one dict per point records that as every point's error."""
    rows = getattr(function, "rows", None)
    if rows is None:
        return run_chunk(function, chunk)
    try:
        results = rows(list(chunk))
    except Exception:  # noqa: BLE001 - the user's function: each point then says its own
        return run_chunk(function, chunk)
    if not (
        isinstance(results, (list, tuple))
        and len(results) == len(chunk)
        and all(isinstance(row, dict) for row in results)
    ):
        got = f"{len(results)} items" if isinstance(results, (list, tuple)) else "a "
        got += "" if isinstance(results, (list, tuple)) else type(results).__name__
        message = (
            f"TypeError: function.rows returned {got} for {len(chunk)} points, expected a list "
            "of one dict per point"
        )
        return [{"error": message} for _ in chunk]
    return [dict(row) for row in results]


def sweep(
    function: Callable[..., dict[str, Any]],
    grid: Any,
    client: Any = None,
    chunk: int | None = None,
    progress: bool = True,
) -> Any:
    """``function(**point)`` at every point of ``grid``; a pandas DataFrame in grid order
    (see the module: a plain function runs on Dask, one carrying ``rows`` in batches).

    Args:
        function: ``function(**point) -> dict`` of metrics; picklable (module-level functions
            and closures both travel). It may carry ``rows``, ``function.rows(points) ->``
            one dict per point (a batch, as :func:`robustness` does).
        grid: dict of name -> values (their product) or a list of dicts.
        client: None (a plain function: a LocalCluster of processes on this machine, one per
            core, closed after; a function carrying ``rows``: this process, no cluster), a
            ``dask.distributed.Client``, or a scheduler address ``"tcp://host:8786"``.
        chunk: points per task (or per ``rows`` call); None: on Dask, timed on the first
            point (run here) so that a task runs about TASK_SECONDS (a function carrying
            ``rows``: ROWS_CHUNK), and at most the points per worker; here, ROWS_CHUNK.
        progress: a progress bar over the points (tqdm, on stderr).

    Raises:
        InputError: a bad grid (or over MAX_POINTS points), chunk, progress, client address,
            ``function.rows`` not callable, or (on Dask) a function or grid values that cannot
            be pickled.
        MissingDependencyError: dask.distributed or pandas missing.
        RobodynError: the scheduler cannot be reached.
    """
    distributed, pandas = extras()
    if not callable(function):
        raise refused(
            "function",
            "callable",
            type(function).__name__,
            f"function must be a callable (**point) -> dict, got {type(function).__name__}",
        )
    rows = getattr(function, "rows", None)
    if rows is not None and not callable(rows):
        raise refused(
            "function.rows",
            "callable (points) -> [dict per point] | absent",
            type(rows).__name__,
            f"function.rows must be a callable (points) -> one dict per point, or absent; got "
            f"{type(rows).__name__}",
        )
    todo = points(grid)
    if chunk is not None:
        chunk = check_int(chunk, "chunk", minimum=1, maximum=10**7)
    progress = check_bool(progress, "progress")
    if rows is not None and client is None:
        found = _run_here(function, todo, chunk or ROWS_CHUNK, progress)
    else:
        _check_picklable(function, "function")
        _check_picklable(todo, "grid values")
        client, owned = _client(distributed, client)
        try:
            found = _run(client, function, todo, chunk, progress)
        finally:
            if owned:
                cluster_of = getattr(client, "cluster", None)
                client.close()
                if cluster_of is not None:
                    cluster_of.close()
    table = pandas.DataFrame([{**point, **row} for point, row in zip(todo, found)])
    return table


def _bar(progress: bool, total: int, initial: int = 0) -> Any:
    """A tqdm bar over a sweep's points on stderr, or None."""
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc="sweep", unit="point", leave=False)


def _run_here(
    function: Callable[..., dict[str, Any]],
    todo: list[dict[str, Any]],
    chunk: int,
    progress: bool,
) -> list[dict[str, Any]]:
    """The points of a function carrying ``rows``, in this process, ``chunk`` per call."""
    found: list[dict[str, Any]] = []
    bar = _bar(progress, len(todo))
    try:
        for start in range(0, len(todo), chunk):
            part = todo[start : start + chunk]
            found += run_rows(function, part)
            if bar is not None:
                bar.update(len(part))
    finally:
        if bar is not None:
            bar.close()
    return found


def _run(
    client: Any,
    function: Callable[..., dict[str, Any]],
    todo: list[dict[str, Any]],
    chunk: int | None,
    progress: bool,
) -> list[dict[str, Any]]:
    batched = getattr(function, "rows", None) is not None
    first: list[dict[str, Any]] = []
    seconds = 0.0
    if not batched:  # a plain function's first point, timed here: it sizes the chunks
        first_start = time.perf_counter()
        first = run_chunk(function, todo[:1])
        seconds = time.perf_counter() - first_start
    rest = todo[len(first) :]
    if not rest:
        return first
    workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
    if chunk is None:  # a batch per worker (at most ROWS_CHUNK points), or ~TASK_SECONDS
        chunk = ROWS_CHUNK if batched else max(1, math.ceil(TASK_SECONDS / max(seconds, 1e-6)))
        chunk = min(chunk, math.ceil(len(rest) / workers))
    chunks = [rest[i : i + chunk] for i in range(0, len(rest), chunk)]
    futures = client.map(run_rows, [function] * len(chunks), chunks, pure=False)
    index = {future.key: k for k, future in enumerate(futures)}
    results: list[list[dict[str, Any]] | None] = [None] * len(futures)
    bar = _bar(progress, len(todo), initial=len(first))
    from dask.distributed import as_completed

    try:
        for future in as_completed(futures):  # type: ignore[no-untyped-call]
            k = index[future.key]
            results[k] = future.result()
            if bar is not None:
                bar.update(len(chunks[k]))
    except KeyboardInterrupt:
        client.cancel(futures)
        raise
    finally:
        if bar is not None:
            bar.close()
    return first + [row for block in results if block is not None for row in block]


# --- rd.sweep is this module, callable ------------------------------------------------------------


class SweepModule(types.ModuleType):
    """The module ``robodyn.sweep``, callable as its :func:`sweep`: ``rd.sweep`` is the module,
    so ``rd.sweep(function, grid)`` runs a sweep and ``import robodyn.sweep as s`` gives
    ``s.robustness``, ``s.points``...; ``from robodyn.sweep import sweep`` is the function."""

    def __call__(
        self,
        function: Callable[..., dict[str, Any]],
        grid: Any,
        client: Any = None,
        chunk: int | None = None,
        progress: bool = True,
    ) -> Any:
        """:func:`sweep` (the same arguments)."""
        return sweep(function, grid, client, chunk, progress)


def _callable_module() -> SweepModule:
    this = sys.modules[__name__]
    this.__class__ = SweepModule
    return cast(SweepModule, this)


#: This module, callable (what ``rd.sweep`` is; typed as such for type checkers).
module: SweepModule = _callable_module()
