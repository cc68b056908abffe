"""robodyn check ARM: check the properties of the dynamics (Table 2.3-1) on random states.

Check and quantify the properties of the arm's dynamics (the book's Table 2.3-1) on random
states: exit 0 when every property holds, 1 when one fails.
"""

from __future__ import annotations

import argparse

from robodyn.cli.common import EXIT_CHECK_FAILED, EXIT_OK, add_arm, load_arm


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn check."""
    add_arm(parser)
    parser.add_argument(
        "--samples", type=int, default=500, metavar="N", help="random states to check (default 500)"
    )
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print JSON for scripts")


def run(args: argparse.Namespace) -> int:
    from robodyn.properties import check_properties

    arm = load_arm(args)
    report = check_properties(arm, samples=args.samples, seed=args.seed, progress=not args.json)
    print(report.to_json() if args.json else report)
    return EXIT_OK if report.ok else EXIT_CHECK_FAILED
