"""Argument checks shared across robodyn: joint vectors (the fast path of every dynamics
call), scalars, times, integers, paths to write, "must be an rd.X", finite blocks, distinct
names. A raise site names the argument and the value; the helper writes the sentence.

Every number robodyn takes is finite and of magnitude at most :data:`MAX_INPUT`: the dynamics
are polynomials of degree at most four in the joint positions, velocities and accelerations
(with URDF numbers bounded by 1e9), so below that bound no output can overflow to infinity.
"""

from __future__ import annotations

import inspect
import math
import numbers
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from robodyn.errors import InputError, PathError

#: Largest norm of a joint vector and largest magnitude of a scalar robodyn accepts.
MAX_INPUT = 1e50

_F64 = np.dtype(np.float64)
_hypot = math.hypot
_INF = math.inf


def refused(name: str, expected: str, got: str, message: str | None = None) -> InputError:
    """The InputError for argument ``name``: ``message``, by default
    "{name} must be {expected}, got {got}", with ``argument``, ``expected`` and ``got`` kept.

    Args:
        got: what came, as text (``shown(value)``, ``f"shape {x.shape}"``, a type's name).
    """
    text = f"{name} must be {expected}, got {got}" if message is None else message
    return InputError(text, argument=name, expected=expected, got=got)


def shown(value: Any, width: int = 60) -> str:
    """``repr(value)``, cut at ``width`` characters (for the ``got`` of a message)."""
    return repr(value)[:width]


def shape_refused(name: str, expected: str, shape: tuple[int, ...]) -> InputError:
    """The InputError "{name} has shape {shape}, expected {expected}"."""
    got = f"shape {shape}"
    return refused(name, expected, got, f"{name} has {got}, expected {expected}")


def check_instance(
    value: Any,
    kind: type | tuple[type, ...],
    name: str,
    expected: str,
    needs: str | None = None,
) -> Any:
    """``value`` if it is an instance of ``kind``: "must be an rd.X".

    Args:
        expected: the kind as the user knows it, e.g. ``"an rd.actuators.Actuator"``.
        needs: the sentence instead of "{name} must be {expected}", e.g. ``"simulate needs an
            arm (an rd.Manipulator from rd.load)"``; ", got {type}" follows either.

    Raises:
        InputError: "{name} must be {expected}, got {type of value}".
    """
    if not isinstance(value, kind):
        got = type(value).__name__
        raise refused(name, expected, got, None if needs is None else f"{needs}, got {got}")
    return value


def check_names(value: Any, name: str) -> list[str]:
    """``value`` as a list of distinct, non-empty str names.

    Raises:
        InputError: not a list or tuple of str, an empty name, or a name given twice (named).
    """
    names = list(value) if isinstance(value, (list, tuple)) else None
    if names is None or not all(isinstance(v, str) and v for v in names):
        raise refused(name, "a list of non-empty str names", shown(value))
    twice = sorted({v for v in names if names.count(v) > 1})
    if twice:
        raise refused(
            name,
            "distinct names",
            ", ".join(twice),
            f"{name} names {', '.join(repr(v) for v in twice)} more than once: expected "
            "distinct names",
        )
    return names


def check_block(
    value: Any, name: str, width: int, rows: int | None = None, bound: float = MAX_INPUT
) -> NDArray[np.float64]:
    """``value`` as a float64 block of shape (N, width) (N = ``rows`` if given), every entry
    finite and of magnitude <= ``bound``; a bad row is named by its index.

    Raises:
        InputError: another shape, or a row holding NaN, infinity or a value beyond bound.
    """
    floats = isinstance(value, np.ndarray) and value.dtype == np.float64
    block = value if floats else as_float_array(value, name)
    expected = f"shape ({'N' if rows is None else rows}, {width})"
    if block.ndim != 2 or block.shape[1] != width or (rows is not None and len(block) != rows):
        raise shape_refused(name, expected, block.shape)
    bad = np.flatnonzero(~(np.abs(block) <= bound).all(axis=1))
    if len(bad):
        row = int(bad[0])
        raise refused(
            name,
            "finite rows",
            f"row {row}",
            f"{name} row {row} holds NaN, infinity or a value beyond {bound:.3g}: "
            f"{np.array2string(block[row], precision=4)} ({len(bad)} bad "
            f"row{'s' if len(bad) > 1 else ''} of {len(block)})",
        )
    return block


