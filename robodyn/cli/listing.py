"""robodyn list: list the robot names robodyn.load accepts.

Print, one a line, the names ARM takes besides a path to a URDF file or a MuJoCo MJCF .xml
file: the textbook arms built into robodyn (polar, elbow, cylindrical, ...) and the robots of
example-robot-data (ur5, panda, ...) when it is installed.
"""

from __future__ import annotations

import argparse

from robodyn.cli.common import EXIT_OK


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn list."""
    del parser  # none


def run(args: argparse.Namespace) -> int:
    from robodyn.loading import available

    print("\n".join(available()))
    return EXIT_OK
