"""What the commands share: registering one (from its module's docstring, ``arguments`` and
``run``), the ARM argument, loading it, checking output paths and the optional modules a
command needs (before its work), printing arrays, writing pages."""

from __future__ import annotations

import argparse
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from robodyn.checks import check_path, check_writable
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


def add_arm(parser: argparse.ArgumentParser) -> None:
    """The ARM argument, --gravity and --no-validate-inertia."""
    parser.add_argument(
        "arm",
        metavar="ARM",
        help="a textbook arm (polar, elbow, cylindrical), a robot of "
        "example-robot-data (ur5, panda, ...; see 'robodyn list') or a URDF file",
    )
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
        help="load moving links whose inertia is not physical (some published URDFs have them)",
    )


def load_arm(args: argparse.Namespace) -> Manipulator:
    """The arm named by ARM, with --gravity and --no-validate-inertia."""
    from robodyn.loading import load

    return load(args.arm, gravity=args.gravity, validate_inertia=args.validate_inertia)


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