def check_positive(value: Any, name: str, what: str = "number") -> float:
    """``value`` as a finite float > 0 (a gain, a mass, a time constant): :func:`check_scalar`.

    Raises:
        InputError: not a finite number > 0.
    """
    return check_scalar(value, name, minimum=0.0, strict=True, what=what)


def vector_check(n: int, slow: Callable[[Any, str], Any]) -> Callable[[Any, str], Any]:
    """A check ``vector(x, name)`` for joint vectors of shape (n,), with a fast path.

    A float64 array of shape (n,) whose norm is at most MAX_INPUT (so finite) passes uncopied
    in about 0.2 us: its values as a list and their ``math.hypot``, which is NaN or infinite
    when any value is, and raises TypeError for a 2-D array's rows. Anything else goes to
    ``slow(x, name)``, which converts it or raises.
    """

    def vector(x: Any, name: str) -> Any:
        try:
            # len first: a stacked block (N, n) skips the list of all its values
            if x.dtype is _F64 and len(x) == n:
                if _hypot(*x.tolist()) <= MAX_INPUT:  # TypeError for a 2-D block's rows
                    return x
        except (AttributeError, TypeError):
            pass
        return slow(x, name)

    return vector


def checked_vector(x: Any, name: str, n: int) -> NDArray[np.float64]:
    """The slow path of a :func:`vector_check` for vectors that are no joint vectors: ``x``
    as a float64 array of shape (n,), finite, of norm <= MAX_INPUT.

    Raises:
        InputError: anything else, saying what came.
    """
    value = as_float_array(x, name)
    if value.shape != (n,):
        raise shape_refused(name, f"({n},)", value.shape)
    if not _hypot(*value.tolist()) <= MAX_INPUT:
        got = np.array2string(value, precision=4)
        message = f"{name} holds NaN, infinity or values beyond {MAX_INPUT:g}"
        raise refused(name, f"finite, norm <= {MAX_INPUT:g}", got, message)
    return value


def all_finite(x: np.ndarray) -> bool:
    """True when every entry of the float64 vector ``x`` (1-D) is finite, in ~0.15 us for
    small ones: ``math.hypot`` of its values is finite unless one is not, or they are so large
    that it overflows (then NumPy decides)."""
    return _hypot(*x.tolist()) < _INF or bool(np.isfinite(x).all())


def check_scalar(
    value: Any,
    name: str,
    minimum: float | None = None,
    strict: bool = False,
    what: str = "number",
    maximum: float = MAX_INPUT,
) -> float:
    """``value`` as a finite float, at least ``minimum`` (above it if ``strict``), at most
    ``maximum``. Booleans and strings are refused.

    Args:
        what: how to call the quantity in the message, e.g. ``"time"``.

    Raises:
        InputError: not a real number, not finite, or out of range.
    """
    bound = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
    if maximum < _INF:  # "finite" says the rest
        bound += f" and <= {maximum:g}" if minimum is not None else f" of magnitude <= {maximum:g}"
    try:
        complex_ = isinstance(value, (complex, np.complexfloating))
        x = math.nan if complex_ or isinstance(value, (str, bytes)) else float(value)
    except (TypeError, ValueError, OverflowError):
        x = math.nan
    if (
        isinstance(value, (bool, np.bool_))
        or not abs(x) <= maximum
        or (minimum is not None and (x <= minimum if strict else x < minimum))
    ):
        raise refused(name, f"a finite {what}{bound}", repr(value))
    return x


def as_float_array(value: Any, name: str, ndmin: int = 0) -> np.ndarray:
    """``value`` as a float64 array (a copy), whatever its nesting; shape is the caller's check.

    Raises:
        InputError: ragged nesting, or entries that are not real numbers.
    """
    try:
        raw = np.array(value, ndmin=ndmin)
        if raw.dtype.kind not in "iufO" or _holds_bool(value):  # bools, strings, complex, ...
            raise TypeError(raw.dtype)
        if raw.dtype.kind == "O" and not all(isinstance(v, numbers.Real) for v in raw.flat):
            raise TypeError(raw.dtype)  # None (NumPy reads NaN), strings ("2" reads 2.0), ...
        return raw.astype(np.float64)
    except OverflowError as err:
        message = (
            f"{name} holds a number too large for a float (beyond 1.8e308), got {shown(value)}"
        )
        raise refused(name, "real numbers", shown(value), message) from err
    except (TypeError, ValueError) as err:
        message = f"{name} must hold real numbers, got {shown(value)}"
        raise refused(name, "real numbers", shown(value), message) from err


