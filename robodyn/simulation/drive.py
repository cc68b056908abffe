"""What a model kind supplies to a run: its drive.

A run integrates x = [q; qd; s] (s: the model's own states, k of them) under inputs u (n,).
Everything that differs between a bare arm and an actuated plant is here: how the inputs become
joint torques and how the extra states move (:meth:`Drive.forces`), which rigid part's forward
dynamics turns the torques into accelerations (:attr:`Drive.accelerating`), and the energy the
model stores beyond T + P. The one system (:mod:`robodyn.simulation.system`) does the rest.
A model hands out its drive by ``model.drive()``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]
_EMPTY = np.zeros(0)
_EMPTY.flags.writeable = False


class Drive:
    """A bare arm's drive: the inputs are the joint torques, no states of its own.

    Attributes:
        name: the model's name; n: joints; k: the model's own states (0 here).
        mechanics: the rigid part (a Manipulator: M, V, G, F, energies, stops' M^-1).
        accelerating: the Manipulator whose forward dynamics :meth:`forces` feeds (the
            mechanics; a linear plant's without the damping its matrix folds in).
        actuated: whether the inputs are actuator inputs (a plant) rather than joint torques.
        state_names: the names of the k states; input_names: of the n inputs.
    """

    actuated = False

    def __init__(self, arm: Manipulator) -> None:
        self.name, self.n, self.k = arm.name, arm.n, 0
        self.mechanics = self.accelerating = arm
        self.state_names: list[str] = []
        self.input_names = list(arm.joint_names)
        #: the inputs are the torques fed to ``accelerating`` (no call of :meth:`forces`)
        self.direct = True
        #: K (n + k, 2n + k) with [tau; sdot] = K [qd; s; u] where forces are linear, or None
        self.linear: Array | None = None

    def forces(self, qd: Array, s: Array, u: Array) -> tuple[Array, Array]:
        """(the torques fed to ``accelerating`` (n,), sdot (k,)) of one state; unchecked."""
        return u, _EMPTY

    def forces_rows(self, QD: Array, S: Array, U: Array) -> tuple[Array, Array]:
        """:meth:`forces` of rows: QD (B, n), S (B, k), U (B, n) -> (B, n), (B, k)."""
        return U, np.zeros((len(U), 0))

    def joint_torques(self, QD: Array, S: Array, U: Array) -> Array:
        """The torques applied at the joints at samples (N, n), (N, k), (N, n) -> (N, n) (the
        record's ``tau``; NaN where a failed run's samples hold NaN)."""
        return U

    def stored_energy(self, S: Array) -> Array:
        """Energy stored beyond the mechanics' T + P at samples S (N, k) -> (N,), [J]."""
        return np.zeros(len(S))

    def failure_hint(self) -> str:
        """What to try when a run of this model diverges ("" for none)."""
        return ""


class PlantDrive(Drive):
    """An actuated plant's drive (``rd.actuated``): s are the actuator states (currents,
    pressures), u the actuator inputs (volts, valve openings; torques at bare joints).

    Linear actuators without Coulomb friction take one matrix product per state: K gives
    [tau_a - damping qd; sdot] from [qd; s; u], the viscous damping folded in, and the forward
    dynamics is the mechanics' without it. Others ask each actuator.
    """

    actuated = True

    def __init__(self, plant: Plant) -> None:
        from robodyn.actuators.plant import plant_kernels

        mechanics = plant.mechanics
        self.model = plant
        self.name, self.n, self.k = plant.name, plant.n, plant.k
        self.mechanics = self.accelerating = mechanics
        self.state_names = list(plant.actuator_state_names)
        self.input_names = list(plant.input_names)
        self.direct = False
        self._plant = plant
        self._kernels = plant_kernels(plant)
        K = plant.linear_actuators()
        self._K: Array | None = None
        self.linear = None
        if K is not None and not mechanics.friction.any():
            n = self.n
            self._K = K.copy()
            self._K[:n, :n] -= np.diag(mechanics.damping)
            self._Kt = np.ascontiguousarray(self._K.T)
            self.linear = self._K
            self.accelerating = mechanics.with_joint_dynamics(damping=np.zeros(n))

    def forces(self, qd: Array, s: Array, u: Array) -> tuple[Array, Array]:
        if self._K is not None:
            out = self._K @ np.concatenate((qd, s, u))
            return out[: self.n], out[self.n :]
        return self._kernels.torques(qd, s, u), self._kernels.derivative(qd, s, u)

    def forces_rows(self, QD: Array, S: Array, U: Array) -> tuple[Array, Array]:
        n = self.n
        if self._K is not None:
            out = np.hstack((QD, S, U)) @ self._Kt
            return np.ascontiguousarray(out[:, :n]), out[:, n:]
        pairs = [self.forces(qd, s, u) for qd, s, u in zip(QD, S, U)]
        tau = np.array([p[0] for p in pairs]).reshape(len(U), n)
        return tau, np.array([p[1] for p in pairs]).reshape(len(U), self.k)

    def joint_torques(self, QD: Array, S: Array, U: Array) -> Array:
        return self._kernels.joint_torques_of(QD, S, U)

    def stored_energy(self, S: Array) -> Array:
        return np.asarray(self._kernels.energies(S), dtype=np.float64)

    def failure_hint(self) -> str:
        times = [a.electrical_time_constant() for a in self._plant.actuators if a is not None]
        constants = [c for c in times if c is not None]
        shortest = f"{min(constants):.3g} s here" if constants else "no motor has inductance"
        return f'; stiff electrics need dt well below L / R ({shortest}) or method="Radau"'
