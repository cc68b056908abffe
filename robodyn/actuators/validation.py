"""What a plant checks of what it is given: the actuators :func:`robodyn.actuated` takes, once,
before the plant steps through them unchecked (one entry per joint, each None or an
:class:`~robodyn.actuators.base.Actuator` whose declarations are consistent and whose methods
give finite values at rest, and are linear when it says so), and the blocks of samples or
stacked states its methods take (:func:`sample_blocks`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.actuators.base import Actuator, actuator_kernels
from robodyn.checks import (
    as_float_array,
    check_block,
    check_bool,
    check_instance,
    check_scalar,
    refused,
    shown,
)
from robodyn.errors import InputError, RobodynError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def refusal(
    what: str, attribute: str, expected: str, got: Any, argument: str | None = None
) -> InputError:
    """The InputError "{what}: {attribute} must be {expected}, got {got}" for the argument
    ``argument`` (by default the attribute); ``got`` a value (shown by its repr) or a str."""
    text = got if isinstance(got, str) else shown(got)
    message = f"{what}: {attribute} must be {expected}, got {text}"
    return refused(argument or attribute, expected, text, message)


def checked_actuators(arm: Manipulator, actuators: Any) -> list[Actuator | None]:
    """``actuators`` as a list of one entry per joint of ``arm``, each checked.

    Raises:
        InputError: not a list (or tuple) of n entries, an entry that is no Actuator, or an
            actuator whose attributes or methods give bad values at rest.
    """
    entries = list(actuators) if isinstance(actuators, (list, tuple)) else None
    if entries is None or len(entries) != arm.n:
        expected = (
            f"a list of {arm.n} entries, one per joint of {arm.name} "
            f"({', '.join(arm.joint_names)}), each an rd.actuators.Actuator (DCMotor, "
            "Hydraulic, ...) or None"
        )
        raise refusal("actuated", "actuators", expected, repr(actuators)[:80])
    return [_checked(joint, a) for joint, a in zip(arm.joint_names, entries)]


def _checked(joint: str, given: Any) -> Actuator | None:
    """``given`` (or None), its attributes checked and its methods tried once at rest."""
    if given is None:
        return None
    expected = "an rd.actuators.Actuator (a DCMotor, a Hydraulic, a subclass of yours) or None"
    needs = f"actuated: the actuator of joint {joint} must be {expected}"
    actuator: Actuator = check_instance(given, Actuator, "actuators", expected, needs)
    what = f"the actuator of joint {joint} ({type(actuator).__name__})"
    names, units = actuator.state_names, actuator.state_units
    if not isinstance(names, tuple) or not all(isinstance(s, str) and s for s in names):
        raise refusal(what, "state_names", "a tuple of non-empty names", names)
    k = len(names)
    if len(set(names)) != k or not isinstance(units, tuple) or len(units) != k:
        expected = "distinct, with one entry of state_units each"
        raise refusal(what, "state_names", expected, f"{names!r:.60} and {units!r:.60}")
    if not isinstance(actuator.input_name, str) or not actuator.input_name:
        raise refusal(what, "input_name", "a non-empty str", actuator.input_name)
    check_scalar(actuator.reflected_inertia, f"{what}: reflected_inertia", minimum=0.0)
    check_scalar(actuator.damping, f"{what}: damping", minimum=0.0)
    weights = actuator.energy_weights
    if weights is not None:
        w = as_float_array(weights, f"{what}: energy_weights")
        if w.shape != (k,) or not np.isfinite(w).all() or (w < 0).any():
            raise refusal(what, "energy_weights", f"None or {k} finite values >= 0", weights)
    _try_at_rest(what, actuator, k)
    return actuator


def _try_at_rest(what: str, actuator: Actuator, k: int) -> None:
    """Call the actuator's torque, derivative and stored_energy once at rest (qd = 0, z = 0,
    u = 0), through the unchecked kernels (so that the messages are these, not the base's)."""
    z, unchecked = np.zeros(k), actuator_kernels(actuator)
    try:
        torque = unchecked.torque(0.0, z.copy(), 0.0)
        rate = as_float_array(unchecked.derivative(0.0, z.copy(), 0.0), f"{what}: derivative")
        energy = unchecked.stored_energy(z.copy())
    except (TypeError, ValueError, ArithmeticError, IndexError, NotImplementedError) as err:
        if isinstance(err, RobodynError):
            raise
        got = f"{type(err).__name__}: {err}"
        raise refusal(
            f"{what} fails at rest (qd = 0, z = 0, u = 0)",
            "actuators",
            "torque, derivative and stored_energy defined",
            got,
        ) from err
    check_scalar(torque, f"{what}: torque(...) at rest", maximum=np.inf)
    # the energy its states hold: >= 0 (a spring, an inductor, oil under pressure)
    check_scalar(energy, f"{what}: stored_energy(...) at rest", minimum=0.0, maximum=np.inf)
    if rate.shape != (k,) or not np.isfinite(rate).all():
        got = f"shape {rate.shape}" if rate.shape != (k,) else f"{rate.tolist()}"
        raise refused(
            "derivative",
            f"{k} finite values",
            got,
            f"{what}: derivative(qd, z, u) must return {k} finite values (one per state "
            f"{actuator.state_names}), got {got} at rest",
        )
    if check_bool(actuator.is_linear, f"{what}: is_linear"):
        _check_linear(what, actuator, k, np.append(torque, rate))


def _check_linear(what: str, actuator: Actuator, k: int, at_rest: Vector) -> None:
    """Refuse an actuator that says it is linear (``is_linear``) but whose torque and derivative
    are not: the plant would simulate it by its slopes at rest, a silent wrong result. Linear
    means zero at rest and additive: f(a + b) = f(a) + f(b) at two points (qd, z, u)."""
    unchecked = actuator_kernels(actuator)
    a = (0.3, np.linspace(0.2, 0.9, k), -0.4)
    b = (-0.7, np.linspace(0.6, -0.5, k), 1.1)
    both = (a[0] + b[0], a[1] + b[1], a[2] + b[2])

    def f(qd: float, z: Vector, u: float) -> Vector:
        torque = unchecked.torque(qd, z.copy(), u)
        return np.append(torque, np.asarray(unchecked.derivative(qd, z.copy(), u), dtype=float))

    try:
        fa, fb, fab = f(*a), f(*b), f(*both)
    except (TypeError, ValueError, ArithmeticError, IndexError):
        fa = fb = fab = np.full(k + 1, np.nan)
    scale = float(np.abs(np.concatenate([fa, fb])).max()) if np.isfinite(fa + fb).all() else 0.0
    tolerance = 1e-9 * scale
    if not (
        np.isfinite(fab).all()
        and np.abs(at_rest).max() <= tolerance
        and np.abs(fab - fa - fb).max() <= tolerance
    ):
        raise refused(
            "is_linear",
            "torque and derivative linear in (qd, z, u)",
            "a nonlinear or affine actuator",
            f"{what} says is_linear = True, but its torque and derivative are not linear in "
            f"(qd, z, u) (zero at rest and additive, checked at two points): the plant would "
            "simulate it by its slopes at rest. Return False from is_linear (the default)",
        )


def ndim(value: Any) -> int:
    """np.ndim, and 1 for ragged nesting (which the vector checks then name)."""
    try:
        return int(np.ndim(value))
    except ValueError:
        return 1


def sample_blocks(
    method: str, widths: dict[str, int], named: dict[str, ArrayLike], one_row: bool
) -> list[Matrix]:
    """The blocks ``named`` (name -> value, widths[name] columns each, the same number N of
    rows) given to ``method``, as float64 arrays; with ``one_row`` a vector is one row.

    Raises:
        InputError: a block not finite (or beyond MAX_INPUT), of another width or N.
    """
    checked: list[Matrix] = []
    for name, value in named.items():
        label, width = f"{method}: {name}", widths[name]
        block = as_float_array(value, label)
        if one_row and block.shape == (width,):
            block = block[None, :]
        rows = len(checked[0]) if checked else None
        checked.append(check_block(block, label, width, rows))
    return checked
