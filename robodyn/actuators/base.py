"""The actuator protocol: :class:`Actuator`, the base of DCMotor, Hydraulic and yours.

An actuator drives one joint. It has states z of its own (``state_names``, k of them, maybe
none), takes one input u (``input_name``: volts, a valve opening, ...), and applies the joint
torque ``torque(qd, z, u)`` [N m] (or force [N] on a prismatic joint) while its states move by
``zdot = derivative(qd, z, u)``; qd is its joint's rate. ``reflected_inertia`` [kg m^2] is added
to the diagonal of M at its joint and ``damping`` [N m s/rad] to the joint's viscous friction
(the plant puts ``damping * qd`` into plant.F, so the torque law sees ``torque + damping qd``).
``stored_energy(z)`` [J] is the energy its states hold; the plant's energy adds it to T + P.

The plant asks nothing else of an actuator, and never its type: the optional methods below
have defaults that hold for any actuator, and DCMotor and Hydraulic override them with their
closed forms.

The protocol methods (:data:`PROTOCOL`) are checked where a user calls them: every subclass's
own ``torque``, ``derivative``, ``current``, ``power_loss``, ``input_power`` and
``stored_energy`` are wrapped when the class is made (no ``super()`` call needed), so qd and u
must be finite numbers and z finite of shape (k,), and what the method returns must be finite
too (else an InputError saying what came). The plant steps through :func:`actuator_kernels`,
the same methods without the checks.
"""

from __future__ import annotations

import functools
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import (
    MAX_INPUT,
    as_float_array,
    check_int,
    check_scalar,
    checked_vector,
    refused,
)
from robodyn.errors import InputError, RobodynError

Array = NDArray[np.float64]

#: The protocol methods of the state (qd, z, u) that the base checks, and stored_energy(z).
PROTOCOL = ("torque", "derivative", "current", "power_loss", "input_power", "stored_energy")


@dataclass(frozen=True)
class Inversion:
    """How an actuator produces a joint torque tau from its input, once its states settle:
    ``u = per_torque * tau + per_rate * qd``. ``state`` is the index (in its own states) of a
    state that follows the torque as ``z[state] = state_per_torque * tau`` (a motor's current,
    for a current loop), or None; ``limit`` the saturation |u| <= limit of the input, or None."""

    per_torque: float
    per_rate: float = 0.0
    state: int | None = None
    state_per_torque: float = 0.0
    limit: float | None = None

    def __post_init__(self) -> None:
        """Check the fields; keep them as floats (state as an int).

        Raises:
            InputError: per_torque not finite or of magnitude outside [1e-50, 1e50] (the
                plant's input matrix takes 1 / per_torque), per_rate or state_per_torque not
                finite, state neither None nor an integer >= 0, limit neither None nor a
                finite number > 0.
        """
        per_torque = check_scalar(self.per_torque, "per_torque")
        if not abs(per_torque) >= 1 / MAX_INPUT:
            bounds = f"[{1 / MAX_INPUT:g}, {MAX_INPUT:g}]"
            raise refused(
                "per_torque",
                f"magnitude in {bounds}",
                repr(per_torque),
                f"per_torque must be nonzero, of magnitude in {bounds} (the input matrix takes "
                f"1 / per_torque), got {per_torque!r}",
            )
        state = self.state  # the index of one of the actuator's k states (k: see the plant)
        state = None if state is None else check_int(state, "state")
        limit = self.limit
        fields = {
            "per_torque": per_torque,
            "per_rate": check_scalar(self.per_rate, "per_rate"),
            "state": state,
            "state_per_torque": check_scalar(self.state_per_torque, "state_per_torque"),
            "limit": None if limit is None else check_scalar(limit, "limit", 0.0, strict=True),
        }
        for key, value in fields.items():
            object.__setattr__(self, key, value)  # a frozen dataclass sets them so


