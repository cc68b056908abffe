"""Parameter sweeps on Dask: :func:`sweep`, and the robustness study of ``robodyn sweep``.

``rd.sweep(function, grid)`` evaluates ``function(**point)`` at every point of ``grid`` (a dict
of name -> values, whose product is taken, or a list of dicts) on a Dask distributed cluster and
returns a pandas DataFrame, one row per point in grid order: the point's parameters, then the
metrics ``function`` returned (a dict). A point that raises records ``"<Type>: <message>"`` in an
``error`` column; the others go on. Points travel in chunks, each sized to run about a second
(a Dask task costs ~50 ms here), so short simulations do not drown in scheduling. A grid holds
at most :data:`MAX_POINTS` points (refused before any is built); the function and the grid's
values must be picklable (they travel to the workers), and are checked before a cluster starts.

Needs the ``distributed`` extra (``pip install robodyn[distributed]``: dask.distributed, pandas),
imported only here.
"""

from __future__ import annotations

import itertools
import math
import os
import pickle
import re
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import check_bool, check_int, check_scalar, check_time, refused
from robodyn.errors import MissingDependencyError, RobodynError
from robodyn.optional import require
from robodyn.sensor import MAX_DELAY

#: The seconds of work one Dask task should carry at least.
TASK_SECONDS = 1.0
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