def _holds_bool(value: Any) -> bool:
    """True when a (nested) list, tuple or object array holds a boolean, which NumPy would
    read as 0 or 1."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, (list, tuple)):
        return any(_holds_bool(v) for v in value)
    if isinstance(value, np.ndarray) and value.dtype == object:
        return any(_holds_bool(v) for v in value.flat)
    return False


def check_int(value: Any, name: str, minimum: int = 0, maximum: int = 2**63 - 1) -> int:
    """``value`` as an int in [minimum, maximum] (an integral float passes; a bool does not).

    Raises:
        InputError: not an integer, or out of range.
    """
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if isinstance(value, float) and value.is_integer():
        ok, value = True, int(value)
    if not ok or not minimum <= int(value) <= maximum:
        raise refused(name, f"an integer in [{minimum}, {maximum}]", shown(value))
    return int(value)


#: Shortest time span robodyn takes (a duration, a step), [s]: below it a quintic's 1 / T^5
#: overflows.
MIN_TIME = 1e-9


def check_time(value: Any, name: str) -> float:
    """A finite time >= MIN_TIME (1 ns) in [s].

    Raises:
        InputError: not a finite number >= 1e-9.
    """
    return check_scalar(value, name, minimum=MIN_TIME, what="time", maximum=1e9)


def check_writable(path: Path) -> None:
    """Refuse, before any work, a path whose folder is missing or read-only, or a folder.

    Raises:
        PathError: the path cannot be written (``.path``, ``.reason``).
    """
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise PathError(path, f"folder {str(folder)!r} does not exist")
    if path.is_dir():
        raise PathError(path, "it is a folder")
    if not os.access(folder, os.W_OK):
        raise PathError(path, f"folder {str(folder)!r} is not writable")


def check_path(value: Any, name: str) -> Path:
    """``value`` (a str or os.PathLike) as a Path.

    Raises:
        InputError: not a str or path, empty, or holding a NUL byte.
    """
    check_instance(value, (str, os.PathLike), name, "a path (str or pathlib.Path)")
    text = os.fspath(value)
    if not isinstance(text, str) or not text or "\x00" in text:
        message = f"{name} {text!r:.80} is not a usable path (empty, bytes or holding a NUL byte)"
        raise refused(name, "a non-empty path without NUL bytes", shown(text, 80), message)
    return Path(text)


def require_joints(arm: Any, what: str) -> None:
    """Refuse an arm with no moving joints (n = 0) for ``what``, which needs some.

    Raises:
        InputError: arm.n == 0 (an InputError is a RobodynError).
    """
    if arm.n == 0:
        message = (
            f"{what} needs moving joints, and {arm.name} has none (every joint of its URDF is "
            "fixed): expected an arm with at least one revolute, continuous or prismatic joint"
        )
        raise refused("arm", "an arm with n >= 1 joints", f"{arm.name} with n = 0", message)


class ModelKind:
    """The base of robodyn's model kinds, on which :func:`check_arm` dispatches without
    importing them: ``rd.Manipulator``, and ``rd.actuators.Plant`` (``actuated = True``)."""

    #: True for a model with actuators (a plant from ``rd.actuated``).
    actuated: ClassVar[bool] = False


def check_arm(arm: Any, what: str, plants: bool = False) -> None:
    """Refuse anything but a loaded arm (an rd.Manipulator; with ``plants``, also an actuated
    rd.actuators.Plant) as ``what``'s arm.

    Raises:
        InputError: arm is neither.
    """
    needs = (
        f"{what} needs an arm (an rd.Manipulator from rd.load or rd.arms"
        f"{', or a plant from rd.actuated' if plants else ''})"
    )
    if not isinstance(arm, ModelKind) or (arm.actuated and not plants):
        got = type(arm).__name__
        raise refused("arm", "rd.Manipulator", got, f"{needs}, got {got}")


def check_bool(value: Any, name: str) -> bool:
    """``value`` if it is a bool (True or False, not 0, 1 or an array).

    Raises:
        InputError: anything else.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise refused(name, "True or False", shown(value))
    return bool(value)


#: Largest deviation of a rigid transform's rotation block from orthonormality (|R^T R - I|)
#: and of its bottom row from [0, 0, 0, 1] that :func:`rigid_transform` accepts.
RIGID_TOLERANCE = 1e-6


