"""robodyn simulate ARM: simulate an arm under control (RK4 at 1 kHz by default).

Simulate ARM from q0 under a controller: computed torque tracking a quintic from q0 to q1
(default), passivity-based, Slotine-Li adaptive or robust control tracking it, PD, PD plus
gravity or PID regulating to q1, or free motion (none); the gain flags replace the demo's
gains. With --payload the simulated arm carries a
payload the controller does not know. Prints a summary; --out, --csv and --plot write the
trajectory.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import time
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.actuators import Plant, actuated
from robodyn.actuators.spec import load_spec, toml_reader
from robodyn.checks import check_int, check_path, check_scalar, check_time, refused
from robodyn.cli.common import (
    EXIT_OK,
    add_arm,
    format_array,
    input_path,
    load_arm,
    output_paths,
    require_modules,
    write_arm_page,
)
from robodyn.cli.gains import CONTROLLERS, add_gain_flags, build_controller
from robodyn.control import (
    TaskSpaceComputedTorque,
    Voltage,
)
from robodyn.errors import SimulationError, VelocityLimitWarning
from robodyn.limits import Limits, speeding
from robodyn.manipulator import Manipulator
from robodyn.sensor import MAX_DELAY, Sensor
from robodyn.simulation import Trajectory, simulate
from robodyn.simulation.simulate import step_count
from robodyn.sweep import MAX_BITS, check_delay, encoder_resolution
from robodyn.trajectory import default_goal
from robodyn.viz.plotting import check_image_path

#: Largest payload [kg] (what with_payload takes).
MAX_PAYLOAD = 1e9


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn simulate."""
    add_arm(parser)
    parser.add_argument(
        "--duration", type=float, default=2.0, metavar="S", help="simulated time [s] (default 2)"
    )
    parser.add_argument(
        "--dt",
        type=float,
        default=1e-3,
        metavar="S",
        help="step and sample spacing [s] (default %(default)s)",
    )
    parser.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="computed-torque",
        help="the control law (default %(default)s); its gains: see 'gains' below",
    )
    parser.add_argument(
        "--payload",
        type=float,
        default=0.0,
        metavar="KG",
        help="the simulated arm carries KG at its tool, unknown to the controller "
        "(default %(default)s)",
    )
    parser.add_argument(
        "--control-dt",
        type=float,
        default=None,
        metavar="S",
        help="sample and hold the control law every S seconds (default: continuous)",
    )
    parser.add_argument(
        "--method",
        default="rk4",
        help="rk4 or a scipy solve_ivp method (RK45, DOP853, Radau, ...) (default %(default)s)",
    )
    parser.add_argument(
        "--q0",
        type=float,
        nargs="+",
        metavar="Q",
        help="initial joint positions (default: the middle of the limits, 0 for angles)",
    )
    parser.add_argument(
        "--q1",
        type=float,
        nargs="+",
        metavar="Q",
        help="goal joint positions (default: q0 plus a quarter of each range, at most 1 rad)",
    )
    parser.add_argument(
        "--motors",
        metavar="SPEC.toml",
        help="drive the joints with actuators from a spec file (DC motors, hydraulics; the "
        "format: docs/actuators.md): the controller's torques become voltages (default: none, "
        "the torques act on the joints directly)",
    )
    add_gain_flags(parser)
    real = parser.add_argument_group(
        "realistic runs",
        "the URDF's joint stops and effort limits, and a sensor between the arm and the "
        "controller (any sensor flag samples the control law: every --dt unless --control-dt)",
    )
    real.add_argument(
        "--limits",
        action="store_true",
        help="joint stops at the URDF's position limits, torques clipped to its efforts",
    )
    real.add_argument(
        "--restitution",
        metavar="E",
        help="with --limits: the stops' restitution in [0, 1] (0, the default: a joint stays)",
    )
    real.add_argument(
        "--encoder-bits",
        metavar="B",
        help="encoders of B bits (1..32): 2 pi / 2**B rad per step (prismatic: travel / 2**B) "
        "(default: none, q exact)",
    )
    real.add_argument(
        "--noise",
        metavar="S",
        help="Gaussian measurement noise, standard deviation [rad or m] (default: none)",
    )
    real.add_argument(
        "--delay", metavar="K", help="the controller sees q K samples old (default 0: none)"
    )
    real.add_argument("--seed", metavar="N", help="with --noise: the noise's seed (default 0)")
    parser.add_argument(
        "--out", metavar="RUN.npz", help="write the trajectory (.npz) (default: not written)"
    )
    parser.add_argument(
        "--csv", metavar="RUN.csv", help="write the trajectory as CSV (default: not written)"
    )
    parser.add_argument(
        "--plot", metavar="RUN.png", help="plot q, tau and energy to a PNG (default: no plot)"
    )
    parser.add_argument(
        "--html",
        metavar="RUN.html",
        help="write the motion as a self-contained Meshcat page (opens offline) (default: no page)",
    )
    parser.add_argument(
        "--no-progress", dest="progress", action="store_false", help="no progress bar"
    )


