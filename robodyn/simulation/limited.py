"""Joint limits applied to a run's system: :class:`Limited` clips the command to +-effort
and, where :class:`~robodyn.simulation.stops.Stops` has joints resting on their stops, holds
them there with the stops' reactions (:func:`~robodyn.simulation.contacts.resting`: each
stop pushes, never pulls; a joint whose free acceleration leaves its stop leaves).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.checks import refused
from robodyn.limits import Limits
from robodyn.simulation.contacts import resting

Array = NDArray[np.float64]


class Limited:
    """A system (an arm's, a plant's, or stacked runs') with :class:`~robodyn.limits.Limits`
    applied: the same state and input; ``side`` (shape (n,), or (B, n) for a batch) says
    which joints rest on a stop (-1 lower, +1 upper, 0 free), set by :class:`Stops`.

    M^-1 at a stop is each row's own (``system.drives``: a batch of distinct arms holds one
    model per row; rows of one model share one).

    Args:
        system: the run's :class:`~robodyn.simulation.system.DrivenSystem`.
        limits: the limits (their joint count checked here).
        rows: B for a batch (``system`` takes rows), None for one run.
    """

    def __init__(self, system: Any, limits: Limits, rows: int | None = None) -> None:
        self.system = system
        self.name, self.n = system.name, system.n
        self.may_stop, self.actuated = system.may_stop, system.actuated
        self.state_size, self.input_size = system.state_size, system.input_size
        self.plant_size, self.controller_states = system.plant_size, system.controller_states
        self.lower, self.upper, self.effort = limits.check(self.n, plant=system.actuated)
        self.restitution = limits.restitution
        self.clips = bool(np.isfinite(self.effort).any())
        self.stops = limits.has_stops
        self.mechanics = system.mechanics
        _check_radii(self.mechanics, self.lower)
        #: (mechanics, its own Data) of each row: M^-1 while the run's system computes
        self._inertias = _row_inertias([drive.mechanics for drive in system.drives])
        self._below = np.tril_indices(self.n, -1)
        self.rows = rows
        self.side = np.zeros((rows, self.n) if rows is not None else self.n, dtype=np.int8)
        #: whether a joint rests on a stop now (kept by :meth:`sides_changed`)
        self.holding = [False]
        #: the one batch row whose resting joints are held, or None for all: while
        #: :class:`Stops` resolves one row's impacts the other rows' states are scratch
        self.focus: int | None = None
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

    def inverse_inertia(self, q: Array, row: int = 0) -> Array:
        """M(q)^-1, shape (n, n), of row ``row``'s mechanics (with a plant's reflected
        inertias; one run: row 0): Pinocchio's computeMinverse (its upper triangle,
        mirrored)."""
        mechanics, data = self._inertias[row]
        upper = np.array(
            pin.computeMinverse(
                mechanics.model, data, mechanics.joints.to_config(np.array(q, dtype=float))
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
            qdd, _ = resting(self.inverse_inertia(x[:n]), xd[n : 2 * n], self.side)
            xd[n : 2 * n] = qdd
            return xd
        rows = np.flatnonzero(self.side.any(axis=1))
        if self.focus is not None:
            rows = rows[rows == self.focus]
        for r in rows:
            Minv = self.inverse_inertia(x[r, :n], int(r))
            qdd, _ = resting(Minv, xd[r, n : 2 * n], self.side[r])
            xd[r, n : 2 * n] = qdd
        return xd

    def reaction(self, t: float, x: Array, u: Array, side: Array) -> Array:
        """The stops' reactions lambda, shape (n,), at one state x with command u and resting
        joints ``side`` (as recorded for that sample)."""
        if not side.any():
            return np.zeros(self.n)
        return resting(*self._free(t, x, u), side)[1]

    def leaving(self, t: float, x: Array, u: Array) -> list[int]:
        """The resting joints (of one run) that leave their stops at state x under command u:
        those the stops' complementarity problem gives no reaction and an acceleration away
        from their stop, indices (m,)."""
        side = self.side
        Minv, a0 = self._free(t, x, u)
        qdd, reaction = resting(Minv, a0, side)
        return [
            int(j) for j in np.flatnonzero((side != 0) & (reaction == 0.0) & (side * qdd < 0.0))
        ]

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


def _row_inertias(mechanics: list[Any]) -> list[tuple[Any, Any]]:
    """(mechanics, a Data of its own) per row, rows of one model sharing one Data."""
    datas: dict[int, Any] = {}
    out = []
    for m in mechanics:
        if id(m) not in datas:
            datas[id(m)] = m.create_data()
        out.append((m, datas[id(m)]))
    return out


def _check_radii(arm: Any, lower: Array) -> None:
    """Refuse a lower stop at or below 0 on a radius joint: the model ends at r = 0 (a
    radius must stay > 0), so the run would stop there before such a stop could act."""
    names = list(arm.joint_names)
    for name in arm.radius_joints:
        j = names.index(name)
        if np.isfinite(lower[j]) and not lower[j] > 0.0:
            raise refused(
                "lower",
                f"lower[{j}] > 0 or -inf",
                f"{lower[j]:g}",
                f"Limits.lower[{j}] = {lower[j]:g} is a stop of the radius {name!r}, which "
                "must stay > 0 (the model ends at r = 0): put the stop above 0, or give "
                "-inf for none",
            )
