"""The errors robodyn raises: :class:`RobodynError` and a few subclasses.

Every error for a bad model or a bad argument is a ``RobodynError`` (itself a ``ValueError``).
Messages say what was expected, what came and what is valid; the offending values are kept
as attributes so that callers can react without parsing text.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar


class RobodynError(ValueError):
    """Base of every error robodyn raises for a bad model or a bad argument.

    The values given are kept as attributes, so that callers can react without parsing text:
    ``RobodynError("...", t=0.5).t == 0.5``. A subclass names its values in :attr:`fields`,
    which may then also come positionally after the message.
    """

    #: the names of the values a subclass keeps, in the order they may come positionally
    fields: ClassVar[tuple[str, ...]] = ()

    def __init__(self, message: str = "", *values: object, **named: object) -> None:
        if len(values) > len(self.fields):
            raise TypeError(f"{type(self).__name__} keeps {self.fields}, got {len(values)} values")
        super().__init__(message)
        self.__dict__.update(zip(self.fields, values), **named)

    def __reduce__(self) -> Any:
        """Pickle with the attributes (an error raised in a worker process reaches its caller
        whole)."""
        return _rebuilt, (type(self), str(self), dict(self.__dict__))


def _rebuilt(kind: type[RobodynError], message: str, values: dict[str, object]) -> RobodynError:
    error = kind.__new__(kind)
    RobodynError.__init__(error, message, **values)
    return error


class RobodynWarning(UserWarning):
    """A warning about a model robodyn loads with a simplification (e.g. ``<mimic>`` ignored)."""


class VelocityLimitWarning(RobodynWarning):
    """A run's |qd| went beyond its velocity limits (``rd.Limits(velocity=)``: reported, never
    enforced)."""


class MimicWarning(RobodynWarning):
    """A URDF's joints carry ``<mimic>``, which robodyn ignores (each is a joint of q).

    Attributes:
        joints: the joints that carry it.
    """

    def __init__(self, message: str, joints: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.joints = joints


class URDFError(RobodynError):
    """The URDF cannot be used: unreadable XML, not a URDF, or an inconsistent model.

    Attributes:
        element: the URDF element at fault, e.g. ``"joint 'elbow'"``, or None for the whole file.
    """

    fields = ("element",)
    element: str | None = None


class InertiaError(URDFError):
    """A link's mass or inertia is not physical (negative, non-finite, not PSD, ...).

    Attributes:
        link: the (first) bad link's name.
        value: its offending value (a mass in [kg] or a 3x3 inertia in [kg m^2]).
        links: every bad link of the URDF.
        escapable: True when only inertias are at fault (``validate_inertia=False`` loads it).
    """

    def __init__(self, message: str, link: str, value: object) -> None:
        super().__init__(message, element=f"link '{link}'")
        self.link = link
        self.value = value
        self.links = [link]
        self.escapable = True


class UnknownRobotError(RobodynError):
    """``rd.load`` got a name that is neither a textbook arm, a robot of example-robot-data,
    nor an existing file.

    Attributes:
        name: the name asked for.
        close_matches: known names that look like it.
        known: every name ``rd.load`` accepts.
    """

    def __init__(self, name: str, known: Sequence[str], close_matches: Sequence[str]) -> None:
        hint = (
            f"did you mean {', '.join(repr(m) for m in close_matches)}? " if close_matches else ""
        )
        super().__init__(
            f"unknown robot {name!r}: {hint}expected a textbook arm (polar, elbow, "
            f"cylindrical), one of the {len(known)} robots of example-robot-data and textbook "
            "arms that rd.available() lists (robodyn list), or a path to a .urdf file"
        )
        self.name = name
        self.known = list(known)
        self.close_matches = list(close_matches)


class InputError(RobodynError):
    """An argument has the wrong shape or type, or holds NaN or infinity.

    Attributes:
        argument: the argument's name, e.g. ``"qd"``.
        expected: what was expected, e.g. ``"shape (6,)"``.
        got: what came, e.g. ``"shape (5,)"``.
    """

    fields = ("argument", "expected", "got")
    argument: str
    expected: str
    got: str


class SingularInertiaError(RobodynError):
    """The inertia matrix M(q) is singular where it must be inverted (forward dynamics).

    Attributes:
        q: the joint positions at which M is singular, shape (n,).
    """

    fields = ("q",)
    q: object

    @classmethod
    def at(cls, robot: str, q: object) -> SingularInertiaError:
        """The error for robot ``robot``'s M(q) being singular at ``q``, shape (n,)."""
        import numpy as np

        q = np.array(q, dtype=float)
        return cls(
            f"M(q) of {robot} is singular at q = {np.array2string(q, precision=6)}: "
            "forward dynamics needs an invertible inertia matrix (a joint whose motion moves "
            "no mass, e.g. the polar arm at r = 0)",
            q=q,
        )


class SimulationError(RobodynError):
    """A simulation stopped: M(q) became singular, the state diverged, or it left the model.

    Attributes:
        t: the time [s] at which it stopped.
        q: joint positions there, shape (n,).
        qd: joint velocities there, shape (n,).
    """

    fields = ("t", "q", "qd")
    t: float
    q: object
    qd: object


class SingularJacobianError(RobodynError):
    """The task-space Jacobian J(q) is rank-deficient where the task-space dynamics need its
    inverse (the elbow arm stretched out, theta2 = 0).

    Attributes:
        q: the joint positions, shape (n,).
        smallest_singular_value: J's smallest singular value there.
    """

    fields = ("q", "smallest_singular_value")
    q: object
    smallest_singular_value: float


class InverseKinematicsError(RobodynError):
    """Inverse kinematics found no joint positions reaching the target.

    Attributes:
        q: the best joint positions found, shape (n,).
        residual: the norm of their error ([m] and [rad]).
    """

    fields = ("q", "residual")
    q: object
    residual: float


class MissingDependencyError(RobodynError):
    """An optional dependency is not installed; the message names the extra that brings it.

    Attributes:
        module: the module that could not be imported.
        extra: the robodyn extra that installs it (``pip install "robodyn[<extra>]"``).
    """

    fields = ("module", "extra")
    module: str
    extra: str


class PathError(RobodynError):
    """A path robodyn was asked to write cannot be written.

    Attributes:
        path: the path.
        reason: why, e.g. ``"it is a folder"``.
    """

    path: Path
    reason: str

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"cannot write {str(path)!r}: {reason}", path=path, reason=reason)


class PackageNotFoundError(RobodynError):
    """A ``package://NAME/...`` file (a mesh) found in none of the folders searched.

    Attributes:
        package: the package's name, NAME.
        folders: the folders searched, in order (see :mod:`robodyn.packages`).
    """

    fields = ("package", "folders")
    package: str
    folders: tuple[Path, ...]


def user_stacklevel() -> int:
    """The ``stacklevel`` of warnings.warn, called here, that names the first frame outside
    the robodyn package (the user's line)."""
    import inspect
    import os

    package = os.path.dirname(os.path.abspath(__file__)) + os.sep
    frame, level = inspect.currentframe(), 0  # this frame is 0, its caller (warning) 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package):
        frame, level = frame.f_back, level + 1
    return max(level, 1)
