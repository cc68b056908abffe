"""Joint-space controllers: PD, PD plus gravity, computed torque and PID.

Gains are scalars or shape (n,) (one per joint). Set points are vectors of shape (n,), or
references ``reference(t) -> (q_d, qd_d, qdd_d)`` from :mod:`robodyn.trajectory`.

- ``PD(Kp, Kv, q_ref)``: tau = Kp (q_d - q) + Kv (qd_d - qd); with a fixed set point,
  tau = Kp (q_ref - q) - Kv qd.
- ``PDGravity(arm, Kp, Kv, q_ref)``: PD plus gravity compensation G(q).
- ``ComputedTorque(arm, reference, Kp, Kv)``: feedback linearization,
  tau = M (qdd_d + Kv e_dot + Kp e) + V + F + G with e = q_d - q: one inverse-dynamics pass.
- ``PID(arm, reference, Kp, Ki, Kv)``: a controller with memory (the integral of e).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import all_finite, check_arm
from robodyn.control.base import (
    Array,
    Controller,
    as_reference,
    check_period,
    checked_memory,
    finite_states_error,
    gain,
    joint_states,
)
from robodyn.errors import InputError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator


class PD(Controller):
    """tau = Kp (q_d - q) + Kv (qd_d - qd).

    Args:
        Kp: position gain, scalar or shape (n,), [N m/rad] or [N/m].
        Kv: velocity gain, scalar or shape (n,), [N m s/rad] or [N s/m].
        q_ref: set point, shape (n,), or a reference ``reference(t) -> (q_d, qd_d, qdd_d)``.
    """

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
            raise InputError(
                f"ComputedTorque cannot form its command from q and qd: {err}",
                argument="q",
                expected="finite joint states",
                got=type(err).__name__,
            ) from err
        return self.arm.inverse_dynamics(q, qd, command)


class PID(Controller):
    """PID with anti-windup and the derivative on the measurement:
    tau = Kp e + Ki z + Kv (qd_d - qd), e = q_d - q, z = integral of e dt, clamped to
    |z| <= integral_limit per joint (anti-windup: the integration stops at the limit while e
    pushes on, and the output uses the clamped z; a continuous state may pass the limit by the
    last integrator step's increment, dt |e|).

    The derivative acts on the measured qd (and the reference's own qd_d), never on a
    differentiated error: a step of the set point gives no derivative kick. With a constant
    load (gravity) the integral removes the steady error a PD leaves: at rest e = 0 and
    Ki z = G(q_ref). Continuous (``period=None``: zdot = e, integrated with the arm) or sampled
    every ``period`` seconds (z_(k+1) = z_k + period e_k, the output held between samples).
    Its state is ``<joint>.integral`` [rad s] or [m s] per joint; stacked states (B, n) and
    per-run gains (B, n) work as for :class:`PD`.

    Args:
        arm: the arm (its joints name the states; the law uses no model).
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Kp, Ki, Kv: gains, scalars or shape (n,): [N m/rad], [N m/(rad s)], [N m s/rad].
        integral_limit: the largest |z| per joint, scalar or shape (n,), > 0; None: no limit.
        period: None (continuous) or the sample period [s].
    """

    uses_actuator_state = False

    def __init__(
        self,
        arm: Manipulator,
        reference: Any,
        Kp: ArrayLike,
        Ki: ArrayLike,
        Kv: ArrayLike,
        *,
        integral_limit: ArrayLike | None = None,
        period: float | None = None,
    ) -> None:
        check_arm(arm, "PID", plants=True)
        n = arm.n
        self.arm = arm
        self.reference = as_reference(reference, n)
        self.Kp, self.Ki, self.Kv = (
            gain(g, name, n) for g, name in ((Kp, "Kp"), (Ki, "Ki"), (Kv, "Kv"))
        )
        self.limit: Array | None = None
        if integral_limit is not None:
            self.limit = gain(integral_limit, "integral_limit", n)
            if not (self.limit > 0).all():
                raise InputError(
                    f"integral_limit must be > 0 (None: no limit), got {self.limit.tolist()}",
                    argument="integral_limit",
                    expected="> 0 or None",
                    got=str(self.limit.tolist()),
                )
        self.period = check_period(period)
        self.state_size = n
        self.state_names = [f"{joint}.integral" for joint in arm.joint_names]

    def error(self, t: float, q: Array, qd: Array) -> tuple[Array, Array]:
        """(e, qd_d - qd) at time t [s]: shape (n,) or (B, n)."""
        q_d, qd_d, _ = self.reference(t)
        q, qd = joint_states(self, q, qd, self.state_size)
        e, ed = q_d - q, qd_d - qd
        if not (all_finite(e) and all_finite(ed) if e.ndim == 1 else np.isfinite(e + ed).all()):
            raise finite_states_error(self, q, qd)
        return e, ed

    def output(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """tau = Kp e + Ki z + Kv (qd_d - qd), shape (n,) or (B, n)."""
        e, ed = self.error(t, q, qd)
        z = checked_memory(self, z, e)
        if self.limit is not None:
            z = np.clip(z, -self.limit, self.limit)
        return np.asarray(self.Kp * e + self.Ki * z + self.Kv * ed, dtype=np.float64)

    def derivative(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """zdot = e, zero on a joint whose integral sits at its limit and e pushes it on."""
        e, _ = self.error(t, q, qd)
        z = checked_memory(self, z, e)
        if self.limit is not None:
            held = (np.abs(z) >= self.limit) & (np.sign(e) == np.sign(z))
            e = np.where(held, 0.0, e)
        return np.asarray(e, dtype=np.float64)

    def update(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """z_(k+1) = z_k + period e_k, clamped to the integral limit."""
        e, _ = self.error(t, q, qd)
        z = checked_memory(self, z, e)
        z_next = z + (self.period or 0.0) * e
        if self.limit is not None:
            z_next = np.clip(z_next, -self.limit, self.limit)
        return np.asarray(z_next, dtype=np.float64)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        """The output with the integral at zero (the PD part): for a direct call."""
        return self.output(t, q, qd, np.zeros(self.state_size))
