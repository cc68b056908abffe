"""rd.Manipulator: a fixed-base manipulator built from one immutable description, its
variants, and the joint-space layer of its methods (see the package)."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn import stacked
from robodyn.checks import as_float_array, check_bool, check_instance, check_scalar, refused
from robodyn.description import ArmDescription, Payload
from robodyn.errors import URDFError
from robodyn.manipulator import model as building
from robodyn.manipulator.dynamics import Dynamics
from robodyn.manipulator.forms import Forms
from robodyn.manipulator.frames import Frames
from robodyn.urdf import ParsedURDF

if TYPE_CHECKING:
    from robodyn.simulation.drive import Drive

Vector = NDArray[np.float64]


class Manipulator(Dynamics, Forms, Frames):
    """A fixed-base manipulator: its URDF, its Pinocchio model and its dynamics.

    Build one with :func:`robodyn.load`, :func:`robodyn.from_urdf_string` or the textbook arms
    of :mod:`robodyn.arms`; the constructor takes URDF text. An arm never changes once built:
    it comes from one :class:`~robodyn.description.ArmDescription` (:attr:`description`), and
    its variants (:meth:`with_payload`, :meth:`with_joint_dynamics`) are new arms built from
    new descriptions, so they compose in any order.

    Args:
        urdf: URDF text (or an already validated :class:`~robodyn.urdf.ParsedURDF`).
        name: the robot's name; defaults to the URDF's ``<robot name=...>``.
        gravity: gravitational acceleration g >= 0 in [m/s^2], acting along the world's -z.
        source: how to name the URDF in error messages (a path, say).
        validate_inertia: reject moving links whose inertia is not physical (not positive
            semi-definite, or breaking the triangle inequality); masses are always checked.
        package_dirs: folders that ``package://`` mesh URIs resolve against (for the viewer).

    Raises:
        URDFError: the URDF is malformed, not a URDF, too large, or an inconsistent model.
        InertiaError: a link's mass or inertia is not physical.
        InputError: gravity is not a finite number >= 0.
    """

    def __init__(
        self,
        urdf: str | bytes | ParsedURDF,
        *,
        name: str | None = None,
        gravity: float = 9.81,
        source: str = "URDF text",
        validate_inertia: bool = True,
        package_dirs: Sequence[str | os.PathLike[str]] | str | os.PathLike[str] = (),
    ) -> None:
        if name is not None and not isinstance(name, str):
            got = type(name).__name__
            message = f"name must be a str (the robot's name), got {got}"
            raise URDFError(message, argument="name", got=got)
        g = check_scalar(gravity, "gravity", minimum=0.0)
        parsed = building.parsed(urdf, source, check_bool(validate_inertia, "validate_inertia"))
        model = building.build_model(parsed, source)
        specs = [parsed.joint(j) for j in list(model.names)[1:]]
        description = ArmDescription(
            urdf=parsed,
            name=name or parsed.name,
            gravity=g,
            armature=tuple(float(a) for a in model.armature),
            damping=tuple(j.damping for j in specs),
            friction=tuple(j.friction for j in specs),
            source=source,
            package_dirs=building.package_dirs(package_dirs),  # type: ignore[arg-type]
        )
        self._own(description, model)

    @classmethod
    def from_description(cls, description: ArmDescription) -> Manipulator:
        """The arm that ``description`` describes (``arm.description`` rebuilds ``arm``).

        Raises:
            InputError: description is no ArmDescription, or a payload's frame is not a frame
                of the model that moves.
            URDFError: Pinocchio cannot build the description's URDF.
        """
        needs = (
            "Manipulator.from_description needs an ArmDescription (arm.description, or "
            "dataclasses.replace of one)"
        )
        check_instance(
            description, ArmDescription, "description", "robodyn.description.ArmDescription", needs
        )
        model = building.build_model(description.urdf, description.source)
        model = building.reduce(model, description)
        building.check_payload_frames(description, model)
        return cls._from_model(description, model)

    # --- description ---------------------------------------------------------------------

    @property
    def urdf(self) -> str:
        """The URDF text this arm was built from (without its payloads and joint dynamics
        changed by variants: see :attr:`description`)."""
        return self._description.urdf.text

    @property
    def parsed_urdf(self) -> ParsedURDF:
        """The validated URDF (its links, joints and the XML given to Pinocchio)."""
        return self._description.urdf

    @property
    def package_dirs(self) -> list[Path]:
        """Folders that ``package://`` mesh URIs resolve against (for the viewer)."""
        return list(self._description.package_dirs)

    @property
    def joint_types(self) -> list[str]:
        """URDF type of each joint: ``"revolute"``, ``"continuous"`` or ``"prismatic"``."""
        return list(self.joints.types)

    @property
    def radius_joints(self) -> list[str]:
        """Prismatic joints declared to be radii (the polar and cylindrical arms' r): the model
        ends where one reaches 0, so a simulation stops there."""
        return [j for j in self._description.urdf.radius_joints if j in self.joint_names]

    @property
    def gravity(self) -> Vector:
        """Gravitational acceleration in the world frame, shape (3,), [m/s^2]."""
        return np.array(self._model.gravity.linear, dtype=float)

    @property
    def damping(self) -> Vector:
        """Viscous friction coefficient of each joint, shape (n,), [N m s/rad] or [N s/m]."""
        return np.array(self._damping, dtype=np.float64)

    @property
    def friction(self) -> Vector:
        """Coulomb friction of each joint, shape (n,), [N m] or [N]."""
        return np.array(self._friction, dtype=np.float64)

    @property
    def position_limits(self) -> tuple[Vector, Vector]:
        """(lower, upper) joint limits, each shape (n,), [rad] or [m]; +-inf for continuous
        joints."""
        return self.joints.lower.copy(), self.joints.upper.copy()

    @property
    def body_names(self) -> list[str]:
        """The link each joint moves (its child link), in joint order."""
        return [self._description.urdf.joint(j).child for j in self.joint_names]

    @property
    def armature(self) -> Vector:
        """Rotor inertia reflected to each joint (Pinocchio's ``armature``, on M's diagonal),
        shape (n,), [kg m^2] or [kg]; zero unless set by :meth:`with_joint_dynamics`."""
        return np.array(self._armature, dtype=np.float64)

    @property
    def payloads(self) -> list[Payload]:
        """The point masses this arm carries (:meth:`with_payload`), in the order added."""
        return list(self._description.payloads)

    def with_joint_dynamics(
        self,
        *,
        armature: ArrayLike | None = None,
        damping: ArrayLike | None = None,
        friction: ArrayLike | None = None,
    ) -> Manipulator:
        """A new arm, the same (payloads included) but for its joints' armature (reflected
        rotor inertia, added to M's diagonal and to T), viscous damping and Coulomb friction,
        each shape (n,), >= 0 (None keeps this arm's). Actuated plants use it for their rigid
        part.

        Raises:
            InputError: a value that is not a finite vector of shape (n,) >= 0.
        """
        description = self._description
        return Manipulator.from_description(
            dataclasses.replace(
                description,
                armature=self._joint_values(armature, "armature", description.armature),
                damping=self._joint_values(damping, "damping", description.damping),
                friction=self._joint_values(friction, "friction", description.friction),
            )
        )

    def _joint_values(self, given: Any, name: str, current: tuple[float, ...]) -> tuple[float, ...]:
        """``given`` as a tuple of n values >= 0; ``current`` when None."""
        if given is None:
            return current
        value = self._vector(given, name)
        if (value < 0).any():
            raise self.joints.input_error(name, "values >= 0", str(np.asarray(value).tolist()))
        return tuple(float(v) for v in value)

    @property
    def locked_joints(self) -> dict[str, float]:
        """The URDF's joints this arm holds fixed (:meth:`locked`): name -> value, [rad] or
        [m]."""
        return dict(self._description.locked)

    def locked(self, joints: Mapping[str, float]) -> Manipulator:
        """A new arm without ``joints`` (joint name -> value, [rad] or [m]), each fixed at its
        value: its M, G and V are the full arm's rows and columns of the joints left, there
        (the way to fix panda's ``<mimic>`` fingers). Payloads, joint dynamics and further
        variants carry over; the joints left keep their names, limits and dynamics.

        Raises:
            InputError: joints is no mapping, names a joint this arm does not have, gives a
                value that is not finite or lies outside the joint's limits, or locks every
                joint.
        """
        if not isinstance(joints, Mapping):
            raise self.joints.input_error(
                "joints", "a dict of joint name -> value", f"{type(joints).__name__}"
            )
        for name in joints:
            if name not in self.joint_names:
                message = (
                    f"locked: {self.name} has no joint {name!r}; valid: "
                    f"{', '.join(self.joint_names)}"
                )
                raise refused("joints", "joints of the arm", repr(name), message)
        for name, value in joints.items():
            check_scalar(value, f"locked value of {name!r}")
        keep = [i for i, name in enumerate(self.joint_names) if name not in joints]
        description = self._description
        return Manipulator.from_description(
            dataclasses.replace(
                description,
                locked=(*description.locked, *joints.items()),
                armature=tuple(description.armature[i] for i in keep),
                damping=tuple(description.damping[i] for i in keep),
                friction=tuple(description.friction[i] for i in keep),
            )
        )

    def with_payload(
        self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0), frame: str | None = None
    ) -> Manipulator:
        """A new arm carrying a point mass ``mass`` [kg] at ``com`` (shape (3,), [m], in the
        frame's axes) of ``frame`` (None: the tool), on top of this arm's payloads: the payload
        of robustness studies.

        Raises:
            InputError: a mass that is not a finite number >= 0, a bad com or frame.
        """
        mass = check_scalar(mass, "mass", minimum=0.0, maximum=1e9)
        offset = as_float_array(com, "com")
        if offset.shape != (3,) or not np.isfinite(offset).all() or np.abs(offset).max() > 1e9:
            raise self.joints.input_error(
                "com", "a finite position of shape (3,)", f"{offset!r:.40}"
            )
        fid = self._tool_id if frame is None else self.frame_index(frame)
        if self._model.frames[fid].parentJoint == 0:
            raise self.joints.input_error(
                "frame", "a frame that moves", f"{frame!r} (welded to the world)"
            )
        payload = Payload(mass, (float(offset[0]), float(offset[1]), float(offset[2])), frame)
        payloads = (*self._description.payloads, payload)
        return Manipulator.from_description(
            dataclasses.replace(self._description, payloads=payloads)
        )

    def drive(self) -> Drive:
        """What this arm supplies to a run (:mod:`robodyn.simulation.drive`): the torques are
        its inputs."""
        from robodyn.simulation.drive import Drive

        return Drive(self)

    def __repr__(self) -> str:
        return f"Manipulator({self.name!r}, n={self.n}, joints={self.joint_names})"

    def to_pinocchio(self, q: ArrayLike) -> Vector:
        """Pinocchio's configuration, shape (model.nq,), for joint positions q, shape (n,):
        a continuous joint's angle becomes (cos, sin); (N, nq) for stacked q (N, n)."""
        single = self._single(q, "q")
        if single is None:
            return stacked.answer(stacked.to_pinocchio, self, (q,), ("q",))
        return np.array(self.joints.to_config(single), dtype=float)

    def from_pinocchio(self, config: ArrayLike) -> Vector:
        """Joint positions q, shape (n,), from Pinocchio's configuration, shape (model.nq,);
        (N, n) for stacked configurations (N, nq)."""
        return self.joints.from_config(config)
