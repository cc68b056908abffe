"""One fixed-step RK4 and one adaptive (scipy ``solve_ivp``) path for any
:class:`~robodyn.simulation.system.System`.

Both take the input law ``law(t, x) -> u``, called with read-only states. With ``hold=None``
the law is part of the continuous dynamics (evaluated at every stage); with ``hold=k`` it is
sampled every k steps and held (a digital controller). Both return ``(t, X, U, XD)``: times
(N,), states (N, state_size), inputs (N, input_size) and state derivatives (N, state_size) at
the samples. A state that becomes non-finite, or that the system says left its model, stops the
run with a :class:`~robodyn.errors.SimulationError` naming the time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import MAX_INPUT, check_scalar, refused
from robodyn.errors import SimulationError
from robodyn.simulation.system import System

Array = NDArray[np.float64]
Law = Callable[[float, Array], Array]  # (t, x) -> u, x read-only
Update = Callable[[float, Array], Array]  # (t, x) -> x with a sampled controller's state updated
Guard = Callable[[float, Array, Array], Array]  # (t, x, after) -> the states kept
Samples = tuple[Array, Array, Array, Array]


class Events(Protocol):
    """What splits steps at events (joint stops: :class:`robodyn.simulation.stops.Stops`)."""

    def pending(self, after: Array, before: Array, h: float) -> bool:
        """Whether the step h from ``before`` that ended at ``after`` needs :meth:`resolve`
        (a quick test: it may have passed an event inside the step)."""
        ...

    def resolve(
        self,
        t: float,
        x: Array,
        after: Array,
        h: float,
        step: Callable[[float, Array, float], Array],
        rate: Callable[[float, Array], Array],
    ) -> Array:
        """The state at t + h given the step (t, x) -> after, events inside it handled."""
        ...

    def crossings(
        self,
        x: Array,
        inputs: Callable[[float, Array], Array] | None = None,
        t: float | None = None,
    ) -> list[Callable[[float, Array], float]]:
        """solve_ivp's terminal event functions of the impacts (and, given the input, the
        departures) that may come from x (at time t: the departures due there happen now)."""
        ...

    def depart(self, joint: int) -> None:
        """Free a resting joint (its departure event)."""
        ...

    def land(self, t: float, x: Array, rate: Callable[[float, Array], Array]) -> Array:
        """The state after the impacts at an event state x (one run)."""
        ...

    def settle(self, x: Array, k: int) -> Array:
        """x at the end of sample interval k - 1, the joints that left their stops freed."""
        ...

    def replay(self, k: int) -> None:
        """Set the resting joints to those recorded at sample k."""
        ...


#: The adaptive methods of scipy.integrate.solve_ivp.
ADAPTIVE_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

_hypot = math.hypot
#: Most impacts inside one sample interval of an adaptive run.
_MAX_EVENTS = 64


def frozen(x: Array) -> Array:
    """x made read-only (the states the integrators hand to laws and systems), returned."""
    x.setflags(write=False)
    return x


def rk4_step(derivative: Callable[[Any], Any], x: Any, h: float, k1: Any = None) -> Any:
    """x after one classic RK4 step h of x' = derivative(x) (k1: derivative(x), when known),
    for any values with + and * (the generated loop of robodyn.compiled.runs writes it on
    CasADi expressions; :func:`rk4` below is the same step on NumPy arrays, its law at each
    stage and its arrays made once)."""
    k1 = derivative(x) if k1 is None else k1
    k2 = derivative(x + 0.5 * h * k1)
    k3 = derivative(x + 0.5 * h * k2)
    k4 = derivative(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _combined(x: Array, h: float, k1: Array, k2: Array, k3: Array, k4: Array) -> Array:
    """x + h/6 (k1 + 2 k2 + 2 k3 + k4), read-only, in place on one new array (on the few
    entries of an arm's state numpy's allocations cost more than its arithmetic)."""
    out = k2 + k3
    out *= 2.0
    out += k1
    out += k4
    out *= h / 6.0
    out += x
    return frozen(out)


def rk4(
    system: System,
    x0: Array,
    steps: int,
    dt: float,
    law: Law,
    hold: int | None,
    progress: bool,
    update: Update | None = None,
    guard: Guard | None = None,
    events: Events | None = None,
) -> Samples:
    """Classic fixed-step RK4 with step ``dt`` [s] for ``steps`` steps from x0, shape
    (state_size,) or stacked runs (B, state_size).

    ``update(t, x) -> x`` (sampled runs) replaces the state at each sample time after the law
    has read it (a sampled controller's own state); ``events`` (joint stops) sees each step and
    may split it at an impact, with sub-steps of the same input; ``guard(t, x, after) -> after``
    checks each step (default: a non-finite state or one that left the model raises; a batch
    instead stops the runs concerned and returns their held states)."""
    f, stop = system.derivative, system.stop_reason
    may_stop = system.may_stop
    h = dt
    x = frozen(np.array(x0, dtype=float))
    X, U, XD = [x], [], []  # appending beats writing rows into arrays
    continuous = hold is None
    period = hold or 1
    u = law(0.0, x)
    start = x if update is None or continuous else update(0.0, x)

    def advance(t: float, x: Array, u: Array, h: float, k1: Array) -> Array:
        """x after one RK4 step h from (t, x) with k1 = f(t, x, u): the law at every stage
        (it sees the stage states, read-only)."""
        half = 0.5 * h
        tm, te = t + half, t + h
        x2 = frozen(x + half * k1)
        k2 = f(tm, x2, law(tm, x2))
        x3 = frozen(x + half * k2)
        k3 = f(tm, x3, law(tm, x3))
        x4 = frozen(x + h * k3)
        k4 = f(te, x4, law(te, x4))
        return _combined(x, h, k1, k2, k3, k4)

    def advance_held(t: float, x: Array, u: Array, h: float, k1: Array) -> Array:
        """The same with the input u held over the step (sampled control)."""
        half = 0.5 * h
        tm = t + half
        k2 = f(tm, x + half * k1, u)
        k3 = f(tm, x + half * k2, u)
        k4 = f(t + h, x + h * k3, u)
        return _combined(x, h, k1, k2, k3, k4)

    if not continuous:
        advance = advance_held

    for k in _progress(steps, progress, system.name):
        t = k * h
        if k and (continuous or k % period == 0):
            u = law(t, x)
            if update is not None:
                x = update(t, x)
        elif k == 0:
            x = start
        k1 = f(t, x, u)
        XD.append(k1)
        U.append(u.copy())  # a user's law may refill one array
        after = advance(t, x, u, h, k1)
        if events is not None and events.pending(after, x, h):

            def step(t0: float, x0: Array, h0: float, held: Array = u) -> Array:
                x0 = frozen(np.array(x0))
                u0 = law(t0, x0) if continuous else held
                return advance(t0, x0, u0, h0, f(t0, x0, u0))

            def rate(t0: float, x0: Array, held: Array = u) -> Array:
                x0 = frozen(np.array(x0))
                return f(t0, x0, law(t0, x0) if continuous else held)

            after = frozen(events.resolve(t, x, after, h, step, rate))
        if guard is not None:
            after = frozen(guard(t, x, after))
        elif not _hypot(*after.tolist()) <= MAX_INPUT or (
            may_stop and stop(t + h, after) is not None
        ):
            halt(system, t, x, after)
        x = after
        X.append(x)
    t_end = steps * h
    u = law(t_end, x) if continuous or steps % period == 0 else u
    U.append(u)
    XD.append(f(t_end, x, u))
    return (
        np.arange(steps + 1, dtype=np.float64) * h,
        np.array(X),
        np.array(U),
        np.array(XD, dtype=np.float64),
    )


class _Diverged(Exception):
    """Raised inside solve_ivp's right-hand side when the derivative is not finite."""

    def __init__(self, t: float, x: Array) -> None:
        self.t, self.x = t, x


def adaptive(
    system: System,
    x0: Array,
    steps: int,
    dt: float,
    law: Law,
    hold: int | None,
    method: str,
    rtol: float,
    atol: float,
    update: Update | None = None,
    events: Events | None = None,
) -> Samples:
    """scipy's ``solve_ivp`` with ``method``, sampled every ``dt`` [s]: one solve for a
    continuous law, one per control interval for a sampled one (``update`` as for
    :func:`rk4`); with ``events`` (joint stops) one per sample interval, each ended at the
    impacts ``events.crossings`` locates (solve_ivp's terminal events) and continued from
    ``events.land``'s state after them."""
    from scipy.integrate import solve_ivp

    f = system.derivative
    grid = np.arange(steps + 1, dtype=np.float64) * dt
    held: list[Array] = []  # the sampled input of each control interval

    def rhs(t: float, x: Array) -> Array:
        x = frozen(np.array(x))
        xd = f(t, x, held[-1] if hold else law(t, x))
        if not _hypot(*xd.tolist()) <= MAX_INPUT * MAX_INPUT:
            raise _Diverged(t, x)
        return xd

    def segment(start: int, stop: int, x: Array) -> tuple[bool, Array]:
        """(success, states at grid[start : stop + 1])."""
        if events is None:
            solution = solve_ivp(
                rhs,
                (grid[start], grid[stop]),
                x,
                method=method,
                t_eval=grid[start : stop + 1],
                rtol=rtol,
                atol=atol,
            )
            return bool(solution.success), solution.y.T
        states, t0, x0, k, landed = [x], grid[start], x, start + 1, False
        for _ in range(_MAX_EVENTS * (stop - start)):  # solve to the next impact, land, go on
            if k > stop:
                return True, np.array(states)
            # just after an impact a joint sits on its stop (its event function 0): a first
            # step spanning its whole rebound would find the root at t0 again
            opening = min(1e-3 * dt, 0.25 * (grid[stop] - t0)) if landed else None
            crossings = events.crossings(x0, inputs, t0)
            solution = solve_ivp(
                rhs,
                (t0, grid[stop]),
                x0,
                method=method,
                t_eval=grid[k : stop + 1],
                rtol=rtol,
                atol=atol,
                events=crossings or None,
                first_step=opening,
                # solve_ivp sees an event's sign at its own step ends only: steps no longer
                # than a sample keep a joint from passing a stop and coming back unseen
                max_step=dt,
            )
            landed = False
            reached = np.asarray(solution.y).T if len(solution.t) else ()
            for row in reached:
                states.append(events.settle(frozen(np.array(row)), k))
                k += 1
            if not solution.success:
                return False, np.array(states)
            if solution.status != 1:
                t0, x0 = grid[k - 1], states[-1]
                continue
            first = min((times[0], i) for i, times in enumerate(solution.t_events) if len(times))
            t0, event = float(first[0]), crossings[first[1]]
            xe = solution.y_events[first[1]][0]
            if event.departure:  # type: ignore[attr-defined]
                events.depart(event.joint)  # type: ignore[attr-defined]
                x0 = frozen(np.array(xe))
            else:
                x0 = frozen(np.array(events.land(t0, xe, rate)))
            landed = True
            if k <= stop and grid[k] - t0 <= 1e-9 * dt:  # the impact at a sample
                states.append(events.settle(x0, k))
                t0, k = grid[k], k + 1
        return False, np.array(states)

    def rate(t: float, x: Array) -> Array:
        return rhs(t, frozen(np.array(x)))

    def inputs(t: float, x: Array) -> Array:
        return held[-1] if hold else law(t, frozen(np.array(x)))

    edges = [*range(0, steps, hold), steps] if hold else [0, steps]
    x = frozen(np.array(x0, dtype=float))
    pieces = [x[None, :]]
    for start, stop in zip(edges[:-1], edges[1:]):
        if hold and start % hold == 0:
            held.append(np.array(law(grid[start], x)))
            if update is not None:
                x = frozen(np.array(update(grid[start], x)))
        try:
            success, states = segment(start, stop, x)
        except _Diverged as err:
            halt(system, float(err.t), err.x, np.full_like(err.x, np.nan))
        ok = [
            _hypot(*s.tolist()) <= MAX_INPUT and system.stop_reason(0.0, s) is None for s in states
        ]
        if not success or len(states) != stop - start + 1 or not all(ok):
            bad = ok.index(False) if not all(ok) else len(states) - 1
            last = max(bad - 1, 0)
            halt(system, float(grid[start + last]), states[last], states[bad])
        pieces.append(states[1:])
        x = frozen(states[-1].copy())
    X = np.vstack(pieces)
    U, XD = [], []
    for k, tk in enumerate(grid):
        xk = frozen(X[k].copy())
        if events is not None:
            events.replay(k)  # the joints resting at this sample
        if hold and not (k == steps and steps % hold == 0):
            u = held[min(k // hold, len(held) - 1)]
        else:
            u = law(tk, xk)
        U.append(np.array(u))
        XD.append(f(tk, xk, u))
    return grid, X, np.array(U), np.array(XD, dtype=np.float64)


def halt(system: System, t: float, before: Array, after: Array) -> None:
    """Raise the SimulationError for a step from ``before`` (at time t) to ``after``."""
    finite = bool(np.isfinite(after).all()) and _hypot(*after.tolist()) <= MAX_INPUT
    reason = system.stop_reason(t, after) if finite else None
    if reason is None:
        reason = system.failure(t, before)
    n = system.n
    q, qd = np.array(before[:n]), np.array(before[n : 2 * n])
    raise SimulationError(
        f"simulation of {system.name} stopped at t = {t:.6g} s: {reason}; "
        f"q = {np.array2string(q, precision=4)}, qd = {np.array2string(qd, precision=4)}",
        t=t,
        q=q,
        qd=qd,
    )


def check_tolerances(rtol: Any, atol: Any) -> tuple[float, float]:
    """rtol and atol of the adaptive methods: finite numbers > 0.

    Raises:
        InputError: either is not a finite number > 0.
    """
    return (
        check_scalar(rtol, "rtol", minimum=0.0, strict=True, maximum=1.0),
        check_scalar(atol, "atol", minimum=0.0, strict=True),
    )


def check_method(method: Any) -> str:
    """``"rk4"`` (any case) or a solve_ivp method name.

    Raises:
        InputError: an unknown method.
    """
    if isinstance(method, str) and method.lower() == "rk4":
        return "rk4"
    if isinstance(method, str) and method in ADAPTIVE_METHODS:
        return str(method)
    raise refused(
        "method",
        "rk4 or a solve_ivp method",
        repr(method),
        f"method {method!r} is unknown; valid: rk4, {', '.join(ADAPTIVE_METHODS)}",
    )


def _progress(steps: int, show: bool, name: str) -> Iterable[int]:
    if not show:
        return range(steps)
    from tqdm import tqdm

    bar: Iterable[int] = tqdm(
        range(steps),
        desc=f"simulate {name}",
        unit="step",
        leave=False,
        disable=False,  # asked for: shown even off a terminal (the CLI asks only on one)
        miniters=max(1, steps // 100),
    )
    return iter(bar)
