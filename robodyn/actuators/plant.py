"""An arm with its actuators: :class:`Plant` and :func:`actuated` (the book's section 2.6).

The plant's mechanical part is the arm with each motor's reflected rotor inertia gear^2 Jm on
its joint and the actuators' damping added to the joint's: gear^2 Bm for every motor, and the
back-EMF damping gear^2 Km Kb / R for motors without inductance (whose current follows the
voltage). In those terms

    plant.M(q) qdd + V + plant.F(qd) + G = tau_a,

where tau_a is what the actuators add: (gear Km / R) v for a motor with L = 0, gear Km i for
one with inductance (i a state), area p for a hydraulic cylinder (p a state), the torque
itself for a joint without actuator; for any :class:`~robodyn.actuators.base.Actuator`,
``torque(qd, z, u) + damping qd``: the plant asks its actuators only through that protocol.
With only L = 0 motors and bare joints this is the Lagrange-Euler form with the voltage as
input, ``tau_a = input_matrix @ v``, and every property of Table 2.3-1 still holds
(``rd.check_properties(plant)``).

A plant *is* that mechanical part: :class:`Plant` is the :class:`~robodyn.Manipulator` of it,
so every dynamics, kinematics and identification method of an arm is a plant's too, the same
method (signatures, docstrings, stacked rows), in joint-torque terms tau_a. The plant adds what
the actuators change: its state equation, linearization, energies and powers, the actuator
states and inputs.

The state is x = [q; qd; z] with z the actuator states in joint order
(``actuator_state_names``: ``"theta1.i"`` [A], ``"h.p"`` [Pa], ``"h.valve"``, the
``state_names`` of each actuator after its joint's name), the input u has one entry per joint
(``input_names``: volts ``".v"``, valve openings ``".u"``, torques ``".tau"``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.actuators.bank import ActuatorBank
from robodyn.actuators.base import Actuator, checked_inversion
from robodyn.actuators.validation import checked_actuators, ndim, sample_blocks
from robodyn.checks import check_arm, checked_vector
from robodyn.errors import RobodynError
from robodyn.manipulator import Manipulator

if TYPE_CHECKING:
    from robodyn.description import ArmDescription
    from robodyn.simulation.drive import PlantDrive

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def actuated(arm: Manipulator, actuators: Sequence[Actuator | None]) -> Plant:
    """The plant of ``arm`` driven by ``actuators``: one entry per joint, in joint order
    (an :class:`~robodyn.actuators.base.Actuator` such as a DCMotor or a Hydraulic, or None
    for a joint that takes its torque directly).

    Raises:
        InputError: not an arm (a plant is not: actuate its ``arm``), a list of the wrong
            length, an entry that is no Actuator, or an actuator whose attributes or methods
            give bad values at rest.
    """
    return Plant(arm, actuators)


class Plant(Manipulator):
    """An arm with actuators (see the module): the Manipulator of its mechanical part, whose
    methods (M, V, C, G, F, inverse and forward dynamics, energies, regressors, kinematics,
    task space) it inherits unchanged, with the actuators' state equation on top
    (:meth:`dynamics`).

    Attributes:
        arm: the bare arm given to :func:`actuated`.
        mechanics: the mechanical part (reflected inertias as armature, the actuators' damping
            in the joints') as a plain Manipulator, on the plant's own model and Data
            (``plant.description`` describes it too).
        actuators: one entry per joint (None: a bare joint).
        n: joints; k: actuator states; state_size: 2 n + k; input_size: n.
        input_names, actuator_state_names: as in the module.
        energy_weights: w, shape (k,), with stored energy sum(w z^2) / 2 when every actuator
            declares such a form, else None (then :meth:`actuator_energy` asks each one).
    """

    #: a model with actuators (robodyn.checks.ModelKind): refused where a bare arm is needed
    actuated: ClassVar[bool] = True

    def __init__(self, arm: Manipulator, actuators: Sequence[Actuator | None]) -> None:
        check_arm(arm, "actuated")
        bank = ActuatorBank(arm.joint_names, checked_actuators(arm, actuators))
        mechanics = arm.with_joint_dynamics(
            armature=arm.armature + bank.reflected, damping=arm.damping + bank.damping
        )
        vars(self).update(vars(mechanics))  # the plant computes as its mechanical part
        self.arm = arm
        self.mechanics = mechanics
        self.actuators: tuple[Actuator | None, ...] = bank.actuators
        self.k = bank.k
        self.state_size = 2 * self.n + self.k
        self.input_size = self.n
        self.input_names = bank.input_names
        self.actuator_state_names = bank.state_names
        self.energy_weights = bank.energy_weights
        self._bank = bank

    # --- what differs from the Manipulator it is ---------------------------------------------

    @classmethod
    def from_description(cls, description: ArmDescription) -> Manipulator:
        """Refused: a description holds no actuators.

        Raises:
            RobodynError: always; ``Manipulator.from_description(plant.description)`` is a
                plant's mechanical part, ``rd.actuated(arm, actuators)`` builds a plant.
        """
        raise RobodynError(
            "Plant.from_description: a description holds no actuators; build a plant with "
            "rd.actuated(arm, actuators) (Manipulator.from_description(plant.description) is "
            "its mechanical part)"
        )

    def with_payload(
        self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0), frame: str | None = None
    ) -> Plant:
        """The same actuators on the arm carrying a payload (see Manipulator.with_payload)."""
        return Plant(self.arm.with_payload(mass, com, frame), self.actuators)

    def locked(self, joints: Mapping[str, float]) -> Plant:
        """The same actuators on the joints left of the arm with ``joints`` locked (see
        Manipulator.locked); the locked joints' actuators go with them."""
        arm = self.arm.locked(joints)
        pairs = zip(self.joint_names, self.actuators, strict=True)
        kept = [a for name, a in pairs if name in arm.joint_names]
        return Plant(arm, kept)

    def with_joint_dynamics(
        self,
        *,
        armature: ArrayLike | None = None,
        damping: ArrayLike | None = None,
        friction: ArrayLike | None = None,
    ) -> Plant:
        """The same actuators on the arm with other joint dynamics (the arm's own, without the
        actuators'; see Manipulator.with_joint_dynamics)."""
        arm = self.arm.with_joint_dynamics(armature=armature, damping=damping, friction=friction)
        return Plant(arm, self.actuators)

    def state_space(self, x: ArrayLike) -> tuple[Vector, Matrix]:
        """Refused: a plant's state has the actuator states too, and its inputs need not enter
        affinely.

        Raises:
            RobodynError: always; use :meth:`dynamics` (x = [q; qd; z]), :meth:`linearize`, or
                ``plant.mechanics.state_space`` for the mechanical part under joint torques.
        """
        raise RobodynError(
            f"{self.name}: a plant's state is x = [q; qd; z] (z: {self.k} actuator states): "
            "use plant.dynamics(x, u) or plant.linearize(q0); plant.mechanics.state_space(x) "
            "is the mechanical part's under the joint torques tau_a"
        )

    def linearize(
        self,
        q0: ArrayLike,
        qd0: ArrayLike | None = None,
        u0: ArrayLike | None = None,
        *,
        z0: ArrayLike | None = None,
    ) -> tuple[Matrix, Matrix]:
        """(A, B), shapes (2n + k, 2n + k) and (2n + k, n), of xdot = dynamics(x, u) about
        (q0, qd0 = 0, z0, u0): the arm's part from Pinocchio's analytic ABA derivatives, the
        actuators' by central differences of their equations (exact for linear ones). z0
        defaults to the actuator states that hold the arm at rest against gravity, u0 to the
        inputs that keep them there (:meth:`holding`)."""
        n, k, bank = self.n, self.k, self._bank
        q0 = self.joints.vector(q0, "q0")
        qd0 = np.zeros(n) if qd0 is None else self.joints.vector(qd0, "qd0")
        if z0 is None or u0 is None:
            z_hold, u_hold = self.holding(q0)
        z0 = z_hold if z0 is None else checked_vector(z0, "z0", k)
        u0 = u_hold if u0 is None else checked_vector(u0, "u", n)
        A_arm, B_arm = super().linearize(q0, qd0, bank.torques(qd0, z0, u0))  # B = [0; M^-1]
        Minv = B_arm[n:]
        dtau_dqd, dtau_dz, dtau_du = bank.jacobians(bank.torques, qd0, z0, u0)
        dz_dqd, dz_dz, dz_du = bank.jacobians(bank.derivative, qd0, z0, u0)
        A = np.zeros((2 * n + k, 2 * n + k))
        A[: 2 * n, : 2 * n] = A_arm
        A[n : 2 * n, n : 2 * n] += Minv @ dtau_dqd
        A[n : 2 * n, 2 * n :] = Minv @ dtau_dz
        A[2 * n :, n : 2 * n] = dz_dqd
        A[2 * n :, 2 * n :] = dz_dz
        B = np.vstack([np.zeros((n, n)), Minv @ dtau_du, dz_du])
        return A, B

    def drive(self) -> PlantDrive:
        """What this plant supplies to a run (:mod:`robodyn.simulation.drive`): its actuators'
        torques, state rates and stored energy."""
        from robodyn.simulation.drive import PlantDrive

        made = self.__dict__.get("_made_drive")  # made once: a linear plant's builds an arm
        if not isinstance(made, PlantDrive) or made.model is not self:
            made = self.__dict__["_made_drive"] = PlantDrive(self)
        return made

    def __repr__(self) -> str:
        kinds = ", ".join(type(a).__name__ if a else "torque" for a in self.actuators)
        return f"Plant({self.name!r}: {kinds})"

    # --- the state equation ------------------------------------------------------------------

    def dynamics(self, x: ArrayLike, u: ArrayLike) -> Vector:
        """xdot for x = [q; qd; z] (shape (2n + k,)) and inputs u (shape (n,)); stacked rows
        X (N, 2n + k) and U (N, n) give (N, 2n + k).

        Raises:
            InputError: x or u of the wrong shape, or not finite.
            SingularInertiaError: M(q) is singular.
        """
        rows = self._stacked("dynamics", x, u)
        if rows is not None:
            return np.array([self.dynamics(*row) for row in zip(*rows)]).reshape(rows[0].shape)
        x, u = self._state(x), checked_vector(u, "u", self.n)
        n, bank = self.n, self._bank
        q, qd, z = x[:n], x[n : 2 * n], x[2 * n :]
        qdd = self.forward_dynamics(q, qd, bank.torques(qd, z, u))
        return np.concatenate([qd, qdd, bank.derivative(qd, z, u)])

    def holding(self, q: ArrayLike) -> tuple[Vector, Vector]:
        """(z, u), shapes (k,) and (n,), that hold the arm at rest at q against gravity: each
        actuator's ``holding(G_j)`` (motor currents G / (gear Km) and voltages R i; cylinder
        pressures G / area with the valve opened to make up the leakage); torques G at bare
        joints.

        Raises:
            RobodynError: an actuator cannot hold its joint's gravity torque there (no state
                holds it, or it needs a non-finite state or input).
        """
        G = self.G(self.joints.vector(q, "q"))  # one state
        z, u = self._bank.holding(G)
        if not (np.isfinite(z).all() and np.isfinite(u).all()):
            raise RobodynError(
                f"{self.name} cannot be held at q = {np.asarray(q).tolist()}: holding its "
                f"gravity torques G = {G.tolist()} needs states {z.tolist()} and inputs "
                f"{u.tolist()}, not all finite",
                q=np.asarray(q),
                G=G,
                z=z,
                u=u,
            )
        return z, u

    @property
    def input_matrix(self) -> Matrix:
        """B, shape (n, n), with plant.M qdd + V + plant.F + G = B u: 1 / per_torque of each
        actuator's :meth:`~robodyn.actuators.base.Actuator.inversion` (gear Km / R for a motor
        without inductance), 1 for bare joints.

        Raises:
            RobodynError: some actuator has a state (inductance, a cylinder) or no inversion:
                its input acts through a state, not directly.
        """
        gains = np.ones(self.n)
        stateful = []
        for j, a, _, s in self._bank.driven:
            inversion = checked_inversion(a)
            if s.stop > s.start or inversion is None or inversion.per_rate != 0:
                stateful.append(self.joint_names[j])
            else:
                gains[j] = 1.0 / inversion.per_torque
        if stateful:
            raise RobodynError(
                f"the plant has actuator states at {', '.join(stateful)}: their inputs act "
                "through the states (use dynamics(x, u) or linearize); input_matrix needs every "
                "actuator to be a motor with L = 0 (or one whose torque is its input times a "
                "gain) or a bare joint",
                joints=stateful,
            )
        return np.diag(gains)

    @property
    def state_slices(self) -> list[slice]:
        """Per joint, the slice of z that holds its actuator's states (empty for none)."""
        return list(self._bank.slices)

    @property
    def state_units(self) -> list[str]:
        """The unit of each actuator state (its actuator's ``state_units``: "A", "Pa", ...)."""
        return [unit for a in self.actuators if a for unit in a.state_units]

    # --- the actuators, checked ----------------------------------------------------------------

    def linear_actuators(self) -> Matrix | None:
        """K, shape (n + k, 2n + k), with [tau_a; zdot] = K [qd; z; u] when every actuator is
        linear (``is_linear``), else None."""
        return self._bank.matrix()

    def actuator_torques(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> Vector:
        """tau_a, shape (n,), [N m] or [N]: what the actuators add to the mechanical part at
        joint velocities qd (n,), actuator states z (k,) and inputs u (n,) (their damping is
        in plant.F).

        Raises:
            InputError: qd, z, u not finite of those shapes.
            RobodynError: an actuator's torque is not finite there.
        """
        return self._finite("actuator_torques", self._bank.torques(*self._sample(qd, z, u)))

    def joint_torques(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> Vector:
        """The torques the actuators apply at the joints, shape (n,), [N m] or [N]: tau_a
        less their damping (for a motor gear Km i - gear^2 Bm qd), at qd (n,), z (k,), u (n,).

        Raises:
            InputError: qd, z, u not finite of those shapes.
            RobodynError: an actuator's torque is not finite there.
        """
        qd, z, u = self._sample(qd, z, u)
        tau = self._bank.torques(qd, z, u) - self._bank.damping * qd
        return self._finite("joint_torques", tau)

    def joint_torques_of(self, QD: ArrayLike, Z: ArrayLike, U: ArrayLike) -> Matrix:
        """:meth:`joint_torques` at every sample: QD (N, n), Z (N, k), U (N, n) -> (N, n).

        Raises:
            InputError: QD, Z, U not finite blocks of those shapes with the same N.
            RobodynError: an actuator's torque is not finite there.
        """
        QD, Z, U = self._samples("joint_torques_of", QD=QD, Z=Z, U=U)
        return self._finite("joint_torques_of", self._bank.joint_torques_of(QD, Z, U))

    def actuator_derivative(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> Vector:
        """zdot, shape (k,), at joint velocities qd (n,), states z (k,), inputs u (n,).

        Raises:
            InputError: qd, z, u not finite of those shapes.
            RobodynError: an actuator's derivative is not finite there.
        """
        zdot = self._bank.derivative(*self._sample(qd, z, u))
        return self._finite("actuator_derivative", zdot)

    def motor_currents(self, QD: ArrayLike, Z: ArrayLike, U: ArrayLike) -> tuple[list[str], Matrix]:
        """(names, currents): the armature current [A] of every actuator that has one
        (``Actuator.current`` not None: the DC motors), shape (N, motors), from the samples'
        velocities QD (N, n), actuator states Z (N, k) and inputs U (N, n).

        Raises:
            InputError: QD, Z, U not finite blocks of those shapes with the same N.
        """
        names, currents = self._bank.currents(*self._samples("motor_currents", QD=QD, Z=Z, U=U))
        return names, self._finite("motor_currents", currents)

    # --- energy and power ------------------------------------------------------------------------

    def actuator_energy(self, z: ArrayLike) -> float:
        """Energy stored in the actuators, [J]: the sum of their ``stored_energy`` (L i^2 / 2
        per inductance, C p^2 / 2 per cylinder)."""
        z = checked_vector(z, "z", self.k)
        return float(self._finite("actuator_energy", self._bank.energies(z[None, :]))[0])

    def actuator_energies(self, Z: ArrayLike) -> Vector:
        """:meth:`actuator_energy` of every row of Z, shape (N, k) -> (N,), [J] (one product
        when every actuator declares ``energy_weights``).

        Raises:
            InputError: Z not a finite block of shape (N, k).
            RobodynError: an actuator's stored energy is not finite there.
        """
        (Z,) = self._samples("actuator_energies", Z=Z)
        return self._finite("actuator_energies", self._bank.energies(Z))

    def energy(self, x: ArrayLike) -> Any:
        """T + P of arm and rotors plus the actuators' stored energy, [J] (a float; (N,) for
        stacked states X (N, 2n + k))."""
        rows = self._stacked("energy", x)
        X = rows[0] if rows is not None else self._state(x)[None, :]
        n = self.n
        Q, QD = X[:, :n], X[:, n : 2 * n]
        stored = self._finite("energy", self._bank.energies(X[:, 2 * n :]))
        if rows is not None:
            return np.asarray(self.kinetic_energy(Q, QD) + self.potential_energy(Q) + stored)
        return float(self.kinetic_energy(Q[0], QD[0]) + self.potential_energy(Q[0]) + stored[0])

    def power(self, x: ArrayLike, u: ArrayLike) -> tuple[float, float]:
        """(power delivered into the actuators [W]: v i, p flow_gain x_v, each actuator's
        ``input_power``, tau qd at bare joints; power dissipated [W]: R i^2, rotor friction,
        leakage (``power_loss``), and the joints' friction). Along any motion
        d(energy)/dt = delivered - dissipated. Stacked rows X (N, 2n + k), U (N, n) give two
        arrays (N,)."""
        rows = self._stacked("power", x, u)
        if rows is not None:
            powers = np.array([self.power(*row) for row in zip(*rows)]).reshape(-1, 2)
            return powers[:, 0], powers[:, 1]  # type: ignore[return-value]
        x, u = self._state(x), checked_vector(u, "u", self.n)
        qd, z = x[self.n : 2 * self.n], x[2 * self.n :]
        delivered, lost = self._bank.powers(qd, z, u)
        lost += float(qd @ self.arm.F(qd))
        if not np.isfinite([delivered, lost]).all():
            raise RobodynError(
                f"power: the actuators' powers are not finite at x = {x.tolist()}, u = "
                f"{u.tolist()} (an actuator's model breaks down there)",
                x=x,
                u=u,
            )
        return delivered, lost

    # --- checks --------------------------------------------------------------------------------

    def _stacked(
        self, method: str, x: ArrayLike, u: ArrayLike | None = None
    ) -> list[Matrix] | None:
        """None for one state x (and input u); for stacked rows the checked blocks X (N, 2n + k)
        (and U (N, n), the same N).

        Raises:
            InputError: blocks of other widths or row counts, or not finite.
        """
        if ndim(x) != 2 and (u is None or ndim(u) != 2):
            return None
        named = {"x": x} if u is None else {"x": x, "u": u}
        return sample_blocks(method, {"x": self.state_size, "u": self.n}, named, one_row=False)

    def _samples(self, method: str, **named: ArrayLike) -> list[Matrix]:
        """The blocks of samples QD (N, n), Z (N, k), U (N, n) given to ``method`` (by name,
        in that order); one sample may come as a vector."""
        return sample_blocks(method, {"QD": self.n, "Z": self.k, "U": self.n}, named, one_row=True)

    def _sample(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> tuple[Vector, Vector, Vector]:
        """One sample (qd (n,), z (k,), u (n,)), checked."""
        n = self.n
        return (
            checked_vector(qd, "qd", n),
            checked_vector(z, "z", self.k),
            checked_vector(u, "u", n),
        )

    def _state(self, x: ArrayLike) -> Vector:
        return checked_vector(x, "x", self.state_size)

    def _finite(self, method: str, value: Vector) -> Vector:
        """``value``, when it is finite.

        Raises:
            RobodynError: it is not: an actuator's model breaks down at the sample.
        """
        if not np.isfinite(value).all():
            raise RobodynError(
                f"{method} of {self.name} is not finite there: an actuator's model breaks "
                f"down at that sample (got {np.asarray(value).tolist()!r:.80})",
                method=method,
                value=value,
            )
        return value


class PlantKernels(NamedTuple):
    """A plant's per-step functions without argument checks (see :func:`plant_kernels`)."""

    #: tau_a(qd (n,), z (k,), u (n,)) -> (n,): what the actuators add (their damping is in F)
    torques: Callable[[Vector, Vector, Vector], Vector]
    #: zdot(qd (n,), z (k,), u (n,)) -> (k,)
    derivative: Callable[[Vector, Vector, Vector], Vector]
    #: joint torques at samples QD (N, n), Z (N, k), U (N, n) -> (N, n)
    joint_torques_of: Callable[[Matrix, Matrix, Matrix], Matrix]
    #: stored energy at samples Z (N, k) -> (N,), [J]
    energies: Callable[[Matrix], Vector]


def plant_kernels(plant: Plant) -> PlantKernels:
    """The unchecked forms of :meth:`Plant.actuator_torques`, :meth:`Plant.actuator_derivative`,
    :meth:`Plant.joint_torques_of` and :meth:`Plant.actuator_energies`: robodyn's internal
    interface for the simulation (robodyn.simulation), which hands them float64 arrays of the
    right shapes and checks the state itself. They return NaN where the model breaks down."""
    bank = plant._bank
    return PlantKernels(bank.torques, bank.derivative, bank.joint_torques_of, bank.energies)
