"""Resolve a robot name, a URDF file or a MuJoCo model (MJCF) to a :class:`Manipulator`.

``rd.load`` takes a textbook arm's name (read from models/<name>.urdf), a robot of the installed
example-robot-data by its name there, or a path to a URDF file or an MJCF file (an XML file
whose root is ``<mujoco>``, read by :mod:`robodyn.mjcf`).
"""

from __future__ import annotations

import difflib
import os
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

from robodyn.arms import ARM_NAMES
from robodyn.checks import check_scalar
from robodyn.errors import (
    MimicWarning,
    RobodynWarning,
    UnknownRobotError,
    URDFError,
    user_stacklevel,
)
from robodyn.manipulator import Manipulator
from robodyn.mjcf import is_mjcf, read_mjcf
from robodyn.urdf import example_robot_names, example_robot_path


def models_dir() -> Path:
    """The folder holding the textbook arms' URDFs (inside the installed package, or the
    repository's models/ when run from a checkout)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "models", here.parent / "models"):
        if (candidate / "elbow.urdf").is_file():
            return candidate
    raise FileNotFoundError(f"robodyn's models folder is missing (looked in {here})")


def available() -> list[str]:
    """Sorted names that :func:`load` accepts: the textbook arms and example-robot-data's
    URDF robots."""
    return sorted({*ARM_NAMES, *example_robot_names()})


def load(
    robot: str | os.PathLike[str],
    *,
    gravity: float = 9.81,
    validate_inertia: bool = True,
    locked: Mapping[str, float] | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] | str | os.PathLike[str] | None = None,
) -> Manipulator:
    """Load a robot as a fixed-base manipulator.

    Args:
        robot: a name from :func:`available` (``"elbow"``, ``"ur5"``, ...) or a path (str or
            pathlib.Path) to a URDF file or a MuJoCo MJCF file (``.xml`` with a ``<mujoco>``
            root: joint ranges, armature, damping, friction loss and actuator effort limits
            carried over; see :mod:`robodyn.mjcf`).
        gravity: gravitational acceleration g >= 0, [m/s^2], along the world's -z.
        validate_inertia: reject moving links whose inertia is not physical (some published
            URDFs have them); masses are always checked.
        package_dirs: folders searched first for ``package://NAME/...`` meshes (a package's
            own folder or the folder holding it; one folder may be given alone); then
            ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH``'s share folders, the URDF's ancestors
            and the installed example-robot-data (:mod:`robodyn.packages`). Meshes are looked
            up when something reads them (the viewer), not here.
        locked: joint name -> value [rad] or [m]: those joints fixed there (``arm.locked``).

    Raises:
        UnknownRobotError: ``robot`` is neither a known name nor a path.
        FileNotFoundError: the path names no file.
        URDFError: the file cannot be read as a URDF or MJCF model robodyn takes, or the
            model has no moving joint (every joint fixed).
        InertiaError: a link's mass or inertia is not physical.
        InputError: a bad ``locked`` (see :meth:`Manipulator.locked`), or ``package_dirs``
            naming no folder.
    """
    if locked is not None:  # the arm as loaded, then locked (no <mimic> warning for those)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            arm = load(
                robot, gravity=gravity, validate_inertia=validate_inertia, package_dirs=package_dirs
            )
        held: set[str] = set(locked) if isinstance(locked, Mapping) else set()
        for warning in caught:
            message = warning.message
            if not (isinstance(message, MimicWarning) and set(message.joints) <= held):
                warnings.warn(message, stacklevel=user_stacklevel())
        return arm.locked(locked)
    if isinstance(robot, str) and "\x00" in robot:
        raise URDFError(f"rd.load got {robot!r:.80}, which holds a NUL byte: no name or path does")
    dirs = () if package_dirs is None else package_dirs
    if isinstance(robot, str) and robot in ARM_NAMES:
        return _load_file(models_dir() / f"{robot}.urdf", robot, gravity, validate_inertia, dirs)
    if isinstance(robot, str) and not _looks_like_path(robot):
        names = example_robot_names()
        if robot in names:
            return _load_file(example_robot_path(robot), robot, gravity, validate_inertia, dirs)
        known = sorted({*ARM_NAMES, *names})
        raise UnknownRobotError(robot, known, difflib.get_close_matches(robot, known, n=3))
    if isinstance(robot, os.PathLike) and "\x00" in os.fspath(robot):
        raise URDFError(f"rd.load got a path holding a NUL byte: {os.fspath(robot)!r:.80}")
    if not isinstance(robot, (str, os.PathLike)):
        raise URDFError(
            f"rd.load expected a robot name or a path (str or pathlib.Path), "
            f"got {type(robot).__name__}"
        )
    path = Path(robot)
    if not path.exists():
        raise FileNotFoundError(
            f"no URDF or MJCF file at {str(path)!r} (resolved: {path.resolve()})"
        )
    return _load_file(path, None, gravity, validate_inertia, dirs)


def from_urdf_string(
    text: str | bytes,
    *,
    name: str | None = None,
    gravity: float = 9.81,
    validate_inertia: bool = True,
) -> Manipulator:
    """Load URDF text as a fixed-base manipulator.

    Args:
        text: the URDF document.
        name: the robot's name; defaults to the URDF's ``<robot name=...>``.
        gravity: gravitational acceleration g >= 0, [m/s^2], along the world's -z.
        validate_inertia: reject moving links whose inertia is not physical.

    Raises:
        URDFError: the text is malformed, not a URDF, or an inconsistent model.
        InertiaError: a link's mass or inertia is not physical.
    """
    return Manipulator(text, name=name, gravity=gravity, validate_inertia=validate_inertia)


def _looks_like_path(text: str) -> bool:
    return text.endswith((".urdf", ".xml")) or os.sep in text or "/" in text or Path(text).exists()


def _load_file(
    path: Path,
    name: str | None,
    gravity: float,
    validate_inertia: bool,
    package_dirs: Sequence[str | os.PathLike[str]] | str | os.PathLike[str],
) -> Manipulator:
    if path.is_dir():
        raise URDFError(f"{str(path)!r} is a folder; expected a URDF or MJCF file")
    if not path.is_file():  # a FIFO, socket or device: reading it could block forever
        raise URDFError(f"{str(path)!r} is not a regular file; expected a URDF or MJCF file")
    try:
        data = path.read_bytes()
    except PermissionError as err:
        raise URDFError(f"cannot read {str(path)!r}: permission denied") from err
    mjcf = None  # a MuJoCo model is written as URDF (robodyn.mjcf), built as any arm
    if is_mjcf(data):
        mjcf = read_mjcf(path, data, check_scalar(gravity, "gravity", minimum=0.0))
    # package://NAME/... meshes: the given folders, then (robodyn.packages) the environment's,
    # the file's ancestors (found from source) and example-robot-data's
    arm = Manipulator(
        data if mjcf is None else mjcf.urdf,
        name=name,
        gravity=gravity,
        source=str(path),
        validate_inertia=validate_inertia,
        package_dirs=package_dirs,
    )
    _require_moving_joint(arm, path)
    if mjcf is None:
        return arm
    if list(mjcf.joint_names) != arm.joint_names:  # guard: the writer keeps MuJoCo's order
        warnings.warn(
            f"{path}: robodyn's q orders the joints {', '.join(arm.joint_names)}; MuJoCo's "
            f"qpos orders them {', '.join(mjcf.joint_names)}: reorder q by name "
            "(arm.joint_names) between the two",
            RobodynWarning,
            stacklevel=user_stacklevel(),
        )
    armature = mjcf.armature_of(arm.joint_names)
    return arm.with_joint_dynamics(armature=armature) if any(armature) else arm


def _require_moving_joint(arm: Manipulator, path: Path) -> None:
    """Refuse a loaded model without a moving joint (every joint fixed, or none at all).

    ``rd.from_urdf_string`` and ``rd.Manipulator`` still build such an arm (n = 0), which what
    needs joints refuses (``robodyn.checks.require_joints``); a file given to ``rd.load`` or the
    command line is refused here, before anything runs on it.

    Raises:
        URDFError: ``arm.n == 0``.
    """
    if arm.n == 0:
        raise URDFError(
            f"{path}: {arm.name} has no moving joint: robodyn models manipulators; expected at "
            "least one revolute, continuous or prismatic joint"
        )
