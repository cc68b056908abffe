"""What an arm is made of: the one immutable description a :class:`~robodyn.Manipulator` is
built from.

A description holds the validated URDF, gravity, the joints' armature, damping and Coulomb
friction, and the payloads the arm carries. An arm never changes after it is built; its
variants (``arm.with_payload``, ``arm.with_joint_dynamics``, the rigid part of ``rd.actuated``)
derive a new description and build a new arm from it, so they compose in any order and any
number of times: payloads add, and the last joint dynamics given win.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from robodyn.urdf import ParsedURDF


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
