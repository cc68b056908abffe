"""robodyn bench: time robodyn's dynamics against the raw Pinocchio calls.

Time M, V, C, G, ID, FD against the raw Pinocchio calls on the same model, interleaved, and
print Markdown tables with the ratios.
"""

from __future__ import annotations

import argparse

from robodyn.checks import check_int
from robodyn.cli.common import EXIT_OK

#: Most interleaved rounds and calls per round ``robodyn bench`` takes.
MAX_ROUNDS, MAX_NUMBER = 1000, 10_000_000


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn bench."""
    parser.add_argument(
        "--robots",
        nargs="+",
        default=["ur5", "panda"],
        metavar="ARM",
        help="the robots to time, names rd.load takes (default ur5 panda)",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=15,
        help=f"interleaved rounds (default 15, at most {MAX_ROUNDS})",
    )
    parser.add_argument(
        "--number",
        type=int,
        default=20000,
        help=f"calls per round (default 20000, at most {MAX_NUMBER})",
    )


def run(args: argparse.Namespace) -> int:
    from robodyn.bench import report
    from robodyn.loading import load

    rounds = check_int(args.rounds, "--rounds", minimum=1, maximum=MAX_ROUNDS)
    number = check_int(args.number, "--number", minimum=1, maximum=MAX_NUMBER)
    for robot in args.robots:
        load(robot)  # a bad name fails before any timing
    print(report(args.robots, rounds, number, progress=True))
    return EXIT_OK
