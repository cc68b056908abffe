"""robodyn derive ARM: derive closed-form M, V, G of an arm (sympy).

Derive the arm's M(q), V(q, qd) and G(q) in closed form (a symbolic Newton-Euler recursion; the
book's section 2.2) and print them.
"""

from __future__ import annotations

import argparse
import json
import sys

from robodyn.cli.common import EXIT_OK, add_arm, load_arm


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn derive."""
    add_arm(parser)
    parser.add_argument("--latex", action="store_true", help="print LaTeX")
    parser.add_argument("--json", action="store_true", help="print JSON (sympy strings)")
    parser.add_argument(
        "--simplify",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="trigsimp the small entries of arms with exact numbers (default; every entry "
        "is expanded and reduced by sin^2 + cos^2 = 1 either way)",
    )
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar on stderr (default: when stderr is a terminal)",
    )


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