@contextlib.contextmanager
def printed_after() -> Iterator[None]:
    """Hold what the block prints and print it after the block (also when it raises): a reader
    that leaves early (``robodyn simulate ... --csv run.csv | head -1``) cannot stop the files
    the block writes after its first lines."""
    held = io.StringIO()
    try:
        with contextlib.redirect_stdout(held):
            yield
    finally:
        sys.stdout.write(held.getvalue())


def run(args: argparse.Namespace) -> int:
    """The command: the summary printed once the run and its files are done."""
    with printed_after():
        return simulate_and_report(args)


def simulate_and_report(args: argparse.Namespace) -> int:
    """The run, its summary and its files (see :func:`add_parser`)."""
    require_modules(args, html="meshcat", plot="matplotlib")
    motors = input_path(args.motors, "--motors")
    if motors is not None:
        toml_reader()
    arm = load_arm(args)
    check_time(args.duration, "--duration")
    payload = check_scalar(args.payload, "--payload", minimum=0.0, maximum=MAX_PAYLOAD)
    output_paths(args, "out", "csv", "plot", "html")  # before the run, not after
    if args.plot is not None:
        check_image_path(check_path(args.plot, "--plot"))
    if args.html is not None:  # its meshes found before the run (PackageNotFoundError)
        from robodyn.viz.viewer import visual_urdf

        visual_urdf(arm)
    q0, q1 = default_goal(arm)
    if args.controller == "task-space" and args.q0 is None:
        q0 = (q0 + q1) / 2  # the middle of the limits is often singular (an arm stretched out)
    q0 = arm.joints.vector(args.q0 if args.q0 is not None else q0, "--q0")
    q1 = arm.joints.vector(args.q1 if args.q1 is not None else q1, "--q1")
    system: Manipulator | Plant = arm
    if motors is not None:
        system = actuated(arm, load_spec(motors, arm.joint_names))
    limits, sensor = realism(args, system)
    control_dt = args.control_dt
    if sensor is not None and control_dt is None:  # a sensor needs sampled control: every
        step = check_time(args.dt, "--dt")  # step the run takes (dt shortened to divide it)
        control_dt = args.duration / step_count(args.duration, step)
    if sensor is not None:  # a delay as long as the run shows the controller only q0
        sample = check_time(control_dt, "--dt" if args.control_dt is None else "--control-dt")
        if sample <= args.duration:  # else the run refuses the period itself
            check_delay(sensor.delay, args.duration, sample, flag="--")
    controller, reference, what = build_controller(system, args, q0, q1, control_dt)
    law = controller
    if isinstance(system, Plant) and controller is not None:
        controller, what = Voltage(system, controller), f"{what}, in volts ({system!r})"
    simulated = system
    if payload > 0:  # the controllers above keep the nominal model
        simulated = system.with_payload(payload)
        what = f"{what}, carrying an unknown {payload:g} kg payload"
    start = time.perf_counter()
    try:
        with summary_says_speeding():
            traj = simulate(
                simulated,
                q0,
                np.zeros(arm.n),
                args.duration,
                dt=args.dt,
                controller=controller,
                control_dt=control_dt,
                method=args.method,
                progress=args.progress and sys.stderr.isatty(),
                limits=limits,
                sensor=sensor,
            )
    except SimulationError as err:
        if args.controller not in ("passivity", "slotine-li", "robust"):
            raise
        raise SimulationError(
            f"{err}; the demo's fixed gains of {args.controller} may be too stiff for dt = "
            f"{args.dt:g} s along a quintic to q1 in {0.75 * args.duration:g} s: try a smaller "
            "--dt (and --control-dt) or a longer --duration",
            err.t,
            err.q,
            err.qd,
        ) from err
    wall = time.perf_counter() - start
    steps = len(traj) - 1
    if sensor is not None and args.control_dt is None:
        what = f"{what}, sampled every step (control_dt = dt: a sensor needs sampled control)"
    print(f"{arm.name}: {steps} steps of {traj.t[1] - traj.t[0]:g} s ({args.method}), {what}")
    print(format_array("q0", q0))
    if controller is not None:
        print(format_array("q1", q1))
    print(format_array("final q", traj.q[-1]))
    if controller is not None:
        print(f"{'final |q - q1|':<16}= {np.abs(traj.q[-1] - q1).max():.3g}")
    if reference is not None:
        error = np.abs(reference(float(traj.t[-1]))[0] - traj.q[-1]).max()
        print(f"{'tracking error':<16}= {error:.3g} (final max |q_d - q|)")
    if args.controller == "slotine-li":
        estimate = float(law.payload_mass(traj.controller_state[-1]))
        print(f"{'estimated mass':<16}= {estimate:.4g} kg of payload (true {payload:g} kg)")
    print(f"{'energy':<16}= {traj.energy[0]:.6g} J -> {traj.energy[-1]:.6g} J")
    print(f"{'wall time':<16}= {wall:.3g} s ({wall / steps * 1e6:.1f} us per step)")
    for line in realism_summary(traj, limits, sensor, arm.joint_names):
        print(line)
    currents = None
    if isinstance(system, Plant):
        currents = system.motor_currents(traj.qd, traj.actuator_state, traj.u)
        for name, column in zip(currents[0], currents[1].T):
            print(f"{'peak ' + name:<16}= {np.abs(column).max():.4g} A")
        print(f"{'peak |u|':<16}= {np.abs(traj.u).max():.4g} ({', '.join(system.input_names)})")
    for path, write in ((args.out, traj.save), (args.csv, traj.to_csv)):
        if path is not None:
            print(f"wrote {write(path)}")
    if args.plot is not None:
        traj.plot(args.plot, reference, currents)
        print(f"wrote {check_path(args.plot, '--plot')}")
    if args.html is not None:
        tracker = law if args.controller == "task-space" else None
        write_arm_page(arm, args.html, traj, target_path(tracker, traj))
    return EXIT_OK


