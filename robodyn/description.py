"""What an arm is made of: the one immutable description a :class:`~robodyn.Manipulator` is
built from.

A description holds the validated URDF, gravity, the joints' armature, damping and Coulomb
friction, the payloads the arm carries and the joints it holds locked. An arm never changes
after it is built; its variants (``arm.with_payload``, ``arm.with_joint_dynamics``,
``arm.locked``, the rigid part of ``rd.actuated``) derive a new description and build a new arm
from it, so they compose in any order and any number of times: payloads add, locked joints add,
and the last joint dynamics given win.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robodyn.checks import MAX_INPUT, as_float_array, check_path, check_scalar, refused, shown
from robodyn.errors import InputError
from robodyn.urdf import SUPPORTED_JOINT_TYPES, ParsedURDF

#: Largest payload mass [kg] and payload offset [m] a description takes (URDF numbers' bound).
MAX_PAYLOAD = 1e9


@dataclass(frozen=True)
class Payload:
    """A point mass carried by a frame of the arm.

    Attributes:
        mass: [kg], >= 0.
        com: its position in the frame's axes, relative to the frame's origin, [m].
        frame: the frame's name; None for the tool (the model's last frame).
    """

    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame: str | None = None

    def __post_init__(self) -> None:
        """Check the fields; keep mass as a float and com as a tuple of three floats.

        Raises:
            InputError: a mass that is no finite number in [0, 1e9], a com that is no finite
                position of shape (3,) within 1e9 m, a frame that is no str or None.
        """
        _set(self, "mass", check_scalar(self.mass, "mass", minimum=0.0, maximum=MAX_PAYLOAD))
        _set(
            self,
            "com",
            _floats(self.com, "com", 3, "a finite position of shape (3,)", None, MAX_PAYLOAD),
        )
        if self.frame is not None and not isinstance(self.frame, str):
            raise refused("frame", "a frame's name or None (the tool)", shown(self.frame))


@dataclass(frozen=True)
class ArmDescription:
    """Everything a Manipulator is built from; build one with ``Manipulator.from_description``.

    Attributes:
        urdf: the validated URDF.
        name: the robot's name.
        gravity: g >= 0 along the world's -z, [m/s^2].
        armature: reflected rotor inertia per joint, shape (n,), [kg m^2] or [kg].
        damping: viscous friction per joint, shape (n,), [N m s/rad] or [N s/m].
        friction: Coulomb friction per joint, shape (n,), [N m] or [N].
        payloads: point masses carried, in the order they were added.
        source: how to name the URDF in messages (a path, say).
        package_dirs: folders that ``package://`` mesh URIs resolve against.
        locked: (joint name, value [rad] or [m]) of the URDF's joints held fixed, in the order
            locked; n counts the joints left (the joint values above are theirs). Values are
            checked against the joints' limits where the model is built.
    """

    urdf: ParsedURDF
    name: str
    gravity: float
    armature: tuple[float, ...]
    damping: tuple[float, ...]
    friction: tuple[float, ...]
    payloads: tuple[Payload, ...] = ()
    source: str = "URDF text"
    package_dirs: tuple[Path, ...] = ()
    locked: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        """Check the fields; keep the joint values as tuples of n floats and package_dirs as a
        tuple of Paths. Payload frames are checked against the model by
        ``Manipulator.from_description``.

        Raises:
            InputError: a field of the wrong type, gravity that is no finite number >= 0, joint
                values that are not n finite numbers >= 0.
        """
        if not isinstance(self.urdf, ParsedURDF):
            raise refused("urdf", "a validated URDF (robodyn.urdf.parse_urdf)", shown(self.urdf))
        for key in ("name", "source"):
            if not isinstance(getattr(self, key), str):
                raise refused(key, "a str", shown(getattr(self, key)))
        _set(self, "gravity", check_scalar(self.gravity, "gravity", minimum=0.0))
        _set(self, "locked", _locked(self.locked, self.urdf))
        n = sum(SUPPORTED_JOINT_TYPES[joint.type] for joint in self.urdf.joints)
        n -= len(self.locked)
        for key in ("armature", "damping", "friction"):
            _set(
                self,
                key,
                _floats(getattr(self, key), key, n, f"{n} finite values >= 0", 0.0, MAX_INPUT),
            )
        payloads = self.payloads
        if not isinstance(payloads, (tuple, list)) or not all(
            isinstance(p, Payload) for p in payloads
        ):
            raise refused("payloads", "a tuple of description.Payload", shown(payloads))
        _set(self, "payloads", tuple(payloads))
        dirs = self.package_dirs
        if not isinstance(dirs, (tuple, list)):
            raise refused("package_dirs", "a tuple of folders (str or pathlib.Path)", shown(dirs))
        _set(self, "package_dirs", tuple(check_path(d, "package_dirs entry") for d in dirs))


def _locked(value: Any, urdf: ParsedURDF) -> tuple[tuple[str, float], ...]:
    """``value`` as a tuple of (name, finite float) pairs naming distinct moving joints of
    ``urdf``, at least one joint left free.

    Raises:
        InputError: anything else, saying what was expected.
    """
    expected = "a tuple of (joint name, finite value) pairs"
    if not isinstance(value, (tuple, list)):
        raise refused("locked", expected, shown(value))
    moving = [j.name for j in urdf.joints if SUPPORTED_JOINT_TYPES[j.type]]
    pairs: list[tuple[str, float]] = []
    for pair in value:
        if not isinstance(pair, (tuple, list)) or len(pair) != 2 or not isinstance(pair[0], str):
            raise refused("locked", expected, shown(pair))
        name = pair[0]
        if name not in moving:
            message = (
                f"locked: {urdf.name} has no moving joint {name!r}; valid: {', '.join(moving)}"
            )
            raise refused("locked", "moving joints of the URDF", repr(name), message)
        if any(name == other for other, _ in pairs):
            raise refused("locked", "each joint locked once", f"{name!r} twice")
        pairs.append((name, check_scalar(pair[1], f"locked value of {name!r}")))
    if pairs and len(pairs) == len(moving):
        message = (
            f"locked: locking every joint of {urdf.name} ({', '.join(moving)}) leaves no "
            "arm; expected at least one joint left free"
        )
        raise refused("locked", "at least one joint left free", f"all {len(moving)}", message)
    return tuple(pairs)


def _set(description: Any, key: str, value: Any) -> None:
    """Set a field of a frozen dataclass from its __post_init__."""
    object.__setattr__(description, key, value)


def _floats(
    value: Any, key: str, size: int, expected: str, minimum: float | None, maximum: float
) -> Any:
    """``value`` as a tuple of ``size`` finite floats of magnitude <= maximum, each >= minimum
    (None: no minimum).

    Raises:
        InputError: anything else, saying what was expected.
    """
    if isinstance(value, (str, bytes, os.PathLike)):
        raise refused(key, expected, shown(value))
    try:
        array = as_float_array(value, key)
    except InputError:
        raise refused(key, expected, shown(value)) from None
    if (
        array.shape != (size,)
        or not np.isfinite(array).all()
        or (array.size and np.abs(array).max() > maximum)
        or (minimum is not None and (array < minimum).any())
    ):
        raise refused(key, expected, shown(value))
    return tuple(float(x) for x in array)
