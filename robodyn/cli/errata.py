"""robodyn errata: list the misprints of the book's Examples 2.2-1, 2.2-2 and Exercise 2.2-3.

Compare every printed entry of the book's examples with their derivation and list those that
differ.
"""

from __future__ import annotations

import argparse
import json

from robodyn.cli.common import EXIT_OK


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn errata."""
    parser.add_argument("--json", action="store_true", help="print JSON")


def run(args: argparse.Namespace) -> int:
    from robodyn.symbolic import errata, lazy
    from robodyn.symbolic.errata import compared

    lazy.load()

    found = errata()
    if args.json:
        rows = [
            {
                "example": e.example,
                "equation": e.equation,
                "entry": e.entry,
                "printed": str(e.printed),
                "derived": str(e.derived),
            }
            for e in found
        ]
        print(json.dumps({"errata": rows, "compared": compared()}, indent=2))
        return EXIT_OK
    for e in found:
        print(e)
    print(f"{len(found)} errata in {len(compared())} printed equations compared")
    return EXIT_OK
