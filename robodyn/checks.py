"""Argument checks shared across robodyn: scalars, times, paths to write."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from robodyn.errors import InputError, RobodynError


def check_scalar(
    value: Any, name: str, minimum: float | None = None, strict: bool = False, what: str = "number"
) -> float:
    """``value`` as a finite float, at least ``minimum`` (above it if ``strict``).

    Args:
        what: how to call the quantity in the message, e.g. ``"time"``.

    Raises:
        InputError: not a real number, not finite, or out of range.
    """
    bound = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if (
        isinstance(value, bool)
        or not math.isfinite(x)
        or (minimum is not None and (x <= minimum if strict else x < minimum))
    ):
        raise InputError(
            f"{name} must be a finite {what}{bound}, got {value!r}",
            argument=name,
            expected=f"finite {what}{bound}",
            got=repr(value),
        )
    return x


def as_float_array(value: Any, name: str, ndmin: int = 0) -> np.ndarray:
    """``value`` as a float64 array (a copy), whatever its nesting; shape is the caller's check.

    Raises:
        InputError: ragged nesting, or entries that are not real numbers.
    """
    try:
        raw = np.array(value, ndmin=ndmin)
        if raw.dtype.kind not in "biufO":  # strings, complex numbers, dates, ...
            raise TypeError(raw.dtype)
        return raw.astype(np.float64)
    except (TypeError, ValueError) as err:
        raise InputError(
            f"{name} must hold real numbers, got {value!r:.60}",
            argument=name,
            expected="real numbers",
            got=repr(value)[:60],
        ) from err


def check_time(value: Any, name: str) -> float:
    """A finite time > 0 in [s].

    Raises:
        InputError: not a finite number > 0.
    """
    return check_scalar(value, name, minimum=0.0, strict=True, what="time")


def check_writable(path: Path) -> None:
    """Refuse, before any work, a path whose folder is missing or read-only, or a folder.

    Raises:
        RobodynError: the path cannot be written.
    """
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise RobodynError(f"cannot write {str(path)!r}: folder {str(folder)!r} does not exist")
    if path.is_dir():
        raise RobodynError(f"cannot write {str(path)!r}: it is a folder")
    if not os.access(folder, os.W_OK):
        raise RobodynError(f"cannot write {str(path)!r}: folder {str(folder)!r} is not writable")
