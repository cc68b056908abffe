"""A controller wired to a system for the integrators: :func:`close_loop`.

The controller's declared layout (:func:`robodyn.control.base.controller_layout`) says all the
run needs: its state z (k entries, appended to the model's state x = [q; qd; s; z]), its period
(None: evaluated at every integrator stage; a number: sampled and held), whether it reads the
actuator states s, and whether it takes stacked rows. The law ``law(t, x) -> [u; zdot]``
evaluates a continuous controller once per stage (``evaluate``: output and state rate
together); a sampled one gives its output at the samples (zdot = 0) and ``update(t, x)`` moves
z there. In a batch a controller is called per row unless it declares ``takes_rows``; a run
whose controller refuses its state or returns NaN stops alone. Every output is checked at every
call; a bad one stops the run (a SimulationError naming the time), or in a batch only that run.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import (
    MAX_INPUT,
    as_float_array,
    check_instance,
    checked_vector,
    refused,
    vector_check,
)
from robodyn.control.base import Layout, controller_layout
from robodyn.errors import InputError, SimulationError
from robodyn.simulation.batch_rows import Runs, as_rows, rows_law, rows_update
from robodyn.simulation.integrators import Law, Update, frozen
from robodyn.simulation.system import ClosedLoop

Array = NDArray[np.float64]


#: zdot of a sampled controller (its state moves at the samples only)
_SAMPLED = object()


@dataclass
class Loop:
    """What :func:`close_loop` gives the integrators.

    Attributes:
        system: the system to integrate (its state ends in the controller's).
        law: ``law(t, x) -> [u; zdot]``; update: the sampled state's update, or None.
        hold: integrator steps per control sample, None for continuous control.
        x0: the initial state, the controller's appended.
        m: entries of the model's input u (the rest of the law's output is zdot).
        state_names: the controller's state names (k of them).
    """

    system: Any
    law: Law
    update: Update | None
    hold: int | None
    x0: Array
    m: int
    state_names: list[str]


def controller_period(controller: Any, control_dt: float | None) -> float | None:
    """The sample period of a run: the controller's own ``period`` or ``control_dt``.

    Raises:
        InputError: both are set and differ.
    """
    own = controller_layout(controller).period if controller is not None else None
    if own is not None and control_dt is not None and abs(own - control_dt) > 1e-12 * own:
        raise refused(
            "control_dt",
            f"None or {own:g}",
            f"{control_dt:g}",
            f"control_dt = {control_dt:g} s differs from the controller's period = {own:g} s; "
            "give one of them",
        )
    return own if own is not None else control_dt


def close_loop(
    system: Any, controller: Any, x0: Array, hold: int | None, runs: Runs | None = None
) -> Loop:
    """Wire ``controller`` (None, a callable, or a Controller) to the model's ``system`` from
    x0, the model's state ((state_size,), or (B, state_size) with ``runs``, a batch's
    bookkeeping); a controller's state is appended (:class:`ClosedLoop`).

    Raises:
        InputError: a controller that is not callable, a bad initial state, a controller of
            actuator states on a bare arm, a state without a period sampled by control_dt.
    """
    n, m, name, S = system.n, system.input_size, system.name, system.state_size
    layout = controller_layout(controller) if controller is not None else None
    k = layout.size if layout is not None else 0
    if layout is not None and layout.uses_actuator_state and not system.actuated:
        raise refused(
            "controller",
            "a plant",
            "an arm",
            f"{type(controller).__name__} reads the actuator states (uses_actuator_state), but "
            f"{name} is a bare arm: run it on a plant (rd.actuated)",
        )
    if hold is not None and k and layout is not None and layout.period is None:
        kind = type(controller).__name__
        raise refused(
            "control_dt",
            "None, with a controller that has state and no period",
            "a number",
            f"{kind} has a state of its own and no period: sampled by control_dt alone, its "
            f"update (z + period * zdot) would never move z. Give the controller its period "
            f"({kind}(..., period=control_dt)) and leave control_dt out, or run it "
            "continuously (control_dt=None)",
        )
    z0 = _initial_states(controller, x0, n, k)
    wiring = Wiring(controller, layout, n, S, m, name, hold is not None)
    one = wiring.law()
    law = one if runs is None else rows_law(wiring, one, m + k, runs, stacked=wiring.stacked_law)
    if controller is None and runs is not None:  # no input: one block of zeros
        zeros = np.zeros((runs.B, m))
        zeros.flags.writeable = False
        law = lambda t, X: zeros  # noqa: E731
    update = None
    if hold is not None and k:
        step = wiring.update()
        update = step if runs is None else rows_update(wiring, step, S, runs)
    x0 = np.concatenate([x0, z0], axis=-1)
    loop_system = ClosedLoop(system, k) if k else system
    return Loop(loop_system, law, update, hold, x0, m, layout.names if layout is not None else [])


def _initial_states(controller: Any, x0: Array, n: int, k: int) -> Array:
    """z0 of every run: (k,) or (B, k)."""
    if not k:
        return np.zeros(x0.shape[:-1] + (0,))
    rows = x0 if x0.ndim == 2 else x0[None, :]
    kind = type(controller).__name__
    Z = []
    for x in rows:
        z0 = controller.initial_state(x[:n].copy(), x[n : 2 * n].copy())
        z = as_float_array(z0, f"{kind}.initial_state's z0")
        if z.shape != (k,) or not (np.abs(z) <= MAX_INPUT).all():
            got = f"shape {z.shape}" if z.shape != (k,) else "NaN, infinity or |z| > 1e50"
            raise refused(
                "controller",
                f"finite, shape ({k},)",
                got,
                f"{kind}.initial_state gave {got}; expected finite values (magnitude <= "
                f"{MAX_INPUT:g}) of shape ({k},) (its state_size)",
            )
        Z.append(z)
    return np.array(Z) if x0.ndim == 2 else Z[0]


class Wiring:
    """The calls of one controller on states x = [q; qd; s; z] (one run), checked."""

    def __init__(
        self,
        controller: Any,
        layout: Layout | None,
        n: int,
        S: int,
        m: int,
        name: str,
        sampled: bool,
    ) -> None:
        self.controller, self.n, self.S, self.m = controller, n, S, m
        self.name, self.sampled = name, sampled
        self.k = layout.size if layout is not None else 0
        self.uses_s = layout is not None and layout.uses_actuator_state
        #: whether the batch calls the controller on stacked rows (its declaration)
        self.takes_rows = layout.takes_rows if layout is not None else True
        self.memory = bool(self.k or self.uses_s)

    def _arguments(self, x: Array) -> tuple[tuple[Array, ...], dict[str, Array]]:
        n, S = self.n, self.S
        kwargs = {"s": x[..., 2 * n : S]} if self.uses_s else {}
        return (x[..., :n], x[..., n : 2 * n], x[..., S:]), kwargs

    def raw(self, t: float, x: Array) -> tuple[Any, Any]:
        """(u, zdot or _SAMPLED for a sampled state) at x, unchecked; x one state or rows."""
        controller = self.controller
        if not self.memory:
            return controller(t, x[..., : self.n], x[..., self.n : 2 * self.n]), _SAMPLED
        (q, qd, z), kwargs = self._arguments(x)
        if self.sampled:
            return controller.output(t, q, qd, z, **kwargs), _SAMPLED
        pair = controller.evaluate(t, q, qd, z, **kwargs)
        if not isinstance(pair, tuple) or len(pair) != 2:
            raise _not_a_pair(self.name, self.n, t, x, pair)
        return pair

    def law(self) -> Law:
        """``law(t, x) -> [u; zdot]`` of one state, each part checked."""
        n, m, k, name = self.n, self.m, self.k, self.name
        if self.controller is None:
            zero = np.zeros(m)
            zero.flags.writeable = False
            return lambda t, x: zero
        u_check = vector_check(m, lambda u, what: checked_vector(u, what, m))
        z_check = vector_check(k, lambda z, what: checked_vector(z, what, k))
        raw, zeros, concatenate = self.raw, np.zeros(k), np.concatenate
        if not self.memory:
            controller, n2 = self.controller, 2 * n

            def plain(t: float, x: Array) -> Array:
                u = controller(t, x[:n], x[n:n2])
                try:
                    checked: Array = u_check(u, "controller output")
                    return checked
                except InputError as err:
                    raise _bad_output(name, n, t, x, "", u, err, f"({m},)") from err

            return plain

        def checked(t: float, x: Array, u: Any, zdot: Any) -> Array:
            try:
                u = u_check(u, "controller output")
            except InputError as err:
                raise _bad_output(name, n, t, x, "output", u, err, f"({m},)") from err
            if zdot is _SAMPLED:
                return concatenate((u, zeros))
            try:
                zdot = z_check(zdot, "controller derivative")
            except InputError as err:
                raise _bad_output(name, n, t, x, "derivative", zdot, err, f"({k},)") from err
            return concatenate((u, zdot))

        if not self.sampled and not self.uses_s:  # the common continuous law, inlined
            evaluate, n2, S = self.controller.evaluate, 2 * n, self.S

            def continuous(t: float, x: Array) -> Array:
                pair = evaluate(t, x[:n], x[n:n2], x[S:])
                if type(pair) is not tuple or len(pair) != 2:
                    raise _not_a_pair(name, n, t, x, pair)
                return checked(t, x, *pair)

            return continuous

        def law(t: float, x: Array) -> Array:
            return checked(t, x, *raw(t, x))

        return law

    def stacked_law(self, t: float, X: Array) -> Array:
        """[U, Zdot] (B, m + k) of rows X, the controller called once on them (takes_rows)."""
        B = len(X)
        if self.controller is None:
            return np.zeros((B, self.m))
        u, zdot = self.raw(t, X)
        U = as_rows(u, B, self.m, "output", t)
        if not self.k:
            return U
        Zd = (
            np.zeros((B, self.k)) if zdot is _SAMPLED else as_rows(zdot, B, self.k, "derivative", t)
        )
        return np.concatenate((U, Zd), axis=1)

    def update(self) -> Update:
        """``update(t, x) -> x`` of one state, z replaced by the controller's update."""
        n, k, name = self.n, self.k, self.name
        step = self.controller.update

        def update(t: float, x: Array) -> Array:
            (q, qd, z), kwargs = self._arguments(x)
            z_next = step(t, q, qd, z, **kwargs)
            try:
                z_next = checked_vector(z_next, "controller update", k)
            except InputError as err:
                raise _bad_output(name, n, t, x, "update", z_next, err, f"({k},)") from err
            return frozen(np.concatenate((x[:-k], z_next)))

        return update

    def stacked_update(self, t: float, X: Array) -> Array:
        """Z (B, k) after the update of rows X, the controller called once on them."""
        (Q, QD, Z), kwargs = self._arguments(X)
        return as_rows(self.controller.update(t, Q, QD, Z, **kwargs), len(X), self.k, "update", t)


