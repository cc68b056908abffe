"""Joint stops in a run: :class:`Stops` finds the impacts inside the integrator's steps, solves
them as contacts and keeps which joints rest on their stops (which
:class:`~robodyn.simulation.limited.Limited` then holds there, pushing, never pulling).

An impact: when a free joint passes a stop during a step (beyond it at the end, or out and
back within the step), the crossing time is located inside the step (the first entry of the
cubic Hermite of q from both ends' q and qd, refined by regula falsi on the integrator's own
sub-steps; solve_ivp's terminal events), the run is stepped to it, and the stops' impulses act
on every joint on a stop that approaches or rests there, as one complementarity problem
(:func:`~robodyn.simulation.contacts.impulse`): each stop pushes, never pulls, a resting
joint may be knocked off its stop, and the kinetic energy never rises for a restitution
e <= 1 (it keeps it for e = 1 and one contact). If the impulses drive a joint leaving its
stop into it, that is the next impact, solved the same way (passes capped: then what still
bounces rests). A joint with no velocity left rests on its stop; the others are free. A
rebound too slow to leave the stop for a whole step (flight time 2 e |qd-| / |qdd| < dt) rests
there instead, so a bouncing joint comes to rest in finitely many impacts.

In a batch each row's impacts are located and solved alone, with its own M^-1 (one model's,
or each row's own arm in a batch of distinct arms): one row's impact splits no other row's
step, so every row is its single run.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import refused
from robodyn.errors import RobodynWarning
from robodyn.simulation.contacts import impulse
from robodyn.simulation.crossing import REACH, Crossing, entry, falsi
from robodyn.simulation.limited import Limited

Array = NDArray[np.float64]
Step = Callable[[float, Array, float], Array]  # (t, x, h) -> the state after a step h
Rate = Callable[[float, Array], Array]  # (t, x) -> xdot with the step's input
#: Most impacts handled inside one step (more: the joints concerned rest at their stops).
#: Coupled joints on their stops knock each other off in bursts of impacts that shrink
#: geometrically (up to ~50 in a 1 ms step of ur5 with four joints on stops).
MAX_EVENTS = 64
#: The reaction [N m or N] below which a resting joint counts as pulled off its stop.
_UNLOADED = 1e-9
#: Relative position tolerance of a located impact.
_TOLERANCE = 1e-12
#: Impulse passes of one impact with the restitution (as many again with none).
_PASSES = 8


class Stops:
    """The impacts and departures of a run's joints at their stops, for the integrator.

    ``resolve(t, x, after, h, step, rate)`` takes a step from (t, x) to ``after`` (h [s]) and
    returns the state at t + h with every impact inside the step handled; ``history`` records
    ``(step index, side)`` wherever the resting joints changed.
    """

    def __init__(self, limited: Limited, dt: float) -> None:
        self.limited = limited
        self.n, self.dt = limited.n, dt
        self.lower, self.upper = limited.lower, limited.upper
        self.e = limited.restitution
        self.history: list[tuple[int, Array]] = [(0, limited.side.copy())]
        self._landed, self._landed_in = 0, -1  # impacts :meth:`land` met in sample interval
        self._warned = False  # whether the run was told of a step with too many impacts
        self._bounded = [
            (j, float(self.lower[j]), float(self.upper[j]))
            for j in range(self.n)
            if np.isfinite(self.lower[j]) or np.isfinite(self.upper[j])
        ]
        # where an event state counts as at the stop (solve_ivp's events land within tolerance)
        self._near_lower = self.lower + _slack(self.lower)
        self._near_upper = self.upper - _slack(self.upper)

    def pending(self, after: Array, before: Array, h: float) -> bool:
        """Whether the step h [s] from ``before`` to ``after`` needs :meth:`resolve`: a joint
        rests on a stop (it may leave it), or a free joint came near enough to one that its
        motion may have passed it (a quick test, in Python floats for one run: numpy on six
        entries costs four times as much)."""
        if self.limited.holding[0]:
            return True
        n = self.n
        if after.ndim == 2:
            q0, q1 = before[:, :n], after[:, :n]
            far = REACH * h * (np.abs(before[:, n : 2 * n]) + np.abs(after[:, n : 2 * n]))
            top, bottom = np.maximum(q0, q1) + far, np.minimum(q0, q1) - far
            return bool(((top > self.upper) | (bottom < self.lower)).any())
        return self._near(before, after, h, None)

    def _near(self, before: Array, after: Array, h: float, free: Any) -> bool:
        """Whether a joint of one run (free during the step if ``free``, (n,) bool, is given)
        came near enough to a stop in the step h [s] from ``before`` to ``after`` that the
        cubic Hermite of its q may pass it (in Python floats)."""
        n = self.n
        start, end = before[: 2 * n].tolist(), after[: 2 * n].tolist()
        loose = None if free is None else free.tolist()
        for j, low, high in self._bounded:
            if loose is not None and not loose[j]:
                continue
            a, b = start[j], end[j]
            reach = REACH * h * (abs(start[n + j]) + abs(end[n + j]))
            if (a if a > b else b) + reach > high or (b if a > b else a) - reach < low:
                return True
        return False

    def check_start(self, x0: Array) -> None:
        """Refuse initial positions beyond a stop.

        Raises:
            InputError: a joint starts below its lower or above its upper stop.
        """
        q = np.atleast_2d(x0)[:, : self.n]
        below, above = q < self.lower, q > self.upper
        if below.any() or above.any():
            row, j = np.argwhere(below | above)[0]
            bound = self.lower[j] if below[row, j] else self.upper[j]
            where = f"run {row}: " if np.ndim(x0) == 2 else ""
            raise refused(
                "q0",
                f"{self.lower[j]:g} <= q0[{j}] <= {self.upper[j]:g}",
                f"{q[row, j]:g}",
                f"{where}q0[{j}] = {q[row, j]:g} is beyond its stop at {bound:g} "
                f"(limits [{self.lower[j]:g}, {self.upper[j]:g}]); start inside the limits",
            )

    def start(self, x0: Array, rate: Rate) -> Array:
        """The initial state with joints starting at a stop resting there (or rebounding, if
        they move into it)."""
        X = np.array(np.atleast_2d(x0))
        n, one = self.n, np.ndim(x0) == 1
        for r, x in enumerate(X):
            at_low = (x[:n] == self.lower) & (x[n : 2 * n] <= 0.0)
            at_high = (x[:n] == self.upper) & (x[n : 2 * n] >= 0.0)
            hits = np.flatnonzero(at_low | at_high)
            if hits.size:
                X[r] = self._impact(0.0, X, r, hits, rate, one)  # a batch: its rows' rate
        self._record(0)
        return X if np.ndim(x0) == 2 else X[0]

    def crossed(self, X: Array) -> Array:
        """Free joints beyond a stop, shape (B, n) bool for states (B, state_size)."""
        q = X[:, : self.n]
        free = self.limited.side.reshape(len(X), -1) == 0
        beyond: Array = ((q < self.lower) | (q > self.upper)) & free
        return beyond

    def resolve(self, t: float, x: Array, after: Array, h: float, step: Step, rate: Rate) -> Array:
        """The state at t + h (shape of x) with the impacts inside the step handled. A batch's
        rows are resolved each alone, from the step's start: the sub-steps of one row's impacts
        split no other row's step (each row stays its single run's RK4 solution), and a row
        without an impact keeps the whole step."""
        one = x.ndim == 1
        X0, X1 = np.atleast_2d(x), np.atleast_2d(after)
        side = self.limited.side.reshape(len(X1), -1)
        free = side == 0  # the joints free during the step (those held may leave at its end)
        changed = self._release(X1, side)
        firsts = self._crossings(X0, X1, h, free)
        if not firsts:
            if changed:
                self._record(round((t + h) / self.dt))
            return after
        if one:
            out: Array = self._resolved(t, X0, X1, h, firsts[0], step, rate, one)[0]
            self._record(round((t + h) / self.dt))
            return out
        out = np.array(X1)
        for row, first in firsts.items():
            self.limited.focus = row  # the other rows' states in its sub-steps are scratch
            try:
                out[row] = self._resolved(t, X0, X1, h, first, step, rate, one)[row]
            finally:
                self.limited.focus = None
        self._record(round((t + h) / self.dt))
        return out

    def _resolved(
        self,
        t: float,
        X0: Array,
        X1: Array,
        h: float,
        first: Crossing,
        step: Step,
        rate: Rate,
        one: bool,
    ) -> Array:
        """The states (B, S) at t + h of the step from X0 (to X1 without impacts) whose row
        ``first.row`` (alone: the others' entries are scratch) first passes a stop at
        ``first``, its impacts inside the step handled."""
        row = first.row
        side = self.limited.side.reshape(len(X1), -1)[row : row + 1]  # a view: row's own
        t0, rest = t, h
        # beyond MAX_EVENTS impacts in the step the joints land with e = 0 (they rest,
        # located in time: no position is reset)
        for count in range(2 * MAX_EVENTS):
            e = 0.0 if count >= MAX_EVENTS else None
            if count == MAX_EVENTS:
                self._overflowed(t)
            s = self._refine(t0, X0, X1, rest, first, step, one)
            joint, sign = first.joint, first.sign
            Xe = np.array(np.atleast_2d(step(t0, X0[0] if one else X0, s * rest)))
            te = t0 + s * rest
            Xe[row, joint] = self.upper[joint] if sign > 0 else self.lower[joint]
            beyond = self.crossed(Xe)[row]
            beyond[joint] = True
            Xe[row] = self._impact(te, Xe, row, np.flatnonzero(beyond), rate, one, e)
            t0, rest, X0 = te, rest - s * rest, Xe
            if rest <= 1e-9 * h:
                return Xe
            X1 = np.array(np.atleast_2d(step(t0, X0[0] if one else X0, rest)))
            free = side == 0
            self._release(X1[row : row + 1], side)
            found = self._crossings(X0[row : row + 1], X1[row : row + 1], rest, free)
            if not found:
                return X1
            first = found[0]._replace(row=row)
        # still more (a Zeno rattle): the joints on their stops land plastically, rest
        self._overflowed(t)
        X0[row] = self._plastic(X0, row)
        X1 = np.array(np.atleast_2d(step(t0, X0[0] if one else X0, rest)))
        beyond = self.crossed(X1)[row]
        if beyond.any():
            X1[row] = self._impact(t + h, X1, row, np.flatnonzero(beyond), rate, one, 0.0)
        return X1

    def crossings(
        self,
        x: Array,
        inputs: Callable[[float, Array], Array] | None = None,
        t: float | None = None,
    ) -> list[Callable[[float, Array], float]]:
        """solve_ivp's terminal event functions from state x: the free joints reaching their
        stops, and (given ``inputs(t, x) -> u``, the run's input) the resting joints' reactions
        falling through zero (the stop would have to pull: the joint leaves). Each function
        has ``joint`` and ``departure`` (True for the latter). Given the time t of x, a resting
        joint its stop would already have to pull there leaves now (an event function that
        starts below zero never crosses it)."""
        if inputs is not None and t is not None and self.limited.side.any():
            u = np.asarray(inputs(t, x))[: self.limited.input_size]
            for joint in self.limited.leaving(t, np.asarray(x)[: self.limited.state_size], u):
                self.depart(joint)
        functions: list[Any] = []
        side = self.limited.side
        free = side == 0
        lower, upper = self.lower, self.upper
        for j in np.flatnonzero(free & np.isfinite(lower)):
            functions.append(_event(_gap(int(j), lower[j], 1.0), int(j)))
        for j in np.flatnonzero(free & np.isfinite(upper)):
            functions.append(_event(_gap(int(j), upper[j], -1.0), int(j)))
        if inputs is not None and side.any():
            for joint, push in self._departures(inputs):
                functions.append(_event(push, joint, departure=True))
        return functions

    def _departures(
        self, inputs: Callable[[float, Array], Array]
    ) -> list[tuple[int, Callable[[float, Array], float]]]:
        """(joint, push(t, x)) of each resting joint: > 0 while its stop pushes (or bears
        nothing: a joint at rest on an unloaded stop stays, not departs each step)."""
        resting = self.limited.side.copy()
        S, m = self.limited.state_size, self.limited.input_size
        needed = self.limited.needed_reaction

        def pushing(j: int) -> Callable[[float, Array], float]:
            def push(t: float, y: Array) -> float:
                u = np.asarray(inputs(t, y))[:m]
                lam = needed(t, np.asarray(y)[:S], u, resting)[j]
                return float(-resting[j] * lam + _UNLOADED)

            return push

        return [(int(j), pushing(int(j))) for j in np.flatnonzero(resting)]

    def depart(self, joint: int) -> None:
        """Free a resting joint whose stop stopped pushing (its departure event)."""
        self.limited.side[joint] = 0
        self.limited.sides_changed()

    def land(self, t: float, x: Array, rate: Rate) -> Array:
        """One run's state x at an event after the impacts of the free joints at (within
        tolerance) or beyond their stops."""
        X: Array = np.array(x)[None, :]
        q = X[0, : self.n]
        near = (q <= self._near_lower) | (q >= self._near_upper)
        hits = np.flatnonzero(near & (self.limited.side == 0))
        if not hits.size:
            return np.array(x)
        sample = int(t // self.dt)  # beyond MAX_EVENTS impacts in a sample: rest (as resolve)
        self._landed = self._landed + 1 if sample == self._landed_in else 1
        self._landed_in = sample
        if self._landed > MAX_EVENTS:
            self._overflowed(t)
        return self._impact(t, X, 0, hits, rate, e=0.0 if self._landed > MAX_EVENTS else None)

    def settle(self, x: Array, k: int) -> Array:
        """x (one run) at sample k, with the resting joints that left their stops freed."""
        self._release(np.asarray(x)[None, :], self.limited.side.reshape(1, -1))
        self._record(k)
        return x

    def replay(self, k: int) -> None:
        """Set the resting joints to those recorded at sample k."""
        side = self.history[0][1]
        for start, recorded in self.history:
            if start > k:
                break
            side = recorded
        self.limited.side[...] = side
        self.limited.sides_changed()

    def _release(self, X: Array, side: Array) -> bool:
        """Free the resting joints that left their stops; whether any did."""
        if not side.any():
            return False
        n = self.n
        q, qd = X[:, :n], X[:, n : 2 * n]
        bound = np.where(side < 0, self.lower, self.upper)
        left = (side != 0) & ((q != bound) | (side * qd < 0.0))
        if not left.any():
            return False
        side[left] = 0
        self.limited.sides_changed()
        return True

    def _crossings(
        self, X0: Array, X1: Array, h: float, free: NDArray[np.bool_]
    ) -> dict[int, Crossing]:
        """Row -> the first of its joints free during the step (``free``, (B, n)) to pass a
        stop in the step h [s] from states X0 to X1 (B, S): where the cubic Hermite of its q
        (from both ends' q and qd) first enters the stop, beyond at the end or out and back
        within the step; rows in which none does are left out."""
        n, tol = self.n, _TOLERANCE
        if len(X0) == 1 and not self._near(X0[0], X1[0], h, free[0]):
            return {}
        q0, q1 = X0[:, :n], X1[:, :n]
        v0, v1 = X0[:, n : 2 * n] * h, X1[:, n : 2 * n] * h
        reach = REACH * (np.abs(v0) + np.abs(v1))  # how far the Hermite strays from its ends
        best: dict[int, Crossing] = {}
        for sign, bound in ((1.0, self.upper), (-1.0, self.lower)):
            g0, g1 = sign * (q0 - bound), sign * (q1 - bound)  # > 0: beyond the stop
            near = (np.maximum(g0, g1) + reach > 0.0) & free
            for r, j in np.argwhere(near):
                scale = tol * max(1.0, abs(float(bound[j])))
                found = entry(
                    float(g0[r, j]), float(g1[r, j]), sign * v0[r, j], sign * v1[r, j], scale
                )
                r = int(r)
                if found is not None and (r not in best or found[0] < best[r].s):
                    best[r] = Crossing(r, int(j), sign, *found)
        return dict(sorted(best.items()))

    def _refine(
        self, t0: float, X0: Array, X1: Array, h: float, c: Crossing, step: Step, one: bool
    ) -> float:
        """The fraction of the step h at which the integrator's own sub-step puts the joint of
        crossing c on its stop (regula falsi with the Illinois rule in the bracket the Hermite
        gives, from its root)."""
        row, joint = c.row, c.joint
        bound = self.upper[joint] if c.sign > 0 else self.lower[joint]
        tol = _TOLERANCE * max(1.0, abs(bound))

        def beyond(s: float) -> float:  # > 0 beyond the stop after the sub-step s h
            xs = np.atleast_2d(step(t0, X0[0] if one else X0, s * h))
            return float(c.sign * (xs[row, joint] - bound))

        a, b, s = c.inside, c.outside, c.s
        fa = float(c.sign * (X0[row, joint] - bound)) if a == 0.0 else beyond(a)
        fb = float(c.sign * (X1[row, joint] - bound)) if b == 1.0 else beyond(b)
        return falsi(beyond, a, b, s, fa, fb, tol)

    def _impact(
        self,
        t: float,
        X: Array,
        r: Any,
        hits: Any,
        rate: Rate,
        one: bool = True,
        e: float | None = None,
    ) -> Array:
        """Row r of X after the impulses of joints ``hits`` meeting their stops, with every
        joint on a stop a contact (see :mod:`robodyn.simulation.contacts`): the joints that
        end with no velocity rest there, the others are free."""
        n, side = self.n, self.limited.side.reshape(len(X), -1)[r]
        x = np.array(X[r])
        q, v = x[:n], x[n : 2 * n]
        e = self.e if e is None else e
        for j in hits:
            into_lower = abs(q[j] - self.lower[j]) <= abs(q[j] - self.upper[j])
            q[j] = self.lower[j] if into_lower else self.upper[j]
        direction = np.where(q == self.upper, 1, np.where(q == self.lower, -1, 0))
        on = np.flatnonzero(direction)  # the joints on a stop (hits, resting, just left)
        away = -direction[on].astype(np.float64)  # +1 at a lower stop
        restitution = np.full(len(on), e)
        if e > 0.0:  # a rebound too slow to leave the stop for a step rests there instead
            given = np.array(X[0] if one else X)  # a copy: the rate may freeze its input
            a = np.atleast_2d(rate(t, given))[r, n : 2 * n]
            slow = (away * a[on] < 0.0) & (2 * e * np.abs(v[on]) < np.abs(a[on]) * self.dt)
            restitution[slow & np.isin(on, hits)] = 0.0
        Minv = self.limited.inverse_inertia(q, int(r))
        for passes in range(2 * _PASSES):  # an impulse may drive a joint leaving a stop in
            speed = away * v[on]
            tiny = _TOLERANCE * max(1.0, float(np.max(np.abs(speed))))
            if passes and not (speed < -tiny).any():
                break
            if passes == _PASSES:  # too many passes: what still bounces rests
                restitution[:] = 0.0
            contact = speed <= (tiny if passes else 0.0)
            v, _ = impulse(Minv, v, on[contact], away[contact], restitution[contact])
        speed = away * v[on]
        tiny = _TOLERANCE * max(1.0, float(np.max(np.abs(speed))))
        staying = speed <= tiny
        v[on[staying]] = 0.0
        side[on] = np.where(staying, direction[on], 0)
        self.limited.sides_changed()
        x[:n], x[n : 2 * n] = q, v
        return x

    def _plastic(self, X: Array, r: int) -> Array:
        """Row r of X with every joint on a stop held there by a two-way plastic impulse
        (J qd+ = 0 through M: the kinetic energy falls by 1/2 (J qd)^T D^-1 (J qd) >= 0), all
        of them resting: the end of a rattle no event-by-event solve finishes in one step."""
        n, side = self.n, self.limited.side.reshape(len(X), -1)[r]
        x = np.array(X[r])
        q, v = x[:n], x[n : 2 * n]
        direction = np.where(q == self.upper, 1, np.where(q == self.lower, -1, 0))
        on = np.flatnonzero(direction)
        if not on.size:
            return x
        Minv = self.limited.inverse_inertia(q, int(r))
        coupling = Minv[:, on]
        v = v - coupling @ np.linalg.solve(Minv[np.ix_(on, on)], v[on])
        v[on] = 0.0
        side[on] = direction[on]
        self.limited.sides_changed()
        x[n : 2 * n] = v
        return x

    def _overflowed(self, t: float) -> None:
        """Warn (once a run) that a step met more than MAX_EVENTS impacts, so that the rest of
        its impacts were plastic whatever the restitution."""
        if self._warned:
            return
        self._warned = True
        warnings.warn(
            f"{self.limited.name}: more than {MAX_EVENTS} impacts in one step of "
            f"{self.dt:g} s near t = {t:g} s (joints rattling on their stops): the "
            "impacts after them are taken with restitution 0 and the joints left on their "
            "stops held there (a plastic impulse through M), whatever the restitution; the "
            "energy balance of such a step holds to about dt^2 only, and a smaller dt resolves "
            "more impacts",
            RobodynWarning,
            stacklevel=2,
        )

    def _record(self, k: int) -> None:
        side = self.limited.side
        if not np.array_equal(self.history[-1][1], side):
            self.history.append((k, side.copy()))

    def sides(self, samples: int) -> Array:
        """The resting joints at every sample: (N, n), or (B, N, n) for a batch, int8."""
        shape = self.limited.side.shape
        out = np.zeros((samples, *shape), dtype=np.int8)
        for (k, side), nxt in zip(self.history, [*self.history[1:], (samples, None)]):
            out[k : nxt[0]] = side
        return out if len(shape) == 1 else np.swapaxes(out, 0, 1)


def _slack(bound: Array) -> Array:
    """1e-9 relative to each finite stop (1e-9 absolute below 1): an event's tolerance."""
    return 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(bound), bound, 0.0)))


def _gap(j: int, bound: float, sign: float) -> Callable[[float, Array], float]:
    """(t, x) -> how far joint j is inside its stop at ``bound`` (sign +1 lower, -1 upper)."""

    def gap(t: float, x: Array) -> float:
        return float(sign * (x[j] - bound))

    return gap


def _event(
    function: Callable[[float, Array], float], joint: int, departure: bool = False
) -> Callable[[float, Array], float]:
    """A terminal solve_ivp event of ``joint``, met when ``function`` falls through zero."""
    function.terminal = True  # type: ignore[attr-defined]
    function.direction = -1.0  # type: ignore[attr-defined]
    function.joint = joint  # type: ignore[attr-defined]
    function.departure = departure  # type: ignore[attr-defined]
    return function
