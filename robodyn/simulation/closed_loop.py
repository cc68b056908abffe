"""A controller wired to a system for the integrators: :func:`close_loop`.

A plain callable ``controller(t, q, qd) -> u`` becomes the input law ``law(t, x) -> u``. A
:class:`~robodyn.control.Controller` with a state z of k entries extends the state to
x = [x_plant; z] (shape (state_size + k,), or (B, state_size + k) for a batch): a continuous one
(``period=None``) by an input [u; zdot] that :class:`ClosedLoop` integrates with the plant at
every integrator stage; a sampled one by ``update(t, x)``, which the integrators call at the
sample times (its zdot is zero between samples). Every output is checked at every call; a bad
one stops the run (a SimulationError naming the time), or in a batch only that run.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import as_float_array, checked_vector, vector_check
from robodyn.control.base import controller_layout
from robodyn.errors import InputError, RobodynError, SimulationError
from robodyn.simulation.integrators import Law, Update
from robodyn.simulation.system import System

Array = NDArray[np.float64]


#: zdot of a sampled controller (its state changes at the samples only)
_SAMPLED = object()


def _frozen(x: Array) -> Array:
    x.setflags(write=False)
    return x


class ClosedLoop:
    """A system with a controller's state appended: x = [x_plant; z], u = [u_plant; zdot].

    Attributes:
        system: the plant's system; k: entries of z.
    """

    def __init__(self, system: Any, k: int) -> None:
        self.system, self.k = system, k
        self.name, self.n = system.name, system.n
        self.may_stop = getattr(system, "may_stop", True)
        self.size = system.state_size  # entries of x_plant
        self.state_size = system.state_size + k
        self.input_size = system.input_size + k
        S, m, f = self.size, system.input_size, system.derivative
        concatenate = np.concatenate

        def derivative(t: float, x: Array, u: Array) -> Array:
            return concatenate((f(t, x[..., :S], u[..., :m]), u[..., m:]), axis=-1)

        self.derivative = derivative

    def stop_reason(self, t: float, x: Array) -> str | None:
        return self.system.stop_reason(t, x[: self.size])  # type: ignore[no-any-return]

    def failure(self, t: float, x: Array) -> str:
        return self.system.failure(t, x[: self.size])  # type: ignore[no-any-return]


@dataclass
class Loop:
    """What :func:`close_loop` gives the integrators.

    Attributes:
        system: the system to integrate (a :class:`ClosedLoop` when the controller has state).
        law: ``law(t, x) -> u``; update: the sampled state's update, or None.
        hold: integrator steps per control sample, None for continuous control.
        x0: the initial state, the controller's appended.
        m: entries of the plant's input u (the rest of the law's output is zdot).
        state_names: the controller's state names (k of them).
    """

    system: Any
    law: Law
    update: Update | None
    hold: int | None
    x0: Array
    m: int
    state_names: list[str]


def controller_period(controller: Any, control_dt: float | None, dt: float) -> float | None:
    """The sample period of a run: the controller's own ``period`` or ``control_dt``.

    Raises:
        InputError: both are set and differ, or a continuous controller state is sampled.
    """
    own = controller_layout(controller).period if controller is not None else None
    if own is not None and control_dt is not None and abs(own - control_dt) > 1e-12 * own:
        raise InputError(
            f"control_dt = {control_dt:g} s differs from the controller's period = {own:g} s; "
            "give one of them",
            argument="control_dt",
            expected=f"None or {own:g}",
            got=f"{control_dt:g}",
        )
    return own if own is not None else control_dt


def close_loop(
    system: System,
    controller: Any,
    x0: Array,
    hold: int | None,
    *,
    batch: Any = None,
) -> Loop:
    """Wire ``controller`` (None, a callable, or a Controller) to ``system`` from x0 (the
    plant's state, (state_size,) or (B, state_size) with ``batch``, the runs' bookkeeping).

    Raises:
        InputError: a controller that is not callable, a bad initial state, a controller of
            actuator states on a system without them.
    """
    n, S, m, name = system.n, system.state_size, system.input_size, system.name
    layout = controller_layout(controller) if controller is not None else None
    k = layout.size if layout else 0
    uses_s = bool(layout and layout.uses_actuator_state)
    if uses_s and S == 2 * n:
        raise InputError(
            f"{type(controller).__name__} reads the actuator states (uses_actuator_state), but "
            f"{name} is a bare arm: run it on a plant (rd.actuated)",
            argument="controller",
            expected="a plant",
            got="an arm",
        )
    if k == 0 and not uses_s:  # no memory: the plain law (a Controller's __call__)
        law = batch.law(controller, m) if batch is not None else controller_law(controller, m, name)
        return Loop(system, law, None, hold, x0, m, [])
    names = layout.names if layout else []
    if hold is not None and k and layout is not None and layout.period is None:
        name = type(controller).__name__
        raise InputError(
            f"{name} has a state of its own and no period: sampled by control_dt alone, its "
            f"update (z + period * zdot) would never move z. Give the controller its period "
            f"(e.g. {name}(..., period=control_dt), or set controller.period) and leave "
            "control_dt out, or run it continuously (control_dt=None)",
            argument="control_dt",
            expected="None, with a controller that has state and no period",
            got="a number",
        )
    z0 = _initial_states(controller, x0, n, k)
    loop_system = ClosedLoop(system, k) if k else system
    evaluate = _evaluator(controller, n, S, uses_s, sampled=hold is not None)
    stacking = Stacking() if batch is not None else None
    checked = _checked(evaluate, m, k, name, stacking, n=n)
    law = batch.rows(checked, m + k) if batch is not None else checked
    update = None
    if hold is not None and k:
        step = _updater(controller, n, S, uses_s)
        step = _checked_update(step, k, name, stacking, n=n)
        update = batch.rows_update(step, S, k) if batch is not None else step
    return Loop(loop_system, law, update, hold, np.concatenate([x0, z0], axis=-1), m, names)


def _initial_states(controller: Any, x0: Array, n: int, k: int) -> Array:
    """z0 of every run: (k,) or (B, k)."""
    rows = x0 if x0.ndim == 2 else x0[None, :]
    Z = []
    for x in rows:
        z0 = controller.initial_state(x[:n].copy(), x[n : 2 * n].copy())
        z = as_float_array(z0, f"{type(controller).__name__}.initial_state's z0")
        if z.shape != (k,) or not np.isfinite(z).all():
            raise InputError(
                f"{type(controller).__name__}.initial_state gave shape {z.shape}; expected a "
                f"finite vector of shape ({k},) (its state_size)",
                argument="controller",
                expected=f"shape ({k},)",
                got=f"shape {z.shape}",
            )
        Z.append(z)
    return np.array(Z) if x0.ndim == 2 else Z[0]


def _evaluator(
    controller: Any, n: int, S: int, uses_s: bool, sampled: bool
) -> Callable[[float, Array], tuple[Any, Any]]:
    """(t, x) -> (u, zdot) of a Controller on x = [q; qd; s; z] (zdot _SAMPLED if sampled)."""
    output, derivative = controller.output, controller.derivative
    both = getattr(controller, "evaluate", None)

    def evaluate(t: float, x: Array) -> tuple[Any, Any]:
        q, qd, z = x[..., :n], x[..., n : 2 * n], x[..., S:]
        kwargs = {"s": x[..., 2 * n : S]} if uses_s else {}
        if sampled:
            return output(t, q, qd, z, **kwargs), _SAMPLED
        if both is not None:
            return both(t, q, qd, z, **kwargs)  # type: ignore[no-any-return]
        return output(t, q, qd, z, **kwargs), derivative(t, q, qd, z, **kwargs)

    return evaluate


def _updater(controller: Any, n: int, S: int, uses_s: bool) -> Callable[[float, Array], Any]:
    update = controller.update

    def step(t: float, x: Array) -> Any:
        q, qd, z = x[..., :n], x[..., n : 2 * n], x[..., S:]
        kwargs = {"s": x[..., 2 * n : S]} if uses_s else {}
        return update(t, q, qd, z, **kwargs)

    return step


def _bad_output(
    name: str, n: int, t: float, x: Array, what: str, got: str, shape: str
) -> SimulationError:
    return SimulationError(
        f"simulation of {name} stopped at t = {t:.6g} s: the controller's {what} was {got}; "
        f"expected finite values of shape {shape}",
        t=t,
        q=np.array(x[:n]),
        qd=np.array(x[n : 2 * n]),
    )


def _as_rows(value: Any, width: int, what: str) -> Array:
    out = np.asarray(value, dtype=np.float64)
    if out.ndim != 2 or out.shape[1] != width:
        raise InputError(
            f"the controller's {what} has shape {out.shape}; expected (B, {width})",
            argument="controller",
            expected=f"(B, {width})",
            got=f"shape {out.shape}",
        )
    return out


class Stacking:
    """Whether a controller with memory answers stacked states (B, ...) as it answers each row
    alone: decided once, at the first call of a batch, by comparing both; a controller written
    for one state (or one that stacks differently) then runs row by row, one that answers only
    stacked (per-run gains (B, n)) stacked."""

    def __init__(self) -> None:
        self.stacks: bool | None = None

    def decide(
        self, together: Callable[[Array], Array], alone: Callable[[Array], Array], X: Array
    ) -> None:
        try:
            stacked = np.asarray(together(X), dtype=np.float64)
        except (RobodynError, TypeError, ValueError, IndexError):
            self.stacks = False
            return
        try:
            rows = np.array([alone(x) for x in X])
        except RobodynError:  # built for this batch (per-run gains): its rows are the stack's
            self.stacks = True
            return
        self.stacks = stacked.shape == rows.shape and bool(
            np.allclose(stacked, rows, rtol=1e-9, atol=1e-12, equal_nan=True)
        )


def _checked(
    evaluate: Callable[[float, Array], tuple[Any, Any]],
    m: int,
    k: int,
    name: str,
    stacking: Stacking | None,
    n: int,
) -> Law:
    """law(t, x) -> [u; zdot], each part checked (zeros for zdot of a sampled state); with
    ``stacking`` (a batch) on blocks X (B, ...), stacked or row by row as it decides."""
    u_check = vector_check(m, lambda u, what: checked_vector(u, what, m))
    zeros = np.zeros(k)

    def law(t: float, x: Array) -> Array:
        u, zdot = evaluate(t, x)
        try:
            u = u_check(u, "controller output")
        except InputError as err:
            raise _bad_output(name, n, t, x, "output", _got(u, err), f"({m},)") from err
        if zdot is _SAMPLED:
            zdot = zeros
        else:
            try:
                zdot = checked_vector(zdot, "controller derivative", k)
            except InputError as err:
                raise _bad_output(name, n, t, x, "derivative", _got(zdot, err), f"({k},)") from err
        return np.concatenate((u, zdot))

    if stacking is None:
        return law

    def together(t: float, X: Array) -> Array:
        u, zdot = evaluate(t, X)
        U = _as_rows(u, m, "output")
        Zd = np.zeros((len(X), k)) if zdot is _SAMPLED else _as_rows(zdot, k, "derivative")
        return np.concatenate((U, Zd), axis=1)

    def rows_law(t: float, X: Array) -> Array:
        if stacking.stacks is None:
            stacking.decide(lambda X: together(t, X), lambda x: law(t, x), X)
        if stacking.stacks:
            return together(t, X)
        return np.array([law(t, x) for x in X]).reshape(len(X), m + k)

    return rows_law


def _checked_update(
    step: Callable[[float, Array], Any], k: int, name: str, stacking: Stacking | None, n: int
) -> Any:
    """update(t, x) -> x with z replaced by the controller's update, checked; with
    ``stacking`` on blocks, stacked or row by row as the law decided."""

    def update(t: float, x: Array) -> Array:
        z = step(t, x)
        try:
            z = checked_vector(z, "controller update", k)
        except InputError as err:
            raise _bad_output(name, n, t, x, "update", _got(z, err), f"({k},)") from err
        return _frozen(np.concatenate((x[:-k], z)))

    if stacking is None:
        return update

    def rows_update(t: float, X: Array) -> Array:
        if stacking.stacks is not False:
            Z = _as_rows(step(t, X), k, "update")
            return np.concatenate((X[:, :-k], Z), axis=1)
        return np.array([update(t, x) for x in X])

    return rows_update


def _got(value: Any, err: InputError) -> str:
    return "None" if value is None else str(err.got)


def controller_law(controller: Any, m: int, name: str) -> Law:
    """The input law ``law(t, x) -> u`` of ``controller(t, q, qd) -> u`` (shape (m,)), with
    q = x[:n] and qd = x[n:2n] read-only views; every output is checked (a float64 array of
    shape (m,) passes in ~0.2 us), and a bad one raises SimulationError naming the time."""
    if controller is None:
        zero = np.zeros(m)
        zero.flags.writeable = False
        return lambda t, x: zero
    n = m
    output = vector_check(m, lambda u, what: checked_vector(u, what, m))
    # robodyn's own controllers return a new array per call; a user's may refill one array,
    # which the integrator keeps for each sample: theirs are copied
    own = type(controller).__module__.startswith("robodyn.")

    def law(t: float, x: Array) -> Array:
        u = controller(t, x[:n], x[n : 2 * n])
        try:
            checked = output(u, "controller output")
            return checked if own else checked.copy()
        except InputError as err:
            raise SimulationError(
                f"simulation of {name} stopped at t = {t:.6g} s: the controller returned "
                f"{_got(u, err)}; expected finite torques of shape ({m},)",
                t=t,
                q=np.array(x[:n]),
                qd=np.array(x[n : 2 * n]),
            ) from err

    return law


def started(loop: Loop, stops: Any) -> Loop:
    """``loop`` from the state after the impacts of joints that start on a stop moving into
    it (``stops``: a :class:`~robodyn.simulation.stops.Stops`, or None), the controller's true
    law giving the accelerations (before any sensor: sample 0 is read after the impacts)."""
    if stops is None:
        return loop
    f, law = loop.system.derivative, loop.law

    def rate(t: float, x: Array) -> Array:
        x = _frozen(np.array(x))
        return f(t, x, law(t, x))  # type: ignore[no-any-return]

    return dataclasses.replace(loop, x0=_frozen(np.array(stops.start(loop.x0, rate))))


def sensed(loop: Loop, sensor: Any, dt: float, steps: int, rows: int | None = None) -> Any:
    """``loop`` with its sampled law and update seeing q and qd through ``sensor`` (an
    rd.Sensor), and the run's :class:`~robodyn.sensor.Reading` (None without a sensor): at
    control sample c (t = c hold dt) the controller reads the sensor's q and qd in place of the
    true ones, the same for its output and its update.

    Raises:
        InputError: a sensor is not an rd.Sensor, or the control is continuous.
    """
    from robodyn.sensor import Sensor

    if sensor is None:
        return loop, None
    if not isinstance(sensor, Sensor):
        raise InputError(
            f"sensor must be an rd.Sensor (or None), got {type(sensor).__name__}",
            argument="sensor",
            expected="rd.Sensor(resolution, noise, delay, seed)",
            got=type(sensor).__name__,
        )
    if loop.hold is None:
        raise InputError(
            "a sensor needs sampled control: give control_dt (or a controller with a period); "
            "a continuous controller would read the sensor at every integrator stage",
            argument="sensor",
            expected="control_dt=k * dt",
            got="control_dt=None",
        )
    n, hold = loop.system.n, loop.hold
    period = hold * dt
    reading = sensor.reading(n, period, steps // hold + 1, rows)
    rate, concatenate = 1.0 / period, np.concatenate

    def seeing(function: Callable[[float, Array], Any]) -> Callable[[float, Array], Any]:
        def through_sensor(t: float, x: Array) -> Any:
            q, qd = reading.seen(round(t * rate), x[..., :n], x[..., n : 2 * n])
            return function(t, _frozen(concatenate((q, qd, x[..., 2 * n :]), axis=-1)))

        return through_sensor

    law, update = seeing(loop.law), None
    if loop.update is not None:
        k, sensed_update = len(loop.state_names), seeing(loop.update)

        def update_on_truth(t: float, x: Array) -> Array:  # the true state, z updated
            out = np.array(x)
            out[..., -k:] = sensed_update(t, x)[..., -k:]
            return _frozen(out)

        update = update_on_truth
    return dataclasses.replace(loop, law=law, update=update), reading
