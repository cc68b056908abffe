"""The ``robodyn`` command: one module per subcommand.

Exit codes: 0 on success, 1 when a check fails, 2 on bad usage or bad input (the error's message
on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from robodyn.cli import (
    bench,
    check,
    derive,
    dynamics,
    listing,
    show,
    simulate,
    sweep,
    taskspace,
)
from robodyn.cli.common import EXIT_BAD_INPUT
from robodyn.errors import InertiaError, RobodynError

_COMMANDS = (dynamics, check, simulate, show, taskspace, derive, sweep, bench, listing)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except (RobodynError, FileNotFoundError) as err:
        message = str(err)
        if isinstance(err, InertiaError) and err.escapable:
            message = message.replace("pass validate_inertia=False", "pass --no-validate-inertia")
        print(f"robodyn {args.command}: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _parser() -> argparse.ArgumentParser:
    from robodyn import __version__

    parser = argparse.ArgumentParser(
        prog="robodyn",
        description="Robot manipulator dynamics: tau = M(q) qdd + V(q, qd) + F(qd) + G(q).",
    )
    parser.add_argument("--version", action="version", version=f"robodyn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in _COMMANDS:
        command.add_parser(commands)
    return parser