def sweep(
    function: Callable[..., dict[str, Any]],
    grid: Any,
    client: Any = None,
    chunk: int | None = None,
    progress: bool = True,
) -> Any:
    """``function(**point)`` at every point of ``grid`` on Dask; a pandas DataFrame in grid
    order (see the module).

    Args:
        function: ``function(**point) -> dict`` of metrics; picklable (module-level functions
            and closures both travel).
        grid: dict of name -> values (their product) or a list of dicts.
        client: None (a LocalCluster of processes on this machine, one per core, closed after),
            a ``dask.distributed.Client``, or a scheduler address ``"tcp://host:8786"``.
        chunk: points per task; None: timed on the first point so that a task runs about
            TASK_SECONDS, and at most the points per worker.
        progress: a progress bar over the chunks (tqdm, on stderr).

    Raises:
        InputError: a bad grid (or over MAX_POINTS points), chunk, progress, client address, or
            a function or grid values that cannot be pickled.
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
    todo = points(grid)
    if chunk is not None:
        chunk = check_int(chunk, "chunk", minimum=1, maximum=10**7)
    progress = check_bool(progress, "progress")
    _check_picklable(function, "function")
    _check_picklable(todo, "grid values")
    client, owned = _client(distributed, client)
    try:
        rows = _run(client, function, todo, chunk, progress)
    finally:
        if owned:
            cluster_of = getattr(client, "cluster", None)
            client.close()
            if cluster_of is not None:
                cluster_of.close()
    table = pandas.DataFrame([{**point, **row} for point, row in zip(todo, rows)])
    return table


def _run(
    client: Any,
    function: Callable[..., dict[str, Any]],
    todo: list[dict[str, Any]],
    chunk: int | None,
    progress: bool,
) -> list[dict[str, Any]]:
    first_start = time.perf_counter()
    first = run_chunk(function, todo[:1])  # timed here: it sizes the chunks
    seconds = time.perf_counter() - first_start
    rest = todo[1:]
    if not rest:
        return first
    workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
    if chunk is None:
        chunk = max(1, math.ceil(TASK_SECONDS / max(seconds, 1e-6)))
        chunk = min(chunk, math.ceil(len(rest) / workers))
    chunks = [rest[i : i + chunk] for i in range(0, len(rest), chunk)]
    futures = client.map(run_chunk, [function] * len(chunks), chunks, pure=False)
    index = {future.key: k for k, future in enumerate(futures)}
    results: list[list[dict[str, Any]] | None] = [None] * len(futures)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), initial=1, desc="sweep", unit="point", leave=False)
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


# --- the robustness study of robodyn sweep -------------------------------------------------------

#: The controllers of ``robodyn sweep --controller``.
CONTROLLERS = ("computed-torque", "pd-gravity", "pd", "passivity", "slotine-li", "robust")
#: The passivity family: tau = Y theta - Kd s, s = -(e_dot + Lambda e).
PASSIVITY = ("passivity", "slotine-li", "robust")
#: The robust law's boundary layer [rad/s] (as ``robodyn simulate --controller robust``).
BOUNDARY_LAYER = 0.1
#: The control sample [s] of a sweep point with a sensor (1 kHz, the simulation's step).
SAMPLE = 1e-3
#: Most bits of an encoder (a step of 2 pi / 2**32 rad is 1.5 nrad).
MAX_BITS = 32


def encoder_resolution(arm: Any, bits: Any) -> NDArray[np.float64]:
    """The step [rad or m] of a ``bits``-bit encoder on each joint of ``arm``, shape (n,):
    2 pi / 2**bits for an angle (revolute, continuous), the joint's travel
    (upper - lower) / 2**bits for a prismatic joint with finite URDF limits, else
    1 m / 2**bits.

    Raises:
        InputError: bits not an integer in [1, MAX_BITS].
    """
    from robodyn.limits import Limits

    counts = 2.0 ** check_int(bits, "encoder_bits", 1, MAX_BITS)
    stops = Limits.from_arm(arm)
    lower, upper, _ = stops.check(arm.n, plant=getattr(arm, "actuators", None) is not None)
    travel = np.where(np.isfinite(upper - lower), upper - lower, 1.0)
    prismatic = np.array([kind == "prismatic" for kind in arm.joints.types])
    return np.where(prismatic, travel, 2 * np.pi) / counts


def sample_period(duration: float) -> float:
    """The sensor's sample [s] in a run of ``duration`` [s]: the step rd.simulate takes for a
    dt of SAMPLE (shortened to divide the duration, 0.2505 / 251 s for 0.2505 s).

    Raises:
        InputError: a duration that is not a finite time > 0, or shorter than SAMPLE.
    """
    from robodyn.simulation.simulate import step_count

    duration = check_time(duration, "duration")
    return duration / step_count(duration, SAMPLE)


def check_delay(delay: Any, duration: float, sample: float, flag: str = "") -> int:
    """``delay`` (control samples of ``sample`` [s]) if an integer in [0, MAX_DELAY] shorter
    than the run of ``duration`` [s]; ``flag`` prefixes the name in messages.

    Raises:
        InputError: not such an integer, or delay * sample >= duration (the controller would
            see only the start, never the arm move).
    """
    count = check_int(delay, f"{flag}delay", 0, MAX_DELAY)
    most = max(math.ceil(duration / sample - 1e-9) - 1, 0)  # the largest delay * sample < duration
    if count > most:
        raise refused(
            f"{flag}delay",
            f"an integer in [0, {most}]",
            str(count),
            f"{flag}delay {count} samples of {sample:g} s is {count * sample:g} s, not shorter "
            f"than the run of {duration:g} s: the controller would never see the arm move; "
            f"give at most {most} samples or a longer run",
        )
    return count


def check_controller(controller: Any, Kp: float, Kv: float, gamma: float, flag: str = "") -> str:
    """``controller`` if one of CONTROLLERS whose gains it can use (see :func:`robustness`);
    ``flag`` prefixes the names in messages (``"--"`` for the command line).

    Raises:
        InputError: an unknown name; Kv = 0 for the passivity family (Lambda = Kp / Kv);
            Kp = 0 for robust (its ultimate bound needs Lambda > 0); gamma not > 0 and finite.
    """
    if not isinstance(controller, str) or controller not in CONTROLLERS:
        raise refused(
            f"{flag}controller",
            " | ".join(CONTROLLERS),
            repr(controller)[:40],
            f"{flag}controller {controller!r:.40} is unknown; valid: {', '.join(CONTROLLERS)}",
        )
    if controller in PASSIVITY and not Kv > 0:
        raise refused(
            f"{flag}Kv",
            f"> 0 for {controller}",
            f"{Kv:g}",
            f"{flag}Kv must be > 0 for {controller}: its sliding surface's slope is "
            f"Lambda = Kp / Kv (and Kd = Kv diag M(q1)), got Kv = {Kv:g}",
        )
    if controller == "robust" and not Kp > 0:
        raise refused(
            f"{flag}Kp",
            "> 0 for robust",
            f"{Kp:g}",
            f"{flag}Kp must be > 0 for robust: its ultimate bound needs Lambda = Kp / Kv > 0, "
            f"got Kp = {Kp:g}",
        )
    if controller == "slotine-li":
        check_scalar(gamma, f"{flag}gamma", minimum=0.0, strict=True, what="adaptation gain")
    return controller


def robustness(
    robot: str,
    controller: str,
    Kp: float,
    Kv: float,
    payload: float,
    duration: float = 2.0,
    gamma: float = 10.0,
    encoder_bits: int | None = None,
    delay: int | None = None,
    limits: bool = False,
    q0: Any = None,
    q1: Any = None,
) -> dict[str, float]:
    """Tracking of a controller designed on the nominal ``robot`` while the simulated arm
    carries ``payload`` [kg] at its tool: RMS and peak joint error [rad or m] of the true q
    along the demonstration quintic (arriving at 3/4 of ``duration`` [s]), and peak applied
    torque [N m or N].

    ``encoder_bits`` (an int in [1, 32], see :func:`encoder_resolution`) or ``delay`` (control
    samples, >= 0, shorter than the run; 0 too, sampled as the delays it is compared with)
    put an ``rd.Sensor`` between the arm and the controller, sampled every SAMPLE [s];
    ``limits`` runs under ``rd.Limits.from_arm(nominal)`` (its stops and efforts) and adds
    ``saturated``, the share of samples whose command was clipped.

    ``q0``, ``q1`` (shape (n,)): the quintic's start and goal (default: ``default_goal``).

    ``controller`` is one of CONTROLLERS. Kp [1/s^2] and Kv [1/s] are computed torque's
    acceleration gains (PD and PD plus gravity take them as they are); the passivity family
    gets the same PD on the tracking error, -Kd s = Kd (e_dot + Lambda e) with
    Kd = Kv diag(M_nominal(q1)) and Lambda = Kp / Kv [1/s]. Slotine-Li adapts with
    Gamma = ``gamma`` (> 0) and adds ``estimated_payload`` [kg], the tool mass its final
    estimate added; robust control bounds the model error by rho = ||G_nominal(q1)|| [N m]
    with a boundary layer of BOUNDARY_LAYER (as ``robodyn simulate``).

    Raises:
        InputError: see :func:`check_controller` and :func:`check_delay`.
    """
    import robodyn as rd
    from robodyn.trajectory import default_goal

    check_controller(controller, Kp, Kv, gamma)
    nominal = rd.load(robot)
    actual = nominal.with_payload(payload)
    start, goal = default_goal(nominal)
    q0 = nominal.joints.vector(start if q0 is None else q0, "q0")
    q1 = nominal.joints.vector(goal if q1 is None else q1, "q1")
    reference = rd.trajectory.quintic(q0, q1, 0.75 * duration)
    sampled = encoder_bits is not None or delay is not None
    period = sample_period(duration) if sampled else None  # a law with memory steps by it
    law: Any
    if controller == "computed-torque":
        law = rd.control.ComputedTorque(nominal, reference, Kp, Kv)
    elif controller == "pd-gravity":
        law = rd.control.PDGravity(nominal, Kp, Kv, reference)
    elif controller == "pd":
        law = rd.control.PD(Kp, Kv, reference)
    else:
        Lambda, Kd = Kp / Kv, Kv * np.diag(nominal.M(q1))
        if controller == "passivity":
            law = rd.control.PassivityBased(nominal, reference, Lambda, Kd)
        elif controller == "slotine-li":
            law = rd.control.SlotineLi(nominal, reference, Lambda, Kd, gamma, period=period)
        else:
            rho = float(np.linalg.norm(nominal.G(q1)))
            law = rd.control.Robust(
                nominal, reference, Lambda, Kd, rho, boundary_layer=BOUNDARY_LAYER
            )
    sensor, control_dt = None, None
    if delay is not None:
        delay = check_delay(delay, duration, sample_period(duration))
    if sampled:
        resolution = None if encoder_bits is None else encoder_resolution(nominal, encoder_bits)
        control_dt = period
        sensor = rd.Sensor(resolution, delay=delay or 0)
    bounds = rd.Limits.from_arm(nominal) if check_bool(limits, "limits") else None
    traj = rd.simulate(
        actual,
        q0,
        np.zeros(nominal.n),
        duration,
        controller=law,
        control_dt=control_dt,
        limits=bounds,
        sensor=sensor,
    )
    desired = np.array([reference(t)[0] for t in traj.t])
    error = traj.q - desired
    metrics = {
        "rms_error": float(np.sqrt(np.mean(error**2))),
        "peak_error": float(np.abs(error).max()),
        "peak_torque": float(np.abs(traj.tau).max()),
    }
    if bounds is not None:
        metrics["saturated"] = float(np.mean((traj.tau != traj.tau_command).any(axis=1)))
    if controller == "slotine-li":
        metrics["estimated_payload"] = float(law.payload_mass(traj.controller_state[-1]))
    return metrics
