"""An arm with its actuators: :class:`Plant` and :func:`actuated` (the book's section 2.6).

The plant's mechanical part is the arm with each motor's reflected rotor inertia gear^2 Jm on
its joint and the actuators' damping added to the joint's: gear^2 Bm for every motor, and the
back-EMF damping gear^2 Km Kb / R for motors without inductance (whose current follows the
voltage). In those terms

    plant.M(q) qdd + V + plant.F(qd) + G = tau_a,

where tau_a is what the actuators add: (gear Km / R) v for a motor with L = 0, gear Km i for
one with inductance (i a state), area p for a hydraulic cylinder (p a state), the torque
itself for a joint without actuator. With only L = 0 motors and bare joints this is the
Lagrange-Euler form with the voltage as input, ``tau_a = input_matrix @ v``, and every
property of Table 2.3-1 still holds (``rd.check_properties(plant)``).

The state is x = [q; qd; z] with z the actuator states in joint order
(``actuator_state_names``: ``"theta1.i"`` [A], ``"h.p"`` [Pa], ``"h.valve"``), the input u has
one entry per joint (``input_names``: volts ``".v"``, valve openings ``".u"``, torques ``".tau"``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.actuators.dc_motor import DCMotor
from robodyn.actuators.hydraulic import Hydraulic
from robodyn.checks import check_arm, checked_vector
from robodyn.errors import InputError, RobodynError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator
    from robodyn.taskspace import TaskSpace

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Actuator = DCMotor | Hydraulic
_UNITS = {"i": "A", "p": "Pa", "valve": "1"}


def _limited(actuator: Actuator | None) -> bool:
    """True for an actuator with a saturation (not linear)."""
    if isinstance(actuator, DCMotor):
        return actuator.voltage_limit is not None or actuator.current_limit is not None
    return isinstance(actuator, Hydraulic) and actuator.opening_limit is not None


def actuated(arm: Manipulator, actuators: Sequence[Actuator | None]) -> Plant:
    """The plant of ``arm`` driven by ``actuators``: one entry per joint, in joint order
    (a DCMotor, a Hydraulic, or None for a joint that takes its torque directly).

    Raises:
        InputError: not an arm, a list of the wrong length, or an entry that is no actuator.
    """
    return Plant(arm, actuators)


class Plant:
    """An arm with actuators (see the module). Its dynamics methods are the Manipulator's, in
    joint-torque terms of the mechanical part; :meth:`dynamics` is the whole state equation.

    Attributes:
        arm: the bare arm.
        equivalent: the mechanical part as a Manipulator (reflected inertias, actuator damping).
        actuators: one entry per joint (None: a bare joint).
        n: joints; k: actuator states; state_size: 2 n + k; input_size: n.
        input_names, actuator_state_names: as in the module.
    """

    def __init__(self, arm: Manipulator, actuators: Sequence[Actuator | None]) -> None:
        check_arm(arm, "actuated")
        entries = list(actuators) if isinstance(actuators, (list, tuple)) else None
        if entries is None or len(entries) != arm.n:
            raise InputError(
                f"actuators must be a list of {arm.n} entries, one per joint of {arm.name} "
                f"({', '.join(arm.joint_names)}), each a DCMotor, a Hydraulic or None; got "
                f"{actuators!r:.80}",
                argument="actuators",
                expected=f"list of {arm.n}",
                got=repr(actuators)[:80],
            )
        for joint, entry in zip(arm.joint_names, entries):
            if entry is not None and not isinstance(entry, (DCMotor, Hydraulic)):
                raise InputError(
                    f"the actuator of joint {joint} must be an rd.actuators.DCMotor, "
                    f"rd.actuators.Hydraulic or None, got {type(entry).__name__}",
                    argument="actuators",
                    expected="DCMotor | Hydraulic | None",
                    got=type(entry).__name__,
                )
        self.arm = arm
        self.actuators: tuple[Actuator | None, ...] = tuple(entries)
        self.n = arm.n
        self.name = arm.name
        reflected = np.array([a.reflected_inertia if a else 0.0 for a in entries])
        self._actuator_damping = np.array([a.damping if a else 0.0 for a in entries])
        self.equivalent = arm.with_joint_dynamics(
            armature=arm.armature + reflected, damping=arm.damping + self._actuator_damping
        )
        self.input_names = [
            f"{joint}.{a.input_name if a else 'tau'}" for joint, a in zip(arm.joint_names, entries)
        ]
        self.actuator_state_names: list[str] = []
        self._slices: list[slice] = []
        for joint, a in zip(arm.joint_names, entries):
            start = len(self.actuator_state_names)
            self.actuator_state_names += [f"{joint}.{s}" for s in (a.state_names if a else ())]
            self._slices.append(slice(start, len(self.actuator_state_names)))
        self.k = len(self.actuator_state_names)
        self.state_size = 2 * self.n + self.k
        self.input_size = self.n
        # Without limits every actuator is linear: tau_a and zdot are matrices times (qd, z, u),
        # taken once from the actuators' own equations (the simulation's fast path).
        self._linear: tuple[Matrix, ...] | None = None
        if not any(_limited(a) for a in entries):
            zeros = (np.zeros(self.n), np.zeros(self.k), np.zeros(self.n))
            torque = self._actuator_jacobians(self._actuator_torques, *zeros)
            rate = self._actuator_jacobians(self._actuator_derivative, *zeros)
            self._linear = (*torque, *rate)
        #: stored energy = sum(energy_weights * z^2) / 2: L per current, C per pressure, 0 valves
        self.energy_weights = np.zeros(self.k)
        for a, sl in zip(entries, self._slices):
            if isinstance(a, DCMotor) and a.L > 0:
                self.energy_weights[sl] = a.L
            elif isinstance(a, Hydraulic):
                self.energy_weights[sl.start] = a.capacitance
        self._frictionless: Manipulator | None = None

    # --- the mechanical part (the Manipulator's interface) -------------------------------------

    @property
    def joint_names(self) -> list[str]:
        return self.arm.joint_names

    @property
    def joint_types(self) -> list[str]:
        return self.arm.joint_types

    @property
    def position_limits(self) -> tuple[Vector, Vector]:
        return self.arm.position_limits

    @property
    def radius_joints(self) -> list[str]:
        return self.arm.radius_joints

    @property
    def damping(self) -> Vector:
        """The joints' viscous friction with the actuators' damping, shape (n,)."""
        return self.equivalent.damping

    @property
    def friction(self) -> Vector:
        return self.equivalent.friction

    @property
    def joints(self) -> Any:
        return self.equivalent.joints

    def M(self, q: ArrayLike) -> Matrix:
        """M(q) + diag(gear^2 Jm), shape (n, n)."""
        return self.equivalent.M(q)

    def V(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        return self.equivalent.V(q, qd)

    def C(self, q: ArrayLike, qd: ArrayLike) -> Matrix:
        return self.equivalent.C(q, qd)

    def G(self, q: ArrayLike) -> Vector:
        return self.equivalent.G(q)

    def F(self, qd: ArrayLike) -> Vector:
        """The arm's friction plus gear^2 Bm qd, plus gear^2 Km Kb / R qd for L = 0 motors."""
        return self.equivalent.F(qd)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector:
        """tau_a = plant.M qdd + V + plant.F + G, shape (n,): what the actuators must add."""
        return self.equivalent.inverse_dynamics(q, qd, qdd)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
        """qdd of the mechanical part under actuator torques tau_a, shape (n,)."""
        return self.equivalent.forward_dynamics(q, qd, tau)

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """The arm's and the rotors' kinetic energy, [J]."""
        return float(self.equivalent.kinetic_energy(q, qd))

    def potential_energy(self, q: ArrayLike) -> float:
        return float(self.equivalent.potential_energy(q))

    def parameters(self) -> Vector:
        return self.equivalent.parameters()

    def parameter_names(self) -> list[str]:
        return self.equivalent.parameter_names()

    def regressor(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Matrix:
        return self.equivalent.regressor(q, qd, qdd)

    def frame_pose(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        return self.equivalent.frame_pose(q, frame)

    def task_space(
        self, q: ArrayLike, qd: ArrayLike, frame: str | None = None, axes: Any = None
    ) -> TaskSpace:
        return self.equivalent.task_space(q, qd, frame, axes)

    def task_axes(self, frame: str | None = None) -> list[str]:
        return self.equivalent.task_axes(frame)

    def jacobian(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        return self.equivalent.jacobian(q, frame)

    @property
    def input_matrix(self) -> Matrix:
        """B, shape (n, n), with plant.M qdd + V + plant.F + G = B u: diag(gear Km / R) for
        motors without inductance, 1 for bare joints.

        Raises:
            RobodynError: some actuator has a state (inductance, a cylinder): its input acts
                through that state, not directly.
        """
        stateful = [j for j, s in zip(self.joint_names, self._slices) if s.stop > s.start]
        if stateful:
            raise RobodynError(
                f"the plant has actuator states at {', '.join(stateful)}: their inputs act "
                "through the states (use dynamics(x, u) or linearize); input_matrix needs every "
                "actuator to be a motor with L = 0 or a bare joint"
            )
        gains = [a.input_gain if isinstance(a, DCMotor) else 1.0 for a in self.actuators]
        return np.diag(np.array(gains, dtype=np.float64))

    # --- actuators ------------------------------------------------------------------------------

    def linear_actuators(self) -> Matrix | None:
        """K, shape (n + k, 2n + k), with [tau_a; zdot] = K [qd; z; u] when no actuator has a
        limit (they are then linear), else None."""
        if self._linear is None:
            return None
        T_qd, T_z, T_u, D_qd, D_z, D_u = self._linear
        return np.block([[T_qd, T_z, T_u], [D_qd, D_z, D_u]])

    def actuator_torques(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        """tau_a, shape (n,): what the actuators add to the mechanical part (their damping is in
        plant.F)."""
        if self._linear is not None:
            T_qd, T_z, T_u = self._linear[:3]
            return np.asarray(T_qd @ qd + T_z @ z + T_u @ u, dtype=np.float64)
        return self._actuator_torques(qd, z, u)

    def _actuator_torques(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        tau = np.array(u, dtype=np.float64)
        for j, (a, s) in enumerate(zip(self.actuators, self._slices)):
            if a is not None:
                state = tuple(z[s].tolist())
                tau[j] = a.torque(float(u[j]), float(qd[j]), state) + a.damping * float(qd[j])
        return tau

    def joint_torques(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        """The torques the actuators apply at the joints, shape (n,): tau_a less their damping
        (for a motor gear Km i - gear^2 Bm qd)."""
        return self.actuator_torques(qd, z, u) - self._actuator_damping * qd

    def joint_torques_of(self, QD: Matrix, Z: Matrix, U: Matrix) -> Matrix:
        """:meth:`joint_torques` at every sample: QD (N, n), Z (N, k), U (N, n) -> (N, n)."""
        K = self.linear_actuators()
        if K is None:
            return np.array([self.joint_torques(*s) for s in zip(QD, Z, U)]).reshape(QD.shape)
        tau = np.hstack([QD, Z, U]) @ K[: self.n].T
        return np.asarray(tau - self._actuator_damping * QD, dtype=np.float64)

    def actuator_derivative(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        """zdot, shape (k,)."""
        if self._linear is not None:
            D_qd, D_z, D_u = self._linear[3:]
            return np.asarray(D_qd @ qd + D_z @ z + D_u @ u, dtype=np.float64)
        return self._actuator_derivative(qd, z, u)

    def _actuator_derivative(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        zdot = np.empty(self.k)
        for j, (a, s) in enumerate(zip(self.actuators, self._slices)):
            if a is not None and s.stop > s.start:
                zdot[s] = a.state_derivative(float(u[j]), float(qd[j]), tuple(z[s].tolist()))
        return zdot

    def dynamics(self, x: ArrayLike, u: ArrayLike) -> Vector:
        """xdot for x = [q; qd; z] (shape (2n + k,)) and inputs u (shape (n,)).

        Raises:
            InputError: x or u of the wrong shape, or not finite.
            SingularInertiaError: M(q) is singular.
        """
        x, u = self._state(x), self._input(u)
        n = self.n
        q, qd, z = x[:n], x[n : 2 * n], x[2 * n :]
        qdd = self.equivalent.forward_dynamics(q, qd, self.actuator_torques(qd, z, u))
        return np.concatenate([qd, qdd, self.actuator_derivative(qd, z, u)])

    def linearize(
        self,
        q0: ArrayLike,
        qd0: ArrayLike | None = None,
        z0: ArrayLike | None = None,
        u0: ArrayLike | None = None,
    ) -> tuple[Matrix, Matrix]:
        """(A, B), shapes (2n + k, 2n + k) and (2n + k, n), of xdot = dynamics(x, u) about
        (q0, qd0 = 0, z0, u0): the arm's part from Pinocchio's analytic ABA derivatives, the
        actuators' (linear away from their limits) exactly by their coefficients. z0 defaults
        to the actuator states that hold the arm at rest against gravity, u0 to the inputs
        that keep them there."""
        n, k = self.n, self.k
        q0 = self.equivalent.joints.vector(q0, "q0")
        qd0 = np.zeros(n) if qd0 is None else self.equivalent.joints.vector(qd0, "qd0")
        z_hold, u_hold = self.holding(q0)
        z0 = z_hold if z0 is None else self._vector(z0, k, "z0")
        u0 = u_hold if u0 is None else self._input(u0)
        tau0 = self.actuator_torques(qd0, z0, u0)
        A_arm, B_arm = self.equivalent.linearize(q0, qd0, tau0)  # B_arm = [0; M^-1]
        Minv = B_arm[n:]
        dtau_dqd, dtau_dz, dtau_du = self._actuator_jacobians(
            lambda qd, z, u: self.actuator_torques(qd, z, u), qd0, z0, u0
        )
        dz_dqd, dz_dz, dz_du = self._actuator_jacobians(self.actuator_derivative, qd0, z0, u0)
        A = np.zeros((2 * n + k, 2 * n + k))
        A[: 2 * n, : 2 * n] = A_arm
        A[n : 2 * n, n : 2 * n] += Minv @ dtau_dqd
        A[n : 2 * n, 2 * n :] = Minv @ dtau_dz
        A[2 * n :, n : 2 * n] = dz_dqd
        A[2 * n :, 2 * n :] = dz_dz
        B = np.vstack([np.zeros((n, n)), Minv @ dtau_du, dz_du])
        return A, B

    def holding(self, q: ArrayLike) -> tuple[Vector, Vector]:
        """(z, u) that hold the arm at rest at q against gravity: motor currents G / (gear Km)
        and voltages R i; cylinder pressures G / area with the valve closed (leakage held by
        an opening p (Kc + Cl) / flow_gain); torques G at bare joints."""
        G = self.equivalent.G(self.equivalent.joints.vector(q, "q"))  # one state
        z, u = np.zeros(self.k), np.zeros(self.n)
        for j, (a, s) in enumerate(zip(self.actuators, self._slices)):
            if a is None:
                u[j] = G[j]
            elif isinstance(a, DCMotor):
                current = G[j] / (a.gear * a.Km)
                u[j] = a.R * current
                if a.L > 0:
                    z[s] = [current]
            else:
                p = G[j] / a.area
                opening = p * (a.pressure_gain + a.leakage) / a.flow_gain
                u[j] = opening
                z[s] = [p, opening] if a.valve_time_constant > 0 else [p]
        return z, u

    def motor_currents(self, QD: ArrayLike, Z: ArrayLike, U: ArrayLike) -> tuple[list[str], Matrix]:
        """(names, currents): each DC motor's armature current [A] at every sample, shape
        (N, motors), from the samples' velocities QD (N, n), actuator states Z (N, k) and inputs
        U (N, n): the state for motors with inductance, (v - Kb gear qd) / R without."""
        QD, Z, U = (np.atleast_2d(np.asarray(a, dtype=np.float64)) for a in (QD, Z, U))
        names, columns = [], []
        for j, (a, s) in enumerate(zip(self.actuators, self._slices)):
            if isinstance(a, DCMotor):
                names.append(f"{self.joint_names[j]}.i")
                columns.append(
                    [
                        a.current(float(u[j]), float(qd[j]), tuple(z[s].tolist()))
                        for qd, z, u in zip(QD, Z, U)
                    ]
                )
        return names, np.array(columns, dtype=np.float64).T.reshape(len(QD), len(names))

    # --- energy --------------------------------------------------------------------------------

    def actuator_energy(self, z: ArrayLike) -> float:
        """Energy stored in the actuators, [J]: L i^2 / 2 per inductance, C p^2 / 2 per cylinder."""
        z = self._vector(z, self.k, "z")
        return 0.5 * float(self.energy_weights @ (z * z))

    @property
    def inviscid(self) -> Manipulator:
        """The mechanical part without its viscous damping (which :meth:`linear_actuators`'
        users fold into their matrix), made once."""
        if self._frictionless is None:
            self._frictionless = self.equivalent.with_joint_dynamics(damping=np.zeros(self.n))
        return self._frictionless

    def energy(self, x: ArrayLike) -> float:
        """T + P of arm and rotors plus the actuators' stored energy, [J]."""
        x = self._state(x)
        n = self.n
        q, qd = x[:n], x[n : 2 * n]
        mechanical = float(self.equivalent.kinetic_energy(q, qd))
        mechanical += float(self.equivalent.potential_energy(q))
        return mechanical + self.actuator_energy(x[2 * n :])

    def power(self, x: ArrayLike, u: ArrayLike) -> tuple[float, float]:
        """(power delivered into the actuators [W]: v i, p flow_gain x_v, tau qd at bare
        joints; power dissipated [W]: R i^2, rotor friction, leakage, and the joints' friction).
        Along any motion d(energy)/dt = delivered - dissipated."""
        x, u = self._state(x), self._input(u)
        n = self.n
        qd, z = x[n : 2 * n], x[2 * n :]
        delivered, lost = 0.0, float(qd @ self.arm.F(qd))
        for j, (a, s) in enumerate(zip(self.actuators, self._slices)):
            if a is None:
                delivered += float(u[j] * qd[j])
                continue
            state = tuple(z[s].tolist())
            delivered += a.input_power(float(u[j]), float(qd[j]), state)
            lost += a.power_loss(float(u[j]), float(qd[j]), state)
        return delivered, lost

    # --- checks --------------------------------------------------------------------------------

    def _state(self, x: ArrayLike) -> Vector:
        return self._vector(x, self.state_size, "x")

    def _input(self, u: ArrayLike) -> Vector:
        return self._vector(u, self.n, "u")

    def _vector(self, value: ArrayLike, size: int, name: str) -> Vector:
        return checked_vector(value, name, size)

    def _actuator_jacobians(
        self, f: Any, qd: Vector, z: Vector, u: Vector
    ) -> tuple[Matrix, Matrix, Matrix]:
        """df/dqd, df/dz, df/du of an actuator function, by central differences (exact to
        rounding: the actuators are linear away from their limits)."""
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

    def __repr__(self) -> str:
        kinds = ", ".join(type(a).__name__ if a else "torque" for a in self.actuators)
        return f"Plant({self.name!r}: {kinds})"

    @property
    def state_units(self) -> list[str]:
        """The unit of each actuator state: "A", "Pa" or "1"."""
        return [_UNITS[name.rsplit(".", 1)[1]] for name in self.actuator_state_names]
