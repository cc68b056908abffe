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

from robodyn.checks import all_finite

if TYPE_CHECKING:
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
        self.acceleration = arm.acceleration_function()
        self._radius = [arm.joint_names.index(j) for j in arm.radius_joints]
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
        if not all_finite(self.acceleration(x[:n].copy(), x[n:].copy(), np.zeros(n))):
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
