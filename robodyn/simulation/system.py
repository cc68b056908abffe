"""The system protocol the integrators run on, and the one system every run uses.

A system has a state x of ``state_size`` entries and an input u of ``input_size`` entries and
answers ``xdot = derivative(t, x, u)``; after every step the integrator asks
``stop_reason(t, x)`` whether the state left the model. :class:`DrivenSystem` is that system for
any model kind (its :class:`~robodyn.simulation.drive.Drive`): x = [q; qd; s], u the model's
inputs, xdot = [qd; FD(q, qd, tau + tau_d); sdot]; :class:`ClosedLoop` appends a controller's
own state. One run takes x of shape (state_size,); a batch of B runs takes rows (B,
state_size) (their forward dynamics one ``abaInParallel``); a batch of one steps as one run.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.checks import all_finite
from robodyn.manipulator import acceleration_kernel

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator
    from robodyn.simulation.drive import Drive

Array = NDArray[np.float64]
_concatenate = np.concatenate
Disturbance = Callable[[float], Any]  # t -> tau_d, shape (n,) (or (B, n) for a batch)


class System(Protocol):
    """What :mod:`robodyn.simulation.integrators` integrate (x: one state (state_size,), or
    rows (B, state_size) where ``rows`` is B).

    Attributes:
        name: for messages and progress bars.
        n: joint positions q, the first n entries of x (the joint velocities qd follow).
        state_size: entries of x; input_size: entries of u.
        plant_size: entries of x that are the model's (2n + k; a controller's state follows).
        controller_states: entries of x after plant_size (a controller's state z).
        rows: B for a batch, None for one run.
        may_stop: whether ``stop_reason`` can ever answer (False: the integrator need not ask).
        mechanics: the rigid part (a Manipulator); actuated: whether u drives actuators.
    """

    name: str
    n: int
    state_size: int
    input_size: int
    plant_size: int
    rows: int | None
    may_stop: bool
    actuated: bool

    @property
    def mechanics(self) -> Manipulator: ...

    def derivative(self, t: float, x: Array, u: Array) -> Array:
        """xdot, shape of x, at time t [s]; non-finite where the model breaks down."""
        ...

    def stop_reason(self, t: float, x: Array) -> str | None:
        """Why the simulation must stop at the finite state x (one run), or None to go on."""
        ...

    def failure(self, t: float, x: Array) -> str:
        """Why the state became non-finite just after (t, x) (one run): in words."""
        ...

    def outside(self, X: Array) -> Array:
        """Rows (B, state_size) whose state left the model, shape (B,) bool."""
        ...

    def energy(self, X: Array) -> Array:
        """The model's stored energy at samples X (N, >= plant_size) -> (N,), [J]."""
        ...


class DrivenSystem:
    """The one system of a run (see the module): a model's drive, an optional disturbance,
    and one run (``rows=None``) or B rows.

    It computes in Datas of its own, so runs of one arm can go in several threads. A radius
    joint of the arm (``arm.radius_joints``) must stay > 0.

    Args:
        drive: the model's drive (``model.drive()``).
        disturbance: ``tau_d(t) -> (n,)`` (a batch: (n,) or (B, n)) added to the joint
            torques, or None.
        rows: B for a batch, None for one run.
        variants: one drive per row (B models of one structure: payloads, inertias, joint
            dynamics differing), or None: every row is ``drive``'s model.
    """

    derivative: Callable[[float, Array, Array], Array]

    def __init__(
        self,
        drive: Drive,
        disturbance: Disturbance | None = None,
        rows: int | None = None,
        variants: list[Drive] | None = None,
    ) -> None:
        self.drive = drive
        #: the drive of each row (all ``drive`` when the rows share one model)
        self.drives = variants if variants is not None else [drive] * (rows or 1)
        self.name, self.n, n = drive.name, drive.n, drive.n
        self.mechanics = drive.mechanics
        self.actuated = drive.actuated
        self.plant_size = 2 * n + drive.k
        self.controller_states = 0
        self.state_size = self.plant_size
        self.input_size = n
        self.rows = rows
        self.disturbance = disturbance
        radius = [drive.mechanics.joint_names.index(j) for j in drive.mechanics.radius_joints]
        #: indices in q of the radius joints (which must stay > 0)
        self.radius_indices = tuple(radius)
        self.may_stop = bool(radius)
        self._fd = acceleration_kernel(drive.accelerating)  # unchecked: x is the integrator's
        single = self._single()
        #: ``derivative(t, x, u)`` -> xdot (a closure over the constants: a third less overhead
        #: per call than a method)
        if rows is None:
            self.derivative = single
        elif variants is not None and rows > 1:
            self.derivative = self._variants()
        else:
            self.derivative = self._rows(single)

    def _single(self) -> Callable[[float, Array, Array], Array]:
        """The derivative of one state (state_size,)."""
        n, n2, S = self.n, 2 * self.n, self.plant_size
        fd, push, concatenate = self._fd, self.disturbance, _concatenate
        drive = self.drive
        forces = drive.forces
        if drive.direct:  # a bare arm: the input is the torque
            if push is None:

                def derivative(t: float, x: Array, u: Array) -> Array:
                    qd = x[n:]
                    return concatenate((qd, fd(x[:n], qd, u)))

                return derivative

            def pushed(t: float, x: Array, u: Array) -> Array:
                qd = x[n:]
                return concatenate((qd, fd(x[:n], qd, u + push(t))))

            return pushed
        K, matmul = drive.linear, np.matmul
        if K is not None:  # linear actuators: one matrix product gives [tau; sdot]

            def linear(t: float, x: Array, u: Array) -> Array:
                out = matmul(K, concatenate((x[n:], u)))  # x[n:] = [qd; s]
                qd, tau = x[n:n2], out[:n]
                if push is not None:
                    tau = tau + push(t)
                return concatenate((qd, fd(x[:n], qd, tau), out[n:]))

            return linear

        def general(t: float, x: Array, u: Array) -> Array:
            qd = x[n:n2]
            tau, sd = forces(qd, x[n2:S], u)
            if push is not None:
                tau = tau + push(t)
            return concatenate((qd, fd(x[:n], qd, tau), sd))

        return general

    def _rows(
        self, single: Callable[[float, Array, Array], Array]
    ) -> Callable[[float, Array, Array], Array]:
        """The derivative of rows (B, state_size); a batch of one is stepped as one run."""
        from robodyn import stacked

        if self.rows == 1:
            one = single if self.disturbance is None else self.row(0).derivative

            def one_row(t: float, X: Array, U: Array) -> Array:
                return one(t, X[0], U[0])[None, :]

            return one_row
        n, n2, S = self.n, 2 * self.n, self.plant_size
        push, contiguous, hstack = self.disturbance, np.ascontiguousarray, np.hstack
        accelerating, forces_rows = self.drive.accelerating, self.drive.forces_rows
        accelerations, direct = stacked.accelerations, self.drive.direct

        def derivative(t: float, X: Array, U: Array) -> Array:
            QD = contiguous(X[:, n:n2])
            if direct:
                TAU, SD = U, X[:, n2:n2]
            else:
                TAU, SD = forces_rows(QD, X[:, n2:S], U)
            if push is not None:
                TAU = TAU + push(t)
            QDD = accelerations(accelerating, contiguous(X[:, :n]), QD, contiguous(TAU))
            return hstack((QD, QDD, SD))

        return derivative

    def _variants(self) -> Callable[[float, Array, Array], Array]:
        """The derivative of rows of distinct models of one structure: row by row, each
        through its own model's forward dynamics (Pinocchio's pools hold one model per thread,
        not per row)."""
        n, n2, S, B = self.n, 2 * self.n, self.plant_size, self.rows or 1
        push, drives = self.disturbance, self.drives
        kernels = [acceleration_kernel(d.accelerating) for d in drives]
        forces = [d.forces for d in drives]
        direct = self.drive.direct

        def derivative(t: float, X: Array, U: Array) -> Array:
            out = np.empty_like(X)
            out[:, :n] = X[:, n:n2]
            P = None if push is None else np.broadcast_to(push(t), (B, n))
            for b in range(B):
                qd = X[b, n:n2]
                if direct:
                    tau = U[b] if P is None else U[b] + P[b]
                else:
                    tau, out[b, n2:S] = forces[b](qd, X[b, n2:S], U[b])
                    tau = tau if P is None else tau + P[b]
                out[b, n:n2] = kernels[b](X[b, :n], qd, tau)
            return out

        return derivative

    def row(self, b: int) -> DrivenSystem:
        """Run b of a batch as a system of one run (its own model and disturbance row)."""
        push = self.disturbance
        B, n = self.rows or 1, self.n
        own = None if push is None else (lambda t: np.broadcast_to(push(t), (B, n))[b])
        return DrivenSystem(self.drives[b], own, None)

    def stop_reason(self, t: float, x: Array) -> str | None:
        """A radius at or below 0, where the model ends; else None."""
        for i in self.radius_indices:
            if not x[i] > 0.0:
                return (
                    f"{self.mechanics.joint_names[i]} reached 0, where the model ends "
                    "(a radius must stay > 0)"
                )
        return None

    def outside(self, X: Array) -> Array:
        """Rows whose state left the model (a radius at or below 0), shape (B,) bool."""
        if not self.radius_indices:
            return np.zeros(len(X), dtype=bool)
        return np.asarray(~(X[:, list(self.radius_indices)] > 0.0).all(axis=1))

    def failure(self, t: float, x: Array) -> str:
        """ "M(q) is singular" if it is at x, else that the state diverged."""
        n = self.n
        fd = acceleration_kernel(self.mechanics)
        if not all_finite(fd(x[:n].copy(), x[n : 2 * n].copy(), np.zeros(n))):
            return "M(q) is singular"
        return (
            "the state diverged (NaN, infinity, or a step the integrator could not take)"
            + self.drive.failure_hint()
        )

    def energy(self, X: Array) -> Array:
        """T + P of the mechanics (Pinocchio 4 counts the armature's rotor energy in T) plus
        the model's stored energy at every row of X (N, >= plant_size) -> (N,), [J]."""
        n, S, mechanics = self.n, self.plant_size, self.mechanics
        data, energy, to_config = (
            mechanics.create_data(),
            pin.computeMechanicalEnergy,
            mechanics.joints.to_config,
        )
        X = np.asarray(X)
        Q, QD = X[:, :n], X[:, n : 2 * n]
        mechanical = np.array(
            [energy(mechanics.model, data, to_config(q), qd) for q, qd in zip(Q, QD)]
        )
        return np.asarray(mechanical + self.drive.stored_energy(X[:, 2 * n : S]))


class ArmSystem(DrivenSystem):
    """A bare arm as a :class:`System` of one run: x = [q; qd], shape (2n,), u = tau (n,).

    Args:
        arm: the arm.
        disturbance: ``tau_d(t) -> (n,)`` added to the input, or None.
    """

    def __init__(self, arm: Manipulator, disturbance: Disturbance | None = None) -> None:
        from robodyn.simulation.drive import Drive

        super().__init__(Drive(arm), disturbance)
        self.arm = arm


class ClosedLoop:
    """A system with a controller's state appended: x = [x_model; z], u = [u_model; zdot].

    Attributes:
        system: the model's system; controller_states: entries k of z.
    """

    def __init__(self, system: Any, k: int) -> None:
        self.system = system
        self.name, self.n, self.rows = system.name, system.n, system.rows
        self.mechanics, self.actuated = system.mechanics, system.actuated
        self.may_stop, self.plant_size = system.may_stop, system.plant_size
        self.controller_states = k
        self.state_size = system.state_size + k
        self.input_size = system.input_size + k
        S, m, f = system.state_size, system.input_size, system.derivative
        concatenate = np.concatenate

        def one(t: float, x: Array, u: Array) -> Array:
            return concatenate((f(t, x[:S], u[:m]), u[m:]))

        def rows(t: float, X: Array, U: Array) -> Array:
            return concatenate((f(t, X[:, :S], U[:, :m]), U[:, m:]), axis=1)

        self.derivative = one if system.rows is None else rows

    def stop_reason(self, t: float, x: Array) -> str | None:
        return self.system.stop_reason(t, x[: self.plant_size])  # type: ignore[no-any-return]

    def failure(self, t: float, x: Array) -> str:
        return self.system.failure(t, x[: self.plant_size])  # type: ignore[no-any-return]

    def outside(self, X: Array) -> Array:
        return self.system.outside(X)  # type: ignore[no-any-return]

    def energy(self, X: Array) -> Array:
        return self.system.energy(X)  # type: ignore[no-any-return]
