"""PID: the joint-space controller with memory (the integral of the position error)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import all_finite, check_arm, refused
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

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator


class PID(Controller):
    """PID with anti-windup and the derivative on the measurement:
    tau = Kp e + Ki z + Kv (qd_d - qd), e = q_d - q, z = integral of e dt, clamped to
    |z| <= integral_limit per joint (anti-windup: the integration stops at the limit while e
    pushes on, and the output uses the clamped z; a continuous state may pass the limit by the
    last integrator step's increment, dt |e|).

    The derivative acts on the measured qd (and the reference's own qd_d), never on a
    differentiated error: a step of the set point gives no derivative kick. With a constant
    load (gravity) the integral removes the steady error a PD leaves: at rest e = 0 and
    Ki z = G(q_ref). Continuous (``period=None``: zdot = e, integrated with the arm; a run asks
    :meth:`evaluate`, one reference and one error per stage) or sampled every ``period``
    seconds (z_(k+1) = z_k + period e_k, the output held between samples). Its state is
    ``<joint>.integral`` [rad s] or [m s] per joint; stacked states (B, n) and per-run gains
    (B, n) work as for :class:`~robodyn.control.joint.PD` (``takes_rows``).

    Args:
        arm: the arm (its joints name the states; the law uses no model).
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Kp, Ki, Kv: gains, scalars or shape (n,): [N m/rad], [N m/(rad s)], [N m s/rad].
        integral_limit: the largest |z| per joint, scalar or shape (n,), > 0; None: no limit.
        period: None (continuous) or the sample period [s].
    """

    takes_rows = True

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
                raise refused(
                    "integral_limit",
                    "> 0 or None",
                    str(self.limit.tolist()),
                    f"integral_limit must be > 0 (None: no limit), got {self.limit.tolist()}",
                )
        self.period = check_period(period)
        self.state_size = n
        self.state_names = [f"{joint}.integral" for joint in arm.joint_names]

    def error(self, t: float, q: Array, qd: Array) -> tuple[Array, Array]:
        """(e, qd_d - qd) at time t [s]: shape (n,) or (B, n).

        Raises:
            InputError: q or qd of another shape, or not finite.
        """
        q_d, qd_d, _ = self.reference(t)
        q, qd = joint_states(self, q, qd, self.state_size)
        e, ed = q_d - q, qd_d - qd
        if not (all_finite(e) and all_finite(ed) if e.ndim == 1 else np.isfinite(e + ed).all()):
            raise finite_states_error(self, q, qd)
        return e, ed

    def _terms(self, t: float, q: Array, qd: Array, z: Array) -> tuple[Array, Array, Array]:
        """(e, qd_d - qd, z checked), once per evaluation."""
        e, ed = self.error(t, q, qd)
        return e, ed, checked_memory(self, z, e)

    def _output(self, e: Array, ed: Array, z: Array) -> Array:
        if self.limit is not None:
            z = np.clip(z, -self.limit, self.limit)
        return np.asarray(self.Kp * e + self.Ki * z + self.Kv * ed, dtype=np.float64)

    def _rate(self, e: Array, z: Array) -> Array:
        if self.limit is not None:
            held = (np.abs(z) >= self.limit) & (np.sign(e) == np.sign(z))
            e = np.where(held, 0.0, e)
        return np.asarray(e, dtype=np.float64)

    def evaluate(
        self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any
    ) -> tuple[Array, Array]:
        """(tau, zdot) of :meth:`output` and :meth:`derivative` from one reference call and
        one error, shapes (n,) each (or (B, n))."""
        e, ed, z = self._terms(t, q, qd, z)
        return self._output(e, ed, z), self._rate(e, z)

    def output(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """tau = Kp e + Ki z + Kv (qd_d - qd), shape (n,) or (B, n)."""
        return self._output(*self._terms(t, q, qd, z))

    def derivative(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """zdot = e, zero on a joint whose integral sits at its limit and e pushes it on."""
        e, _, z = self._terms(t, q, qd, z)
        return self._rate(e, z)

    def update(self, t: float, q: Array, qd: Array, z: Array, **kwargs: Any) -> Array:
        """z_(k+1) = z_k + period e_k, clamped to the integral limit."""
        e, _, z = self._terms(t, q, qd, z)
        z_next = z + (self.period or 0.0) * e
        if self.limit is not None:
            z_next = np.clip(z_next, -self.limit, self.limit)
        return np.asarray(z_next, dtype=np.float64)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        """The output with the integral at zero (the PD part): for a direct call."""
        return self.output(t, q, qd, np.zeros(self.state_size))
