"""Joint stops and torque limits in a run: :class:`Limited` (the system with the limits
applied) and :class:`Stops` (the impacts, located inside the integrator's steps).

Torque limits: the applied torque is the command clipped to +-effort.

Stops: a joint j at a stop is held there by a reaction lambda_j (a torque on that joint only),
the smallest that keeps it from moving into the stop: with a0 = FD(q, qd, tau) the free
accelerations and A the set of resting joints, M qdd = M a0 + sum_A e_j lambda_j with
qdd_A = 0, i.e. lambda_A = -(Minv_AA)^-1 a0_A, qdd = a0 + Minv[:, A] lambda_A (the other
joints feel the reaction through the inertia matrix). A stop pushes, never pulls: a joint whose
lambda would pull (the net torque draws it away) is left out of A for that evaluation, so it
accelerates off the stop, and once it has left the joint is free again (with RK4 at the end
of the step; with solve_ivp at a terminal event, the reaction that would hold it falling
through zero).

An impact: when a free joint passes a stop during a step, the crossing time is located inside
the step (a cubic Hermite guess from both ends' q and qd, refined by regula falsi on the
integrator's own sub-steps; solve_ivp's terminal events), the run is stepped to it, and an
impulse through M acts: with J
the rows of the joints hitting (and those resting), qd+ = qd- + Minv J^T Lambda such that
J qd+ = -e J qd- for the joints hitting (0 for those resting), the least change of kinetic
energy that does so (the kinetic energy lost is (1 - e^2) times the part in the stop's
direction, 1/2 (J qd-)^T (J Minv J^T)^-1 (J qd-); all of it for one uncoupled joint). A
rebound too slow to leave the stop for a whole step (flight time 2 e |qd-| / |qdd| < dt) rests
there instead, so a bouncing joint comes to rest in finitely many impacts.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.errors import InputError, RobodynWarning
from robodyn.limits import Limits

Array = NDArray[np.float64]
Step = Callable[[float, Array, float], Array]  # (t, x, h) -> the state after a step h
Rate = Callable[[float, Array], Array]  # (t, x) -> xdot with the step's input
#: Most impacts handled inside one step (more: the joints concerned rest at their stops).
MAX_EVENTS = 16
#: The reaction [N m or N] below which a resting joint counts as pulled off its stop.
_UNLOADED = 1e-9
#: Relative position tolerance of a located impact.
_TOLERANCE = 1e-12


def _resting(Minv: Array, a0: Array, side: Array) -> tuple[Array, Array]:
    """(qdd, lambda), shapes (n,), of one state: the accelerations with the joints of
    ``side`` (-1 at the lower stop, +1 at the upper, 0 free) held where pushed into their
    stops, and the stops' reactions (0 for the joints not held)."""
    active = np.flatnonzero(side)
    lam = np.zeros(len(a0))
    if len(active) == 1:  # one joint at a stop (the common case): scalars
        j = int(active[0])
        push = -a0[j] / Minv[j, j]
        if side[j] * push > 0.0:  # it would have to pull: the joint leaves
            return a0, lam
        lam[j] = push
        qdd = a0 + Minv[:, j] * push
        qdd[j] = 0.0
        return qdd, lam
    while active.size:
        block = Minv[np.ix_(active, active)]
        push = -np.linalg.solve(block, a0[active])
        pulling = side[active] * push  # > 0: the stop would have to pull
        worst = int(np.argmax(pulling))
        if pulling[worst] <= 0.0:
            lam[active] = push
            qdd = a0 + Minv[:, active] @ push
            qdd[active] = 0.0
            return qdd, lam
        active = np.delete(active, worst)
    return a0, lam


