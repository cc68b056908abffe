"""robodyn show ARM: show an arm (or a saved trajectory) in Meshcat, live or as an HTML page.

Show ARM in Meshcat: live in the browser (a server on 127.0.0.1 only, until Ctrl-C) or, with
--html, as a self-contained page that works offline.
"""

from __future__ import annotations

import argparse
import time

from robodyn.cli.common import (
    EXIT_OK,
    add_arm,
    input_path,
    load_arm,
    output_paths,
    require_modules,
    write_page,
)


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn show."""
    add_arm(parser)
    parser.add_argument(
        "--q",
        type=float,
        nargs="+",
        metavar="Q",
        help="joint positions (default: 0 clipped to the limits)",
    )
    parser.add_argument(
        "--traj",
        metavar="RUN.npz",
        help="a trajectory saved by simulate --out (default: none, the arm stands still)",
    )
    parser.add_argument(
        "--html",
        metavar="OUT.html",
        help="write a page instead of serving (default: serve a live page)",
    )
    parser.add_argument("--open", action="store_true", help="open the live page in a browser")


def run(args: argparse.Namespace) -> int:
    from robodyn.simulation import Trajectory
    from robodyn.viz import viewer as viewers

    require_modules(args, "meshcat")
    saved = input_path(args.traj, "--traj")
    output_paths(args, "html")
    arm = load_arm(args)
    q = None if args.q is None else arm.joints.vector(args.q, "--q")
    traj = None if saved is None else Trajectory.load(saved)
    if traj is not None:
        viewers.check_trajectory(arm, traj)
    if args.html is not None:
        viewer = viewers.Viewer(arm, live=False)
        if q is not None:
            viewer.show(q)
        write_page(viewer, args.html, traj)
        return EXIT_OK
    with viewers.Viewer(arm, open=args.open) as viewer:
        if q is not None:
            viewer.show(q)
        print(f"{arm.name} in Meshcat at {viewer.url} (127.0.0.1 only); Ctrl-C to stop")
        try:
            while True:
                if traj is not None:
                    viewer.play(traj)
                else:
                    time.sleep(3600)
        except KeyboardInterrupt:
            pass
    return EXIT_OK
