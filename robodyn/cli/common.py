"""What the commands share: registering one (from its module's docstring, ``arguments`` and
``run``), the ARM argument, loading it, checking output paths and the optional modules a
command needs (before its work), printing arrays, writing pages."""

from __future__ import annotations

import argparse
import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from robodyn.checks import check_path, check_writable, refused
from robodyn.errors import RobodynError
from robodyn.optional import require

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator
    from robodyn.simulation import Trajectory

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT = 0, 1, 2
#: A reader closed the pipe (``robodyn ... | head``): 128 + SIGPIPE, as the shell reports.
EXIT_BROKEN_PIPE = 141
#: Ctrl-C: 128 + SIGINT.
EXIT_INTERRUPTED = 130
UNITS = {"prismatic": "m"}  # every other joint type is an angle in [rad]


def register(commands: Any, module: ModuleType) -> None:
    """Add the command ``module`` defines to ``commands`` (argparse's subparsers): its name,
    help and description from the module's docstring (its first paragraph reads ``robodyn NAME
    [USAGE]: help``, the paragraphs after it are the description), its flags from
    ``module.arguments(parser)`` and its work from ``module.run(args) -> exit code``."""
    summary, _, description = (module.__doc__ or "").strip().partition("\n\n")
    usage, _, text = " ".join(summary.split()).partition(": ")
    parser = commands.add_parser(
        usage.split()[1], help=text.removesuffix("."), description=" ".join(description.split())
    )
    module.arguments(parser)
    parser.set_defaults(run=module.run)


#: What ARM is, for the help of every command that takes one.
ARM_HELP = (
    "a name from 'robodyn list' (a textbook arm: polar, elbow, cylindrical; a robot of "
    "example-robot-data: ur5, panda, ...), a URDF file or a MuJoCo MJCF .xml file"
)


def add_arm(parser: argparse.ArgumentParser) -> None:
    """The ARM argument, --gravity, --no-validate-inertia, --package-dir and --lock."""
    parser.add_argument("arm", metavar="ARM", help=ARM_HELP)
    parser.add_argument(
        "--gravity",
        type=float,
        default=9.81,
        metavar="G",
        help="gravitational acceleration along -z, [m/s^2] (default 9.81)",
    )
    parser.add_argument(
        "--no-validate-inertia",
        dest="validate_inertia",
        action="store_false",
        help="load moving links whose inertia is not physical (some published URDFs have "
        "them) (default: refuse them)",
    )
    add_package_dirs(parser)
    add_lock(parser)


def add_package_dirs(parser: argparse.ArgumentParser) -> None:
    """--package-dir DIR (repeatable; ``args.package_dirs``, read by :func:`load_arm`)."""
    parser.add_argument(
        "--package-dir",
        dest="package_dirs",
        action="append",
        metavar="DIR",
        help="a folder searched first for package://NAME/... meshes (the package's own folder "
        "or the folder holding it); repeat for more (default: none; then ROS_PACKAGE_PATH, "
        "AMENT_PREFIX_PATH, the file's ancestors and example-robot-data)",
    )


def add_lock(parser: argparse.ArgumentParser) -> None:
    """--lock NAME=VALUE (repeatable; ``args.lock``, read by :func:`load_arm` and checked by
    :func:`locks`)."""
    parser.add_argument(
        "--lock",
        dest="lock",
        action="append",
        metavar="NAME=VALUE",
        help="hold joint NAME fixed at VALUE [rad] or [m]: the arm loses that joint, so q and "
        "every per-joint list have one value fewer (e.g. --lock panda_finger_joint1=0.02); "
        "repeat for more (default: none)",
    )


def load_arm(args: argparse.Namespace) -> Manipulator:
    """The arm named by ARM, with --gravity, --no-validate-inertia, --package-dir and --lock:
    ``rd.load(ARM, ..., package_dirs=[DIR, ...], locked={NAME: VALUE, ...})`` (a flag the
    command does not have: rd.load's default).

    Raises:
        InputError: a --package-dir that is no folder, a --lock that is no NAME=VALUE, names
            a joint the arm does not have (or one twice), holds it outside its limits or
            locks every joint.
    """
    from robodyn.loading import load

    dirs = [package_dir(value) for value in getattr(args, "package_dirs", None) or ()]
    options: dict[str, Any] = {
        "gravity": getattr(args, "gravity", 9.81),  # a command without these flags: the
        "validate_inertia": getattr(args, "validate_inertia", True),  # defaults of rd.load
        "package_dirs": dirs or None,
    }
    pairs = getattr(args, "lock", None) or ()
    if not pairs:
        return load(args.arm, **options)
    try:  # rd.load's own locking (it keeps quiet about <mimic> on the joints locked)
        return load(args.arm, **options, locked=locks(pairs))
    except RobodynError:
        with warnings.catch_warnings():  # said by the load above, if it got that far
            warnings.simplefilter("ignore")
            full = load(args.arm, **options)
        locks(pairs, full)  # the pair at fault in the command's words, with the valid joints
        raise


