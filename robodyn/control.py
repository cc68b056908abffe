"""Joint-space controllers. A controller is any callable ``controller(t, q, qd) -> tau``.

Gains are scalars or shape (n,) (one per joint). Set points are vectors of shape (n,), or
references ``reference(t) -> (q_d, qd_d, qdd_d)`` from :mod:`robodyn.trajectory`.

- ``PD(Kp, Kv, q_ref)``: tau = Kp (q_d - q) + Kv (qd_d - qd); with a fixed set point,
  tau = Kp (q_ref - q) - Kv qd.
- ``PDGravity(arm, Kp, Kv, q_ref)``: PD plus gravity compensation G(q).
- ``ComputedTorque(arm, reference, Kp, Kv)``: feedback linearization,
  tau = M (qdd_d + Kv e_dot + Kp e) + V + F + G with e = q_d - q: one inverse-dynamics pass.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import as_float_array, check_arm
from robodyn.errors import InputError
from robodyn.trajectory import Hold, Reference, quintic

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]


def _gain(value: ArrayLike, name: str, n: int | None) -> Array:
    gain = as_float_array(value, name, ndmin=1)
    if gain.shape == (1,) and n is not None:
        gain = np.full(n, gain[0])
    if gain.ndim != 1 or (n is not None and gain.shape != (n,)) or not np.isfinite(gain).all():
        raise InputError(
            f"{name} must be a finite scalar or shape ({n},), got shape {gain.shape}",
            argument=name,
            expected=f"scalar or shape ({n},)",
            got=f"shape {gain.shape}",
        )
    if (gain < 0).any():
        raise InputError(
            f"{name} must be >= 0 (a negative gain destabilizes), got {gain.tolist()}",
            argument=name,
            expected=">= 0",
            got=str(gain.tolist()),
        )
    return gain


def _reference(target: Any, n: int | None) -> Reference:
    if callable(target):
        return target  # type: ignore[no-any-return]
    reference = Hold(target)
    if n is not None and reference.q.shape != (n,):
        raise InputError(
            f"q_ref has shape {reference.q.shape}, expected ({n},)",
            argument="q_ref",
            expected=f"shape ({n},)",
            got=f"shape {reference.q.shape}",
        )
    return reference


def _state(x: Any, size: int, name: str) -> Array:
    """A joint vector given to a controller called directly, or an InputError."""
    value = as_float_array(x, "q")
    if value.shape != (size,):
        raise InputError(
            f"{name} got q of shape {value.shape}; it was built for {size} joints",
            argument="q",
            expected=f"shape ({size},)",
            got=f"shape {value.shape}",
        )
    return value


class PD:
    """tau = Kp (q_d - q) + Kv (qd_d - qd).

    Args:
        Kp: position gain, scalar or shape (n,), [N m/rad] or [N/m].
        Kv: velocity gain, scalar or shape (n,), [N m s/rad] or [N s/m].
        q_ref: set point, shape (n,), or a reference ``reference(t) -> (q_d, qd_d, qdd_d)``.
    """

    def __init__(self, Kp: ArrayLike, Kv: ArrayLike, q_ref: Any, n: int | None = None) -> None:
        self.reference = _reference(q_ref, n)
        size = n if n is not None else len(self.reference(0.0)[0])
        self.Kp = _gain(Kp, "Kp", size)
        self.Kv = _gain(Kv, "Kv", size)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q_d, qd_d, _ = self.reference(t)
        shape = self.Kp.shape
        if getattr(q, "shape", None) != shape or getattr(qd, "shape", None) != shape:
            q, qd = (_state(x, len(self.Kp), type(self).__name__) for x in (q, qd))
        return self.Kp * (q_d - q) + self.Kv * (qd_d - qd)


class PDGravity(PD):
    """PD plus gravity compensation: tau = Kp (q_d - q) + Kv (qd_d - qd) + G(q).

    Args:
        arm: the arm whose G(q) is compensated.
        Kp, Kv: gains, scalars or shape (n,).
        q_ref: set point, shape (n,), or a reference.
    """

    def __init__(self, arm: Manipulator, Kp: ArrayLike, Kv: ArrayLike, q_ref: Any) -> None:
        check_arm(arm, "PDGravity")
        super().__init__(Kp, Kv, q_ref, n=arm.n)
        self.arm = arm

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        return super().__call__(t, q, qd) + self.arm.G(q)


class ComputedTorque:
    """Computed-torque control (feedback linearization):
    tau = M(q) (qdd_d + Kv e_dot + Kp e) + V(q, qd) + F(qd) + G(q), e = q_d - q.

    On the exact model the closed loop is e_ddot + Kv e_dot + Kp e = 0.

    Args:
        arm: the model used by the controller.
        reference: ``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point of shape (n,).
        Kp, Kv: gains, scalars or shape (n,), [1/s^2] and [1/s].
    """

    def __init__(self, arm: Manipulator, reference: Any, Kp: ArrayLike, Kv: ArrayLike) -> None:
        check_arm(arm, "ComputedTorque")
        self.arm = arm
        self.reference = _reference(reference, arm.n)
        self.Kp = _gain(Kp, "Kp", arm.n)
        self.Kv = _gain(Kv, "Kv", arm.n)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q_d, qd_d, qdd_d = self.reference(t)
        command = qdd_d + self.Kv * (qd_d - qd) + self.Kp * (q_d - q)
        return self.arm.inverse_dynamics(q, qd, command)


#: The controllers of ``robodyn simulate --controller``.
CONTROLLERS = ("computed-torque", "pd-gravity", "pd", "none")


def demo_controller(
    arm: Manipulator, kind: str, q0: Array, q1: Array, duration: float
) -> tuple[Any, Reference | None, str]:
    """(controller, reference, description) of a demonstration run from q0 to q1 (shape (n,))
    over ``duration`` [s]: computed torque (Kp = 100, Kv = 20: critically damped at 10 rad/s)
    tracking a quintic that arrives at 3/4 of the duration; PD or PD plus gravity with gains
    100 and 20 scaled by M(q1)'s diagonal (each joint's inertia), regulating to q1; or no
    control (None)."""
    if kind == "computed-torque":
        reference = quintic(q0, q1, 0.75 * duration)
        controller = ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
        return (
            controller,
            reference,
            f"computed torque tracking a quintic to q1 in {0.75 * duration:g} s",
        )
    if kind in ("pd", "pd-gravity"):
        scale = np.diag(arm.M(q1))  # gains sized to each joint's inertia
        if kind == "pd":
            return PD(100.0 * scale, 20.0 * scale, q1), None, "pd regulating to q1"
        return PDGravity(arm, 100.0 * scale, 20.0 * scale, q1), None, "pd-gravity regulating to q1"
    if kind == "none":
        return None, None, "free motion"
    raise InputError(
        f"controller {kind!r} is unknown; valid: {', '.join(CONTROLLERS)}",
        argument="controller",
        expected=" | ".join(CONTROLLERS),
        got=repr(kind),
    )
