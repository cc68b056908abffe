"""The ``robodyn`` command: one module per subcommand (its docstring is its help, its
``arguments(parser)`` its flags, its ``run(args)`` its work).

Exit codes: 0 on success, 1 when a check fails, 2 on bad usage or bad input (the error's message
on stderr, one line, no traceback), 141 when the reader of its output closed the pipe
(``robodyn ... | head``: it stops quietly), 130 on Ctrl-C. Warnings print as one line each,
without source lines; numerical RuntimeWarnings only when the command succeeds (when it fails,
its error says what went wrong).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from robodyn.cli import (
    bench,
    check,
    derive,
    dynamics,
    errata,
    ik,
    listing,
    show,
    simulate,
    sweep,
    taskspace,
)
from robodyn.cli.common import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, register
from robodyn.errors import InertiaError, RobodynError

#: The commands in the order ``robodyn -h`` lists them; each module's docstring gives its help.
_COMMANDS = (
    dynamics,
    check,
    simulate,
    show,
    taskspace,
    ik,
    derive,
    errata,
    sweep,
    bench,
    listing,
)


#: What robodyn's messages tell a Python caller to do, and the flag that does it here.
FLAGS = {
    "rd.load(path, package_dirs=[...])": "--package-dir DIR",
    "arm.locked({joint: value}) or rd.load(..., locked=...)": "--lock NAME=VALUE",
}


def in_flags(message: str) -> str:
    """``message`` with the Python calls it suggests replaced by the command's flags."""
    for call, flag in FLAGS.items():
        message = message.replace(call, flag)
    return message


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    try:
        try:
            return _run(argv)
        finally:
            sys.stdout.flush()  # a closed pipe shows here when the output was buffered
    except BrokenPipeError:
        # the reader (head, a pager) is gone: send what is left of the output nowhere (Python
        # would flush it again at exit and complain) and stop quietly, as a shell tool does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


def _run(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    held: list[str] = []
    with _one_line_warnings(args.command, held):
        try:
            code = int(args.run(args))
        except (RobodynError, FileNotFoundError) as err:
            message = " ".join(str(err).split())  # one line
            if isinstance(err, FileNotFoundError) and err.filename is not None:
                message = f"no file at {err.filename!r}"  # not "[Errno 2] No such file..."
            if isinstance(err, InertiaError) and err.escapable:
                message = message.replace(
                    "pass validate_inertia=False", "pass --no-validate-inertia"
                )
            print(f"robodyn {args.command}: error: {in_flags(message)}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt:
            return EXIT_INTERRUPTED
    for line in held:
        print(line, file=sys.stderr)
    return code


@contextmanager
def _one_line_warnings(command: str, held: list[str]) -> Iterator[None]:
    """Warnings as ``robodyn <command>: warning: <message>`` on stderr, no source lines;
    RuntimeWarnings (numerical: an overflow, a 0/0) go to ``held``, to print on success."""

    def show(message: Any, category: type[Warning], *args: Any, **kwargs: Any) -> None:
        line = f"robodyn {command}: warning: {in_flags(' '.join(str(message).split()))}"
        if issubclass(category, RuntimeWarning):
            held.append(line)
        else:
            print(line, file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _parser() -> argparse.ArgumentParser:
    from robodyn import __version__

    parser = argparse.ArgumentParser(
        prog="robodyn",
        epilog="Exit codes: 0 success, 1 a check failed, 2 bad usage or bad input.",
        description="Robot manipulator dynamics: tau = M(q) qdd + V(q, qd) + F(qd) + G(q).",
    )
    parser.add_argument("--version", action="version", version=f"robodyn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in _COMMANDS:
        register(commands, command)
    return parser
