"""The Lagrange-Euler dynamics of a fixed-base manipulator, on Pinocchio.

    tau = M(q) qdd + V(q, qd) + F(qd) + G(q)

M is the joint-space inertia matrix (Pinocchio's CRBA, armature included), V the Coriolis and
centripetal vector (no gravity), F joint friction and G gravity. Pinocchio's
``nonLinearEffects`` is ``C(q, qd) qd + G(q)``; robodyn computes V in one pass as the
nonlinear effects of a zero-gravity twin of the model, so V never pays for a second gravity pass.

Friction is viscous plus Coulomb, from the URDF's ``<dynamics damping=... friction=...>``:
``F(qd) = damping * qd + friction * sign(qd)``, with ``sign(0) = 0``: at rest a joint feels no
friction (stiction is not modelled). Pinocchio stores these coefficients but its algorithms
ignore them, so robodyn adds F itself in inverse and forward dynamics.

Conventions: ``q`` has one entry per joint degree of freedom (n of them), in Pinocchio's joint
order (``joint_names``): an angle in [rad] for revolute and continuous joints (Pinocchio stores
a continuous joint as (cos, sin); robodyn converts), a displacement in [m] for prismatic
joints. Gravity acts along the world's -z axis.

Threads: a Manipulator computes in one ``pinocchio.Data`` of its own, so one arm must not be
called from two threads at once. Loading is thread-safe, and so is one arm per thread (load it
in each, or share the model and call :meth:`Manipulator.create_data` for code that computes on
``arm.model`` directly). Every input is checked (dtype, shape, finite, norm <= 1e50, beyond
which the dynamics would overflow); every output is a fresh array.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn import identification, kinematics, stacked, statespace, taskspace
from robodyn.checks import all_finite, as_float_array, check_bool, check_path, check_scalar
from robodyn.description import ArmDescription, Payload
from robodyn.errors import InputError, SingularInertiaError, URDFError
from robodyn.joints import JointSpace, Stacked
from robodyn.urdf import ParsedURDF, captured_stderr, parse_urdf, parser_reason

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

# Pinocchio's algorithms, typed (its bindings are not): each returns a fresh float64 array.
_crba: Callable[..., Matrix] = pin.crba
_nle: Callable[..., Vector] = pin.nonLinearEffects
_gravity: Callable[..., Vector] = pin.computeGeneralizedGravity
_coriolis: Callable[..., Matrix] = pin.computeCoriolisMatrix
_rnea: Callable[..., Vector] = pin.rnea
_aba: Callable[..., Vector] = pin.aba
_kinematics: Callable[..., None] = pin.forwardKinematics
_placement: Callable[..., Any] = pin.updateFramePlacement
_frame_jacobian: Callable[..., Matrix] = pin.computeFrameJacobian
_classical: Callable[..., Any] = pin.getFrameClassicalAcceleration
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ID_NAMES = ("q", "qd", "qdd")
_FD_NAMES = ("q", "qd", "tau")


class Manipulator:
    """A fixed-base manipulator: its URDF, its Pinocchio model and its dynamics.

    Build one with :func:`robodyn.load`, :func:`robodyn.from_urdf_string` or the textbook arms
    of :mod:`robodyn.arms`; the constructor takes URDF text. An arm never changes once built:
    it comes from one :class:`~robodyn.description.ArmDescription` (:attr:`description`), and
    its variants (:meth:`with_payload`, :meth:`with_joint_dynamics`) are new arms built from
    new descriptions, so they compose in any order.

    Args:
        urdf: URDF text (or an already validated :class:`~robodyn.urdf.ParsedURDF`).
        name: the robot's name; defaults to the URDF's ``<robot name=...>``.
        gravity: gravitational acceleration g >= 0 in [m/s^2], acting along the world's -z.
        source: how to name the URDF in error messages (a path, say).
        validate_inertia: reject moving links whose inertia is not physical (not positive
            semi-definite, or breaking the triangle inequality); masses are always checked.
        package_dirs: folders that ``package://`` mesh URIs resolve against (for the viewer).

    Raises:
        URDFError: the URDF is malformed, not a URDF, too large, or an inconsistent model.
        InertiaError: a link's mass or inertia is not physical.
        InputError: gravity is not a finite number >= 0.
    """

    def __init__(
        self,
        urdf: str | bytes | ParsedURDF,
        *,
        name: str | None = None,
        gravity: float = 9.81,
        source: str = "URDF text",
        validate_inertia: bool = True,
        package_dirs: Sequence[str | os.PathLike[str]] = (),
    ) -> None:
        if name is not None and not isinstance(name, str):
            raise URDFError(f"name must be a str (the robot's name), got {type(name).__name__}")
        g = check_scalar(gravity, "gravity", minimum=0.0)
        validate_inertia = check_bool(validate_inertia, "validate_inertia")
        if isinstance(urdf, ParsedURDF):
            parsed = urdf
        else:
            parsed = parse_urdf(urdf, source, validate_inertia=validate_inertia)
        model = _build_model(parsed, source)
        specs = [parsed.joint(j) for j in list(model.names)[1:]]
        description = ArmDescription(
            urdf=parsed,
            name=name or parsed.name,
            gravity=g,
            armature=tuple(float(a) for a in model.armature),
            damping=tuple(j.damping for j in specs),
            friction=tuple(j.friction for j in specs),
            source=source,
            package_dirs=_package_dirs(package_dirs),
        )
        self._build(description, model)

    @classmethod
    def from_description(cls, description: ArmDescription) -> Manipulator:
        """The arm that ``description`` describes (``arm.description`` rebuilds ``arm``).

        Raises:
            InputError: description is no ArmDescription, or a payload's frame is not a frame
                of the model that moves.
            URDFError: Pinocchio cannot build the description's URDF.
        """
        if not isinstance(description, ArmDescription):
            raise InputError(
                "Manipulator.from_description needs an ArmDescription (arm.description, or "
                f"dataclasses.replace of one), got {type(description).__name__}",
                argument="description",
                expected="robodyn.description.ArmDescription",
                got=type(description).__name__,
            )
        model = _build_model(description.urdf, description.source)
        for payload in description.payloads:  # the fields are the description's own check
            frame = payload.frame
            if frame is not None and not model.existFrame(frame):
                raise InputError(
                    f"a payload's frame: {description.name} has no frame {frame!r}; valid: "
                    f"{', '.join(f.name for f in model.frames)}",
                    argument="payloads",
                    expected="frames of the model",
                    got=repr(frame),
                )
            fid = model.nframes - 1 if frame is None else model.getFrameId(frame)
            if model.frames[fid].parentJoint == 0:
                raise InputError(
                    f"a payload's frame {frame!r} is welded to the world: it adds nothing to "
                    "the dynamics; expected a frame that moves",
                    argument="payloads",
                    expected="a frame that moves",
                    got=f"{frame!r} (welded to the world)",
                )
        arm = cls.__new__(cls)
        arm._build(description, model)
        return arm

    def _build(self, description: ArmDescription, model: pin.Model) -> None:
        """Set up this arm from ``description`` and Pinocchio's model of its URDF: the one place
        where a model is changed, before anything computes on it."""
        model.name = description.name
        model.gravity = pin.Motion(np.array([0.0, 0.0, -description.gravity]), np.zeros(3))
        self._description = description
        self._armature = np.array(description.armature, dtype=np.float64)
        self._damping = np.array(description.damping, dtype=np.float64)
        self._friction = np.array(description.friction, dtype=np.float64)
        for array in (self._armature, self._damping, self._friction):
            array.setflags(write=False)
        model.armature = self._armature.copy()  # reflected rotor inertia, on M's diagonal
        model.damping = self._damping.copy()
        model.friction = self._friction.copy()
        for payload in description.payloads:
            # the tool (None) is the model's last frame; a name is checked by with_payload
            fid = model.nframes - 1 if payload.frame is None else model.getFrameId(payload.frame)
            frame = model.frames[fid]
            # the point mass, in its joint's axes (frame.placement: frame in its joint's axes)
            com = frame.placement.act(np.array(payload.com, dtype=np.float64))
            inertia = pin.Inertia(payload.mass, com, np.zeros((3, 3)))
            model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + inertia
        self._model = model
        self._data = model.createData()
        # V = nonLinearEffects without gravity: one pass on a zero-gravity twin of the model,
        # computing in the same Data (it fits any model of the same structure).
        self._model_no_gravity = pin.Model(model)
        self._model_no_gravity.gravity = pin.Motion.Zero()

        self.name: str = description.name
        self.n: int = model.nv
        parsed = description.urdf
        #: The joint coordinates: checks and the q <-> configuration map (robodyn.joints).
        self.joints = JointSpace(
            model, [parsed.joint(j).type for j in list(model.names)[1:]], self.name
        )
        self.joint_names: list[str] = list(self.joints.names)
        self._has_damping = bool(self._damping.any())
        self._has_coulomb = bool(self._friction.any())
        self._vector = self.joints.vector
        self._vectors = self.joints.vectors
        self._config = self.joints.config
        self._to_config = self.joints.to_config
        self._identity_map = self.joints.identity_map
        self._default_axes: dict[int, list[str]] = {}
        self._frame_ids: dict[str | None, int] = {None: model.nframes - 1}
        self._tool_id = model.nframes - 1  # frame=None: the tool, the model's last frame
        self._rows: dict[tuple[int, Any], tuple[int, ...]] = {}

    # --- description ---------------------------------------------------------------------

    @property
    def description(self) -> ArmDescription:
        """What this arm is built from: URDF, gravity, joint dynamics and payloads
        (immutable; ``Manipulator.from_description(arm.description)`` rebuilds the arm)."""
        return self._description

    @property
    def model(self) -> pin.Model:
        """The ``pinocchio.Model`` behind this arm (for power users; treat it as read-only:
        robodyn keeps a zero-gravity twin of it for V, and variants are built from
        :attr:`description`, never from the model)."""
        return self._model

    @property
    def data(self) -> pin.Data:
        """The arm's own ``pinocchio.Data``, which every method of the arm overwrites: for
        code computing on :attr:`model` in the arm's thread (robodyn's statespace and
        identification); elsewhere use :meth:`create_data`."""
        return self._data

    def create_data(self) -> pin.Data:
        """A new ``pinocchio.Data`` for :attr:`model`, for code that calls Pinocchio itself
        (one per thread; the arm's own methods use a Data of their own)."""
        return self._model.createData()

    @property
    def urdf(self) -> str:
        """The URDF text this arm was built from (without its payloads and joint dynamics
        changed by variants: see :attr:`description`)."""
        return self._description.urdf.text

    @property
    def parsed_urdf(self) -> ParsedURDF:
        """The validated URDF (its links, joints and the XML given to Pinocchio)."""
        return self._description.urdf

    @property
    def package_dirs(self) -> list[Path]:
        """Folders that ``package://`` mesh URIs resolve against (for the viewer)."""
        return list(self._description.package_dirs)

    @property
    def joint_types(self) -> list[str]:
        """URDF type of each joint: ``"revolute"``, ``"continuous"`` or ``"prismatic"``."""
        return list(self.joints.types)

    @property
    def radius_joints(self) -> list[str]:
        """Prismatic joints declared to be radii (the polar and cylindrical arms' r): the model
        ends where one reaches 0, so a simulation stops there."""
        return list(self._description.urdf.radius_joints)

    @property
    def gravity(self) -> Vector:
        """Gravitational acceleration in the world frame, shape (3,), [m/s^2]."""
        return np.array(self._model.gravity.linear, dtype=float)

    @property
    def damping(self) -> Vector:
        """Viscous friction coefficient of each joint, shape (n,), [N m s/rad] or [N s/m]."""
        return np.array(self._damping, dtype=np.float64)

    @property
    def friction(self) -> Vector:
        """Coulomb friction of each joint, shape (n,), [N m] or [N]."""
        return np.array(self._friction, dtype=np.float64)

    @property
    def position_limits(self) -> tuple[Vector, Vector]:
        """(lower, upper) joint limits, each shape (n,), [rad] or [m]; +-inf for continuous
        joints."""
        return self.joints.lower.copy(), self.joints.upper.copy()

    @property
    def body_names(self) -> list[str]:
        """The link each joint moves (its child link), in joint order."""
        return [self._description.urdf.joint(j).child for j in self.joint_names]

    @property
    def armature(self) -> Vector:
        """Rotor inertia reflected to each joint (Pinocchio's ``armature``, on M's diagonal),
        shape (n,), [kg m^2] or [kg]; zero unless set by :meth:`with_joint_dynamics`."""
        return np.array(self._armature, dtype=np.float64)

    @property
    def payloads(self) -> list[Payload]:
        """The point masses this arm carries (:meth:`with_payload`), in the order added."""
        return list(self._description.payloads)

    def with_joint_dynamics(
        self,
        *,
        armature: ArrayLike | None = None,
        damping: ArrayLike | None = None,
        friction: ArrayLike | None = None,
    ) -> Manipulator:
        """A new arm, the same (payloads included) but for its joints' armature (reflected
        rotor inertia, added to M's diagonal and to T), viscous damping and Coulomb friction,
        each shape (n,), >= 0 (None keeps this arm's). Actuated plants use it for their rigid
        part.

        Raises:
            InputError: a value that is not a finite vector of shape (n,) >= 0.
        """
        description = self._description
        return Manipulator.from_description(
            dataclasses.replace(
                description,
                armature=self._joint_values(armature, "armature", description.armature),
                damping=self._joint_values(damping, "damping", description.damping),
                friction=self._joint_values(friction, "friction", description.friction),
            )
        )

    def _joint_values(self, given: Any, name: str, current: tuple[float, ...]) -> tuple[float, ...]:
        """``given`` as a tuple of n values >= 0; ``current`` when None."""
        if given is None:
            return current
        value = self._vector(given, name)
        if (value < 0).any():
            raise self.joints.input_error(name, "values >= 0", str(np.asarray(value).tolist()))
        return tuple(float(v) for v in value)

    def with_payload(
        self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0), frame: str | None = None
    ) -> Manipulator:
        """A new arm carrying a point mass ``mass`` [kg] at ``com`` (shape (3,), [m], in the
        frame's axes) of ``frame`` (None: the tool), on top of this arm's payloads: the payload
        of robustness studies.

        Raises:
            InputError: a mass that is not a finite number >= 0, a bad com or frame.
        """
        mass = check_scalar(mass, "mass", minimum=0.0, maximum=1e9)
        offset = as_float_array(com, "com")
        if offset.shape != (3,) or not np.isfinite(offset).all() or np.abs(offset).max() > 1e9:
            raise self.joints.input_error(
                "com", "a finite position of shape (3,)", f"{offset!r:.40}"
            )
        fid = self._tool_id if frame is None else self.frame_index(frame)
        if self._model.frames[fid].parentJoint == 0:
            raise self.joints.input_error(
                "frame", "a frame that moves", f"{frame!r} (welded to the world)"
            )
        payload = Payload(mass, (float(offset[0]), float(offset[1]), float(offset[2])), frame)
        payloads = (*self._description.payloads, payload)
        return Manipulator.from_description(
            dataclasses.replace(self._description, payloads=payloads)
        )

    def __repr__(self) -> str:
        return f"Manipulator({self.name!r}, n={self.n}, joints={self.joint_names})"

    # --- dynamics --------------------------------------------------------------------------

    @stacked.rows("q", batch=stacked.inertia, inline=True)
    def M(self, q: ArrayLike) -> Matrix:
        """Inertia matrix M(q), shape (n, n), symmetric positive definite for a physical arm.

        Args:
            q: joint positions, shape (n,), [rad] or [m] per joint.
        """
        try:
            return _crba(self._model, self._data, self._config(q, "q"))
        except Stacked:
            return stacked.dispatch(Manipulator.M, self, q)

    @stacked.rows("q", "qd", batch=stacked.coriolis_vector, inline=True)
    def V(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """Coriolis and centripetal vector V(q, qd) = C(q, qd) qd, shape (n,), no gravity.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        # Pinocchio's nonLinearEffects is C qd + G; on the zero-gravity twin it is V alone.
        try:
            return _nle(
                self._model_no_gravity, self._data, self._config(q, "q"), self._vector(qd, "qd")
            )
        except Stacked:
            return stacked.dispatch(Manipulator.V, self, q, qd)

    @stacked.rows("q", "qd", batch=stacked.coriolis, inline=True)
    def C(self, q: ArrayLike, qd: ArrayLike) -> Matrix:
        """Coriolis matrix C(q, qd), shape (n, n): ``C @ qd == V`` and Mdot - 2C is
        skew-symmetric.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        try:
            return _coriolis(self._model, self._data, self._config(q, "q"), self._vector(qd, "qd"))
        except Stacked:
            return stacked.dispatch(Manipulator.C, self, q, qd)

    @stacked.rows("q", batch=stacked.gravity, inline=True)
    def G(self, q: ArrayLike) -> Vector:
        """Gravity vector G(q) = dP/dq, shape (n,), [N m] or [N].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
        """
        try:
            return _gravity(self._model, self._data, self._config(q, "q"))
        except Stacked:
            return stacked.dispatch(Manipulator.G, self, q)

    @stacked.rows("qd", batch=stacked.friction)
    def F(self, qd: ArrayLike) -> Vector:
        """Joint friction F(qd) = damping * qd + friction * sign(qd), shape (n,), [N m] or [N].

        ``sign(0) = 0``: a joint at rest feels no friction.

        Args:
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        qd = self._vector(qd, "qd")
        return self._damping * qd + self._friction * np.sign(qd)

    @stacked.rows(*_ID_NAMES, batch=stacked.inverse_dynamics, inline=True)
    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector:
        """Joint torques tau = M qdd + V + F + G, shape (n,), [N m] or [N].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            qdd: joint accelerations, shape (n,), [rad/s^2] or [m/s^2].
        """
        try:
            q, qd, qdd = self._vectors(q, qd, qdd, _ID_NAMES)
        except Stacked:
            return stacked.dispatch(Manipulator.inverse_dynamics, self, q, qd, qdd)
        config = q if self._identity_map else self._to_config(q)
        tau = _rnea(self._model, self._data, config, qd, qdd)
        if self._has_damping:
            tau += self._damping * qd
        if self._has_coulomb:
            tau += self._friction * np.sign(qd)
        return tau

    @stacked.rows(*_FD_NAMES, batch=stacked.forward_dynamics, inline=True)
    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
        """Joint accelerations qdd = M^-1 (tau - V - F - G), shape (n,), [rad/s^2] or [m/s^2].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            tau: joint torques, shape (n,), [N m] or [N].

        Raises:
            SingularInertiaError: M(q) is singular (e.g. the polar arm at r = 0).
        """
        try:
            q, qd, tau = self._vectors(q, qd, tau, _FD_NAMES)
        except Stacked:
            return stacked.dispatch(Manipulator.forward_dynamics, self, q, qd, tau)
        if self._has_damping:
            tau = tau - self._damping * qd
        if self._has_coulomb:
            tau = tau - self._friction * np.sign(qd)
        config = q if self._identity_map else self._to_config(q)
        qdd = _aba(self._model, self._data, config, qd, tau)
        if not all_finite(qdd):
            raise SingularInertiaError.at(self.name, q)
        return qdd

    def acceleration_function(
        self, data: pin.Data | None = None
    ) -> Callable[[ArrayLike, ArrayLike, ArrayLike], Vector]:
        """``qdd = fd(q, qd, tau)``, shape (n,): :meth:`forward_dynamics` computed in ``data``
        (a new Data by default), so each thread can have its own; fd checks its arguments as
        forward_dynamics does (one state, not stacked rows) and returns a fresh array.
        Integrators step through :func:`acceleration_kernel`, the same without checks.

        Raises:
            InputError: data is neither None nor a pinocchio.Data of this arm's model (and fd:
                q, qd, tau not finite of shape (n,)); SingularInertiaError (fd): M(q) singular.
        """
        model = self._model
        if data is not None and not (
            isinstance(data, pin.Data)
            and data.M.shape == (model.nv, model.nv)
            and len(data.oMi) == model.njoints
        ):
            raise InputError(
                f"data must be None or a pinocchio.Data of {self.name}'s model "
                f"(arm.create_data()), got {type(data).__name__}",
                argument="data",
                expected=f"None or {self.name}'s pinocchio.Data",
                got=type(data).__name__,
            )
        kernel, vectors, name = acceleration_kernel(self, data), self.joints.vectors, self.name

        def fd(q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
            q, qd, tau = vectors(q, qd, tau, _FD_NAMES)
            qdd = np.array(kernel(q, qd, tau), dtype=np.float64)
            if not all_finite(qdd):
                raise SingularInertiaError.at(name, q)
            return qdd

        return fd

    @stacked.rows("q", "qd")
    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> Any:
        """Kinetic energy T = qd^T M(q) qd / 2 in [J] (a float; (N,) for stacked states)."""
        config, qd = self._config(q, "q"), self._vector(qd, "qd")
        # Pinocchio 4's kinetic energy counts the armature's (rotor) energy too
        return float(pin.computeKineticEnergy(self._model, self._data, config, qd))

    @stacked.rows("q")
    def potential_energy(self, q: ArrayLike) -> Any:
        """Potential energy P(q) in [J], zero for every mass at height z = 0 of the world (a
        float; (N,) for stacked states)."""
        config = self._config(q, "q")
        return float(pin.computePotentialEnergy(self._model, self._data, config))

    # --- state-variable forms (robodyn.statespace) ---------------------------------------

    @stacked.rows("x", width=2)
    def state_space(self, x: ArrayLike) -> tuple[Vector, Matrix]:
        """(f, g) with xdot = f(x) + g(x) u for x = [q; qd], shape (2n,): f shape (2n,),
        g shape (2n, n); friction is part of f. Stacked states X (N, 2n) give (N, 2n) and
        (N, 2n, n).

        Raises:
            SingularInertiaError: M(q) is singular.
        """
        return statespace.state_space(self, self.joints.state(x, "x"))

    def linearize(
        self, q0: ArrayLike, qd0: ArrayLike | None = None, u0: ArrayLike | None = None
    ) -> tuple[Matrix, Matrix]:
        """(A, B), shapes (2n, 2n) and (2n, n), of xdot = f + g u about (q0, qd0, u0), from
        Pinocchio's analytic ABA derivatives. qd0 defaults to 0; u0 to the torque holding the
        state, ID(q0, qd0, 0).

        One state only: a block of states is an InputError.

        Raises:
            SingularInertiaError: M(q0) is singular.
        """
        return statespace.linearize(self, self._vector(q0, "q0"), qd0, u0)

    @stacked.rows("q", "qd")
    def momentum(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """Generalized momentum p = M(q) qd, shape (n,)."""
        return statespace.momentum(self, self._vector(q, "q"), self._vector(qd, "qd"))

    @stacked.rows("q", "p")
    def hamiltonian(self, q: ArrayLike, p: ArrayLike) -> float:
        """H(q, p) = p^T M(q)^-1 p / 2 + P(q), [J].

        Raises:
            SingularInertiaError: M(q) is singular.
        """
        return statespace.hamiltonian(self, self._vector(q, "q"), self._vector(p, "p"))

    @stacked.rows("q", "p", "tau")
    def hamiltonian_dynamics(
        self, q: ArrayLike, p: ArrayLike, tau: ArrayLike
    ) -> tuple[Vector, Vector]:
        """(qdot, pdot), each shape (n,): qdot = dH/dp = M^-1 p and
        pdot = -dH/dq + tau - F(qdot), computed analytically as C^T qdot - G + tau - F.

        Raises:
            SingularInertiaError: M(q) is singular.
        """
        q, p, tau = self._vector(q, "q"), self._vector(p, "p"), self._vector(tau, "tau")
        return statespace.hamiltonian_dynamics(self, q, p, tau)

    # --- kinematics and task space (robodyn.kinematics, robodyn.taskspace) ---------------------

    @property
    def frames(self) -> list[str]:
        """Names of the model's frames (links and joints of the URDF); ``frame=None`` in the
        methods below means the last of them, the tool."""
        return kinematics.frame_names(self)

    @stacked.rows("q")
    def frame_pose(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        """T_wf, shape (4, 4): the pose of ``frame`` (None: the tool) in the world at joint
        positions q (shape (n,)); world <- frame, [m]."""
        fid = self._tool_id if frame is None else self.frame_index(frame)
        _kinematics(self._model, self._data, self._config(q, "q"))
        pose: Matrix = _placement(self._model, self._data, fid).homogeneous  # a fresh array
        return pose

    @stacked.rows("q")
    def jacobian(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        """J, shape (6, n), rows [vx vy vz wx wy wz]: the velocity of the frame's origin and its
        angular velocity, both in world axes: ``[v; w] = J(q) qd``."""
        fid = self._tool_id if frame is None else self.frame_index(frame)
        J = _frame_jacobian(self._model, self._data, self._config(q, "q"), fid, _WORLD)
        return J if J.ndim == 2 else J.reshape(6, 1)  # Pinocchio gives one joint's J as (6,)

    @stacked.rows("q", "qd")
    def jacobian_dot_qd(self, q: ArrayLike, qd: ArrayLike, frame: str | None = None) -> Vector:
        """Jdot qd, shape (6,): the frame's classical acceleration at qdd = 0 (origin, then
        angular), world axes, [m/s^2] and [rad/s^2]."""
        fid = self._tool_id if frame is None else self.frame_index(frame)
        config, qd = self._config(q, "q"), self._vector(qd, "qd")
        _kinematics(self._model, self._data, config, qd, self.joints.zeros)
        acceleration = _classical(self._model, self._data, fid, _WORLD)
        return np.concatenate([acceleration.linear, acceleration.angular])

    def frame_index(self, frame: str | None) -> int:
        """Pinocchio's index of ``frame`` (None: the tool, the model's last frame).

        Raises:
            InputError: no frame of that name (the message lists close matches).
        """
        try:
            return self._frame_ids[frame]
        except (KeyError, TypeError):
            pass
        fid = kinematics.frame_id(self, frame)
        self._frame_ids[frame] = fid
        return fid

    @stacked.rows("q")
    def manipulability(self, q: ArrayLike, frame: str | None = None, axes: Any = None) -> Any:
        """sqrt(det(J J^T)) of the rows ``axes`` of J (default: :meth:`task_axes`): a float;
        (N,) for stacked states (N, n)."""
        q = self._vector(q, "q")
        return kinematics.manipulability(self, q, frame, self._axes(frame, axes))

    def task_axes(self, frame: str | None = None) -> list[str]:
        """The default task coordinates of ``frame``: all six when n >= 6, else the translations
        the frame moves along (``["x", "z"]`` for the planar textbook arms)."""
        return list(self._axes(frame, None))

    def task_space(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        frame: str | None = None,
        axes: Any = None,
        *,
        expressed_in: ArrayLike | None = None,
    ) -> taskspace.TaskSpace:
        """The dynamics of ``frame``'s coordinates ``axes`` (default :meth:`task_axes`) at
        (q, qd): ``M_y ydd + V_y + F_y + G_y = M_y J M^-1 tau`` (robodyn.taskspace).
        ``expressed_in``: T_wc (4, 4) of a fixed camera whose axes the coordinates use.

        Raises:
            SingularJacobianError: J is rank-deficient at q.
            SingularInertiaError: M(q) is singular.
        """
        fid = self._tool_id if frame is None else self.frame_index(frame)
        try:
            rows = self._rows[fid, axes if not isinstance(axes, list) else tuple(axes)]
        except (KeyError, TypeError):
            rows = tuple(kinematics.axis_indices(self, self._axes(frame, axes), frame))
            try:
                self._rows[fid, axes if not isinstance(axes, list) else tuple(axes)] = rows
            except TypeError:  # unhashable axes: resolved, not kept
                pass
        return taskspace.task_space(self, q, qd, fid, rows, expressed_in)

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
        """q, shape (n,), with ``frame_pose(q, frame) == T`` (a (4, 4) pose, or a (3,)
        position), within the joint limits, to ``tolerance``; stacked targets (N, 4, 4) or
        (N, 3) give (N, n), one seed per row (q0 (n,) or (N, n)), or with ``follow=True``
        each row seeded by the previous answer (see robodyn.kinematics.inverse_kinematics).

        Raises:
            InverseKinematicsError: out of reach (it says how close it came).
        """
        return kinematics.inverse_kinematics(
            self,
            T,
            q0,
            frame,
            tolerance=tolerance,
            max_iterations=max_iterations,
            restarts=restarts,
            follow=follow,
        )

    def _axes(self, frame: str | None, axes: Any) -> Any:
        """axes, or the frame's default axes (names), computed once per frame."""
        if axes is not None:
            return axes
        key = kinematics.frame_id(self, frame)
        if key not in self._default_axes:
            rows = kinematics.default_axes(self, frame)
            self._default_axes[key] = [kinematics.AXES[i] for i in rows]
        return self._default_axes[key]

    # --- linearity in the parameters (robodyn.identification) ------------------------------

    @stacked.rows(*_ID_NAMES)
    def regressor(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Matrix:
        """W(q, qd, qdd), shape (n, p), with ``W @ arm.parameters() == inverse_dynamics``.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            qdd: joint accelerations, shape (n,), [rad/s^2] or [m/s^2].
        """
        return identification.regressor(self, q, qd, qdd)

    @stacked.rows("q", "qd", "qd_r", "qdd_r")
    def reference_regressor(
        self, q: ArrayLike, qd: ArrayLike, qd_r: ArrayLike, qdd_r: ArrayLike
    ) -> Matrix:
        """Y(q, qd, qd_r, qdd_r), shape (n, p) ((N, n, p) for stacked rows), with
        ``Y @ arm.parameters() == M(q) qdd_r + C(q, qd) qd_r + G(q) + F(qd)``, C the Christoffel
        Coriolis matrix :meth:`C`; equal to :meth:`regressor` (q, qd, qdd_r) when qd_r = qd.
        The regressor of passivity-based and adaptive (Slotine-Li) control.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            qd_r: reference velocities, shape (n,), [rad/s] or [m/s].
            qdd_r: reference accelerations, shape (n,), [rad/s^2] or [m/s^2].
        """
        return identification.reference_regressor(self, q, qd, qd_r, qdd_r)

    def parameters(self) -> Vector:
        """phi, shape (p,) with p = 13 n: per joint, the 10 inertial parameters of the body it
        moves, then per joint damping, friction and armature (see robodyn.identification)."""
        return identification.parameters(self)

    def parameter_names(self) -> list[str]:
        """Names of the entries of :meth:`parameters`, e.g. ``"link1.m"``, ``"theta1.damping"``."""
        return identification.parameter_names(self)

    # --- q (one angle per continuous joint) <-> Pinocchio's configuration -------------------

    @stacked.rows("q", batch=stacked.to_pinocchio)
    def to_pinocchio(self, q: ArrayLike) -> Vector:
        """Pinocchio's configuration, shape (model.nq,), for joint positions q, shape (n,):
        a continuous joint's angle becomes (cos, sin); (N, nq) for stacked q (N, n)."""
        return np.array(self.joints.to_config(self._vector(q, "q")), dtype=float)

    def from_pinocchio(self, config: ArrayLike) -> Vector:
        """Joint positions q, shape (n,), from Pinocchio's configuration, shape (model.nq,);
        (N, n) for stacked configurations (N, nq)."""
        return self.joints.from_config(config)


def _build_model(parsed: ParsedURDF, source: str) -> pin.Model:
    """Pinocchio's fixed-base model of a validated URDF, its parser's errors in our words.

    urdfdom reports some faults (a number it cannot read) on stderr and builds the model
    anyway, with that value zero: any error it prints refuses the model, except about visual
    or collision geometry, which dynamics never use (the viewer reports those).
    """
    failure: Exception | None = None
    with captured_stderr() as stderr:
        try:
            model = pin.buildModelFromXML(parsed.xml)
        except (RuntimeError, ValueError) as err:
            failure = err
    complaint = parser_reason(stderr.getvalue())
    if failure is None and (not complaint or _geometry_only(complaint)):
        return model
    reason = complaint or "its URDF parser rejected the model"
    raise URDFError(
        f"{source}: Pinocchio cannot build robot {parsed.name!r}: {reason}"
    ) from failure


def acceleration_kernel(
    arm: Manipulator, data: pin.Data | None = None
) -> Callable[[Vector, Vector, Vector], Vector]:
    """``qdd = fd(q, qd, tau)``: the arm's forward dynamics without argument checks, robodyn's
    internal interface for its integrators (robodyn.simulation), which make their own float64
    arrays of shape (n,); users call ``arm.acceleration_function``. It computes in ``data`` (a
    new Data by default), so each thread can have its own. Its result is non-finite where M(q)
    is singular; it is Pinocchio's ABA itself when no friction or continuous joint needs
    adding (then it returns a view into ``data``: copy what you keep)."""
    model, data = arm._model, data if data is not None else arm.create_data()
    if arm._identity_map and not (arm._has_damping or arm._has_coulomb):
        return functools.partial(_aba, model, data)
    aba, to_config = _aba, arm.joints.to_config
    damping, coulomb = arm._damping, arm._friction
    has_damping, has_coulomb = arm._has_damping, arm._has_coulomb
    identity = arm.joints.identity_map

    def fd(q: Vector, qd: Vector, tau: Vector) -> Vector:
        if has_damping:
            tau = tau - damping * qd
        if has_coulomb:
            tau = tau - coulomb * np.sign(qd)
        return aba(model, data, q if identity else to_config(q), qd, tau)

    return fd


def _geometry_only(complaint: str) -> bool:
    """True when each of urdfdom's complaints ends in a visual or collision element."""
    ends = [part for part in complaint.split("; ") if part.startswith("Could not parse")]
    return bool(ends) and all(" visual element" in e or " collision element" in e for e in ends)


def _package_dirs(value: Any) -> tuple[Path, ...]:
    """The folders ``package://`` URIs resolve against: a sequence of paths (not one str).

    Raises:
        InputError: anything else.
    """
    if isinstance(value, (str, bytes, os.PathLike)) or not isinstance(value, (list, tuple)):
        raise InputError(
            f"package_dirs must be a list of folders, got {type(value).__name__}",
            argument="package_dirs",
            expected="a list or tuple of str or pathlib.Path",
            got=type(value).__name__,
        )
    return tuple(check_path(d, "package_dirs entry") for d in value)