class Actuator:
    """Base of actuators (see the module). A subclass sets ``state_names``, ``input_name``,
    ``reflected_inertia`` and ``damping`` (attributes or properties) and defines
    :meth:`torque`, :meth:`derivative` and :meth:`stored_energy`; the base needs no
    constructor arguments.

    Attributes:
        state_names: its own states, e.g. ``("i",)``; ``()`` for none.
        state_units: the unit of each state, for plots (default ``"1"`` each).
        input_name: the input's name, e.g. ``"v"``.
        reflected_inertia: added to M's diagonal at its joint, >= 0, [kg m^2] or [kg].
        damping: viscous friction it adds at its joint, >= 0, [N m s/rad] or [N s/m].
        energy_weights: w with ``stored_energy(z) = sum(w z^2) / 2`` when the stored energy is
            that diagonal quadratic form (the plant then sums it for many samples at once),
            else None.
    """

    state_names: tuple[str, ...] = ()
    input_name: str = "u"
    reflected_inertia: float = 0.0
    damping: float = 0.0
    energy_weights: tuple[float, ...] | None = None

    @property
    def state_units(self) -> tuple[str, ...]:
        return ("1",) * len(self.state_names)

    @property
    def is_linear(self) -> bool:
        """True when torque and derivative are linear in (qd, z, u) (no saturation): the plant
        then takes their coefficients once and simulates by one matrix product. False by
        default, which is always correct (only slower)."""
        return False

    def torque(self, qd: float, z: Array, u: float) -> float:
        """The joint torque it applies [N m] (or force [N]) at joint rate qd, states z (k,),
        input u."""
        raise NotImplementedError(f"{type(self).__name__} defines no torque(qd, z, u)")

    def derivative(self, qd: float, z: Array, u: float) -> Array:
        """zdot, shape (k,); zeros(0) for an actuator without states."""
        if self.state_names:
            raise NotImplementedError(f"{type(self).__name__} defines no derivative(qd, z, u)")
        return np.zeros(0)

    def stored_energy(self, z: Array) -> float:
        """Energy its states hold [J]: sum(w z^2) / 2 with declared ``energy_weights``, 0 for
        an actuator without states."""
        if self.energy_weights is not None:
            return 0.5 * float(np.dot(self.energy_weights, np.square(z)))
        if self.state_names:
            raise NotImplementedError(
                f"{type(self).__name__} defines neither stored_energy(z) nor energy_weights"
            )
        return 0.0

    # --- optional: what controllers, messages and energy balances ask --------------------------

    def inversion(self) -> Inversion | None:
        """How to produce a joint torque from the input (for ``rd.control.Voltage``), or None
        when it has no such inversion (the default)."""
        return None

    def electrical_time_constant(self) -> float | None:
        """Its fastest electrical time constant [s] (L / R for a motor), which an explicit
        integrator's step must stay well below; None when it has none (the default)."""
        return None

    def current(self, qd: float, z: Array, u: float) -> float | None:
        """The armature current [A] of an electric motor, None for other actuators."""
        return None

    def power_loss(self, qd: float, z: Array, u: float) -> float:
        """Power it dissipates [W]; 0 by default (then :meth:`input_power` is the net power)."""
        return 0.0

    def input_power(self, qd: float, z: Array, u: float) -> float:
        """Power its supply delivers [W]. By default the energy balance: what it stores per
        second plus what it gives the joint plus what it loses,
        ``d stored_energy / dt + torque qd + power_loss``."""
        zdot = np.asarray(self.derivative(qd, z, u), dtype=np.float64)
        rate = 0.0
        if zdot.size:
            if self.energy_weights is not None:
                rate = float(np.dot(self.energy_weights, z * zdot))
            else:  # d E / dt = grad E . zdot, by a central difference along zdot
                h = 1e-6 * (1.0 + float(np.abs(z).max())) / (1.0 + float(np.abs(zdot).max()))
                up, down = self.stored_energy(z + h * zdot), self.stored_energy(z - h * zdot)
                rate = (up - down) / (2 * h)
        return rate + self.torque(qd, z, u) * qd + self.power_loss(qd, z, u)

    def holding(self, tau: float) -> tuple[Array, float]:
        """(z, u), z shape (k,): the states and input that hold the static torque tau [N m] at
        rest (qd = 0), where ``derivative(0, z, u) = 0`` and ``torque(0, z, u) = tau``. By
        default found by Newton's method on those k + 1 equations (one step when linear).

        Raises:
            RobodynError: Newton's method found no such state.
        """
        tau = check_scalar(tau, "tau")
        k = len(self.state_names)
        x = np.zeros(k + 1)  # [z; u]
        unchecked = actuator_kernels(self)  # Newton's iterates may leave the model: NaN stops

        def residual(x: Array) -> Array:
            z, u = x[:k], float(x[k])
            zdot = np.asarray(unchecked.derivative(0.0, z, u), dtype=np.float64)
            return np.append(zdot, unchecked.torque(0.0, z, u) - tau)

        for _ in range(50):
            r = residual(x)
            scale = 1.0 + np.abs(x)
            if np.abs(r).max() <= 1e-12 * (1.0 + abs(tau)):
                return x[:k].copy(), float(x[k])
            h = 1e-6 * scale
            J = np.column_stack(
                [
                    (residual(x + hi * e) - residual(x - hi * e)) / (2 * hi)
                    for hi, e in zip(h, np.eye(k + 1))
                ]
            )
            try:
                x = x - np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                break
            if not np.isfinite(x).all():
                break
        raise RobodynError(
            f"{type(self).__name__} has no state holding a torque of {tau:.6g} at rest "
            "(Newton's method did not converge); define holding(tau) for it",
            tau=tau,
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _check_protocol(cls)


def checked_inversion(actuator: Actuator) -> Inversion | None:
    """``actuator.inversion()``, checked: None or an :class:`Inversion` whose ``state`` (if
    any) indexes one of the actuator's states.

    Raises:
        InputError: anything else, naming the actuator.
    """
    inversion = actuator.inversion()
    k = len(actuator.state_names)
    if inversion is not None and (
        not isinstance(inversion, Inversion)
        or (inversion.state is not None and not inversion.state < k)
    ):
        raise refused(
            "inversion",
            f"None or Inversion(state in [0, {k}))",
            repr(inversion)[:80],
            f"{type(actuator).__name__}.inversion() must return None or an "
            f"rd.actuators.Inversion whose state indexes one of its {k} states, got "
            f"{inversion!r:.80}",
        )
    return inversion


def checked_holding(actuator: Actuator, tau: float) -> tuple[Array, float]:
    """``actuator.holding(tau)``, checked: a pair (z, u) of real numbers, z of shape (k,) and u
    a scalar (whether they are finite is the caller's message: it names the arm's state).

    Raises:
        InputError: anything else, naming the actuator.
    """
    held = actuator.holding(tau)
    k = len(actuator.state_names)
    try:
        z_held, u_held = held
        z, u = as_float_array(z_held, "z"), as_float_array(u_held, "u")
        if z.shape != (k,) or u.shape != ():
            raise TypeError("shapes")
    except (TypeError, ValueError) as err:  # not a pair; an InputError is a ValueError too
        raise refused(
            "holding",
            f"(z of shape ({k},), u)",
            repr(held)[:80],
            f"{type(actuator).__name__}.holding({tau:.6g}) must return (z, u): its {k} states "
            f"(shape ({k},)) and its input (a number), got {held!r:.80}",
        ) from err
    return z, float(u)


class Kernels(NamedTuple):
    """An actuator's protocol methods without argument checks (see :func:`actuator_kernels`):
    qd and u floats, z a float64 array of shape (k,) that the method may keep."""

    torque: Callable[[float, Array, float], float]
    derivative: Callable[[float, Array, float], Array]
    current: Callable[[float, Array, float], float | None]
    power_loss: Callable[[float, Array, float], float]
    input_power: Callable[[float, Array, float], float]
    stored_energy: Callable[[Array], float]


_LARGEST = float(np.finfo(np.float64).max)  # a result may exceed MAX_INPUT, not be infinite

#: checked method -> the method as its class wrote it
_UNCHECKED: dict[Callable[..., Any], Callable[..., Any]] = {}


def actuator_kernels(actuator: Actuator) -> Kernels:
    """The protocol methods of ``actuator`` bound to it as its class wrote them, without the
    checks the base wraps around them: robodyn's internal interface for the plant, which
    calls them once per step with floats qd, u and a fresh z of shape (k,) it has checked.
    They raise whatever the actuator's code raises and return what it returns (NaN
    included); users call the checked methods."""

    def unchecked(name: str) -> Any:
        method = getattr(actuator, name)
        raw = _UNCHECKED.get(getattr(method, "__func__", method))
        return method if raw is None else types.MethodType(raw, actuator)

    return Kernels(*(unchecked(name) for name in Kernels._fields))


def _check_protocol(cls: type) -> None:
    """Wrap the protocol methods that ``cls`` itself defines (plain functions) in their checks."""
    for name in PROTOCOL:
        method = vars(cls).get(name)
        if isinstance(method, types.FunctionType) and method not in _UNCHECKED:
            checked = (
                _checked_energy(method) if name == "stored_energy" else _checked_rates(name, method)
            )
            _UNCHECKED[checked] = method
            setattr(cls, name, checked)


def _checked_rates(name: str, method: Callable[..., Any]) -> Callable[..., Any]:
    """``method(self, qd, z, u)`` with qd, u finite numbers and z finite of shape (k,), and its
    result checked: a finite number (None too for ``current``), or for ``derivative`` finite
    values of shape (k,)."""

    @functools.wraps(method)
    def checked(self: Actuator, qd: Any, z: Any, u: Any) -> Any:
        qd, u = check_scalar(qd, "qd"), check_scalar(u, "u")
        z = check_states(self, z)
        value = method(self, qd, z, u)
        if name == "derivative":
            return _rates(self, value, {"qd": qd, "z": z, "u": u})
        if name == "current" and value is None:
            return None
        return _finite(self, name, value, {"qd": qd, "z": z, "u": u})

    return checked


def _checked_energy(method: Callable[..., Any]) -> Callable[..., Any]:
    """``stored_energy(self, z)`` with z finite of shape (k,), returning a finite number."""

    @functools.wraps(method)
    def checked(self: Actuator, z: Any) -> float:
        z = check_states(self, z)
        return _finite(self, "stored_energy", method(self, z), {"z": z})

    return checked


def check_states(actuator: Actuator, z: Any) -> Array:
    """z as a float64 array (a copy): finite, one entry per state of ``actuator``.

    Raises:
        InputError: anything else, naming the states.
    """
    names = tuple(actuator.state_names)
    return checked_vector(z, f"z (the states {names} of {type(actuator).__name__})", len(names))


def _finite(actuator: Actuator, name: str, value: Any, at: dict[str, Any]) -> float:
    """``value`` (what method ``name`` returned at the arguments ``at``) as a float, when it
    is a finite number."""
    try:
        return check_scalar(value, name, maximum=_LARGEST)
    except InputError as err:
        raise _bad_result(actuator, name, repr(value)[:60], at) from err


def _rates(actuator: Actuator, value: Any, at: dict[str, Any]) -> Array:
    """zdot (what derivative returned at the arguments ``at``) as a float64 array, when it
    holds k finite values."""
    k = len(actuator.state_names)
    try:
        zdot = as_float_array(value, "derivative")
    except InputError as err:
        raise _bad_result(actuator, "derivative", repr(value)[:60], at) from err
    if zdot.shape != (k,) or not np.isfinite(zdot).all():
        raise _bad_result(actuator, "derivative", np.array2string(zdot, precision=4), at)
    return zdot


def _bad_result(actuator: Actuator, name: str, got: str, at: dict[str, Any]) -> InputError:
    k = len(actuator.state_names)
    expected = f"{k} finite values" if name == "derivative" else "a finite number"
    where = ", ".join(f"{key} = {np.asarray(v).tolist()}" for key, v in at.items())
    return InputError(
        f"{type(actuator).__name__}.{name} returned {got} at {where}, expected {expected} "
        "(its model breaks down there, or it is written wrong)",
        argument=name,
        expected=expected,
        got=got,
    )


_check_protocol(Actuator)


def check_derived(owner: object, values: dict[str, tuple[float, bool]]) -> None:
    """Refuse parameters whose derived quantities (``name: (value, must_be_nonzero)``), which
    the model divides by or multiplies with, underflow to 0 or overflow: the model would hand
    out infinity or NaN later.

    Raises:
        InputError: a value beyond MAX_INPUT, or a non-zero one below 1 / MAX_INPUT.
    """
    for what, (value, nonzero) in values.items():
        if not value <= MAX_INPUT or (nonzero and not value >= 1.0 / MAX_INPUT):
            kind = type(owner).__name__
            raise refused(
                kind,
                f"{what} in [{1 / MAX_INPUT:g}, {MAX_INPUT:g}]",
                f"{value:.3g}",
                f"{kind} parameters give {what} = {value:.3g}, outside "
                f"[{1 / MAX_INPUT:g}, {MAX_INPUT:g}]: the model would divide by 0 or overflow "
                f"({owner!r})",
            )