def package_dir(value: str) -> Path:
    """A --package-dir as a Path.

    Raises:
        InputError: empty, holding a NUL byte, or no folder there.
    """
    path = check_path(value, "--package-dir").expanduser()
    if not path.is_dir():
        raise refused(
            "--package-dir",
            "a folder",
            repr(value),
            f"--package-dir {value!r} is no folder (resolved: {path.absolute()}); expected a "
            "folder holding ROS packages or a package's own folder",
        )
    return path


def locks(pairs: Sequence[str], arm: Manipulator | None = None) -> dict[str, float]:
    """The --lock NAME=VALUE pairs as joint name -> value; with ``arm``, each checked against
    its joints and limits.

    Raises:
        InputError: a pair that is no NAME=VALUE with a finite number, a name given twice;
            with ``arm``: a name none of its joints, a value outside the joint's limits, every
            joint locked (each message lists the valid joints).
    """
    valid = "" if arm is None else f"; valid joints of {arm.name}: {', '.join(arm.joint_names)}"
    example = arm.joint_names[0] if arm is not None and arm.n else "NAME"
    out: dict[str, float] = {}
    for pair in pairs:
        name, sign, text = pair.partition("=")
        name = name.strip()
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not sign or not name or not math.isfinite(value):
            raise refused(
                "--lock",
                "NAME=VALUE",
                repr(pair),
                f"--lock expects NAME=VALUE, a joint's name and a finite value [rad] or [m] "
                f"(e.g. --lock {example}=0), got {pair!r}{valid}",
            )
        if name in out:
            raise refused("--lock", "each joint once", repr(name), f"--lock {name} is given twice")
        out[name] = value
        if arm is None:
            continue
        if name not in arm.joint_names:
            raise refused(
                "--lock",
                "a joint of the arm",
                repr(name),
                f"--lock {pair}: {arm.name} has no joint {name!r}{valid}",
            )
        j = arm.joint_names.index(name)
        low, high = arm.position_limits[0][j], arm.position_limits[1][j]
        if not low <= value <= high:
            raise refused(
                "--lock",
                f"a value within {name}'s limits [{low:g}, {high:g}]",
                f"{value:g}",
                f"--lock {pair}: {value:g} is outside {name}'s limits [{low:g}, {high:g}]; "
                "expected a value within them",
            )
    if arm is not None and len(out) == arm.n:
        raise refused(
            "--lock",
            "at least one joint left free",
            f"all {arm.n}",
            f"--lock locks every joint of {arm.name}, which leaves no arm; expected at least "
            f"one joint left free{valid}",
        )
    return out


def require_modules(args: argparse.Namespace, *modules: str, **by_flag: str) -> None:
    """Import, before any work, the optional modules a command needs: ``modules`` always, and
    ``by_flag[flag]`` (e.g. ``html="meshcat"``) when ``args.<flag>`` was given.

    Raises:
        MissingDependencyError: one is missing (its message names the extra).
    """
    for module in modules:
        require(module, f"robodyn {args.command}")
    for flag, module in by_flag.items():
        if getattr(args, flag) is not None:
            require(module, f"robodyn {args.command} --{flag}")


def output_paths(args: argparse.Namespace, *flags: str) -> None:
    """Refuse, before any work, an output path (``args.<flag>``) that is empty or cannot be
    written; a flag not given is skipped.

    Raises:
        RobodynError: a bad path (named by its flag).
    """
    for flag in flags:
        value = getattr(args, flag)
        if value is not None:
            check_writable(check_path(value, f"--{flag}"))


def input_path(value: str | None, flag: str) -> Path | None:
    """The path of an input flag (None when not given).

    Raises:
        InputError: empty or holding a NUL byte.
    """
    return None if value is None else check_path(value, flag)


def format_array(label: str, value: np.ndarray) -> str:
    """``label = value`` to 6 decimals, matrices on indented lines; never ``-0.``."""
    value = np.round(value, 6) + 0.0  # -1e-17 prints as 0, not -0.
    text = np.array2string(value, precision=6, suppress_small=True, max_line_width=100)
    if value.ndim == 1:
        return f"{label:<16}= {text}"
    indent = "\n    "
    return f"{label} =" + indent + indent.join(text.splitlines())


def write_page(viewer: Any, path: str, traj: Trajectory | None) -> None:
    """Save the viewer's scene (and traj's motion) as a page and say where it is."""
    written = viewer.save_html(path, traj, trail=traj is not None)
    print(f"wrote {written}: open file://{written.resolve()} in a browser")


def write_arm_page(
    arm: Manipulator, path: str, traj: Trajectory | None = None, target: np.ndarray | None = None
) -> None:
    """A page of ``arm`` (and traj's motion; ``target``, shape (N, 3): a target path to draw)
    drawn without a server."""
    from robodyn.viz.viewer import Viewer

    viewer = Viewer(arm, live=False)
    if target is not None:
        viewer.draw_path(target, "target")
    write_page(viewer, path, traj)