#: The start of the RobodynWarning a run beyond its velocity limits gives
#: (robodyn.limits.warn_speeding); the summary's ``velocity`` line says the same.
SPEEDING = "the run exceeded the velocity limits"


@contextlib.contextmanager
def summary_says_speeding() -> Iterator[None]:
    """Leave out the run's velocity-limit warning (its summary line says it), no other."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=VelocityLimitWarning)
        yield


def number(text: str) -> int | float | str:
    """A flag's text as an int, else a float, else the text itself (for a robodyn check to
    refuse in one line, where argparse's ``type=`` would print its usage)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def realism(args: argparse.Namespace, system: Manipulator | Plant) -> tuple[Limits | None, Any]:
    """The run's ``rd.Limits`` (--limits, --restitution) and ``rd.Sensor`` (--encoder-bits,
    --noise, --delay, --seed), None where not asked.

    Raises:
        InputError: a bad value, or --restitution without --limits, --seed without --noise.
    """
    if args.restitution is not None and not args.limits:
        raise refused(
            "--restitution",
            "--limits --restitution E",
            f"--restitution {args.restitution}",
            "--restitution is the stops' restitution: give --limits too",
        )
    if args.seed is not None and args.noise is None:
        raise refused(
            "--seed",
            "--noise S --seed N",
            f"--seed {args.seed}",
            "--seed seeds the measurement noise: give --noise S too",
        )
    limits = None
    if args.limits:
        e = 0.0 if args.restitution is None else number(args.restitution)
        e = check_scalar(e, "--restitution", minimum=0.0, maximum=1.0, what="restitution")
        limits = Limits.from_arm(system, restitution=e)
    given = (args.encoder_bits, args.noise, args.delay)
    if all(value is None for value in given):
        return limits, None
    arm = system.arm if isinstance(system, Plant) else system
    resolution: float | NDArray[np.float64] | None = None
    noise = None
    if args.encoder_bits is not None:
        bits = check_int(number(args.encoder_bits), "--encoder-bits", 1, MAX_BITS)
        steps = encoder_resolution(arm, bits)
        resolution = float(steps[0]) if (steps == steps[0]).all() else steps  # a shorter repr
    if args.noise is not None:
        noise = check_scalar(
            number(args.noise), "--noise", minimum=0.0, what="standard deviation [rad or m]"
        )
    delay = 0 if args.delay is None else check_int(number(args.delay), "--delay", 0, MAX_DELAY)
    seed = 0 if args.seed is None else check_int(number(args.seed), "--seed", 0, 2**63 - 1)
    return limits, Sensor(resolution, noise, delay, seed)


