"""robodyn list: the robot names robodyn.load accepts."""

from __future__ import annotations

import argparse

from robodyn.cli.common import EXIT_OK


def add_parser(commands: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the command."""
    names = commands.add_parser("list", help="list the robot names robodyn.load accepts")
    names.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from robodyn.loading import available

    print("\n".join(available()))
    return EXIT_OK
