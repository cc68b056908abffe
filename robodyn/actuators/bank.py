"""The actuators of a plant's joints taken together: :class:`ActuatorBank`.

A bank knows where each actuator's states sit in the plant's state vector z (k entries, in
joint order), what its actuators add to the mechanical part (reflected inertia, damping) and
their equations at all n joints at once. Its methods are unchecked: they take float64 arrays
qd (n,), z (k,), u (n,) (or blocks of samples) of the right shapes, and return NaN where an
actuator's model breaks down. :class:`~robodyn.actuators.plant.Plant` checks around them, and
the simulation steps through them (``plant_kernels``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from robodyn.actuators.base import Actuator, Kernels, actuator_kernels, checked_holding

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
#: an actuator equation at all joints, f(qd (n,), z (k,), u (n,)) -> (m,)
Equation = Callable[[Vector, Vector, Vector], Vector]


class ActuatorBank:
    """The actuators of n joints (None: a bare joint, whose input is its torque).

    Attributes:
        actuators: one entry per joint; joint_names; n: joints; k: actuator states.
        input_names, state_names: ``"<joint>.<input_name>"`` (``".tau"`` at bare joints) and
            ``"<joint>.<state>"`` per actuator state, in joint order.
        slices: per joint, the slice of z holding its actuator's states (empty for none).
        reflected, damping: the inertia and viscous damping the actuators add, shapes (n,).
        energy_weights: w, shape (k,), with stored energy sum(w z^2) / 2 when every actuator
            declares such a form, else None.
        driven: per joint with an actuator: (index, actuator, its kernels, its slice).
    """

    def __init__(self, joint_names: Sequence[str], actuators: Sequence[Actuator | None]) -> None:
        self.actuators = tuple(actuators)
        self.n = len(self.actuators)
        self.joint_names = list(joint_names)
        pairs = list(zip(joint_names, self.actuators))
        self.input_names = [f"{j}.{a.input_name if a else 'tau'}" for j, a in pairs]
        self.state_names: list[str] = []
        self.slices: list[slice] = []
        for joint, a in pairs:
            start = len(self.state_names)
            self.state_names += [f"{joint}.{s}" for s in (a.state_names if a else ())]
            self.slices.append(slice(start, len(self.state_names)))
        self.k = len(self.state_names)
        self.reflected = np.array([float(a.reflected_inertia) if a else 0.0 for a in actuators])
        self.damping = np.array([float(a.damping) if a else 0.0 for a in actuators])
        self.driven: list[tuple[int, Actuator, Kernels, slice]] = [
            (j, a, actuator_kernels(a), s)
            for j, (a, s) in enumerate(zip(self.actuators, self.slices))
            if a is not None
        ]
        self.bare = [j for j, a in enumerate(self.actuators) if a is None]
        self.energy_weights: Vector | None = np.zeros(self.k)
        for _, a, _, s in self.driven:
            if a.energy_weights is None:
                self.energy_weights = None
                break
            self.energy_weights[s] = np.asarray(a.energy_weights, dtype=np.float64)
        # Linear actuators: tau_a and zdot are matrices times (qd, z, u), taken once from the
        # actuators' own equations (the simulation's fast path).
        self.linear: tuple[Matrix, ...] | None = None
        if all(a.is_linear for _, a, _, _ in self.driven):
            zeros = (np.zeros(self.n), np.zeros(self.k), np.zeros(self.n))
            torque = self.jacobians(self._each_torque, *zeros)
            rate = self.jacobians(self._each_derivative, *zeros)
            self.linear = (*torque, *rate)

    # --- the equations ---------------------------------------------------------------------

    def torques(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        """tau_a (n,): what the actuators add to the mechanical part (their damping included,
        which the plant puts in F); the input itself at bare joints."""
        if self.linear is not None:
            T_qd, T_z, T_u = self.linear[:3]
            return np.asarray(T_qd @ qd + T_z @ z + T_u @ u, dtype=np.float64)
        return self._each_torque(qd, z, u)

    def derivative(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        """zdot (k,)."""
        if self.linear is not None:
            D_qd, D_z, D_u = self.linear[3:]
            return np.asarray(D_qd @ qd + D_z @ z + D_u @ u, dtype=np.float64)
        return self._each_derivative(qd, z, u)

    def joint_torques_of(self, QD: Matrix, Z: Matrix, U: Matrix) -> Matrix:
        """The torques applied at the joints (tau_a less the actuators' damping) at samples
        QD (N, n), Z (N, k), U (N, n) -> (N, n)."""
        K = self.matrix()
        if K is None:
            tau = [self.torques(*sample) for sample in zip(QD, Z, U)]
            applied: NDArray[np.float64] = np.array(tau).reshape(QD.shape) - self.damping * QD
            return applied
        tau = np.hstack([QD, Z, U]) @ K[: self.n].T
        return np.asarray(tau - self.damping * QD, dtype=np.float64)

    def energies(self, Z: Matrix) -> Vector:
        """The energy the actuators store at samples Z (N, k) -> (N,), [J] (one product when
        every actuator declares ``energy_weights``)."""
        if self.energy_weights is not None:
            return np.asarray(0.5 * (Z * Z) @ self.energy_weights, dtype=np.float64)
        stored = np.zeros(len(Z))
        for _, _, unchecked, s in self.driven:
            if s.stop > s.start:
                stored += [float(unchecked.stored_energy(z[s].copy())) for z in Z]
        return stored

    def matrix(self) -> Matrix | None:
        """K, shape (n + k, 2n + k), with [tau_a; zdot] = K [qd; z; u] when every actuator is
        linear, else None."""
        if self.linear is None:
            return None
        T_qd, T_z, T_u, D_qd, D_z, D_u = self.linear
        return np.block([[T_qd, T_z, T_u], [D_qd, D_z, D_u]])

    def jacobians(
        self, f: Equation, qd: Vector, z: Vector, u: Vector
    ) -> tuple[Matrix, Matrix, Matrix]:
        """df/dqd, df/dz, df/du of an actuator equation at (qd, z, u), by central differences
        (exact to rounding for linear actuators)."""
        size = len(f(qd, z, u))
        columns = []
        for index, point in enumerate((qd, z, u)):
            block = []
            for i, e in enumerate(np.eye(len(point))):
                h = 1e-3 * (1.0 + abs(point[i]))  # relative: pressures are ~1e6 Pa
                up, down = [qd, z, u], [qd, z, u]
                up[index], down[index] = point + h * e, point - h * e
                block.append((f(*up) - f(*down)) / (2 * h))
            columns.append(np.array(block).T.reshape(size, len(point)))
        return columns[0], columns[1], columns[2]

    def _each_torque(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        tau = np.array(u, dtype=np.float64)
        for j, _, unchecked, s in self.driven:
            rate = float(qd[j])
            tau[j] = unchecked.torque(rate, z[s].copy(), float(u[j])) + self.damping[j] * rate
        return tau

    def _each_derivative(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        zdot = np.empty(self.k)
        for j, _, unchecked, s in self.driven:
            if s.stop > s.start:
                zdot[s] = unchecked.derivative(float(qd[j]), z[s].copy(), float(u[j]))
        return zdot

    # --- what users ask of the actuators -------------------------------------------------------

    def powers(self, qd: Vector, z: Vector, u: Vector) -> tuple[float, float]:
        """(power the supplies deliver, power the actuators dissipate) [W] at one sample: each
        actuator's ``input_power`` and ``power_loss``, and tau qd at bare joints."""
        bare = self.bare
        delivered, lost = float(u[bare] @ qd[bare]), 0.0
        for j, _, unchecked, s in self.driven:
            rate, state, v = float(qd[j]), z[s].copy(), float(u[j])
            delivered += float(unchecked.input_power(rate, state, v))
            lost += float(unchecked.power_loss(rate, state, v))
        return delivered, lost

    def currents(self, QD: Matrix, Z: Matrix, U: Matrix) -> tuple[list[str], Matrix]:
        """(names ``"<joint>.i"``, currents (N, motors) [A]) of the actuators that have an
        armature current (``Actuator.current`` not None), at samples QD, Z, U."""
        zeros, names, columns = np.zeros(self.k), [], []
        for j, _, unchecked, s in self.driven:
            if unchecked.current(0.0, zeros[s].copy(), 0.0) is None:
                continue
            names.append(f"{self.joint_names[j]}.i")
            current = [
                unchecked.current(float(qd[j]), z[s].copy(), float(u[j]))
                for qd, z, u in zip(QD, Z, U)
            ]
            columns.append([math.nan if i is None else float(i) for i in current])
        return names, np.array(columns, dtype=np.float64).T.reshape(len(QD), len(names))

    def holding(self, G: Vector) -> tuple[Vector, Vector]:
        """(z (k,), u (n,)) holding the joint torques G (n,) at rest: each actuator's checked
        ``holding``, the torque itself at bare joints (maybe not finite: the caller says so)."""
        z, u = np.zeros(self.k), np.array(G, dtype=np.float64)
        for j, a, _, s in self.driven:
            z[s], u[j] = checked_holding(a, float(G[j]))
        return z, u
