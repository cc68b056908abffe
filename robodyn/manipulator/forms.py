"""An arm's energies, state-variable forms (robodyn.statespace: the state space, the
Hamiltonian form) and its linearity in the parameters (robodyn.identification: the
regressors). Each method takes one state or stacked rows (robodyn.stacked)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn import identification, stacked, statespace
from robodyn.manipulator.core import ArmCore

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
_QQD, _QP, _QPT = ("q", "qd"), ("q", "p"), ("q", "p", "tau")
_ID_NAMES = ("q", "qd", "qdd")
_REFERENCE_NAMES = ("q", "qd", "qd_r", "qdd_r")


class Forms(ArmCore):
    """Energies, state-variable forms and regressors of an arm (see the module)."""

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> Any:
        """Kinetic energy T = qd^T M(q) qd / 2 in [J] (a float; (N,) for stacked states)."""
        config = self._single_config(q, "q")
        if config is None or (velocity := self._single(qd, "qd")) is None:
            return stacked.answer(stacked.kinetic_energy, self, (q, qd), _QQD)
        # Pinocchio 4's kinetic energy counts the armature's (rotor) energy too
        return float(pin.computeKineticEnergy(self._model, self._data, config, velocity))

    def potential_energy(self, q: ArrayLike) -> Any:
        """Potential energy P(q) in [J], zero for every mass at height z = 0 of the world (a
        float; (N,) for stacked states)."""
        config = self._single_config(q, "q")
        if config is None:
            return stacked.answer(stacked.potential_energy, self, (q,), ("q",))
        return float(pin.computePotentialEnergy(self._model, self._data, config))

    def state_space(self, x: ArrayLike) -> tuple[Vector, Matrix]:
        """(f, g) with xdot = f(x) + g(x) u for x = [q; qd], shape (2n,): f shape (2n,),
        g shape (2n, n); friction is part of f. Stacked states X (N, 2n) give (N, 2n) and
        (N, 2n, n).

        Raises:
            SingularInertiaError: M(q) is singular.
        """
        state = self.joints.single_state(x, "x")
        if state is None:
            return stacked.answer(stacked.state_space, self, (x,), ("x",), width=2)
        return statespace.state_space(self, state)  # type: ignore[arg-type]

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
        return statespace.linearize(self, self._vector(q0, "q0"), qd0, u0)  # type: ignore[arg-type]

    def momentum(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """Generalized momentum p = M(q) qd, shape (n,)."""
        checked = self.joints.all_single((q, qd), _QQD)
        if checked is None:
            return stacked.answer(stacked.momentum, self, (q, qd), _QQD)
        return statespace.momentum(self, *checked)  # type: ignore[arg-type]

    def hamiltonian(self, q: ArrayLike, p: ArrayLike) -> Any:
        """H(q, p) = p^T M(q)^-1 p / 2 + P(q), [J] (a float; (N,) for stacked rows).

        Raises:
            SingularInertiaError: M(q) is singular.
        """
        checked = self.joints.all_single((q, p), _QP)
        if checked is None:
            return stacked.answer(stacked.hamiltonian, self, (q, p), _QP)
        return statespace.hamiltonian(self, *checked)  # type: ignore[arg-type]

    def hamiltonian_dynamics(
        self, q: ArrayLike, p: ArrayLike, tau: ArrayLike
    ) -> tuple[Vector, Vector]:
        """(qdot, pdot), each shape (n,): qdot = dH/dp = M^-1 p and
        pdot = -dH/dq + tau - F(qdot), computed analytically as C^T qdot - G + tau - F.

        Raises:
            SingularInertiaError: M(q) is singular.
        """
        checked = self.joints.all_single((q, p, tau), _QPT)
        if checked is None:
            answer = stacked.answer(stacked.hamiltonian_dynamics, self, (q, p, tau), _QPT)
            return answer
        return statespace.hamiltonian_dynamics(self, *checked)  # type: ignore[arg-type]

    def regressor(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Matrix:
        """W(q, qd, qdd), shape (n, p), with ``W @ arm.parameters() == inverse_dynamics``;
        (N, n, p) for stacked rows.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            qdd: joint accelerations, shape (n,), [rad/s^2] or [m/s^2].
        """
        checked = self.joints.all_single((q, qd, qdd), _ID_NAMES)
        if checked is None:
            answer = stacked.answer(stacked.regressor, self, (q, qd, qdd), _ID_NAMES)
            return answer
        return identification.regressor(self, *checked)  # type: ignore[arg-type]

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
        values = (q, qd, qd_r, qdd_r)
        checked = self.joints.all_single(values, _REFERENCE_NAMES)
        if checked is None:
            answer = stacked.answer(stacked.regressor, self, values, _REFERENCE_NAMES)
            return answer
        return identification.reference_regressor(self, *checked)  # type: ignore[arg-type]

    def parameters(self) -> Vector:
        """phi, shape (p,) with p = 13 n: per joint, the 10 inertial parameters of the body it
        moves, then per joint damping, friction and armature (see robodyn.identification)."""
        return identification.parameters(self)  # type: ignore[arg-type]

    def parameter_names(self) -> list[str]:
        """Names of the entries of :meth:`parameters`, e.g. ``"link1.m"``, ``"theta1.damping"``."""
        return identification.parameter_names(self)  # type: ignore[arg-type]
