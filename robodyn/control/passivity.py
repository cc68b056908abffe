"""Passivity-based control with known parameters (Slotine-Li's law without adaptation).

With e = q_d - q, the reference velocity qd_r = qd_d + Lambda e, its derivative
qdd_r = qdd_d + Lambda e_dot and the sliding variable s = qd - qd_r (= -(e_dot + Lambda e)):

    tau = Y(q, qd, qd_r, qdd_r) theta - Kd s = M qdd_r + C(q, qd) qd_r + G + F(qd) - Kd s,

Y the reference regressor (``arm.reference_regressor``) and theta = ``arm.parameters()``. On the
exact model the closed loop is M s_dot + C s + Kd s = 0: it uses the linearity in the
parameters and the skew symmetry of Mdot - 2C (Table 2.3-1), C the Christoffel Coriolis matrix.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import check_scalar
from robodyn.control.base import Array, checked_memory
from robodyn.control.sliding import (
    SlidingLaw,
    finite_result,
    inertia_matrix,
    quadratic,
    sliding,
    true_parameters,
)

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.manipulator import Manipulator


class PassivityBased(SlidingLaw):
    """Passivity-based control with known parameters (see the module):
    tau = Y(q, qd, qd_r, qdd_r) theta - Kd s, theta = ``arm.parameters()`` of the arm it was
    built on. On that model e and e_dot converge to zero exponentially.

    Args:
        arm: the model (an arm, or a plant: then tau is what its actuators add).
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Lambda: the sliding surface's slope, scalar or shape (n,), [1/s].
        Kd: the damping on s, scalar or shape (n,), [N m s/rad] or [N s/m].

    Stacked states (B, n) and per-run gains (B, n) work as for the other controllers.
    """

    def __init__(
        self, arm: Manipulator | Plant, reference: Any, Lambda: ArrayLike, Kd: ArrayLike
    ) -> None:
        super().__init__(arm, reference, Lambda, Kd)
        self.theta = arm.parameters()

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        """tau, shape (n,) or (B, n)."""
        q, qd, _, qd_r, qdd_r, s = sliding(self, t, q, qd)
        Y = self.arm.reference_regressor(q, qd, qd_r, qdd_r)
        return finite_result(self, t, Y @ self.theta - self.Kd * s, "torque")

    def lyapunov(self, t: float, q: Any, qd: Any, z: Any = None, parameters: Any = None) -> Array:
        """V = 1/2 s^T M s + e^T Lambda Kd e (float, or shape (B,) for stacked states).

        On the model (M of ``parameters``, shape (p,), or None: the controller's own) with
        diagonal gains, V_dot = -(e_dot^T Kd e_dot + e^T Lambda Kd Lambda e) <= 0, from
        M s_dot + C s + Kd s = 0, the skew symmetry of Mdot - 2C and e_dot = -s - Lambda e.
        z: None or the empty state (shape (0,) or (B, 0)); the law has none.

        Raises:
            InputError: bad t, states, z or parameters.
        """
        check_scalar(t, "t", what="time", maximum=1e9)
        q, qd, e, _, _, s = sliding(self, t, q, qd)
        if z is not None:
            checked_memory(self, z, q)
        theta = None if parameters is None else true_parameters(self.arm, parameters)
        M = inertia_matrix(self.arm, q, theta)
        V = quadratic(s, M) + np.sum(e * self.Lambda * self.Kd * e, axis=-1)
        return finite_result(self, t, V, "Lyapunov function")
