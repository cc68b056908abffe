"""robodyn derive ARM: closed-form M, V, G (sympy); robodyn errata: the book's misprints."""

from __future__ import annotations

import argparse
import json
import sys

from robodyn.cli.common import EXIT_OK, add_arm, load_arm


def add_parser(commands: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the commands derive and errata."""
    derive = commands.add_parser(
        "derive",
        help="derive closed-form M, V, G of an arm (sympy)",
        description="Derive the arm's M(q), V(q, qd) and G(q) in closed form (a symbolic "
        "Newton-Euler recursion; the book's section 2.2) and print them.",
    )
    add_arm(derive)
    derive.add_argument("--latex", action="store_true", help="print LaTeX")
    derive.add_argument("--json", action="store_true", help="print JSON (sympy strings)")
    derive.add_argument(
        "--simplify",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="trigsimp the small entries of arms with exact numbers (default; every entry "
        "is expanded and reduced by sin^2 + cos^2 = 1 either way)",
    )
    derive.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar on stderr (default: when stderr is a terminal)",
    )
    derive.set_defaults(run=run)
    errata = commands.add_parser(
        "errata",
        help="list the misprints of the book's Examples 2.2-1, 2.2-2 and Exercise 2.2-3",
        description="Compare every printed entry of the book's examples with their "
        "derivation and list those that differ.",
    )
    errata.add_argument("--json", action="store_true", help="print JSON")
    errata.set_defaults(run=run_errata)


def run(args: argparse.Namespace) -> int:
    from robodyn.symbolic import derive, lazy

    lazy.load()  # sympy missing: say so before loading the arm
    arm = load_arm(args)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    d = derive(arm, simplify=args.simplify, progress=progress)
    if args.json:
        document = {
            "robot": arm.name,
            "q": [str(s) for s in d.q],
            "qd": [str(s) for s in d.qd],
            "M": [[str(v) for v in d.M.row(i)] for i in range(d.n)],
            "V": [str(v) for v in d.V],
            "G": [str(v) for v in d.G],
        }
        print(json.dumps(document, indent=2))
    elif args.latex:
        print(d.latex())
    else:
        print(f"{arm.name}: q = [{', '.join(map(str, d.q))}]")
        for key in ("M", "V", "G"):
            matrix = getattr(d, key)
            for i in range(matrix.rows):
                for j in range(matrix.cols):
                    label = f"{key}{i + 1}{j + 1}" if key == "M" else f"{key}{i + 1}"
                    print(f"{label:<4} = {matrix[i, j]}")
    return EXIT_OK


def run_errata(args: argparse.Namespace) -> int:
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