def realism_summary(
    traj: Trajectory, limits: Limits | None, sensor: Any, names: list[str]
) -> list[str]:
    """The summary's lines on the limits (saturated share and peak command over effort, the
    stop contacts per joint) and the sensor (its settings, the largest measurement error)."""
    lines = []
    if limits is not None:
        _, _, effort = limits.check(traj.q.shape[1])
        if np.isfinite(effort).any():
            saturated = (traj.tau != traj.tau_command).any(axis=1)
            ratio = np.abs(traj.tau_command) / effort  # 0 where effort is infinite
            j = int(np.unravel_index(np.argmax(ratio), ratio.shape)[1])
            lines.append(
                f"{'saturated':<16}= {saturated.mean():.1%} of samples (peak |tau_command| / "
                f"effort = {ratio.max():.3g}, at {names[j]})"
            )
        resting = (traj.limit_torque != 0).sum(axis=0)
        bounces = impacts(traj, limits)
        touched = [
            f"{name} {rest} samples resting, {hits} impacts"
            for name, rest, hits in zip(names, resting.tolist(), bounces.tolist())
            if rest or hits
        ]
        lines.append(f"{'stop contacts':<16}= {'; '.join(touched) or 'none'}")
        if limits.has_velocity:  # said only when exceeded (here, not as a warning too)
            fast = speeding(traj.t, traj.qd, limits.velocities(len(names)), names, False)
            if fast:
                lines.append(
                    f"{'velocity':<16}= beyond the limits (not enforced): {'; '.join(fast)}"
                )
    if sensor is not None:
        lines.append(f"{'sensor':<16}= {sensor!r}")
        error = np.abs(traj.q_measured - traj.q).max()
        lines.append(f"{'sensor error':<16}= {error:.3g} (max |q_measured - q|)")
    return lines


def impacts(traj: Trajectory, limits: Limits) -> NDArray[np.int64]:
    """Per joint, the sample intervals in which it struck a stop and left it again (a
    bounce): its velocity turned from into a stop to away from it, and the stop lies within
    what the two velocities cover in the interval. Shape (n,)."""
    lower, upper, _ = limits.check(traj.q.shape[1])
    h = np.diff(traj.t)[:, None]
    before, after = traj.qd[:-1], traj.qd[1:]
    reach = h * (np.abs(before) + np.abs(after)) + 1e-12
    q0, q1 = traj.q[:-1], traj.q[1:]
    at_lower = (before < 0) & (after > 0) & (q0 - lower <= reach) & (q1 - lower <= reach)
    at_upper = (before > 0) & (after < 0) & (upper - q0 <= reach) & (upper - q1 <= reach)
    return (at_lower | at_upper).sum(axis=0)  # type: ignore[no-any-return]


def target_path(controller: TaskSpaceComputedTorque | None, traj: Trajectory) -> np.ndarray | None:
    """The tool's target positions (N, 3) at the times of ``traj`` for a task-space controller
    (coordinates it does not track follow the tool), for the page; None without one."""
    if controller is None:
        return None
    target, arm = controller.target, controller.arm
    points = np.array([arm.frame_pose(q, controller.frame)[:3, 3] for q in traj.q])
    for k, tk in enumerate(traj.t):
        desired = target.reference(tk)[0]
        if target.pose:
            points[k] = desired[:3, 3]
        else:
            points[k, target.rows] = desired
    return points
