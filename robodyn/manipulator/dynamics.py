"""The joint-space dynamics of an arm (Lewis, Dawson & Abdallah, ch. 2):

    tau = M(q) qdd + V(q, qd) + F(qd) + G(q)

M is the joint-space inertia matrix (Pinocchio's CRBA, armature included), V the Coriolis and
centripetal vector (no gravity), F joint friction (robodyn.friction) and G gravity.
Pinocchio's ``nonLinearEffects`` is ``C(q, qd) qd + G(q)``; robodyn computes V in one pass as
the nonlinear effects of a zero-gravity twin of the model, so V never pays for a second
gravity pass.

Each method takes one state, shape (n,), or stacked rows (N, n): the argument check answers
None for rows (``arm.joints.single``), and the method hands them to robodyn.stacked.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn import stacked
from robodyn.checks import all_finite, refused
from robodyn.errors import SingularInertiaError
from robodyn.friction import friction_law
from robodyn.manipulator.algorithms import aba as _aba
from robodyn.manipulator.algorithms import coriolis_matrix as _coriolis
from robodyn.manipulator.algorithms import crba as _crba
from robodyn.manipulator.algorithms import generalized_gravity as _gravity
from robodyn.manipulator.algorithms import non_linear_effects as _nle
from robodyn.manipulator.algorithms import rnea as _rnea
from robodyn.manipulator.core import ArmCore

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_Q, _QQD, _QD = ("q",), ("q", "qd"), ("qd",)
_ID_NAMES = ("q", "qd", "qdd")
_FD_NAMES = ("q", "qd", "tau")


class Dynamics(ArmCore):
    """M, V, C, G, F, inverse and forward dynamics of an arm (see the module)."""

    def M(self, q: ArrayLike) -> Matrix:
        """Inertia matrix M(q), shape (n, n), symmetric positive definite for a physical arm;
        (N, n, n) for stacked rows.

        Args:
            q: joint positions, shape (n,), [rad] or [m] per joint.
        """
        config = self._single_config(q, "q")
        if config is None:
            return stacked.answer(stacked.inertia, self, (q,), _Q)
        return _crba(self._model, self._data, config)

    def V(self, q: ArrayLike, qd: ArrayLike) -> Vector:
        """Coriolis and centripetal vector V(q, qd) = C(q, qd) qd, shape (n,), no gravity.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        config = self._single_config(q, "q")
        if config is None or (velocity := self._single(qd, "qd")) is None:
            answer = stacked.answer(stacked.coriolis_vector, self, (q, qd), _QQD)
            return answer
        # Pinocchio's nonLinearEffects is C qd + G; on the zero-gravity twin it is V alone.
        return _nle(self._model_no_gravity, self._data, config, velocity)

    def C(self, q: ArrayLike, qd: ArrayLike) -> Matrix:
        """Coriolis matrix C(q, qd), shape (n, n): ``C @ qd == V`` and Mdot - 2C is
        skew-symmetric.

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        config = self._single_config(q, "q")
        if config is None or (velocity := self._single(qd, "qd")) is None:
            return stacked.answer(stacked.coriolis, self, (q, qd), _QQD)
        return _coriolis(self._model, self._data, config, velocity)

    def G(self, q: ArrayLike) -> Vector:
        """Gravity vector G(q) = dP/dq, shape (n,), [N m] or [N].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
        """
        config = self._single_config(q, "q")
        if config is None:
            return stacked.answer(stacked.gravity, self, (q,), _Q)
        return _gravity(self._model, self._data, config)

    def F(self, qd: ArrayLike) -> Vector:
        """Joint friction F(qd) = damping * qd + friction * sign(qd), shape (n,), [N m] or [N]
        (robodyn.friction). ``sign(0) = 0``: a joint at rest feels no friction.

        Args:
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
        """
        velocity = self._single(qd, "qd")
        if velocity is None:
            return stacked.answer(stacked.friction, self, (qd,), _QD)
        law = self._friction_law
        return np.zeros(self.n) if law is None else law(velocity)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Vector:
        """Joint torques tau = M qdd + V + F + G, shape (n,), [N m] or [N].

        Args:
            q: joint positions, shape (n,), [rad] or [m].
            qd: joint velocities, shape (n,), [rad/s] or [m/s].
            qdd: joint accelerations, shape (n,), [rad/s^2] or [m/s^2].
        """
        checked = self._singles(q, qd, qdd, _ID_NAMES)
        if checked is None:
            answer = stacked.answer(stacked.inverse_dynamics, self, (q, qd, qdd), _ID_NAMES)
            return answer
        q, qd, qdd = checked
        config = q if self._identity_map else self._to_config(q)
        tau = _rnea(self._model, self._data, config, qd, qdd)
        law = self._friction_law
        if law is not None:
            tau += law(qd)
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
        checked = self._singles(q, qd, tau, _FD_NAMES)
        if checked is None:
            answer = stacked.answer(stacked.forward_dynamics, self, (q, qd, tau), _FD_NAMES)
            return answer
        q, qd, tau = checked
        law = self._friction_law
        if law is not None:
            tau = tau - law(qd)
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
            raise refused(
                "data",
                f"None or {self.name}'s pinocchio.Data",
                type(data).__name__,
                f"data must be None or a pinocchio.Data of {self.name}'s model "
                f"(arm.create_data()), got {type(data).__name__}",
            )
        kernel, vectors, name = acceleration_kernel(self, data), self.joints.vectors, self.name

        def fd(q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> Vector:
            q, qd, tau = vectors(q, qd, tau, _FD_NAMES)
            qdd = np.array(kernel(q, qd, tau), dtype=np.float64)
            if not all_finite(qdd):
                raise SingularInertiaError.at(name, q)
            return qdd

        return fd


def acceleration_kernel(
    arm: Any, data: pin.Data | None = None
) -> Callable[[Vector, Vector, Vector], Vector]:
    """``qdd = fd(q, qd, tau)``: the arm's forward dynamics without argument checks, robodyn's
    internal interface for its integrators (robodyn.simulation), which make their own float64
    arrays of shape (n,); users call ``arm.acceleration_function``. It computes in ``data`` (a
    new Data by default), so each thread can have its own. Its result is non-finite where M(q)
    is singular; it is Pinocchio's ABA itself when no friction or continuous joint needs
    adding (then it returns a view into ``data``: copy what you keep)."""
    model, data = arm.model, data if data is not None else arm.create_data()
    law, joints = friction_law(arm.damping, arm.friction), arm.joints
    if joints.identity_map and law is None:
        return functools.partial(_aba, model, data)
    aba, to_config = _aba, joints.to_config

    def fd(q: Vector, qd: Vector, tau: Vector) -> Vector:
        return aba(model, data, to_config(q), qd, tau if law is None else tau - law(qd))

    return fd
