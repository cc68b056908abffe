"""Argument checks shared across robodyn: scalars, times, paths to write."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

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
