"""robodyn bench: robodyn's dynamics timed against the raw Pinocchio calls."""

from __future__ import annotations

import argparse

from robodyn.cli.common import EXIT_OK
from robodyn.errors import RobodynError


def add_parser(commands: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the command."""
    bench = commands.add_parser(
        "bench",
        help="time robodyn's dynamics against the raw Pinocchio calls",
        description="Time M, V, C, G, ID, FD against the raw Pinocchio calls on the same "
        "model, interleaved, and print Markdown tables with the ratios.",
    )
    bench.add_argument("--robots", nargs="+", default=["ur5", "panda"], metavar="ARM")
    bench.add_argument("--rounds", type=int, default=15, help="interleaved rounds (default 15)")
    bench.add_argument("--number", type=int, default=20000, help="calls per round")
    bench.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from robodyn.bench import report

    if args.rounds < 1 or args.number < 1:
        raise RobodynError(
            f"--rounds and --number must be >= 1, got {args.rounds} and {args.number}"
        )
    print(report(args.robots, args.rounds, args.number, progress=True))
    return EXIT_OK
