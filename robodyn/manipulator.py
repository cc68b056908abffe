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

A Manipulator is not thread-safe: it reuses one ``pinocchio.Data`` per model.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn import identification, statespace
from robodyn.checks import as_float_array, check_scalar
from robodyn.errors import InputError, SingularInertiaError, URDFError
from robodyn.urdf import ParsedURDF, captured_stderr, parse_urdf, parser_reason

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_ndarray = np.ndarray
_F64 = np.dtype(np.float64)
_crba = pin.crba
_nle = pin.nonLinearEffects
_gravity = pin.computeGeneralizedGravity
_coriolis = pin.computeCoriolisMatrix
_rnea = pin.rnea
_aba = pin.aba


class Manipulator:
    """A fixed-base manipulator: its URDF, its Pinocchio model and its dynamics.

    Build one with :func:`robodyn.load`, :func:`robodyn.from_urdf_string` or the textbook arms
    of :mod:`robodyn.arms`; the constructor takes URDF text.

    Args:
        urdf: URDF text (or an already validated :class:`~robodyn.urdf.ParsedURDF`).
        name: the robot's name; defaults to the URDF's ``<robot name=...>``.
        gravity: gravitational acceleration g >= 0 in [m/s^2], acting along the world's -z.
        source: how to name the URDF in error messages (a path, say).
        validate_inertia: reject moving links whose inertia is not physical (not positive
            semi-definite, or breaking the triangle inequality); masses are always checked.
        package_dirs: folders that ``package://`` mesh URIs resolve against (for the viewer).

    Raises:
        URDFError: the URDF is malformed, not a URDF, or an inconsistent model.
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
        if isinstance(urdf, ParsedURDF):
            parsed = urdf
        else:
            parsed = parse_urdf(urdf, source, validate_inertia=validate_inertia)
        g = check_scalar(gravity, "gravity", minimum=0.0)
        model = _build_model(parsed, source)
        model.name = name or parsed.name
        model.gravity = pin.Motion(np.array([0.0, 0.0, -g]), np.zeros(3))
        self._parsed = parsed
        self.package_dirs: list[Path] = [Path(d) for d in package_dirs]
        self._model = model
        self._data = model.createData()
        # V = nonLinearEffects without gravity: one pass on a zero-gravity twin of the model.
        self._model_no_gravity = pin.Model(model)
        self._model_no_gravity.gravity = pin.Motion.Zero()
        self._data_no_gravity = self._model_no_gravity.createData()

        self.name: str = model.name
        self.n: int = model.nv
        self.joint_names: list[str] = list(model.names)[1:]
        self._shape = (self.n,)
        joints = [parsed.joint(j) for j in self.joint_names]
        self._damping = np.array([j.damping for j in joints], dtype=float)
        self._friction = np.array([j.friction for j in joints], dtype=float)
        model.damping = self._damping.copy()
        model.friction = self._friction.copy()
        self._has_damping = bool(self._damping.any())
        self._has_coulomb = bool(self._friction.any())
        self._joint_types = [j.type for j in joints]
        self._setup_configuration_map()

    # --- description ---------------------------------------------------------------------

    @property
    def model(self) -> pin.Model:
        """The ``pinocchio.Model`` behind this arm (for power users; treat it as read-only:
        robodyn keeps a zero-gravity twin of it for V)."""
        return self._model

    @property
    def urdf(self) -> str:
        """The URDF text this arm was built from."""
        return self._parsed.text

    @property
    def joint_types(self) -> list[str]:
        """URDF type of each joint: ``"revolute"``, ``"continuous"`` or ``"prismatic"``."""
        return list(self._joint_types)

    @property
    def gravity(self) -> Vector:
        """Gravitational acceleration in the world frame, shape (3,), [m/s^2]."""
        return np.array(self._model.gravity.linear, dtype=float)

    @property
    def damping(self) -> Vector:
        """Viscous friction coefficient of each joint, shape (n,), [N m s/rad] or [N s/m]."""
        return self._damping.copy()

    @property
    def friction(self) -> Vector:
        """Coulomb friction of each joint, shape (n,), [N m] or [N]."""
        return self._friction.copy()

    @property
    def position_limits(self) -> tuple[Vector, Vector]:
        """(lower, upper) joint limits, each shape (n,), [rad] or [m]; +-inf for continuous
        joints."""
        return self._lower.copy(), self._upper.copy()

    def __repr__(self) -> str:
        return f"Manipulator({self.name!r}, n={self.n}, joints={self.joint_names})"

    # --- dynamics --------------------------------------------------------------------------

    def M(self, q: ArrayLike) -> Matrix:
        """Inertia matrix M(q), shape (n, n), symmetric positive definite for a physical arm.

        Args:
            q: joint positions, shape (n,), [rad] or [m] per joint.
        """
        return _crba(self._model, self._data, self._config(q, "q"))

    def V(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """Coriolis and centripetal vector V(q, qd) = C(q, qd) qd, shape (n,), no gravity.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        # Pinocchio's nonLinearEffects is C qd + G; on the zero-gravity twin it is V alone.
        return _nle(
            self._model_no_gravity,
            self._data_no_gravity,
            self._config(q, "q"),
            self._vector(qd, "qd"),
        )

    def C(self, q: ArrayLike, qd: ArrayLike) -> Matrix:
        """Coriolis matrix C(q, qd), shape (n, n): ``C @ qd == V`` and Mdot - 2C is
        skew-symmetric.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        return _coriolis(self._model, self._data, self._config(q, "q"), self._vector(qd, "qd"))

    def G(self, q: ArrayLike) -> Vector:
        """Gravity vector G(q) = dP/dq, shape (n,), [N m] or [N].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
        """
        return _gravity(self._model, self._data, self._config(q, "q"))

    def F(self, qd: ArrayLike) -> Vector:
        """Joint friction F(qd) = damping * qd + friction * sign(qd), shape (n,), [N m] or [N].

        ``sign(0) = 0``: a joint at rest feels no friction.

        Args:
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        qd = self._vector(qd, "qd")
        return self._damping * qd + self._friction * np.sign(qd)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector:
        """Joint torques tau = M qdd + V + F + G, shape (n,), [N m] or [N].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            qdd: joint accelerations, shape (n,), [rad/s^2] or [m/s^2].
        """
        qd = self._vector(qd, "qd")
        tau = _rnea(self._model, self._data, self._config(q, "q"), qd, self._vector(qdd, "qdd"))
        if self._has_damping:
            tau += self._damping * qd
        if self._has_coulomb:
            tau += self._friction * np.sign(qd)
        return tau

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
        """Joint accelerations qdd = M^-1 (tau - V - F - G), shape (n,), [rad/s^2] or [m/s^2].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            tau: joint torques, shape (n,), [N m] or [N].

        Raises:
            SingularInertiaError: M(q) is singular (e.g. the polar arm at r = 0).
        """
        qd = self._vector(qd, "qd")
        tau = self._vector(tau, "tau")
        if self._has_damping:
            tau = tau - self._damping * qd
        if self._has_coulomb:
            tau = tau - self._friction * np.sign(qd)
        qdd = _aba(self._model, self._data, self._config(q, "q"), qd, tau)
        total = sum(qdd.tolist())
        if total - total != 0.0 and not np.isfinite(qdd).all():
            raise self._singular(q)
        return qdd

    def _acceleration(self, q: Vector, qd: Vector, tau: Vector) -> Vector:
        """forward_dynamics without argument checks, for robodyn's integrators, which made
        the (float64, shape (n,)) arguments themselves; non-finite where M(q) is singular."""
        if self._has_damping:
            tau = tau - self._damping * qd
        if self._has_coulomb:
            tau = tau - self._friction * np.sign(qd)
        config = q if self._identity_map else self._config_via_map(q, "q")
        return _aba(self._model, self._data, config, qd, tau)

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """Kinetic energy T = qd^T M(q) qd / 2 in [J]."""
        qd = self._vector(qd, "qd")
        return 0.5 * float(qd @ (self.M(q) @ qd))

    def potential_energy(self, q: ArrayLike) -> float:
        """Potential energy P(q) in [J], zero for every mass at height z = 0 of the world."""
        return float(pin.computePotentialEnergy(self._model, self._data, self._config(q, "q")))

    # --- state-variable forms (robodyn.statespace) ---------------------------------------

    def state_space(self, x: ArrayLike) -> tuple[Vector, Matrix]:
        """(f, g) with xdot = f(x) + g(x) u for x = [q; qd], shape (2n,): f shape (2n,),
        g shape (2n, n); friction is part of f.

        Raises:
            SingularInertiaError: M(q) is singular.
        """
        return statespace.state_space(self, x)

    def linearize(
        self, q0: ArrayLike, qd0: ArrayLike | None = None, u0: ArrayLike | None = None
    ) -> tuple[Matrix, Matrix]:
        """(A, B), shapes (2n, 2n) and (2n, n), of xdot = f + g u about (q0, qd0, u0), from
        Pinocchio's analytic ABA derivatives. qd0 defaults to 0; u0 to the torque holding the
        state, ID(q0, qd0, 0)."""
        return statespace.linearize(self, q0, qd0, u0)

    def momentum(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """Generalized momentum p = M(q) qd, shape (n,)."""
        return statespace.momentum(self, q, qd)

    def hamiltonian(self, q: ArrayLike, p: ArrayLike) -> float:
        """H(q, p) = p^T M(q)^-1 p / 2 + P(q), [J]."""
        return statespace.hamiltonian(self, q, p)

    def hamiltonian_dynamics(
        self, q: ArrayLike, p: ArrayLike, tau: ArrayLike
    ) -> tuple[Vector, Vector]:
        """(qdot, pdot), each shape (n,): qdot = dH/dp = M^-1 p and
        pdot = -dH/dq + tau - F(qdot), computed analytically as C^T qdot - G + tau - F."""
        return statespace.hamiltonian_dynamics(self, q, p, tau)

    # --- linearity in the parameters (robodyn.identification) ------------------------------

    def regressor(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Matrix:
        """W(q, qd, qdd), shape (n, p), with ``W @ arm.parameters() == inverse_dynamics``.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            qdd: joint accelerations, shape (n,), [rad/s^2] or [m/s^2].
        """
        return identification.regressor(self, q, qd, qdd)

    def parameters(self) -> Vector:
        """phi, shape (p,) with p = 13 n: per joint, the 10 inertial parameters of the body it
        moves, then per joint damping, friction and armature (see robodyn.identification)."""
        return identification.parameters(self)

    def parameter_names(self) -> list[str]:
        """Names of the entries of :meth:`parameters`, e.g. ``"link1.m"``, ``"theta1.damping"``."""
        return identification.parameter_names(self)

    @property
    def body_names(self) -> list[str]:
        """The link each joint moves (its child link), in joint order."""
        return [self._parsed.joint(j).child for j in self.joint_names]

    # --- argument checks -------------------------------------------------------------------

    def _vector(self, x: Any, name: str) -> Vector:
        """``x`` as a finite float64 array of shape (n,); such an array passes uncopied.

        The fast path costs about 0.25 us: a float64 array's values as a list, and their sum,
        which is finite only if every value is (a 2-D array's rows make ``sum`` fail).
        """
        try:
            if x.dtype is _F64:
                values = x.tolist()
                total = sum(values)
                if total - total == 0.0 and len(values) == self.n:
                    return x
        except (AttributeError, TypeError):
            pass
        return self._checked(x, name)

    def _checked(self, x: Any, name: str) -> Vector:
        """The slow path of :meth:`_vector`: convert, or raise saying what is wrong."""
        x = self._coerce(x, name)
        if not np.isfinite(x).all():
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(x))]
            raise InputError(
                f"{name} holds NaN or infinity at joint{'s' if len(bad) > 1 else ''} "
                f"{', '.join(bad)}; expected finite numbers",
                argument=name,
                expected="finite numbers",
                got=np.array2string(x, precision=4),
            )
        return x

    def _coerce(self, x: Any, name: str) -> Vector:
        raw = as_float_array(x, name)
        if raw.shape != self._shape:
            raise self._input_error(name, f"shape {self._shape}", f"shape {raw.shape}")
        return raw

    def _input_error(self, name: str, expected: str, got: str) -> InputError:
        joints = ", ".join(self.joint_names[:8]) + (", ..." if self.n > 8 else "")
        return InputError(
            f"{name} has {got}, expected {expected} for {self.name} (joints: {joints})",
            argument=name,
            expected=expected,
            got=got,
        )

    def _singular(self, q: Any) -> SingularInertiaError:
        q = np.asarray(q, dtype=float)
        return SingularInertiaError(
            f"M(q) of {self.name} is singular at q = {np.array2string(q, precision=6)}: "
            "forward dynamics needs an invertible inertia matrix (a joint whose motion moves "
            "no mass, e.g. the polar arm at r = 0)",
            q=q,
        )

    # --- q (one angle per continuous joint) <-> Pinocchio's configuration -------------------

    def _setup_configuration_map(self) -> None:
        model = self._model
        lower, upper = [], []
        # Pinocchio orders joints' q and v entries alike, so a walk in joint order maps them.
        self._continuous = [jtype == "continuous" for jtype in self._joint_types]
        self._cont_v, self._cos_q, self._sin_q, self._lin_v, self._lin_q = [], [], [], [], []
        for joint, continuous in zip(list(model.joints)[1:], self._continuous):
            iq, iv = joint.idx_q, joint.idx_v
            if continuous:
                self._cont_v.append(iv)
                self._cos_q.append(iq)
                self._sin_q.append(iq + 1)
                lower.append(-math.inf)
                upper.append(math.inf)
            else:
                self._lin_v.append(iv)
                self._lin_q.append(iq)
                lower.append(float(model.lowerPositionLimit[iq]))
                upper.append(float(model.upperPositionLimit[iq]))
        self._lower = np.array(lower, dtype=float)
        self._upper = np.array(upper, dtype=float)
        # _config(q, "q"): checked q as Pinocchio's configuration; q itself when nq == nv.
        self._identity_map = model.nq == model.nv
        self._config = self._vector if self._identity_map else self._config_via_map

    def _config_via_map(self, q: Any, name: str) -> Vector:
        """Checked q, shape (n,), as Pinocchio's configuration vector, shape (nq,); used as
        ``_config`` when some joint is continuous (otherwise ``_config`` is ``_vector``)."""
        config: list[float] = []
        for angle, continuous in zip(self._vector(q, name).tolist(), self._continuous):
            if continuous:
                config += (math.cos(angle), math.sin(angle))
            else:
                config.append(angle)
        return np.array(config)

    def to_pinocchio(self, q: ArrayLike) -> Vector:
        """Pinocchio's configuration, shape (model.nq,), for joint positions q, shape (n,):
        a continuous joint's angle becomes (cos, sin)."""
        return self._config_via_map(q, "q")

    def from_pinocchio(self, config: ArrayLike) -> Vector:
        """Joint positions q, shape (n,), from Pinocchio's configuration, shape (model.nq,)."""
        config = np.asarray(config, dtype=float)
        if config.shape != (self._model.nq,):
            raise self._input_error("config", f"shape ({self._model.nq},)", f"shape {config.shape}")
        q = np.empty(self.n)
        q[self._lin_v] = config[self._lin_q]
        q[self._cont_v] = np.arctan2(config[self._sin_q], config[self._cos_q])
        return q


def _build_model(parsed: ParsedURDF, source: str) -> pin.Model:
    """Pinocchio's fixed-base model of a validated URDF, its parser's errors in our words."""
    with captured_stderr() as stderr:
        try:
            return pin.buildModelFromXML(parsed.xml)
        except (RuntimeError, ValueError) as err:
            failure = err
    reason = parser_reason(stderr.getvalue()) or "its URDF parser rejected the model"
    raise URDFError(
        f"{source}: Pinocchio cannot build robot {parsed.name!r}: {reason}"
    ) from failure