class Limited:
    """A system (an arm's, a plant's, or stacked runs') with :class:`~robodyn.limits.Limits`
    applied: the same state and input; ``side`` (shape (n,), or (B, n) for a batch) says
    which joints rest on a stop (-1 lower, +1 upper, 0 free), set by :class:`Stops`.

    Args:
        system: an ArmSystem, PlantSystem or Rows.
        limits: the limits (their joint count checked here).
        rows: B for a batch (``system`` a Rows), None for one run.
    """

    def __init__(self, system: Any, limits: Limits, rows: int | None = None) -> None:
        self.system = system
        self.name, self.n = system.name, system.n
        self.may_stop = getattr(system, "may_stop", True)
        self.state_size, self.input_size = system.state_size, system.input_size
        one = getattr(system, "one", system)  # a batch's Rows: the system of one run
        plant = getattr(one, "plant", None)
        self.lower, self.upper, self.effort = limits.check(self.n, plant=plant is not None)
        self.restitution = limits.restitution
        self.clips = bool(np.isfinite(self.effort).any())
        self.stops = limits.has_stops
        self.mechanics = one.arm
        _check_radii(self.mechanics, self.lower)
        self._data = one.arm.create_data()  # its own: M^-1 while the run's system computes
        self._below = np.tril_indices(self.n, -1)
        self.rows = rows
        self.side = np.zeros((rows, self.n) if rows is not None else self.n, dtype=np.int8)
        #: whether a joint rests on a stop now (kept by :meth:`sides_changed`)
        self.holding = [False]
        f = system.derivative
        low, high = -self.effort, self.effort
        clip, holding = self.clips, self.holding
        last: list[Any] = [None, None]  # the last input's values and its clipped form

        def derivative(t: float, x: Array, u: Array) -> Array:
            if clip:
                if u.ndim == 1:  # a held input is clipped once per step, not per stage:
                    key = u.tobytes()  # by its values (a controller may refill one array)
                    if key != last[0]:
                        last[0], last[1] = key, np.minimum(np.maximum(u, low), high)
                    u = last[1]
                else:
                    u = np.minimum(np.maximum(u, low), high)
            xd: Array = f(t, x, u)
            if holding[0]:
                xd = self._held(x, xd)
            return xd

        self.derivative = derivative

    def sides_changed(self) -> None:
        """Note that ``side`` changed (a joint came to rest on a stop or left it)."""
        self.holding[0] = bool(self.side.any())

    def applied(self, U: Array) -> Array:
        """The torques applied for commands U (any shape ending in n): clipped to +-effort."""
        return np.minimum(np.maximum(U, -self.effort), self.effort) if self.clips else U

    def inverse_inertia(self, q: Array) -> Array:
        """M(q)^-1, shape (n, n), of the mechanics (with a plant's reflected inertias):
        Pinocchio's computeMinverse (its upper triangle, mirrored)."""
        mechanics = self.mechanics
        upper = np.array(
            pin.computeMinverse(
                mechanics.model, self._data, mechanics.joints.to_config(np.array(q, dtype=float))
            ),
            dtype=np.float64,
        )
        below = self._below
        upper[below] = upper.T[below]  # the lower triangle Pinocchio leaves unset
        return upper

    def _held(self, x: Array, xd: Array) -> Array:
        n = self.n
        xd = np.array(xd)
        if self.rows is None:
            qdd, _ = _resting(self.inverse_inertia(x[:n]), xd[n : 2 * n], self.side)
            xd[n : 2 * n] = qdd
            return xd
        for r in np.flatnonzero(self.side.any(axis=1)):
            qdd, _ = _resting(self.inverse_inertia(x[r, :n]), xd[r, n : 2 * n], self.side[r])
            xd[r, n : 2 * n] = qdd
        return xd

    def reaction(self, t: float, x: Array, u: Array, side: Array) -> Array:
        """The stops' reactions lambda, shape (n,), at one state x with command u and resting
        joints ``side`` (as recorded for that sample)."""
        if not side.any():
            return np.zeros(self.n)
        return _resting(*self._free(t, x, u), side)[1]

    def needed_reaction(self, t: float, x: Array, u: Array, side: Array) -> Array:
        """The reactions, shape (n,), that would hold every joint of ``side`` at one state x
        with command u, signs unchecked: a stop that would have to pull shows as a reaction
        of the wrong sign (where :meth:`reaction` has the joint leave)."""
        active = np.flatnonzero(side)
        out = np.zeros(self.n)
        if active.size:
            Minv, a0 = self._free(t, x, u)
            out[active] = -np.linalg.solve(Minv[np.ix_(active, active)], a0[active])
        return out

    def _free(self, t: float, x: Array, u: Array) -> tuple[Array, Array]:
        """(M^-1 (n, n), the free accelerations a0 (n,)) at one state x under command u."""
        n = self.n
        if self.rows is None:
            a0 = np.asarray(self.system.derivative(t, x, self.applied(u)))[n : 2 * n]
        else:  # the batch's system takes rows
            rows = self.system.derivative(t, x[None, :], self.applied(u[None, :]))
            a0 = np.asarray(rows)[0, n : 2 * n]
        return self.inverse_inertia(x[:n]), a0

    def stop_reason(self, t: float, x: Array) -> str | None:
        return self.system.stop_reason(t, x)  # type: ignore[no-any-return]

    def failure(self, t: float, x: Array) -> str:
        return self.system.failure(t, x)  # type: ignore[no-any-return]

    def energy(self, X: Array) -> Array:
        return self.system.energy(X)  # type: ignore[no-any-return]

    def outside(self, X: Array) -> Any:
        return self.system.outside(X)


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

    def pending(self, after: Array) -> bool:
        """Whether the step that ended at ``after`` needs :meth:`resolve`: a joint rests on
        a stop (it may leave it), or a free joint passed one (a quick test, in Python
        floats: numpy on six entries costs four times as much)."""
        if self.limited.holding[0]:
            return True
        if after.ndim == 2:
            return bool(self.crossed(after).any())
        q = after[: self.n].tolist()
        for j, low, high in self._bounded:
            if not low <= q[j] <= high:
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
            raise InputError(
                f"{where}q0[{j}] = {q[row, j]:g} is beyond its stop at {bound:g} "
                f"(limits [{self.lower[j]:g}, {self.upper[j]:g}]); start inside the limits",
                argument="q0",
                expected=f"{self.lower[j]:g} <= q0[{j}] <= {self.upper[j]:g}",
                got=f"{q[row, j]:g}",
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
        """The state at t + h (shape of x) with the impacts inside the step handled."""
        one = x.ndim == 1
        X0, X1 = np.atleast_2d(x), np.atleast_2d(after)
        side = self.limited.side.reshape(len(X1), -1)
        changed = self._release(X1, side)
        hits = self.crossed(X1)
        if not hits.any():
            if changed:
                self._record(round((t + h) / self.dt))
            return after
        t0, rest = t, h
        for _ in range(MAX_EVENTS * len(X1)):  # per run: a batch's rows may all hit
            fraction, row, joint = self._earliest(X0, X1, hits, rest)
            s = self._refine(t0, X0, X1, rest, fraction, row, joint, step, one)
            Xe = np.array(np.atleast_2d(step(t0, X0[0] if one else X0, s * rest)))
            te = t0 + s * rest
            bound = self.lower[joint] if X1[row, joint] < self.lower[joint] else self.upper[joint]
            Xe[row, joint] = bound
            beyond = self.crossed(Xe)
            beyond[row, joint] = True
            for r in np.flatnonzero(beyond.any(axis=1)):
                Xe[r] = self._impact(te, Xe, r, np.flatnonzero(beyond[r]), rate, one)
            t0, rest, X0 = te, rest - s * rest, Xe
            if rest <= 1e-9 * h:
                X1 = Xe
                break
            X1 = np.array(np.atleast_2d(step(t0, X0[0] if one else X0, rest)))
            self._release(X1, side)
            hits = self.crossed(X1)
            if not hits.any():
                break
        else:  # too many impacts in one step: the joints still beyond rest at their stops
            self._overflowed(t)
            beyond = self.crossed(X1)
            for r in np.flatnonzero(beyond.any(axis=1)):
                X1[r] = self._impact(t + h, X1, r, np.flatnonzero(beyond[r]), rate, one, 0.0)
        self._record(round((t + h) / self.dt))
        return X1[0] if one else X1

    def crossings(
        self, x: Array, inputs: Callable[[float, Array], Array] | None = None
    ) -> list[Callable[[float, Array], float]]:
        """solve_ivp's terminal event functions from state x: the free joints reaching their
        stops, and (given ``inputs(t, x) -> u``, the run's input) the resting joints' reactions
        falling through zero (the stop would have to pull: the joint leaves). Each function
        has ``joint`` and ``departure`` (True for the latter)."""
        functions: list[Any] = []
        side = self.limited.side
        free = side == 0
        lower, upper = self.lower, self.upper
        for j in np.flatnonzero(free & np.isfinite(lower)):
            functions.append(_event(_gap(int(j), lower[j], 1.0), int(j)))
        for j in np.flatnonzero(free & np.isfinite(upper)):
            functions.append(_event(_gap(int(j), upper[j], -1.0), int(j)))
        if inputs is not None and side.any():
            resting = side.copy()
            S, m = self.limited.state_size, self.limited.input_size
            needed = self.limited.needed_reaction

            def pushing(j: int) -> Callable[[float, Array], float]:
                def push(t: float, y: Array) -> float:  # > 0 while the stop pushes (or bears
                    # nothing: a joint at rest on an unloaded stop stays, not departs each step)
                    u = np.asarray(inputs(t, y))[:m]
                    lam = needed(t, np.asarray(y)[:S], u, resting)[j]
                    return float(-resting[j] * lam + _UNLOADED)

                return push

            for j in np.flatnonzero(resting):
                functions.append(_event(pushing(int(j)), int(j), departure=True))
        return functions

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

    def _earliest(self, X0: Array, X1: Array, hits: Array, h: float) -> tuple[float, int, int]:
        """(fraction of the step, row, joint) of the first crossing among ``hits``: the
        smallest root in [0, 1] of the cubic Hermite of q between both ends."""
        n, best = self.n, (2.0, 0, 0)
        for r, j in np.argwhere(hits):
            bound = self.lower[j] if X1[r, j] < self.lower[j] else self.upper[j]
            q0, q1 = X0[r, j] - bound, X1[r, j] - bound
            m0, m1 = X0[r, n + j] * h, X1[r, n + j] * h
            cubic = [2 * q0 + m0 - 2 * q1 + m1, -3 * q0 - 2 * m0 + 3 * q1 - m1, m0, q0]
            roots = np.roots(cubic) if np.any(cubic[:3]) else np.array([])
            real = [z.real for z in roots if abs(z.imag) < 1e-9 and -1e-9 <= z.real <= 1 + 1e-9]
            s = min(real) if real else q0 / (q0 - q1)  # linear when the cubic has no root
            if s < best[0]:
                best = (float(min(max(s, 0.0), 1.0)), int(r), int(j))
        return best

    def _refine(
        self,
        t0: float,
        X0: Array,
        X1: Array,
        h: float,
        s: float,
        row: int,
        joint: int,
        step: Step,
        one: bool,
    ) -> float:
        """The fraction of the step at which the integrator's own sub-step puts q[joint] of
        ``row`` on its stop (regula falsi with the Illinois rule, from the guess s)."""
        bound = self.lower[joint] if X1[row, joint] < self.lower[joint] else self.upper[joint]
        tol = _TOLERANCE * max(1.0, abs(bound))
        a, fa = 0.0, X0[row, joint] - bound
        b, fb = 1.0, X1[row, joint] - bound
        if fa == 0.0:
            return 0.0
        for _ in range(8):
            if not 0.0 < s < 1.0:
                s = 0.5 * (a + b)
            xs = np.atleast_2d(step(t0, X0[0] if one else X0, s * h))
            fs = xs[row, joint] - bound
            if abs(fs) <= tol:
                return s
            if (fs > 0) == (fa > 0):
                a, fa = s, fs
                fb *= 0.5
            else:
                b, fb = s, fs
                fa *= 0.5
            s = (a * fb - b * fa) / (fb - fa)
        return s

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
        """Row r of X after the impulse of joints ``hits`` on their stops (see the module)."""
        n, side = self.n, self.limited.side.reshape(len(X), -1)[r]
        x = np.array(X[r])
        q, v = x[:n], x[n : 2 * n]
        e = self.e if e is None else e
        for j in hits:
            into_lower = abs(q[j] - self.lower[j]) <= abs(q[j] - self.upper[j])
            q[j] = self.lower[j] if into_lower else self.upper[j]
        direction = np.where(q <= self.lower, -1, 1)  # which stop each joint is at
        Minv = self.limited.inverse_inertia(q)
        resting = [int(j) for j in np.flatnonzero(side)]
        if e > 0.0:
            given = np.array(X[0] if one else X)  # a copy: the rate may freeze its input
            a = np.atleast_2d(rate(t, given))[r, n : 2 * n]
            for j in hits:
                into = direction[j] * a[j] > 0.0  # the free motion presses it into the stop
                if into and 2 * e * abs(v[j]) < abs(a[j]) * self.dt:
                    resting.append(int(j))
        else:
            resting += [int(j) for j in hits]
        bouncing = [int(j) for j in hits if int(j) not in resting]
        rows = resting + bouncing
        target = np.concatenate([np.zeros(len(resting)), -e * v[bouncing]])
        J = np.zeros((len(rows), n))
        J[np.arange(len(rows)), rows] = 1.0
        impulse = np.linalg.solve(J @ Minv @ J.T, target - J @ v)
        v += Minv @ J.T @ impulse
        for j in resting:
            v[j] = 0.0
            side[j] = direction[j]
        self.limited.sides_changed()
        x[:n], x[n : 2 * n] = q, v
        return x

    def _overflowed(self, t: float) -> None:
        """Warn (once a run) that a step met more than MAX_EVENTS impacts, so that joints
        were set to rest at their stops whatever the restitution (kinetic energy lost)."""
        if self._warned:
            return
        self._warned = True
        warnings.warn(
            f"{self.limited.name}: more than {MAX_EVENTS} impacts in one step of "
            f"{self.dt:g} s near t = {t:g} s (a joint rattling between close stops): the "
            "joints concerned rest at their stops from there, losing their kinetic energy "
            "whatever the restitution; a smaller dt resolves more impacts",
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


def _check_radii(arm: Any, lower: Array) -> None:
    """Refuse a lower stop at or below 0 on a radius joint: the model ends at r = 0 (a
    radius must stay > 0), so the run would stop there before such a stop could act."""
    names = list(arm.joint_names)
    for name in arm.radius_joints:
        j = names.index(name)
        if np.isfinite(lower[j]) and not lower[j] > 0.0:
            raise InputError(
                f"Limits.lower[{j}] = {lower[j]:g} is a stop of the radius {name!r}, which "
                "must stay > 0 (the model ends at r = 0): put the stop above 0, or give "
                "-inf for none",
                argument="lower",
                expected=f"lower[{j}] > 0 or -inf",
                got=f"{lower[j]:g}",
            )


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
