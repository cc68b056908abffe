"""Actuator spec files (TOML) for ``robodyn simulate ARM --motors spec.toml``.

One table per joint, named after the joint; ``[default]`` applies to every joint without a
table of its own; a joint with neither takes its torque directly. ``type`` is ``"dc"`` (the
default) or ``"hydraulic"``; the other keys are the actuator's parameters, SI units:

    [default]
    Km = 0.05      # [N m/A]
    Kb = 0.05      # [V s/rad]
    R = 1.0        # [ohm]
    L = 0.001      # [H], 0 for no inductance
    Jm = 1e-4      # [kg m^2]
    Bm = 1e-5      # [N m s/rad]
    gear = 50
    voltage_limit = 48   # [V], optional

    [h]
    type = "hydraulic"
    area = 1e-3
    volume = 1e-4
    bulk_modulus = 1.4e9
    flow_gain = 1e-3
"""

from __future__ import annotations

import os
from types import ModuleType
from typing import Any

from robodyn.actuators.dc_motor import DCMotor
from robodyn.actuators.hydraulic import Hydraulic
from robodyn.checks import check_path
from robodyn.errors import MissingDependencyError, RobodynError
from robodyn.optional import require

_KINDS: dict[str, Any] = {"dc": DCMotor, "hydraulic": Hydraulic}


def toml_reader() -> ModuleType:
    """tomllib (Python 3.11+), or its backport tomli (the ``toml`` extra, Python 3.10).

    Raises:
        MissingDependencyError: neither is installed.
    """
    try:
        return require("tomllib", "reading actuator spec files")
    except MissingDependencyError:
        return require("tomli", "reading actuator spec files", extra="toml")


def load_spec(
    path: str | os.PathLike[str], joint_names: list[str]
) -> list[DCMotor | Hydraulic | None]:
    """One actuator (or None) per joint of ``joint_names`` from the TOML file at ``path``.

    Raises:
        FileNotFoundError: no file there.
        MissingDependencyError: no TOML reader (Python 3.10 without the ``toml`` extra).
        RobodynError: not TOML (or not UTF-8), a table naming no joint, an unknown type or
            parameter, or bad values (the actuator's own message).
    """
    tomllib = toml_reader()
    path = check_path(path, "path")
    try:
        with path.open("rb") as stream:
            document = tomllib.load(stream)
    except tomllib.TOMLDecodeError as err:
        raise RobodynError(f"{str(path)!r} is not a TOML file: {err}") from err
    except UnicodeDecodeError as err:
        raise RobodynError(
            f"{str(path)!r} is not a TOML file: not UTF-8 text (byte {err.start})"
        ) from err
    except IsADirectoryError as err:
        raise RobodynError(f"{str(path)!r} is a folder; expected a TOML file") from err
    if not document:  # a run without motors, silently, is not what --motors asked for
        raise RobodynError(
            f"{str(path)!r} holds no actuator tables; expected [default] or one table per "
            f"joint ({', '.join(joint_names)})"
        )
    unknown = [name for name in document if name != "default" and name not in joint_names]
    if unknown:
        raise RobodynError(
            f"{str(path)!r} has tables for {', '.join(unknown)}, which are not joints; "
            f"joints: {', '.join(joint_names)} (and [default] for all)"
        )
    return [_actuator(document.get(j, document.get("default")), j, path) for j in joint_names]


def _actuator(table: Any, joint: str, path: os.PathLike[str]) -> DCMotor | Hydraulic | None:
    if table is None:
        return None
    if not isinstance(table, dict):
        raise RobodynError(f"{str(path)!r}: [{joint}] must be a table of parameters")
    parameters = dict(table)
    kind = parameters.pop("type", "dc")
    if not isinstance(kind, str) or kind not in _KINDS:
        raise RobodynError(
            f"{str(path)!r}: [{joint}] type {kind!r} is unknown; valid: {', '.join(_KINDS)}"
        )
    try:
        actuator: DCMotor | Hydraulic = _KINDS[kind](**parameters)
    except TypeError as err:
        raise RobodynError(
            f"{str(path)!r}: [{joint}] {kind} actuator: {err}".replace(".__init__()", "")
        ) from err
    except RobodynError as err:
        raise RobodynError(f"{str(path)!r}: [{joint}]: {err}") from err
    return actuator
