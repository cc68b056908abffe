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

The state is x = [q; qd; z] with z the actuator states in joint order
(``actuator_state_names``: ``"theta1.i"`` [A], ``"h.p"`` [Pa], ``"h.valve"``, the
``state_names`` of each actuator after its joint's name), the input u has one entry per joint
(``input_names``: volts ``".v"``, valve openings ``".u"``, torques ``".tau"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.actuators.base import (
    Actuator,
    actuator_kernels,
    checked_holding,
    checked_inversion,
)
from robodyn.checks import (
    MAX_INPUT,
    as_float_array,
    check_arm,
    check_bool,
    check_scalar,
    checked_vector,
)
from robodyn.errors import InputError, RobodynError

if TYPE_CHECKING:
    import pinocchio as pin

    from robodyn.manipulator import Manipulator
    from robodyn.taskspace import TaskSpace

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def actuated(arm: Manipulator, actuators: Sequence[Actuator | None]) -> Plant:
    """The plant of ``arm`` driven by ``actuators``: one entry per joint, in joint order
    (an :class:`~robodyn.actuators.base.Actuator` such as a DCMotor or a Hydraulic, or None
    for a joint that takes its torque directly).

    Raises:
        InputError: not an arm, a list of the wrong length, an entry that is no Actuator, or
            an actuator whose attributes or methods give bad values at rest.
    """
    return Plant(arm, actuators)


def _checked_actuator(joint: str, actuator: Any) -> Actuator | None:
    """``actuator`` (or None), its attributes checked and its methods tried once at rest."""
    if actuator is None:
        return None
    if not isinstance(actuator, Actuator):
        raise InputError(
            f"the actuator of joint {joint} must be an rd.actuators.Actuator (a DCMotor, a "
            f"Hydraulic, a subclass of yours) or None, got {type(actuator).__name__}",
            argument="actuators",
            expected="Actuator | None",
            got=type(actuator).__name__,
        )
    what = f"the actuator of joint {joint} ({type(actuator).__name__})"
    names = actuator.state_names
    if not isinstance(names, tuple) or not all(isinstance(s, str) and s for s in names):
        raise InputError(
            f"{what}: state_names must be a tuple of non-empty names, got {names!r:.60}",
            argument="state_names",
            expected="tuple[str, ...]",
            got=repr(names)[:60],
        )
    k = len(names)
    units = actuator.state_units
    if len(set(names)) != k or not isinstance(units, tuple) or len(units) != k:
        raise InputError(
            f"{what}: state_names must be distinct, with one entry of state_units each; got "
            f"{names!r:.60} and {units!r:.60}",
            argument="state_names",
            expected="distinct names, one unit each",
            got=repr(names)[:60],
        )
    if not isinstance(actuator.input_name, str) or not actuator.input_name:
        raise InputError(
            f"{what}: input_name must be a non-empty str, got {actuator.input_name!r:.60}",
            argument="input_name",
            expected="str",
            got=repr(actuator.input_name)[:60],
        )
    check_scalar(actuator.reflected_inertia, f"{what}: reflected_inertia", minimum=0.0)
    check_scalar(actuator.damping, f"{what}: damping", minimum=0.0)
    weights = actuator.energy_weights
    if weights is not None:
        w = as_float_array(weights, f"{what}: energy_weights")
        if w.shape != (k,) or not np.isfinite(w).all() or (w < 0).any():
            raise InputError(
                f"{what}: energy_weights must be None or {k} finite values >= 0, got "
                f"{weights!r:.60}",
                argument="energy_weights",
                expected=f"None or shape ({k},), >= 0",
                got=repr(weights)[:60],
            )
    z, unchecked = np.zeros(k), actuator_kernels(actuator)  # its own messages, not the base's
    try:
        torque = unchecked.torque(0.0, z.copy(), 0.0)
        rate = as_float_array(unchecked.derivative(0.0, z.copy(), 0.0), f"{what}: derivative")
        energy = unchecked.stored_energy(z.copy())
    except (TypeError, ValueError, ArithmeticError, IndexError, NotImplementedError) as err:
        if isinstance(err, RobodynError):
            raise
        raise InputError(
            f"{what} fails at rest (qd = 0, z = 0, u = 0): {type(err).__name__}: {err}",
            argument="actuators",
            expected="torque, derivative and stored_energy defined",
            got=type(err).__name__,
        ) from err
    check_scalar(torque, f"{what}: torque(...) at rest", maximum=np.inf)
    # the energy its states hold: >= 0 (a spring, an inductor, oil under pressure)
    check_scalar(energy, f"{what}: stored_energy(...) at rest", minimum=0.0, maximum=np.inf)
    if rate.shape != (k,) or not np.isfinite(rate).all():
        raise InputError(
            f"{what}: derivative(qd, z, u) must return {k} finite values (one per state "
            f"{names}), got shape {rate.shape} at rest",
            argument="derivative",
            expected=f"shape ({k},)",
            got=f"shape {rate.shape}",
        )
    if check_bool(actuator.is_linear, f"{what}: is_linear"):
        _check_linear(what, unchecked, k, np.append(torque, rate))
    return actuator


def _check_linear(what: str, unchecked: Any, k: int, at_rest: Vector) -> None:
    """Refuse an actuator that says it is linear (``is_linear``) but whose torque and derivative
    are not: the plant would simulate it by its slopes at rest, a silent wrong result. Linear
    means zero at rest and additive: f(a + b) = f(a) + f(b) at two points (qd, z, u)."""
    a = (0.3, np.linspace(0.2, 0.9, k), -0.4)
    b = (-0.7, np.linspace(0.6, -0.5, k), 1.1)
    both = (a[0] + b[0], a[1] + b[1], a[2] + b[2])

    def f(qd: float, z: Vector, u: float) -> Vector:
        torque = unchecked.torque(qd, z.copy(), u)
        return np.append(torque, np.asarray(unchecked.derivative(qd, z.copy(), u), dtype=float))

    try:
        fa, fb, fab = f(*a), f(*b), f(*both)
    except (TypeError, ValueError, ArithmeticError, IndexError):
        fa = fb = fab = np.full(k + 1, np.nan)
    scale = float(np.abs(np.concatenate([fa, fb])).max()) if np.isfinite(fa + fb).all() else 0.0
    tolerance = 1e-9 * scale
    if not (
        np.isfinite(fab).all()
        and np.abs(at_rest).max() <= tolerance
        and np.abs(fab - fa - fb).max() <= tolerance
    ):
        raise InputError(
            f"{what} says is_linear = True, but its torque and derivative are not linear in "
            f"(qd, z, u) (zero at rest and additive, checked at two points): the plant would "
            "simulate it by its slopes at rest. Return False from is_linear (the default)",
            argument="is_linear",
            expected="torque and derivative linear in (qd, z, u)",
            got="a nonlinear or affine actuator",
        )


def _ndim(value: Any) -> int:
    """np.ndim, and 1 for ragged nesting (which the vector checks then name)."""
    try:
        return int(np.ndim(value))
    except ValueError:
        return 1


class Plant:
    """An arm with actuators (see the module). Its dynamics and kinematics methods are the
    Manipulator's, with the same signatures, in joint-torque terms of the mechanical part (so
    stacked rows work alike); :meth:`dynamics` is the whole state equation.

    Attributes:
        arm: the bare arm.
        equivalent: the mechanical part as a Manipulator (reflected inertias, actuator damping).
        actuators: one entry per joint (None: a bare joint).
        n: joints; k: actuator states; state_size: 2 n + k; input_size: n.
        input_names, actuator_state_names: as in the module.
        energy_weights: w, shape (k,), with stored energy sum(w z^2) / 2 when every actuator
            declares such a form, else None (then :meth:`actuator_energy` asks each one).
    """

    def __init__(self, arm: Manipulator, actuators: Sequence[Actuator | None]) -> None:
        check_arm(arm, "actuated")
        entries = list(actuators) if isinstance(actuators, (list, tuple)) else None
        if entries is None or len(entries) != arm.n:
            raise InputError(
                f"actuators must be a list of {arm.n} entries, one per joint of {arm.name} "
                f"({', '.join(arm.joint_names)}), each an rd.actuators.Actuator (DCMotor, "
                f"Hydraulic, ...) or None; got {actuators!r:.80}",
                argument="actuators",
                expected=f"list of {arm.n}",
                got=repr(actuators)[:80],
            )
        entries = [_checked_actuator(j, a) for j, a in zip(arm.joint_names, entries)]
        self.arm = arm
        self.actuators: tuple[Actuator | None, ...] = tuple(entries)
        self.n = arm.n
        self.name = arm.name
        reflected = np.array([float(a.reflected_inertia) if a else 0.0 for a in entries])
        self._actuator_damping = np.array([float(a.damping) if a else 0.0 for a in entries])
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
        self._driven = [(j, a, s) for j, (a, s) in enumerate(zip(entries, self._slices)) if a]
        #: per driven joint: its index, its actuator's protocol without the checks (the
        #: plant checks qd, z, u once per call; the simulation steps through these), its slice
        self._kernels = [(j, actuator_kernels(a), s) for j, a, s in self._driven]
        # Linear actuators: tau_a and zdot are matrices times (qd, z, u), taken once from the
        # actuators' own equations (the simulation's fast path).
        self._linear: tuple[Matrix, ...] | None = None
        if all(a is None or a.is_linear for a in entries):
            zeros = (np.zeros(self.n), np.zeros(self.k), np.zeros(self.n))
            torque = self._actuator_jacobians(self._each_torque, *zeros)
            rate = self._actuator_jacobians(self._each_derivative, *zeros)
            self._linear = (*torque, *rate)
        self.energy_weights: Vector | None = np.zeros(self.k)
        for a, sl in zip(entries, self._slices):
            if a is not None and a.energy_weights is None:
                self.energy_weights = None
                break
            if a is not None:
                self.energy_weights[sl] = np.asarray(a.energy_weights, dtype=np.float64)
        self._frictionless: Manipulator | None = None

    # --- the mechanical part: the Manipulator's interface, same signatures --------------------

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
    def gravity(self) -> Vector:
        return self.arm.gravity

    @property
    def armature(self) -> Vector:
        """The joints' armature with the actuators' reflected inertias, shape (n,)."""
        return self.equivalent.armature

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

    @property
    def model(self) -> pin.Model:
        """The mechanical part's pinocchio.Model."""
        return self.equivalent.model

    @property
    def frames(self) -> list[str]:
        return self.equivalent.frames

    @property
    def body_names(self) -> list[str]:
        return self.equivalent.body_names

    @property
    def urdf(self) -> str:
        return self.arm.urdf

    @property
    def package_dirs(self) -> list[Any]:
        return self.arm.package_dirs

    @property
    def payloads(self) -> Any:
        """The arm's payloads (see Manipulator.with_payload)."""
        return self.arm.payloads

    def M(self, q: ArrayLike) -> Matrix:
        """M(q) + diag(reflected inertias), shape (n, n) (stacked: (N, n, n))."""
        return self.equivalent.M(q)

    def V(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        return self.equivalent.V(q, qd)

    def C(self, q: ArrayLike, qd: ArrayLike) -> Matrix:
        return self.equivalent.C(q, qd)

    def G(self, q: ArrayLike) -> Vector:
        return self.equivalent.G(q)

    def F(self, qd: ArrayLike) -> Vector:
        """The arm's friction plus the actuators' damping: gear^2 Bm qd, plus
        gear^2 Km Kb / R qd for L = 0 motors."""
        return self.equivalent.F(qd)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector:
        """tau_a = plant.M qdd + V + plant.F + G, shape (n,): what the actuators must add."""
        return self.equivalent.inverse_dynamics(q, qd, qdd)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
        """qdd of the mechanical part under actuator torques tau_a, shape (n,)."""
        return self.equivalent.forward_dynamics(q, qd, tau)

    def acceleration_function(
        self, data: pin.Data | None = None
    ) -> Callable[[Vector, Vector, Vector], Vector]:
        return self.equivalent.acceleration_function(data)

    def create_data(self) -> pin.Data:
        return self.equivalent.create_data()

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> Any:
        """The arm's and the rotors' kinetic energy, [J] (a float; (N,) for stacked rows)."""
        return self.equivalent.kinetic_energy(q, qd)

    def potential_energy(self, q: ArrayLike) -> Any:
        """[J] (a float; (N,) for stacked rows)."""
        return self.equivalent.potential_energy(q)

    def momentum(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        return self.equivalent.momentum(q, qd)

    def hamiltonian(self, q: ArrayLike, p: ArrayLike) -> float:
        return self.equivalent.hamiltonian(q, p)

    def hamiltonian_dynamics(
        self, q: ArrayLike, p: ArrayLike, tau: ArrayLike
    ) -> tuple[Vector, Vector]:
        return self.equivalent.hamiltonian_dynamics(q, p, tau)

    def parameters(self) -> Vector:
        return self.equivalent.parameters()

    def parameter_names(self) -> list[str]:
        return self.equivalent.parameter_names()

    def regressor(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Matrix:
        return self.equivalent.regressor(q, qd, qdd)

    def reference_regressor(
        self, q: ArrayLike, qd: ArrayLike, qd_r: ArrayLike, qdd_r: ArrayLike
    ) -> Matrix:
        """The mechanical part's Y (see Manipulator.reference_regressor): the reflected
        inertias are armature parameters, the actuators' damping viscous friction."""
        return self.equivalent.reference_regressor(q, qd, qd_r, qdd_r)

    def frame_index(self, frame: str | None) -> int:
        return self.equivalent.frame_index(frame)

    def frame_pose(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        return self.equivalent.frame_pose(q, frame)

    def jacobian(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        return self.equivalent.jacobian(q, frame)

    def jacobian_dot_qd(self, q: ArrayLike, qd: ArrayLike, frame: str | None = None) -> Vector:
        return self.equivalent.jacobian_dot_qd(q, qd, frame)

    def manipulability(self, q: ArrayLike, frame: str | None = None, axes: Any = None) -> Any:
        """sqrt(det(J J^T)) (a float; (N,) for stacked states)."""
        return self.equivalent.manipulability(q, frame, axes)

    def task_axes(self, frame: str | None = None) -> list[str]:
        return self.equivalent.task_axes(frame)

    def task_space(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        frame: str | None = None,
        axes: Any = None,
        *,
        expressed_in: ArrayLike | None = None,
    ) -> TaskSpace:
        """The task-space dynamics of the mechanical part (see Manipulator.task_space)."""
        return self.equivalent.task_space(q, qd, frame, axes, expressed_in=expressed_in)

    def inverse_kinematics(
        self,
        T: ArrayLike,
        q0: ArrayLike | None = None,
        frame: str | None = None,
        *,
        tolerance: float = 1e-10,
        max_iterations: int = 500,
        restarts: int = 20,
        follow: bool = False,
    ) -> Vector:
        return self.equivalent.inverse_kinematics(
            T,
            q0,
            frame,
            tolerance=tolerance,
            max_iterations=max_iterations,
            restarts=restarts,
            follow=follow,
        )

    def to_pinocchio(self, q: ArrayLike) -> Vector:
        return self.equivalent.to_pinocchio(q)

    def from_pinocchio(self, config: ArrayLike) -> Vector:
        return self.equivalent.from_pinocchio(config)

    def with_payload(
        self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0), frame: str | None = None
    ) -> Plant:
        """The same actuators on the arm carrying a payload (see Manipulator.with_payload)."""
        return Plant(self.arm.with_payload(mass, com, frame), self.actuators)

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
        for j, a, s in self._driven:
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
                "gain) or a bare joint"
            )
        return np.diag(gains)

    # --- actuators ------------------------------------------------------------------------------

    def linear_actuators(self) -> Matrix | None:
        """K, shape (n + k, 2n + k), with [tau_a; zdot] = K [qd; z; u] when every actuator is
        linear (``is_linear``), else None."""
        if self._linear is None:
            return None
        T_qd, T_z, T_u, D_qd, D_z, D_u = self._linear
        return np.block([[T_qd, T_z, T_u], [D_qd, D_z, D_u]])

    def actuator_torques(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> Vector:
        """tau_a, shape (n,), [N m] or [N]: what the actuators add to the mechanical part at
        joint velocities qd (n,), actuator states z (k,) and inputs u (n,) (their damping is
        in plant.F).

        Raises:
            InputError: qd, z, u not finite of those shapes.
            RobodynError: an actuator's torque is not finite there.
        """
        return self._finite("actuator_torques", self._torques(*self._sample(qd, z, u)))

    def joint_torques(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> Vector:
        """The torques the actuators apply at the joints, shape (n,), [N m] or [N]: tau_a
        less their damping (for a motor gear Km i - gear^2 Bm qd), at qd (n,), z (k,), u (n,).

        Raises:
            InputError: qd, z, u not finite of those shapes.
            RobodynError: an actuator's torque is not finite there.
        """
        qd, z, u = self._sample(qd, z, u)
        return self._finite("joint_torques", self._torques(qd, z, u) - self._actuator_damping * qd)

    def joint_torques_of(self, QD: ArrayLike, Z: ArrayLike, U: ArrayLike) -> Matrix:
        """:meth:`joint_torques` at every sample: QD (N, n), Z (N, k), U (N, n) -> (N, n).

        Raises:
            InputError: QD, Z, U not finite blocks of those shapes with the same N.
            RobodynError: an actuator's torque is not finite there.
        """
        QD, Z, U = self._samples("joint_torques_of", QD=QD, Z=Z, U=U)
        return self._finite("joint_torques_of", self._joint_torques_of(QD, Z, U))

    def actuator_derivative(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> Vector:
        """zdot, shape (k,), at joint velocities qd (n,), states z (k,), inputs u (n,).

        Raises:
            InputError: qd, z, u not finite of those shapes.
            RobodynError: an actuator's derivative is not finite there.
        """
        return self._finite("actuator_derivative", self._derivative(*self._sample(qd, z, u)))

    # the unchecked per-step forms (see plant_kernels)

    def _torques(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        if self._linear is not None:
            T_qd, T_z, T_u = self._linear[:3]
            return np.asarray(T_qd @ qd + T_z @ z + T_u @ u, dtype=np.float64)
        return self._each_torque(qd, z, u)

    def _each_torque(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        tau = np.array(u, dtype=np.float64)
        damping = self._actuator_damping
        for j, unchecked, s in self._kernels:
            rate = float(qd[j])
            tau[j] = unchecked.torque(rate, z[s].copy(), float(u[j])) + damping[j] * rate
        return tau

    def _joint_torques_of(self, QD: Matrix, Z: Matrix, U: Matrix) -> Matrix:
        K = self.linear_actuators()
        if K is None:
            tau = [self._torques(*sample) for sample in zip(QD, Z, U)]
            return np.array(tau).reshape(QD.shape) - self._actuator_damping * QD
        tau = np.hstack([QD, Z, U]) @ K[: self.n].T
        return np.asarray(tau - self._actuator_damping * QD, dtype=np.float64)

    def _derivative(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        if self._linear is not None:
            D_qd, D_z, D_u = self._linear[3:]
            return np.asarray(D_qd @ qd + D_z @ z + D_u @ u, dtype=np.float64)
        return self._each_derivative(qd, z, u)

    def _each_derivative(self, qd: Vector, z: Vector, u: Vector) -> Vector:
        zdot = np.empty(self.k)
        for j, unchecked, s in self._kernels:
            if s.stop > s.start:
                zdot[s] = unchecked.derivative(float(qd[j]), z[s].copy(), float(u[j]))
        return zdot

    def dynamics(self, x: ArrayLike, u: ArrayLike) -> Vector:
        """xdot for x = [q; qd; z] (shape (2n + k,)) and inputs u (shape (n,)); stacked rows
        X (N, 2n + k) and U (N, n) give (N, 2n + k).

        Raises:
            InputError: x or u of the wrong shape, or not finite.
            SingularInertiaError: M(q) is singular.
        """
        rows = self._stacked(x, u)
        if rows is not None:
            return np.array([self.dynamics(*row) for row in zip(*rows)]).reshape(rows[0].shape)
        x, u = self._state(x), self._input(u)
        n = self.n
        q, qd, z = x[:n], x[n : 2 * n], x[2 * n :]
        qdd = self.equivalent.forward_dynamics(q, qd, self._torques(qd, z, u))
        return np.concatenate([qd, qdd, self._derivative(qd, z, u)])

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
        n, k = self.n, self.k
        q0 = self.equivalent.joints.vector(q0, "q0")
        qd0 = np.zeros(n) if qd0 is None else self.equivalent.joints.vector(qd0, "qd0")
        if z0 is None or u0 is None:
            z_hold, u_hold = self.holding(q0)
        z0 = z_hold if z0 is None else self._vector(z0, k, "z0")
        u0 = u_hold if u0 is None else self._input(u0)
        tau0 = self._torques(qd0, z0, u0)
        A_arm, B_arm = self.equivalent.linearize(q0, qd0, tau0)  # B_arm = [0; M^-1]
        Minv = B_arm[n:]
        dtau_dqd, dtau_dz, dtau_du = self._actuator_jacobians(self._torques, qd0, z0, u0)
        dz_dqd, dz_dz, dz_du = self._actuator_jacobians(self._derivative, qd0, z0, u0)
        A = np.zeros((2 * n + k, 2 * n + k))
        A[: 2 * n, : 2 * n] = A_arm
        A[n : 2 * n, n : 2 * n] += Minv @ dtau_dqd
        A[n : 2 * n, 2 * n :] = Minv @ dtau_dz
        A[2 * n :, n : 2 * n] = dz_dqd
        A[2 * n :, 2 * n :] = dz_dz
        B = np.vstack([np.zeros((n, n)), Minv @ dtau_du, dz_du])
        return A, B

    def holding(self, q: ArrayLike) -> tuple[Vector, Vector]:
        """(z, u), shapes (k,) and (n,), that hold the arm at rest at q against gravity: each
        actuator's ``holding(G_j)`` (motor currents G / (gear Km) and voltages R i; cylinder
        pressures G / area with the valve opened to make up the leakage); torques G at bare
        joints.

        Raises:
            RobodynError: an actuator cannot hold its joint's gravity torque there (no state
                holds it, or it needs a non-finite state or input).
        """
        G = self.equivalent.G(self.equivalent.joints.vector(q, "q"))  # one state
        z, u = np.zeros(self.k), G.copy()
        for j, a, s in self._driven:
            state, u[j] = checked_holding(a, float(G[j]))
            z[s] = state
        if not (np.isfinite(z).all() and np.isfinite(u).all()):
            raise RobodynError(
                f"{self.name} cannot be held at q = {np.asarray(q).tolist()}: holding its "
                f"gravity torques G = {G.tolist()} needs states {z.tolist()} and inputs "
                f"{u.tolist()}, not all finite"
            )
        return z, u

    def motor_currents(self, QD: ArrayLike, Z: ArrayLike, U: ArrayLike) -> tuple[list[str], Matrix]:
        """(names, currents): the armature current [A] of every actuator that has one
        (``Actuator.current`` not None: the DC motors), shape (N, motors), from the samples'
        velocities QD (N, n), actuator states Z (N, k) and inputs U (N, n).

        Raises:
            InputError: QD, Z, U not finite blocks of those shapes with the same N.
        """
        QD, Z, U = self._samples("motor_currents", QD=QD, Z=Z, U=U)
        zeros = np.zeros(self.k)
        names, columns = [], []
        for j, unchecked, s in self._kernels:
            if unchecked.current(0.0, zeros[s].copy(), 0.0) is None:
                continue
            names.append(f"{self.joint_names[j]}.i")
            current = [
                unchecked.current(float(qd[j]), z[s].copy(), float(u[j]))
                for qd, z, u in zip(QD, Z, U)
            ]
            columns.append([math.nan if i is None else float(i) for i in current])
        currents = np.array(columns, dtype=np.float64).T.reshape(len(QD), len(names))
        return names, self._finite("motor_currents", currents)

    # --- energy --------------------------------------------------------------------------------

    def actuator_energy(self, z: ArrayLike) -> float:
        """Energy stored in the actuators, [J]: the sum of their ``stored_energy`` (L i^2 / 2
        per inductance, C p^2 / 2 per cylinder)."""
        z = self._vector(z, self.k, "z")
        return float(self._finite("actuator_energy", self._energies(z[None, :]))[0])

    def actuator_energies(self, Z: ArrayLike) -> Vector:
        """:meth:`actuator_energy` of every row of Z, shape (N, k) -> (N,), [J] (one product
        when every actuator declares ``energy_weights``).

        Raises:
            InputError: Z not a finite block of shape (N, k).
            RobodynError: an actuator's stored energy is not finite there.
        """
        (Z,) = self._samples("actuator_energies", Z=Z)
        return self._finite("actuator_energies", self._energies(Z))

    def _energies(self, Z: Matrix) -> Vector:
        if self.energy_weights is not None:
            return np.asarray(0.5 * (Z * Z) @ self.energy_weights, dtype=np.float64)
        stored = np.zeros(len(Z))
        for _, unchecked, s in self._kernels:
            if s.stop > s.start:
                stored += [float(unchecked.stored_energy(z[s].copy())) for z in Z]
        return stored

    @property
    def inviscid(self) -> Manipulator:
        """The mechanical part without its viscous damping (which :meth:`linear_actuators`'
        users fold into their matrix), made once."""
        if self._frictionless is None:
            self._frictionless = self.equivalent.with_joint_dynamics(damping=np.zeros(self.n))
        return self._frictionless

    def energy(self, x: ArrayLike) -> Any:
        """T + P of arm and rotors plus the actuators' stored energy, [J] (a float; (N,) for
        stacked states X (N, 2n + k))."""
        rows = self._stacked(x)
        if rows is not None:
            X, n = rows[0], self.n
            mechanical = self.equivalent.kinetic_energy(X[:, :n], X[:, n : 2 * n])
            mechanical = mechanical + self.equivalent.potential_energy(X[:, :n])
            return np.asarray(mechanical + self._energies(X[:, 2 * n :]))
        x = self._state(x)
        n = self.n
        q, qd = x[:n], x[n : 2 * n]
        mechanical = float(self.equivalent.kinetic_energy(q, qd))
        mechanical += float(self.equivalent.potential_energy(q))
        return mechanical + self.actuator_energy(x[2 * n :])

    def power(self, x: ArrayLike, u: ArrayLike) -> tuple[float, float]:
        """(power delivered into the actuators [W]: v i, p flow_gain x_v, each actuator's
        ``input_power``, tau qd at bare joints; power dissipated [W]: R i^2, rotor friction,
        leakage (``power_loss``), and the joints' friction). Along any motion
        d(energy)/dt = delivered - dissipated. Stacked rows X (N, 2n + k), U (N, n) give two
        arrays (N,)."""
        rows = self._stacked(x, u)
        if rows is not None:
            powers = np.array([self.power(*row) for row in zip(*rows)]).reshape(-1, 2)
            return powers[:, 0], powers[:, 1]  # type: ignore[return-value]
        x, u = self._state(x), self._input(u)
        n = self.n
        qd, z = x[n : 2 * n], x[2 * n :]
        bare = [j for j, a in enumerate(self.actuators) if a is None]
        delivered, lost = float(u[bare] @ qd[bare]), float(qd @ self.arm.F(qd))
        for j, unchecked, s in self._kernels:
            rate, state, v = float(qd[j]), z[s].copy(), float(u[j])
            delivered += float(unchecked.input_power(rate, state, v))
            lost += float(unchecked.power_loss(rate, state, v))
        if not np.isfinite([delivered, lost]).all():
            raise RobodynError(
                f"power: the actuators' powers are not finite at x = {x.tolist()}, u = "
                f"{u.tolist()} (an actuator's model breaks down there)"
            )
        return delivered, lost

    # --- checks --------------------------------------------------------------------------------

    def _stacked(self, x: ArrayLike, u: ArrayLike | None = None) -> tuple[Matrix, ...] | None:
        """None for one state x (and input u); for stacked rows the checked blocks X (N, 2n + k)
        (and U (N, n), the same N).

        Raises:
            InputError: blocks of other widths or row counts, or not finite.
        """
        if _ndim(x) != 2 and (u is None or _ndim(u) != 2):
            return None
        blocks: list[Matrix] = []
        for name, value, width in (("x", x, self.state_size), ("u", u, self.n)):
            if name == "u" and u is None:
                break
            block = as_float_array(value, name)
            N = len(blocks[0]) if blocks else (len(block) if block.ndim == 2 else -1)
            if block.shape != (N, width) or not (np.abs(block) <= MAX_INPUT).all():
                raise InputError(
                    f"stacked {name} must be a finite block of shape (N, {width}) with entries "
                    f"of magnitude <= {MAX_INPUT:g}"
                    f"{f' with N = {N} (the rows of x)' if blocks else ''}, or one state of "
                    f"shape ({width},); got {_what(block, (N, width))}",
                    argument=name,
                    expected=f"shape ({width},) or (N, {width})",
                    got=_what(block, (N, width)),
                )
            blocks.append(block)
        return tuple(blocks)

    def _samples(self, method: str, **blocks: ArrayLike) -> list[Matrix]:
        """The blocks of samples QD (N, n), Z (N, k), U (N, n) given to ``method`` (by name,
        in that order), as float64 arrays; one sample may come as a vector.

        Raises:
            InputError: a block not finite (or beyond MAX_INPUT), of another width or N.
        """
        widths = {"QD": self.n, "Z": self.k, "U": self.n}
        checked: list[Matrix] = []
        for name, value in blocks.items():
            width = widths[name]
            block = as_float_array(value, name)
            if block.ndim == 1 and block.shape == (width,):
                block = block[None, :]
            rows = len(checked[0]) if checked else (len(block) if block.ndim == 2 else -1)
            shaped = block.ndim == 2 and block.shape == (rows, width)
            if not (shaped and (np.abs(block) <= MAX_INPUT).all()):
                raise InputError(
                    f"{method}: {name} must be a finite block of shape (N, {width}) "
                    f"(N samples{f', N = {rows}' if checked else ''}), values of magnitude "
                    f"<= {MAX_INPUT:g}; got shape {block.shape}",
                    argument=name,
                    expected=f"finite, shape (N, {width})",
                    got=f"shape {block.shape}",
                )
            checked.append(block)
        return checked

    def _sample(self, qd: ArrayLike, z: ArrayLike, u: ArrayLike) -> tuple[Vector, Vector, Vector]:
        """One sample (qd (n,), z (k,), u (n,)), checked."""
        return self._vector(qd, self.n, "qd"), self._vector(z, self.k, "z"), self._input(u)

    def _finite(self, method: str, value: Vector) -> Vector:
        """``value``, when it is finite.

        Raises:
            RobodynError: it is not: an actuator's model breaks down at the sample.
        """
        if not np.isfinite(value).all():
            raise RobodynError(
                f"{method} of {self.name} is not finite there: an actuator's model breaks "
                f"down at that sample (got {np.asarray(value).tolist()!r:.80})"
            )
        return value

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
        rounding for linear actuators)."""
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
    def state_slices(self) -> list[slice]:
        """Per joint, the slice of z that holds its actuator's states (empty for none)."""
        return list(self._slices)

    @property
    def state_units(self) -> list[str]:
        """The unit of each actuator state (its actuator's ``state_units``: "A", "Pa", ...)."""
        return [unit for a in self.actuators if a for unit in a.state_units]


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
    return PlantKernels(plant._torques, plant._derivative, plant._joint_torques_of, plant._energies)


def _what(block: Matrix, shape: tuple[int, int]) -> str:
    """What is wrong with a stacked block: its shape, or its values."""
    if block.shape != shape:
        return f"shape {block.shape}"
    return "NaN, infinity or an entry beyond 1e50"
