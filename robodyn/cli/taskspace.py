"""robodyn taskspace ARM --q ...: print a frame's pose, J, M_y, V_y, G_y and manipulability at a
state.

Print the task-space dynamics M_y ydd + V_y + F_y + G_y = f of a frame's coordinates (the book's
section 2.5) at one state: the frame's pose, J (rows in world axes), M_y = (J M^-1 J^T)^-1, V_y,
F_y, G_y and sqrt(det(J J^T)).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from robodyn.cli.common import EXIT_OK, add_arm, format_array, load_arm


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn taskspace."""
    add_arm(parser)
    parser.add_argument(
        "--q", type=float, nargs="+", required=True, metavar="Q", help="joint positions (required)"
    )
    parser.add_argument(
        "--qd", type=float, nargs="+", metavar="QD", help="joint velocities (default 0)"
    )
    parser.add_argument(
        "--frame", default=None, help="a frame name (default: the tool, the last frame)"
    )
    parser.add_argument(
        "--axes",
        nargs="+",
        default=None,
        choices=("x", "y", "z", "rx", "ry", "rz"),
        help="task coordinates (default: all six when n >= 6, else the translations the frame "
        "moves along)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON for scripts")


def run(args: argparse.Namespace) -> int:
    arm = load_arm(args)
    q = arm.joints.vector(args.q, "--q")
    qd = arm.joints.vector(args.qd if args.qd is not None else np.zeros(arm.n), "--qd")
    ts = arm.task_space(q, qd, args.frame, args.axes)
    terms = {
        "pose": arm.frame_pose(q, args.frame),
        "J": ts.J,
        "M_y": ts.M,
        "V_y": ts.V,
        "F_y": ts.F,
        "G_y": ts.G,
    }
    manipulability = arm.manipulability(q, args.frame, list(ts.axes))
    if args.json:
        document: dict[str, object] = {"robot": arm.name, "frame": ts.frame, "axes": list(ts.axes)}
        document.update({k: v.tolist() for k, v in terms.items()})
        document.update(q=q.tolist(), qd=qd.tolist(), manipulability=manipulability)
        print(json.dumps(document, indent=2))
        return EXIT_OK
    print(f"{arm.name}: frame {ts.frame!r}, axes {', '.join(ts.axes)} (world axes)")
    print("M_y ydd + V_y + F_y + G_y = f,  tau = J^T f")
    print(format_array("q", q))
    print(format_array("qd", qd))
    labels = {"pose": "pose (world <- frame)", "J": "J (ydot = J qd)", "M_y": "M_y"}
    for key, value in terms.items():
        print(format_array(labels.get(key, key), value))
    print(f"{'manipulability':<16}= {manipulability:.6g}")
    return EXIT_OK
