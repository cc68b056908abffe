"""The ``robodyn`` command.

Exit codes: 0 on success, 1 when a check fails, 2 on bad usage or bad input (the error's message
on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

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
    check.add_argument(
        "--samples", type=int, default=500, metavar="N", help="random states to check (default 500)"
    )
    check.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    check.add_argument("--json", action="store_true", help="print JSON for scripts")
    check.set_defaults(run=_check)

    sim = commands.add_parser(
        "simulate",
        help="simulate an arm under control (RK4 at 1 kHz by default)",
        description="Simulate ARM from q0 under a controller: computed torque tracking a "
        "quintic from q0 to q1 (default), PD or PD plus gravity regulating to q1, or free "
        "motion (none). Prints a summary; --out, --csv and --plot write the trajectory.",
    )
    _add_arm(sim)
    sim.add_argument(
        "--duration", type=float, default=2.0, metavar="S", help="simulated time [s] (default 2)"
    )
    sim.add_argument(
        "--dt",
        type=float,
        default=1e-3,
        metavar="S",
        help="step and sample spacing [s] (default 0.001)",
    )
    sim.add_argument("--controller", choices=CONTROLLERS, default="computed-torque")
    sim.add_argument(
        "--control-dt",
        type=float,
        default=None,
        metavar="S",
        help="sample and hold the control law every S seconds (default: continuous)",
    )
    sim.add_argument(
        "--method",
        default="rk4",
        help="rk4 (default) or a scipy solve_ivp method (RK45, DOP853, Radau, ...)",
    )
    sim.add_argument(
        "--q0",
        type=float,
        nargs="+",
        metavar="Q",
        help="initial joint positions (default: the middle of the limits, 0 for angles)",
    )
    sim.add_argument(
        "--q1",
        type=float,
        nargs="+",
        metavar="Q",
        help="goal joint positions (default: q0 plus a quarter of each range, at most 1 rad)",
    )
    sim.add_argument("--out", metavar="RUN.npz", help="write the trajectory (.npz)")
    sim.add_argument("--csv", metavar="RUN.csv", help="write the trajectory as CSV")
    sim.add_argument("--plot", metavar="RUN.png", help="plot q, tau and energy to a PNG")
    sim.add_argument(
        "--html",
        metavar="RUN.html",
        help="write the motion as a self-contained Meshcat page (opens offline)",
    )
    sim.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    sim.set_defaults(run=_simulate)

    show = commands.add_parser(
        "show",
        help="show an arm (or a saved trajectory) in Meshcat, live or as an HTML page",
        description="Show ARM in Meshcat: live in the browser (a server on 127.0.0.1 only, "
        "until Ctrl-C) or, with --html, as a self-contained page that works offline.",
    )
    _add_arm(show)
    show.add_argument("--q", type=float, nargs="+", metavar="Q", help="joint positions")
    show.add_argument("--traj", metavar="RUN.npz", help="a trajectory saved by simulate --out")
    show.add_argument("--html", metavar="OUT.html", help="write a page instead of serving")
    show.add_argument("--open", action="store_true", help="open the live page in a browser")
    show.set_defaults(run=_show)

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


CONTROLLERS = ("computed-torque", "pd-gravity", "pd", "none")


def default_goal(arm) -> tuple[np.ndarray, np.ndarray]:  # (Manipulator) -> (q0, q1)
    """Start and goal of the CLI's default motion: q0 in the middle of the limits (0 for
    unlimited angles); q1 moves each joint by a quarter of its range (at most 1 rad or 1 m),
    alternately up and down by 3/4 of that, inside the limits."""
    lower, upper = arm.position_limits
    finite = np.isfinite(lower) & np.isfinite(upper)
    q0 = np.where(finite, (lower + upper) / 2, 0.0)
    span = np.where(finite, upper - lower, 4.0)
    sign = np.where(np.arange(arm.n) % 2 == 0, 1.0, -0.75)
    q1 = np.clip(q0 + sign * np.minimum(span / 4, 1.0), lower, upper)
    return q0, q1


def _simulate(args: argparse.Namespace) -> int:
    import time

    from robodyn.control import PD, ComputedTorque, PDGravity
    from robodyn.simulate import simulate
    from robodyn.trajectory import quintic

    arm = _load(args)
    q0, q1 = default_goal(arm)
    q0 = np.array(args.q0, dtype=float) if args.q0 is not None else q0
    q1 = np.array(args.q1, dtype=float) if args.q1 is not None else q1
    q0, q1 = arm._vector(q0, "q0"), arm._vector(q1, "q1")
    reference = None
    controller: Any
    if args.controller == "computed-torque":
        reference = quintic(q0, q1, 0.75 * args.duration if args.duration > 0 else 1.0)
        controller = ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
        what = f"computed torque tracking a quintic to q1 in {reference.duration:g} s"
    elif args.controller in ("pd", "pd-gravity"):
        scale = np.diag(arm.M(q1))  # gains sized to each joint's inertia
        if args.controller == "pd":
            controller = PD(100.0 * scale, 20.0 * scale, q1)
        else:
            controller = PDGravity(arm, 100.0 * scale, 20.0 * scale, q1)
        what = f"{args.controller} regulating to q1"
    else:
        controller, what = None, "free motion"
    start = time.perf_counter()
    traj = simulate(
        arm,
        q0,
        np.zeros(arm.n),
        args.duration,
        dt=args.dt,
        controller=controller,
        control_dt=args.control_dt,
        method=args.method,
        progress=args.progress,
    )
    wall = time.perf_counter() - start
    steps = len(traj) - 1
    print(f"{arm.name}: {steps} steps of {traj.t[1] - traj.t[0]:g} s ({args.method}), {what}")
    print(_format("q0", q0))
    if args.controller != "none":
        print(_format("q1", q1))
    print(_format("final q", traj.q[-1]))
    if args.controller != "none":
        print(f"{'final |q - q1|':<16}= {np.abs(traj.q[-1] - q1).max():.3g}")
    print(f"{'energy':<16}= {traj.energy[0]:.6g} J -> {traj.energy[-1]:.6g} J")
    print(f"{'wall time':<16}= {wall:.3g} s ({wall / steps * 1e6:.1f} us per step)")
    for path, write in ((args.out, traj.save), (args.csv, traj.to_csv)):
        if path:
            print(f"wrote {write(path)}")
    if args.plot:
        print(f"wrote {traj.plot(args.plot, reference)}")
    if args.html:
        _write_page(arm, args.html, traj)
    return EXIT_OK


def _write_page(arm, path: str, traj=None) -> None:  # (Manipulator, str, Trajectory | None)
    from robodyn.viewer import Viewer

    _write_page_of(Viewer(arm, live=False), path, traj)


def _show(args: argparse.Namespace) -> int:
    from robodyn.simulate import Trajectory
    from robodyn.viewer import Viewer

    arm = _load(args)
    traj = Trajectory.load(args.traj) if args.traj else None
    if args.html:
        viewer = Viewer(arm, live=False)
        if args.q is not None:
            viewer.show(args.q)
        _write_page_of(viewer, args.html, traj)
        return EXIT_OK
    with Viewer(arm, open=args.open) as viewer:
        if args.q is not None:
            viewer.show(args.q)
        print(f"{arm.name} in Meshcat at {viewer.url} (127.0.0.1 only); Ctrl-C to stop")
        try:
            while True:
                if traj is not None:
                    viewer.play(traj)
                else:
                    import time

                    time.sleep(3600)
        except KeyboardInterrupt:
            pass
    return EXIT_OK


def _write_page_of(viewer, path: str, traj) -> None:
    written = viewer.save_html(path, traj, trail=traj is not None)
    print(f"wrote {written}: open file://{written.resolve()} in a browser")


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
