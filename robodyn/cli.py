"""The ``robodyn`` command.

Exit codes: 0 on success, 1 when a check fails, 2 on bad usage or bad input (the error's message
on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

import numpy as np

from robodyn.errors import RobodynError

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT = 0, 1, 2
_UNITS = {"prismatic": "m"}  # every other joint type is an angle in [rad]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except (RobodynError, FileNotFoundError) as err:
        print(f"robodyn {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robodyn",
        description="Robot manipulator dynamics: tau = M(q) qdd + V(q, qd) + F(qd) + G(q).",
    )
    from robodyn import __version__

    parser.add_argument("--version", action="version", version=f"robodyn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    dyn = commands.add_parser(
        "dynamics",
        help="print M, V, G (and C, F, tau) of an arm at a state",
        description="Print the terms of tau = M(q) qdd + V(q, qd) + F(qd) + G(q) at one state. "
        "C and F need --qd; tau needs --qdd (qd defaults to 0).",
    )
    _add_arm(dyn)
    dyn.add_argument(
        "--q",
        type=float,
        nargs="+",
        required=True,
        metavar="Q",
        help="joint positions, one per joint, [rad] or [m]",
    )
    dyn.add_argument(
        "--qd",
        type=float,
        nargs="+",
        metavar="QD",
        help="joint velocities, [rad/s] or [m/s] (default 0)",
    )
    dyn.add_argument(
        "--qdd",
        type=float,
        nargs="+",
        metavar="QDD",
        help="joint accelerations, [rad/s^2] or [m/s^2]; adds tau",
    )
    dyn.add_argument("--json", action="store_true", help="print JSON for scripts")
    dyn.set_defaults(run=_dynamics)

    check = commands.add_parser(
        "check",
        help="check the properties of the dynamics (Table 2.3-1) on random states",
        description="Check and quantify the properties of the arm's dynamics (the book's Table "
        "2.3-1) on random states: exit 0 when every property holds, 1 when one fails.",
    )
    _add_arm(check)
    check.add_argument("--samples", type=int, default=500, metavar="N",
                       help="random states to check (default 500)")  # fmt: skip
    check.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    check.add_argument("--json", action="store_true", help="print JSON for scripts")
    check.set_defaults(run=_check)

    bench = commands.add_parser(
        "bench",
        help="time robodyn's dynamics against the raw Pinocchio calls",
        description="Time M, V, C, G, ID, FD against the raw Pinocchio calls on the same "
        "model, interleaved, and print Markdown tables with the ratios.",
    )
    bench.add_argument("--robots", nargs="+", default=["ur5", "panda"], metavar="ARM")
    bench.add_argument("--rounds", type=int, default=15, help="interleaved rounds (default 15)")
    bench.add_argument("--number", type=int, default=20000, help="calls per round")
    bench.set_defaults(run=_bench)

    names = commands.add_parser("list", help="list the robot names robodyn.load accepts")
    names.set_defaults(run=_list)
    return parser


def _add_arm(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "arm",
        metavar="ARM",
        help="a textbook arm (polar, elbow, cylindrical), a robot of "
        "example-robot-data (ur5, panda, ...; see 'robodyn list') or a URDF file",
    )
    parser.add_argument(
        "--gravity",
        type=float,
        default=9.81,
        metavar="G",
        help="gravitational acceleration along -z, [m/s^2] (default 9.81)",
    )
    parser.add_argument(
        "--no-validate-inertia",
        dest="validate_inertia",
        action="store_false",
        help="load moving links whose inertia is not physical (some published URDFs have them)",
    )


def _load(args: argparse.Namespace):  # -> Manipulator
    from robodyn.loading import load

    return load(args.arm, gravity=args.gravity, validate_inertia=args.validate_inertia)


def _dynamics(args: argparse.Namespace) -> int:
    arm = _load(args)
    q = np.array(args.q)
    qd = np.array(args.qd) if args.qd is not None else np.zeros(arm.n)
    terms: dict[str, np.ndarray] = {"q": q, "qd": qd}
    terms["M"] = arm.M(q)
    terms["V"] = arm.V(q, qd)
    terms["G"] = arm.G(q)
    if args.qd is not None:
        terms["C"] = arm.C(q, qd)
        terms["F"] = arm.F(qd)
    if args.qdd is not None:
        terms["qdd"] = np.array(args.qdd)
        terms["tau"] = arm.inverse_dynamics(q, qd, terms["qdd"])
    if args.json:
        document = {"robot": arm.name, "joints": arm.joint_names, "joint_types": arm.joint_types}
        document.update({k: v.tolist() for k, v in terms.items()})
        print(json.dumps(document, indent=2))
        return EXIT_OK
    units = ", ".join(
        f"{name} [{_UNITS.get(kind, 'rad')}]"
        for name, kind in zip(arm.joint_names, arm.joint_types)
    )
    print(f"{arm.name}: {arm.n} joints ({units}), g = {-arm.gravity[2]:g} m/s^2")
    print("tau = M(q) qdd + V(q, qd) + F(qd) + G(q)")
    labels = {
        "q": "q",
        "qd": "qd" if args.qd is not None else "qd (not given)",
        "M": "M(q)",
        "V": "V(q, qd)",
        "G": "G(q)",
        "C": "C(q, qd)",
        "F": "F(qd)",
        "qdd": "qdd",
        "tau": "tau",
    }
    for key, value in terms.items():
        print(_format(labels[key], value))
    return EXIT_OK


def _format(label: str, value: np.ndarray) -> str:
    value = value + 0.0  # print -0.0 as 0
    text = np.array2string(value, precision=6, suppress_small=True, max_line_width=100)
    if value.ndim == 1:
        return f"{label:<16}= {text}"
    indent = "\n    "
    return f"{label} =" + indent + indent.join(text.splitlines())


def _check(args: argparse.Namespace) -> int:
    from robodyn.properties import check_properties

    arm = _load(args)
    report = check_properties(arm, samples=args.samples, seed=args.seed, progress=not args.json)
    print(report.to_json() if args.json else report)
    return EXIT_OK if report.ok else EXIT_CHECK_FAILED


def _bench(args: argparse.Namespace) -> int:
    from robodyn.bench import report

    if args.rounds < 1 or args.number < 1:
        raise RobodynError(
            f"--rounds and --number must be >= 1, got {args.rounds} and {args.number}"
        )
    print(report(args.robots, args.rounds, args.number))
    return EXIT_OK


def _list(args: argparse.Namespace) -> int:
    from robodyn.loading import available

    print("\n".join(available()))
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
