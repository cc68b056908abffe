"""What the laws of the Slotine-Li family share (:mod:`~robodyn.control.passivity`,
:mod:`~robodyn.control.adaptive`, :mod:`~robodyn.control.robust`): their base
:class:`SlidingLaw` (the model, the reference, Lambda and Kd) and, at time t, the tracking
error e = q_d - q, the reference velocity qd_r = qd_d + Lambda e, its derivative
qdd_r = qdd_d + Lambda e_dot and the sliding variable s = qd - qd_r; the checks of their
states, references and results; M(q) and 1/2 s^T M s of given parameters for their Lyapunov
functions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import all_finite, as_float_array, check_arm, checked_vector, refused
from robodyn.control.base import (
    Array,
    Controller,
    as_reference,
    finite_states_error,
    gain,
    joint_states,
)
from robodyn.errors import InputError

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.manipulator import Manipulator


class SlidingLaw(Controller):
    """Base of the Slotine-Li family: ``arm`` (the model: an arm, or a plant, then tau is what
    its actuators add), ``reference`` (``reference(t) -> (q_d, qd_d, qdd_d)``, or a set point
    of shape (n,)), ``Lambda`` [1/s] and ``Kd`` [N m s/rad] or [N s/m] (scalars, shape (n,), or
    (B, n) per run; with ``positive``, every entry > 0 and no per-run rows). Its laws take
    stacked states (B, n) (``takes_rows``)."""

    takes_rows = True

    def __init__(
        self,
        arm: Manipulator | Plant,
        reference: Any,
        Lambda: ArrayLike,
        Kd: ArrayLike,
        *,
        positive: bool = False,
    ) -> None:
        check_arm(arm, type(self).__name__, plants=True)
        self.arm = arm
        self.reference = as_reference(reference, arm.n)
        checked = positive_gain if positive else gain
        self.Lambda = checked(Lambda, "Lambda", arm.n)
        self.Kd = checked(Kd, "Kd", arm.n)


def positive_gain(value: ArrayLike, name: str, n: int) -> Array:
    """A gain of :func:`~robodyn.control.base.gain`, (n,), every entry > 0.

    Raises:
        InputError: anything else.
    """
    checked = gain(value, name, n)
    if checked.shape != (n,) or not (checked > 0).all():
        raise refused(
            name,
            f"> 0, scalar or ({n},)",
            str(checked.tolist())[:80],
            f"{name} must be > 0 per joint (scalar or shape ({n},)) for the ultimate bound, "
            f"got {checked.tolist()}",
        )
    return checked


_NDARRAY, _F64 = np.ndarray, np.dtype(np.float64)


def sliding(
    controller: Any, t: float, q: Any, qd: Any
) -> tuple[Array, Array, Array, Array, Array, Array]:
    """(q, qd, e, qd_r, qdd_r, s) of a Slotine-Li type law at time t [s] (``controller`` has
    ``reference``, ``Lambda`` and ``arm``); each shape (n,) or stacked (B, n).

    Raises:
        InputError: q or qd of the wrong shape, or not finite; no rows; per-run gains of
            another count of runs; a reference that gave no three finite vectors of shape (n,).
    """
    q, qd = stacked_states(controller, q, qd)
    desired = reference_at(controller, t)
    q_d, qd_d, qdd_d = desired
    e, e_dot = q_d - q, qd_d - qd
    if not np.isfinite(e + e_dot + qdd_d).all():
        raise nonfinite_error(controller, t, q, qd, desired)
    qd_r = qd_d + controller.Lambda * e
    qdd_r = qdd_d + controller.Lambda * e_dot
    return q, qd, e, qd_r, qdd_r, qd - qd_r


def stacked_states(controller: Any, q: Any, qd: Any) -> tuple[Array, Array]:
    """(q, qd) given to a law of this family, shape (n,) or (B, n) with B >= 1, and as many
    rows as its per-run gains (``Lambda`` or ``Kd`` of shape (B, n)) if it has any.

    Raises:
        InputError: another shape, no rows, or per-run gains with one state or another B.
    """
    q, qd = joint_states(controller, q, qd, controller.arm.n)
    name = type(controller).__name__
    if q.ndim == 2 and not len(q):
        raise refused(
            "q",
            f"B >= 1 rows of {controller.arm.n}",
            f"shape {q.shape}",
            f"{name} got stacked states with no rows, q of shape {q.shape}; expected one "
            f"state ({controller.arm.n},) or B >= 1 rows (B, {controller.arm.n})",
        )
    for which in ("Lambda", "Kd"):
        value = getattr(controller, which)
        if value.ndim == 2 and (q.ndim != 2 or len(q) != len(value)):
            raise refused(
                which,
                f"q of shape ({len(value)}, {controller.arm.n})",
                f"q of shape {q.shape}",
                f"{name}'s {which} has shape {value.shape}: per-run gains, one row per run of "
                f"rd.simulate_batch ({len(value)} runs), but q has shape {q.shape}; give "
                f"{len(value)} stacked states, or a gain of shape ({controller.arm.n},) (a gain "
                "matrix is not supported: give its diagonal)",
            )
    return q, qd


def reference_at(controller: Any, t: float) -> tuple[Array, Array, Array]:
    """(q_d, qd_d, qdd_d) = ``controller.reference(t)``, each of shape (n,) (finiteness is
    :func:`sliding`'s to check, with the states).

    Raises:
        InputError: the reference gave anything else.
    """
    n, values = controller.arm.n, controller.reference(t)
    if values.__class__ is tuple and len(values) == 3:  # the fast path: three float vectors
        a, b, c = values
        if a.__class__ is b.__class__ is c.__class__ is _NDARRAY:
            if a.shape == b.shape == c.shape == (n,) and a.dtype == b.dtype == c.dtype == _F64:
                return values
    shapes = [np.shape(v) for v in values] if isinstance(values, (tuple, list)) else []
    if len(shapes) != 3 or any(shape != (n,) for shape in shapes):
        raise refused(
            "reference",
            f"three vectors of shape ({n},)",
            f"shapes {shapes}" if shapes else type(values).__name__,
            f"{type(controller).__name__}'s reference({_time(t)}) gave {values!r:.80}; expected "
            f"(q_d, qd_d, qdd_d), three vectors of shape ({n},)",
        )
    q_d, qd_d, qdd_d = (as_float_array(v, "reference") for v in values)
    return q_d, qd_d, qdd_d


def nonfinite_error(controller: Any, t: float, q: Array, qd: Array, desired: Any) -> InputError:
    """The error for NaN or infinity in the states q, qd or the reference's values
    ``desired`` = (q_d, qd_d, qdd_d) at time t [s]."""
    if not (np.isfinite(q).all() and np.isfinite(qd).all()):
        return finite_states_error(controller, q, qd)
    given = dict(zip(("q_d", "qd_d", "qdd_d"), desired))
    which = next((k for k, v in given.items() if not np.isfinite(v).all()), "qdd_d")
    return refused(
        "reference",
        "finite values",
        f"{which} = {np.array2string(given[which], precision=4)}"[:80],
        f"{type(controller).__name__}'s reference({_time(t)}) gave {which} with NaN or "
        "infinity; expected finite values",
    )


def _time(t: Any) -> str:
    """t for a message: a number as %g, anything else as its short repr."""
    try:
        return f"{float(t):g}"
    except (TypeError, ValueError, OverflowError):
        return repr(t)[:20]


def finite_result(controller: Any, t: float, value: Any, what: str) -> Array:
    """``value`` (the law's torque or Lyapunov function at time t [s]) as a float array, if it
    is finite.

    Raises:
        InputError: NaN or infinity (an overflow: gains, states or estimate too large).
    """
    result: Array = np.asarray(value, dtype=np.float64)
    if not (all_finite(result) if result.ndim == 1 else bool(np.isfinite(result).all())):
        raise refused(
            "controller",
            f"a finite {what}",
            "NaN or infinity",
            f"{type(controller).__name__}'s {what} at t = {_time(t)} overflowed to NaN or "
            "infinity from finite inputs: its gains, the state or the estimate are too large",
        )
    return result


def inertia_matrix(arm: Manipulator | Plant, q: Array, parameters: Array | None) -> Array:
    """M(q), shape (n, n) (stacked q (B, n): (B, n, n)), of the arm with inertial parameters
    ``parameters`` (shape (p,); None: the arm's own): column j is
    Y(q, 0, 0, e_j) theta - Y(q, 0, 0, 0) theta, linear in theta (Table 2.3-1)."""
    if q.ndim == 2:
        return np.array([inertia_matrix(arm, row, parameters) for row in q])
    if parameters is None:
        return np.asarray(arm.M(q), dtype=np.float64)
    n, zero = arm.n, np.zeros(arm.n)
    Q = np.broadcast_to(q, (n + 1, n))
    A = np.vstack([np.eye(n), zero])
    Y = arm.reference_regressor(Q, np.zeros((n + 1, n)), np.zeros((n + 1, n)), A)
    torques = Y @ parameters
    return np.asarray((torques[:n] - torques[n]).T, dtype=np.float64)


def true_parameters(arm: Manipulator | Plant, parameters: Any) -> Array:
    """``parameters`` as a finite vector of the arm's p entries (the true plant's
    ``.parameters()``).

    Raises:
        InputError: anything else.
    """
    return checked_vector(parameters, "parameters", len(arm.parameter_names()))


def quadratic(s: Array, M: Array) -> Array:
    """1/2 s^T M s of each row: a float array of shape () or (B,)."""
    return np.asarray(0.5 * np.einsum("...i,...ij,...j->...", s, M, s), dtype=np.float64)
