"""robodyn dynamics ARM --q ...: print M, V, G (and C, F, tau) of an arm at a state.

Print the terms of tau = M(q) qdd + V(q, qd) + F(qd) + G(q) at one state. C and F need --qd; tau
needs --qdd (qd defaults to 0).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from robodyn.cli.common import EXIT_OK, UNITS, add_arm, format_array, load_arm


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn dynamics."""
    add_arm(parser)
    parser.add_argument(
        "--q",
        type=float,
        nargs="+",
        required=True,
        metavar="Q",
        help="joint positions, one per joint, [rad] or [m] (required)",
    )
    parser.add_argument(
        "--qd",
        type=float,
        nargs="+",
        metavar="QD",
        help="joint velocities, [rad/s] or [m/s] (default 0)",
    )
    parser.add_argument(
        "--qdd",
        type=float,
        nargs="+",
        metavar="QDD",
        help="joint accelerations, [rad/s^2] or [m/s^2]; adds tau (default: none, no tau)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON for scripts")


def run(args: argparse.Namespace) -> int:
    arm = load_arm(args)
    q = arm.joints.vector(args.q, "--q")
    qd = arm.joints.vector(args.qd, "--qd") if args.qd is not None else np.zeros(arm.n)
    terms: dict[str, np.ndarray] = {"q": q, "qd": qd}
    terms["M"] = arm.M(q)
    terms["V"] = arm.V(q, qd)
    terms["G"] = arm.G(q)
    if args.qd is not None:
        terms["C"] = arm.C(q, qd)
        terms["F"] = arm.F(qd)
    if args.qdd is not None:
        terms["qdd"] = arm.joints.vector(args.qdd, "--qdd")
        terms["tau"] = arm.inverse_dynamics(q, qd, terms["qdd"])
    if args.json:
        document = {"robot": arm.name, "joints": arm.joint_names, "joint_types": arm.joint_types}
        document.update({k: v.tolist() for k, v in terms.items()})
        print(json.dumps(document, indent=2))
        return EXIT_OK
    units = ", ".join(
        f"{name} [{UNITS.get(kind, 'rad')}]" for name, kind in zip(arm.joint_names, arm.joint_types)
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
        print(format_array(labels[key], value))
    if args.qd is None:
        print("(C(q, qd) and F(qd) need --qd: not printed)")
    return EXIT_OK
