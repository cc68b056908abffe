"""Joint-space controllers without memory: PD, PD plus gravity and computed torque (PID, with
memory, is :mod:`robodyn.control.pid`).

Gains are scalars or shape (n,) (one per joint). Set points are vectors of shape (n,), or
references ``reference(t) -> (q_d, qd_d, qdd_d)`` from :mod:`robodyn.trajectory`.

- ``PD(Kp, Kv, q_ref)``: tau = Kp (q_d - q) + Kv (qd_d - qd); with a fixed set point,
  tau = Kp (q_ref - q) - Kv qd.
- ``PDGravity(arm, Kp, Kv, q_ref)``: PD plus gravity compensation G(q).
- ``ComputedTorque(arm, reference, Kp, Kv)``: feedback linearization,
  tau = M (qdd_d + Kv e_dot + Kp e) + V + F + G with e = q_d - q: one inverse-dynamics pass.

Each takes stacked states (B, n) and per-run gains (B, n) (``takes_rows``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import all_finite, check_arm, refused
from robodyn.control.base import (
    Array,
    Controller,
    as_reference,
    finite_states_error,
    gain,
    joint_states,
)

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator


class PD(Controller):
    """tau = Kp (q_d - q) + Kv (qd_d - qd).

    Args:
        Kp: position gain, scalar or shape (n,), [N m/rad] or [N/m].
        Kv: velocity gain, scalar or shape (n,), [N m s/rad] or [N s/m].
        q_ref: set point, shape (n,), or a reference ``reference(t) -> (q_d, qd_d, qdd_d)``.
    """

    takes_rows = True

    def __init__(self, Kp: ArrayLike, Kv: ArrayLike, q_ref: Any, n: int | None = None) -> None:
        self.reference = as_reference(q_ref, n)
        size = n if n is not None else len(self.reference(0.0)[0])
        self.Kp = gain(Kp, "Kp", size)
        self.Kv = gain(Kv, "Kv", size)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q_d, qd_d, _ = self.reference(t)
        q, qd = joint_states(self, q, qd, self.Kp.shape[-1])
        tau = self.Kp * (q_d - q) + self.Kv * (qd_d - qd)
        if not (all_finite(tau) if tau.ndim == 1 else np.isfinite(tau).all()):
            raise finite_states_error(self, q, qd)
        return tau


class PDGravity(PD):
    """PD plus gravity compensation: tau = Kp (q_d - q) + Kv (qd_d - qd) + G(q).

    Args:
        arm: the arm whose G(q) is compensated.
        Kp, Kv: gains, scalars or shape (n,).
        q_ref: set point, shape (n,), or a reference.
    """

    def __init__(self, arm: Manipulator, Kp: ArrayLike, Kv: ArrayLike, q_ref: Any) -> None:
        check_arm(arm, "PDGravity", plants=True)
        super().__init__(Kp, Kv, q_ref, n=arm.n)
        self.arm = arm

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        return super().__call__(t, q, qd) + self.arm.G(q)


class ComputedTorque(Controller):
    """Computed-torque control (feedback linearization):
    tau = M(q) (qdd_d + Kv e_dot + Kp e) + V(q, qd) + F(qd) + G(q), e = q_d - q.

    On the exact model the closed loop is e_ddot + Kv e_dot + Kp e = 0.

    Args:
        arm: the model used by the controller.
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Kp, Kv: gains, scalars or shape (n,), [1/s^2] and [1/s].
    """

    takes_rows = True

    def __init__(self, arm: Manipulator, reference: Any, Kp: ArrayLike, Kv: ArrayLike) -> None:
        check_arm(arm, "ComputedTorque", plants=True)
        self.arm = arm
        self.reference = as_reference(reference, arm.n)
        self.Kp = gain(Kp, "Kp", arm.n)
        self.Kv = gain(Kv, "Kv", arm.n)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q_d, qd_d, qdd_d = self.reference(t)
        try:  # a q or qd that does not broadcast is named; one that does, the arm's ID refuses
            command = qdd_d + self.Kv * (qd_d - qd) + self.Kp * (q_d - q)
        except (TypeError, ValueError, OverflowError) as err:
            joint_states(self, q, qd, self.arm.n)  # names a bad q or qd
            raise refused(
                "q",
                "finite joint states",
                type(err).__name__,
                f"ComputedTorque cannot form its command from q and qd: {err}",
            ) from err
        return self.arm.inverse_dynamics(q, qd, command)