def rigid_transform(T: Any, name: str) -> NDArray[np.float64]:
    """``T`` as a float64 (4, 4) rigid transform (a copy): finite, a rotation block T[:3, :3]
    orthonormal to RIGID_TOLERANCE with det +1 (no reflection), a position T[:3, 3] of norm
    <= MAX_INPUT [m], and a bottom row [0, 0, 0, 1] (to RIGID_TOLERANCE).

    Raises:
        InputError: anything else, saying which of these fails and what came.
    """
    value = as_float_array(T, name)
    if value.shape == (4, 4) and _is_rigid(value.tolist()):
        return value  # the common case, in Python floats (numpy on 4 x 4 costs 4x as much)
    expected = "a 4 x 4 rigid transform [[R, p], [0, 0, 0, 1]], R a rotation"

    def refuse(message: str, got: str) -> InputError:
        return refused(name, expected, got, f"{name}{message}")

    if value.shape != (4, 4):
        raise refuse(
            f" has shape {value.shape}, expected (4, 4): {expected}", f"shape {value.shape}"
        )
    if not np.isfinite(value).all():
        raise refuse(
            f" holds NaN or infinity, expected {expected}", np.array2string(value, precision=4)
        )
    bottom = value[3]
    if np.abs(bottom - (0.0, 0.0, 0.0, 1.0)).max() > RIGID_TOLERANCE:
        raise refuse(
            f"'s bottom row is {bottom.tolist()}, expected [0, 0, 0, 1]", str(bottom.tolist())
        )
    R = value[:3, :3]
    deviation = float(np.abs(R.T @ R - np.eye(3)).max())
    if deviation > RIGID_TOLERANCE:
        raise refuse(
            f"'s rotation block T[:3, :3] is not orthonormal: |R^T R - I| = {deviation:.3g}, "
            f"expected at most {RIGID_TOLERANCE:g}",
            np.array2string(R, precision=4),
        )
    det = float(np.linalg.det(R))
    if det < 0:
        raise refuse(
            f"'s rotation block T[:3, :3] has det {det:.3g}: a reflection, expected a rotation "
            "(det +1)",
            np.array2string(R, precision=4),
        )
    distance = _hypot(*value[:3, 3].tolist())  # no overflow to inf for huge entries
    if distance > MAX_INPUT:
        raise refuse(
            f"'s position T[:3, 3] has norm {distance:.3g} [m], beyond {MAX_INPUT:g}",
            np.array2string(value[:3, 3], precision=4),
        )
    return value


def _is_rigid(rows: list[list[float]]) -> bool:
    """Whether the rows of a 4 x 4 transform pass every test of :func:`rigid_transform`."""
    (a, b, c, x), (d, e, f, y), (g, h, i, z), bottom = rows
    if not all(math.isfinite(v) for v in (a, b, c, x, d, e, f, y, g, h, i, z, *bottom)):
        return False
    if max(abs(bottom[0]), abs(bottom[1]), abs(bottom[2]), abs(bottom[3] - 1.0)) > RIGID_TOLERANCE:
        return False
    columns = ((a, d, g), (b, e, h), (c, f, i))
    for j, u in enumerate(columns):  # R^T R = I: the columns orthonormal
        for k in range(j, 3):
            v = columns[k]
            dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
            if abs(dot - (1.0 if j == k else 0.0)) > RIGID_TOLERANCE:
                return False
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return det > 0 and _hypot(x, y, z) <= MAX_INPUT


def check_callable(value: Any, name: str, signature: str, arguments: int | None = None) -> Any:
    """``value`` if it is callable; ``signature`` says how it is called in the message, e.g.
    ``"(t, q, qd) -> tau"``. With ``arguments``, it must also take that many positional
    arguments (checked on its signature, without calling it; a callable without a readable
    signature passes).

    Raises:
        InputError: not callable, or not callable with ``arguments`` positional arguments.
    """
    if not callable(value):
        raise refused(name, f"a callable {signature}", type(value).__name__)
    if arguments is not None and not takes_arguments(value, arguments):
        message = (
            f"{name} must be a callable {signature}, taking {arguments} positional "
            f"argument{'s' if arguments != 1 else ''}; {_signature_of(value)} does not"
        )
        raise refused(name, f"a callable {signature}", _signature_of(value), message)
    return value


def takes_arguments(function: Any, arguments: int, **keywords: Any) -> bool:
    """Whether ``function`` can be called with ``arguments`` positional arguments (and the
    ``keywords``), by its signature; True when it has none Python can read."""
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):
        return True
    try:
        signature.bind(*range(arguments), **keywords)
    except TypeError:
        return False
    return True


def _signature_of(function: Any) -> str:
    name = getattr(function, "__qualname__", type(function).__name__)
    try:
        return f"{name}{inspect.signature(function)}"
    except (TypeError, ValueError):
        return str(name)