def _not_a_pair(name: str, n: int, t: float, x: Array, value: Any) -> SimulationError:
    got = f"a tuple of {len(value)}" if isinstance(value, tuple) else type(value).__name__
    return SimulationError(
        f"simulation of {name} stopped at t = {t:.6g} s: the controller's evaluate returned "
        f"{got}; expected a pair (output, zdot)",
        t=t,
        q=np.array(x[..., :n]),
        qd=np.array(x[..., n : 2 * n]),
    )


def _bad_output(
    name: str, n: int, t: float, x: Array, what: str, value: Any, err: InputError, shape: str
) -> SimulationError:
    got = "None" if value is None else str(err.got)
    said = f"the controller's {what} was {got}" if what else f"the controller returned {got}"
    if np.ndim(value) == 2:  # rows from one state: gains of several runs
        said += " (per-run gains (B, n) are for rd.simulate_batch)"
    return SimulationError(
        f"simulation of {name} stopped at t = {t:.6g} s: {said}; "
        f"expected finite values of shape {shape}",
        t=t,
        q=np.array(x[:n]),
        qd=np.array(x[n : 2 * n]),
    )


def started(loop: Loop, stops: Any) -> Loop:
    """``loop`` from the state after the impacts of joints that start on a stop moving into
    it (``stops``: a :class:`~robodyn.simulation.stops.Stops`, or None), the controller's true
    law giving the accelerations (before any sensor: sample 0 is read after the impacts)."""
    if stops is None:
        return loop
    f, law = loop.system.derivative, loop.law

    def rate(t: float, x: Array) -> Array:
        x = frozen(np.array(x))
        return f(t, x, law(t, x))  # type: ignore[no-any-return]

    return dataclasses.replace(loop, x0=frozen(np.array(stops.start(loop.x0, rate))))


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
    check_instance(sensor, Sensor, "sensor", "an rd.Sensor (or None)")
    if loop.hold is None:
        raise refused(
            "sensor",
            "control_dt=k * dt",
            "control_dt=None",
            "a sensor needs sampled control: give control_dt (or a controller with a period); "
            "a continuous controller would read the sensor at every integrator stage",
        )
    n, hold = loop.system.n, loop.hold
    period = hold * dt
    reading = sensor.reading(n, period, steps // hold + 1, rows)
    rate, concatenate = 1.0 / period, np.concatenate

    def seeing(function: Callable[[float, Array], Any]) -> Callable[[float, Array], Any]:
        def through_sensor(t: float, x: Array) -> Any:
            q, qd = reading.seen(round(t * rate), x[..., :n], x[..., n : 2 * n])
            return function(t, frozen(concatenate((q, qd, x[..., 2 * n :]), axis=-1)))

        return through_sensor

    law, update = seeing(loop.law), None
    if loop.update is not None:
        k, sensed_update = len(loop.state_names), seeing(loop.update)

        def update_on_truth(t: float, x: Array) -> Array:  # the true state, z updated
            out = np.array(x)
            out[..., -k:] = sensed_update(t, x)[..., -k:]
            return frozen(out)

        update = update_on_truth
    return dataclasses.replace(loop, law=law, update=update), reading
