"""The system protocol the integrators run on, and the arm as such a system.

A system has a state x of ``state_size`` entries and an input u of ``input_size`` entries and
answers ``xdot = derivative(t, x, u)``. After every step the integrator asks ``stop_reason(t, x)``
whether the state left the model; a finite state that has not is fine. An arm is the system
x = [q; qd], u = tau (plus an optional disturbance torque), xdot = [qd; FD(q, qd, tau + tau_d)];
actuated plants and stacked batches are further systems of the same protocol.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.actuators.plant import plant_kernels
from robodyn.checks import all_finite
from robodyn.manipulator import acceleration_kernel

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]
_concatenate = np.concatenate
Disturbance = Callable[[float], Any]  # t -> tau_d, shape (n,)


class System(Protocol):
    """What :mod:`robodyn.simulation.integrators` integrate.

    Attributes:
        name: for messages and progress bars.
        n: joint positions q, the first n entries of x (the joint velocities qd follow).
        state_size: entries of x.
        input_size: entries of u.
    """

    name: str
    n: int
    state_size: int
    input_size: int
    #: whether ``stop_reason`` can ever answer (False: the integrator need not ask)
    may_stop: bool

    def derivative(self, t: float, x: Array, u: Array) -> Array:
        """xdot, shape (state_size,), at time t [s]; non-finite where the model breaks down."""
        ...

    def stop_reason(self, t: float, x: Array) -> str | None:
        """Why the simulation must stop at the finite state x, or None to go on."""
        ...

    def failure(self, t: float, x: Array) -> str:
        """Why the state became non-finite just after (t, x): in words for the error."""
        ...


class ArmSystem:
    """An arm as a :class:`System`: x = [q; qd], shape (2n,), u = tau, shape (n,).

    It computes in a Data of its own, so simulations of one arm can run in several threads.
    A radius joint of the arm (``arm.radius_joints``) must stay > 0.

    Args:
        arm: the arm.
        disturbance: ``tau_d(t) -> (n,)`` added to the input, or None.
    """

    derivative: Callable[[float, Array, Array], Array]

    def __init__(self, arm: Manipulator, disturbance: Disturbance | None = None) -> None:
        self.arm = arm
        self.name = arm.name
        self.n = arm.n
        self.state_size = 2 * arm.n
        self.input_size = arm.n
        self.disturbance = disturbance
        self.acceleration = acceleration_kernel(arm)  # unchecked: x is the integrator's
        self._radius = [arm.joint_names.index(j) for j in arm.radius_joints]
        #: indices in q of the radius joints (which must stay > 0)
        self.radius_indices = tuple(self._radius)
        self.may_stop = bool(self._radius)
        #: ``derivative(t, x, u)`` -> xdot = [qd; FD(q, qd, u + tau_d(t))], shape (2n,): a
        #: closure over the arm's constants (a third less overhead per call than a method)
        self.derivative = self._derivative_function()

    def _derivative_function(self) -> Callable[[float, Array, Array], Array]:
        n, fd, push, concatenate = self.n, self.acceleration, self.disturbance, _concatenate
        if push is None:

            def derivative(t: float, x: Array, u: Array) -> Array:
                qd = x[n:]
                return concatenate((qd, fd(x[:n], qd, u)))

        else:

            def derivative(t: float, x: Array, u: Array) -> Array:
                qd = x[n:]
                return concatenate((qd, fd(x[:n], qd, u + push(t))))

        return derivative

    def stop_reason(self, t: float, x: Array) -> str | None:
        """A radius at or below 0, where the model ends; else None."""
        for i in self._radius:
            if not x[i] > 0.0:
                return (
                    f"{self.arm.joint_names[i]} reached 0, where the model ends "
                    "(a radius must stay > 0)"
                )
        return None

    def failure(self, t: float, x: Array) -> str:
        """ "M(q) is singular" if it is at x, else that the state diverged."""
        n = self.n
        if not all_finite(self.acceleration(x[:n].copy(), x[n : 2 * n].copy(), np.zeros(n))):
            return "M(q) is singular"
        return "the state diverged (NaN, infinity, or a step the integrator could not take)"

    def energy(self, X: Array) -> Array:
        """T + P at every row of X, shape (N, 2n) -> (N,), [J] (as ``arm.kinetic_energy +
        arm.potential_energy``; Pinocchio 4 counts the armature's rotor energy in T)."""
        n, model = self.n, self.arm.model
        data, energy, to_config = (
            self.arm.create_data(),
            pin.computeMechanicalEnergy,
            self.arm.joints.to_config,
        )
        Q, QD = X[:, :n], X[:, n:]
        return np.array([energy(model, data, to_config(q), qd) for q, qd in zip(Q, QD)])


class PlantSystem:
    """An actuated plant as a :class:`System`: x = [q; qd; z], shape (2n + k,), u the actuator
    inputs, shape (n,) (volts, valve openings, torques at bare joints).

    Args:
        plant: the plant (``rd.actuated``).
        disturbance: ``tau_d(t) -> (n,)`` added to the joint torques, or None.
    """

    derivative: Callable[[float, Array, Array], Array]

    def __init__(self, plant: Plant, disturbance: Disturbance | None = None) -> None:
        self.plant = plant
        self.arm = plant.equivalent
        self.name = plant.name
        self.n = plant.n
        self.state_size = plant.state_size
        self.input_size = plant.n
        self._mechanics = ArmSystem(plant.equivalent)
        self.radius_indices = self._mechanics.radius_indices
        self.may_stop = self._mechanics.may_stop
        #: ``derivative(t, x, u)`` -> xdot = [qd; FD(q, qd, tau_a + tau_d); zdot]
        self.derivative = self._fast(disturbance) or self._general(disturbance)

    def _general(self, push: Disturbance | None) -> Callable[[float, Array, Array], Array]:
        plant, n = self.plant, self.n
        fd = acceleration_kernel(plant.equivalent)
        unchecked = plant_kernels(plant)  # x and u are the integrator's
        torques, rates = unchecked.torques, unchecked.derivative

        def derivative(t: float, x: Array, u: Array) -> Array:
            qd, z = x[n : 2 * n], x[2 * n :]
            tau = torques(qd, z, u)
            if push is not None:
                tau = tau + push(t)
            return _concatenate((qd, fd(x[:n], qd, tau), rates(qd, z, u)))

        return derivative

    def _fast(self, push: Disturbance | None) -> Callable[[float, Array, Array], Array] | None:
        """Linear actuators and viscous friction only: one matrix K gives [tau_a - damping qd;
        zdot] from [qd; z; u], and Pinocchio's ABA (with the reflected inertias) the rest."""
        plant, n = self.plant, self.n
        K = plant.linear_actuators()
        mechanics = plant.equivalent
        if K is None or push is not None or mechanics.friction.any():
            return None
        K = K.copy()
        K[:n, :n] -= np.diag(mechanics.damping)  # the viscous friction, folded in
        fd = acceleration_kernel(plant.inviscid)
        matmul = np.matmul

        def derivative(t: float, x: Array, u: Array) -> Array:
            out = matmul(K, _concatenate((x[n:], u)))  # x[n:] = [qd; z]
            qd = x[n : 2 * n]
            return _concatenate((qd, fd(x[:n], qd, out[:n]), out[n:]))

        return derivative

    def stop_reason(self, t: float, x: Array) -> str | None:
        """A radius at or below 0 (as for the bare arm); else None."""
        return self._mechanics.stop_reason(t, x)

    def failure(self, t: float, x: Array) -> str:
        reason = self._mechanics.failure(t, x[: 2 * self.n])
        if reason == "M(q) is singular":
            return reason
        return (
            "the state diverged (NaN, infinity, or a step the integrator could not take); "
            f"stiff electrics need dt well below L / R ({self._shortest_time_constant()}) "
            'or method="Radau"'
        )

    def _shortest_time_constant(self) -> str:
        times = [a.electrical_time_constant() for a in self.plant.actuators if a is not None]
        constants = [c for c in times if c is not None]
        return f"{min(constants):.3g} s here" if constants else "no motor has inductance"

    def energy(self, X: Array) -> Array:
        """The plant's energy at every row of X, shape (N, 2n + k) -> (N,), [J]."""
        n, plant = self.n, self.plant
        Z = X[:, 2 * n :]
        stored = plant_kernels(plant).energies(Z)
        return np.asarray(self._mechanics.energy(X[:, : 2 * n]) + stored, dtype=np.float64)


def _one_row_fast(
    rows: Callable[[float, Array, Array], Array],
    one: ArmSystem | PlantSystem,
    push: Disturbance | None,
) -> Callable[[float, Array, Array], Array]:
    """``rows`` with a batch of one run stepped by the single run's derivative (the stacked
    calls' fixed costs made B = 1 seven times slower per step than one run): for an arm with any
    disturbance (it adds to the input), for a plant without one."""
    single = one.derivative  # the system of one run, made without a disturbance
    n = one.n
    if push is not None and getattr(one, "plant", None) is not None:
        return rows
    if push is None:

        def derivative(t: float, X: Array, U: Array) -> Array:
            if len(X) == 1:
                return single(t, X[0], U[0])[None, :]
            return rows(t, X, U)

        return derivative

    def pushed(t: float, X: Array, U: Array) -> Array:
        if len(X) == 1:
            return single(t, X[0], U[0] + np.reshape(push(t), -1)[:n])[None, :]
        return rows(t, X, U)

    return pushed


class Rows:
    """B runs of a system stepped together: states (B, state_size), inputs (B, input_size).

    The arm's forward dynamics of all rows is one ``abaInParallel`` (robodyn.stacked); a
    plant's linear actuators are one matrix product, others go row by row. A row whose
    derivative is not finite (a singular M) yields non-finite rows, for the batch to stop.

    Args:
        one: the system of one run (:class:`ArmSystem` or :class:`PlantSystem`).
        disturbance: ``tau_d(t) -> (n,) or (B, n)`` added to the joint torques, or None.
    """

    derivative: Callable[[float, Array, Array], Array]

    def __init__(self, one: ArmSystem | PlantSystem, disturbance: Disturbance | None) -> None:
        self.one = one
        self.name, self.n = one.name, one.n
        self.state_size, self.input_size = one.state_size, one.input_size
        self.radius = list(one.radius_indices)
        self.may_stop = one.may_stop
        self.derivative = _one_row_fast(self._stacked(one, disturbance), one, disturbance)

    @staticmethod
    def _stacked(
        one: ArmSystem | PlantSystem, disturbance: Disturbance | None
    ) -> Callable[[float, Array, Array], Array]:
        """The derivative of stacked rows (B, state_size)."""
        from robodyn import stacked

        n, push, arm = one.n, disturbance, one.arm
        accelerations, contiguous, hstack = stacked.accelerations, np.ascontiguousarray, np.hstack
        plant = getattr(one, "plant", None)
        if plant is None:

            def derivative(t: float, X: Array, U: Array) -> Array:
                QD = contiguous(X[:, n:])
                tau = U if push is None else U + push(t)
                return hstack((QD, accelerations(arm, contiguous(X[:, :n]), QD, tau)))

            return derivative
        K = plant.linear_actuators()
        if K is not None and not plant.equivalent.friction.any():
            # as PlantSystem's fast path: the viscous friction folded into K, the inviscid ABA
            folded = K.copy()
            folded[:n, :n] -= np.diag(plant.equivalent.damping)
            Kt = np.ascontiguousarray(folded.T)
            inviscid = plant.inviscid

            def linear_plant(t: float, X: Array, U: Array) -> Array:
                out = hstack((X[:, n:], U)) @ Kt  # [tau_a - damping qd, zdot] per row
                QD = contiguous(X[:, n : 2 * n])
                tau = out[:, :n] if push is None else out[:, :n] + push(t)
                QDD = accelerations(inviscid, contiguous(X[:, :n]), QD, contiguous(tau))
                return hstack((QD, QDD, out[:, n:]))

            return linear_plant
        unchecked = plant_kernels(plant)  # x and u are the integrator's
        torques, rates = unchecked.torques, unchecked.derivative

        def actuators(X: Array, U: Array) -> tuple[Array, Array]:
            if K is not None:
                out = hstack((X[:, n:], U)) @ K.T
                return out[:, :n], out[:, n:]
            rows = [
                (torques(x[n : 2 * n], x[2 * n :], u), rates(x[n : 2 * n], x[2 * n :], u))
                for x, u in zip(X, U)
            ]
            return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])

        def plant_derivative(t: float, X: Array, U: Array) -> Array:
            QD = contiguous(X[:, n : 2 * n])
            tau, Zd = actuators(X, U)
            if push is not None:
                tau = tau + push(t)
            QDD = accelerations(arm, contiguous(X[:, :n]), QD, contiguous(tau))
            return hstack((QD, QDD, Zd.reshape(len(X), -1)))

        return plant_derivative

    def outside(self, X: Array) -> Any:
        """Rows whose state left the model (a radius at or below 0), shape (B,) bool."""
        if not self.radius:
            return np.zeros(len(X), dtype=bool)
        return np.asarray(~(X[:, self.radius] > 0.0).all(axis=1))

    def stop_reason(self, t: float, x: Array) -> str | None:
        """Why run x (one row) must stop, or None."""
        return self.one.stop_reason(t, x)

    def failure(self, t: float, x: Array) -> str:
        """Why run x (one row) became non-finite."""
        return self.one.failure(t, x)

    def energy(self, S: Array) -> Array:
        """The energy of every sample of every run, (B, N, state_size) -> (B, N), [J]."""
        return np.array([self.one.energy(run) for run in S]).reshape(S.shape[:2])
