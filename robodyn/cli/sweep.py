"""robodyn sweep ARM: tracking error and peak torque over gains x payloads [x encoder bits x
delays].

Simulate ARM under a controller designed on the nominal arm while the simulated arm carries a
payload at its tool, for every combination of Kp, Kv and payload (and, given, encoder bits and
sensor delay); print the table. On this machine the payloads of each combination of the other
axes run as one batch of payload variants (rd.simulate_batch), with a progress bar when stderr
is a terminal; with --scheduler, chunks of points go to that Dask cluster, each chunk run as
such batches on its worker.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from robodyn.checks import MAX_INPUT, check_int, check_path, check_scalar, check_time
from robodyn.cli.common import EXIT_OK, output_paths, require_modules
from robodyn.cli.simulate import number, printed_after
from robodyn.errors import RobodynError
from robodyn.sensor import MAX_DELAY
from robodyn.sweep import CONTROLLERS, MAX_BITS

#: The simulation step of every point [s] (rd.simulate's default).
DT = 1e-3
#: Largest payload [kg] (what with_payload takes).
MAX_PAYLOAD = 1e9
#: Smallest RMS error a heat map draws (an exact track is drawn there, not left blank).
FLOOR = 1e-16


def arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of robodyn sweep."""
    parser.add_argument(
        "arm", metavar="ARM", help="a name rd.load takes or a URDF file (see 'robodyn list')"
    )
    parser.add_argument(
        "--controller",
        nargs="+",
        default=["computed-torque"],
        metavar="C",
        help=f"one or more of {', '.join(CONTROLLERS)}: their rows sit side by side per "
        "(Kp, Kv, payload) (default computed-torque)",
    )
    parser.add_argument(
        "--Kp",
        type=float,
        nargs="+",
        default=[25.0, 100.0, 400.0],
        metavar="K",
        help="position gains [1/s^2] (computed torque's; PD takes them as they are, the "
        "passivity family Lambda = Kp / Kv), one or more (default 25 100 400)",
    )
    parser.add_argument(
        "--Kv",
        type=float,
        nargs="+",
        default=[10.0, 20.0, 40.0],
        metavar="K",
        help="velocity gains [1/s] (the passivity family: Kd = Kv diag M(q0)), one or more "
        "(default 10 20 40)",
    )
    parser.add_argument(
        "--payload",
        type=float,
        nargs="+",
        default=[0.0, 0.5, 1.0],
        metavar="KG",
        help="payloads at the tool, unknown to the controller [kg] (default 0 0.5 1)",
    )
    parser.add_argument(
        "--q0",
        type=float,
        nargs="+",
        metavar="Q",
        help="the demo motion's start (default: the middle of the limits, 0 for angles)",
    )
    parser.add_argument(
        "--q1",
        type=float,
        nargs="+",
        metavar="Q",
        help="the demo motion's goal (default: q0 plus a quarter of each range, at most 1 rad)",
    )
    parser.add_argument(
        "--gamma",
        type=float,
        nargs="+",
        default=[10.0],
        metavar="G",
        help="Slotine-Li's adaptation gain (> 0), one or more (default 10)",
    )
    parser.add_argument(
        "--encoder-bits",
        nargs="+",
        metavar="B",
        help="encoders of B bits (integers in 1..32) in front of the controller, sampled at "
        "1 kHz: 2 pi / 2**B rad per step (a prismatic joint: its travel / 2**B) (default: none, "
        "q exact)",
    )
    parser.add_argument(
        "--delay",
        nargs="+",
        metavar="K",
        help="the controller sees q K samples old, integers >= 0; sampled every step of the "
        "run (1 ms, shortened to divide --duration) (default: none)",
    )
    parser.add_argument(
        "--limits",
        action="store_true",
        help="run under the URDF's joint stops and effort limits (adds the saturated share)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=2.0,
        metavar="S",
        help="simulated time per point [s] (default %(default)s)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a Dask scheduler (tcp://host:8786) to send chunks of points to, each run as "
        "batches of payloads on its worker (default: none; this process runs the payloads of "
        "each point of the other axes as one batch)",
    )
    parser.add_argument(
        "--out", metavar="SWEEP.csv", help="write the table as CSV (default: not written)"
    )
    parser.add_argument(
        "--plot",
        metavar="SWEEP.png",
        help="RMS error against the one varied axis of Kp, Kv, payload (lines), or heat maps "
        "over two (default: no plot)",
    )


def run(args: argparse.Namespace) -> int:
    from robodyn.loading import load
    from robodyn.simulation.simulate import step_count
    from robodyn.sweep import (
        check_controller,
        check_delay,
        extras,
        robustness,
        sample_period,
        sweep,
    )
    from robodyn.viz.plotting import check_image_path

    extras("robodyn sweep")  # dask.distributed and pandas (as rd.sweep), before any work
    require_modules(args, plot="matplotlib")
    output_paths(args, "out", "plot")
    if args.plot is not None:
        check_image_path(check_path(args.plot, "--plot"))
    for flag, most in (("Kp", MAX_INPUT), ("Kv", MAX_INPUT), ("payload", MAX_PAYLOAD)):
        for value in getattr(args, flag):
            check_scalar(value, f"--{flag}", minimum=0.0, maximum=most)
    args.controller = list(dict.fromkeys(args.controller))  # each name once, in order
    for value in args.gamma:
        check_scalar(value, "--gamma", minimum=0.0, strict=True, what="adaptation gain")
    for controller in args.controller:  # the smallest gains: a zero that a law refuses, if any
        check_controller(controller, min(args.Kp), min(args.Kv), min(args.gamma), flag="--")
    step_count(check_time(args.duration, "--duration"), DT)
    args.encoder_bits = integers(args.encoder_bits, "--encoder-bits", 1, MAX_BITS)
    args.delay = integers(args.delay, "--delay", 0, MAX_DELAY)
    for delay in args.delay or ():
        check_delay(delay, args.duration, sample_period(args.duration), flag="--")
    arm = load(args.arm)  # a bad name fails here, not in every worker
    for flag in ("q0", "q1"):  # checked here, carried to the points as tuples
        value = getattr(args, flag)
        if value is not None:
            setattr(args, flag, tuple(arm.joints.vector(value, f"--{flag}").tolist()))
    # robustness carries rows: without a scheduler the points run here as batches of payloads
    table = sweep(robustness, grid(args), client=args.scheduler, progress=sys.stderr.isatty())
    if "rms_error" not in table:
        raise RobodynError(f"every point of the sweep failed; first: {table['error'].iloc[0]}")
    hidden = ["robot", "duration"] + (["controller"] if len(args.controller) == 1 else [])
    hidden += [flag for flag in ("q0", "q1") if flag in table]  # one motion for every point
    if "limits" in table:  # every point's: the saturated column says what it did
        hidden.append("limits")
    if "gamma" in table and len(args.gamma) == 1:
        hidden.append("gamma")
    if "gamma" in table:  # next to the other parameters (the first point may have none)
        table.insert(table.columns.get_loc("payload") + 1, "gamma", table.pop("gamma"))
    shown = table.drop(columns=hidden)
    with printed_after():  # the files, even when the reader leaves after the table's first line
        print(shown.to_string(index=False, float_format=lambda x: f"{x:.4g}", na_rep="-"))
        if args.out is not None:
            table.to_csv(args.out, index=False)
            print(f"wrote {args.out}")
        if args.plot is not None:
            print(f"wrote {heat_maps(table, args.plot)}")
    return EXIT_OK


def grid(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The sweep's points: every (Kp, Kv, payload), and within it every controller (Slotine-Li
    once per gamma; the others carry no gamma), so rows of one (Kp, Kv, payload) sit together."""
    points = []
    for Kp in args.Kp:
        for Kv in args.Kv:
            for payload in args.payload:
                for controller in args.controller:
                    point = {
                        "robot": args.arm,
                        "controller": controller,
                        "Kp": Kp,
                        "Kv": Kv,
                        "payload": payload,
                        "duration": args.duration,
                    }
                    if getattr(args, "limits", False):
                        point["limits"] = True
                    for flag in ("q0", "q1"):  # given: the demo motion's start and goal
                        if getattr(args, flag, None) is not None:
                            point[flag] = getattr(args, flag)
                    gammas = args.gamma if controller == "slotine-li" else [None]
                    points += [point if g is None else {**point, "gamma": g} for g in gammas]
    for name in ("encoder_bits", "delay"):  # the sensor's axes, given: innermost
        values = getattr(args, name, None)
        if values:
            points = [{**point, name: v} for point in points for v in values]
    return points


def integers(values: list[str] | None, flag: str, lowest: int, highest: int) -> list[int] | None:
    """The integers of a list flag, each once, in order (None when not given).

    Raises:
        InputError: one is no integer in [lowest, highest] (a one-line error, not argparse's).
    """
    if values is None:
        return None
    found = [check_int(number(text), flag, lowest, highest) for text in values]
    return list(dict.fromkeys(found))


def heat_maps(table: Any, path: str) -> str:
    """Write :func:`sweep_figure` of ``table`` to ``path``; returns the path."""
    sweep_figure(table).savefig(path, dpi=100)
    return path


#: The sweep's numeric axes, in the order a figure takes them (x first).
AXES = ("Kp", "Kv", "payload")
#: Largest width and height of a sweep's figure [in] (2400 px at 100 dpi).
MAX_INCHES = 24.0
#: What a row of the figure that failed at every point (so drew nothing) says.
FAILED_EVERYWHERE = "failed at every point"
#: Most tick labels on a heat map's axis.
MAX_TICKS = 10
#: Each axis's label on a figure.
AXIS_LABELS = {"Kp": "Kp", "Kv": "Kv", "payload": "payload [kg]"}


def sweep_figure(table: Any) -> Any:
    """The figure of a sweep's table: with at most one of Kp, Kv, payload varied, lines of RMS
    error against that axis (payload when none varies), one per controller (gamma, encoder,
    delay); with two or three, :func:`heat_map_figure` over the two with the most values, one
    map per value of the third. The figure is at most :data:`MAX_INCHES` across and down."""
    varied = [axis for axis in AXES if table[axis].nunique() > 1]
    if len(varied) <= 1:
        return line_figure(table, varied[0] if varied else "payload")
    # the two with the most values make the maps (3 x 3 x 100: Kp x payload, one per Kv)
    most = sorted(varied, key=lambda axis: -table[axis].nunique())[:2]
    x, y = (axis for axis in AXES if axis in most)
    return heat_map_figure(table, x, y, next(a for a in AXES if a not in (x, y)))


def line_figure(table: Any, axis: str) -> Any:
    """RMS error (log scale) against ``axis`` (a column of ``table``), one line per row label
    of :func:`_row_labels`; failed points (NaN) leave a gap, and a row that failed at every
    point, which draws nothing, says so in the legend."""
    from robodyn.viz.plotting import new_figure

    figure = new_figure("robodyn sweep --plot", 7, 4.5)
    ax = figure.subplots()
    labels = _row_labels(table)
    for label in dict.fromkeys(labels):
        part = table[labels == label].sort_values(axis)
        errors = np.maximum(part["rms_error"].to_numpy(float), FLOOR)
        name = label.rstrip(", ")
        if np.isnan(errors).all():
            name = f"{name}: {FAILED_EVERYWHERE}"
        ax.plot(part[axis].to_numpy(float), errors, "o-", markersize=3, label=name)
    ax.set_yscale("log")
    ax.set_xlabel(AXIS_LABELS[axis])
    ax.set_ylabel("RMS error [rad or m]")
    fixed = ", ".join(f"{a} {table[a].iloc[0]:g}" for a in AXES if a != axis)
    ax.set_title(f"RMS tracking error against {axis} ({fixed})")
    if any(labels != ""):
        ax.legend(loc="best", fontsize="small")
    ax.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    return figure


def heat_map_figure(table: Any, x: str = "Kp", y: str = "Kv", across: str = "payload") -> Any:
    """Heat maps of log10 RMS error over (``x``, ``y``): one per value of ``across`` (payload
    by default), one row per controller (and Slotine-Li's gamma), encoder and delay when the
    table has several (a pandas DataFrame with columns Kp, Kv, payload, rms_error, and
    optionally controller, gamma, encoder_bits, delay); failed points are blank (a map blank
    everywhere says so in its title), an exact track is drawn at log10 FLOOR."""
    from robodyn.viz.plotting import new_figure

    values_across = sorted(table[across].unique())
    labels = _row_labels(table)
    rows = list(dict.fromkeys(labels))
    width, height = 4 * len(values_across), 3.6 * len(rows)
    figure = new_figure("robodyn sweep --plot", min(width, MAX_INCHES), min(height, MAX_INCHES))
    axes = figure.subplots(len(rows), len(values_across), squeeze=False)
    for column, value in enumerate(values_across):
        maps = []
        for label in rows:
            part = table[(labels == label) & (table[across] == value)]
            grid = part.pivot_table(index=y, columns=x, values="rms_error", dropna=False)
            values = np.ma.masked_invalid(np.log10(np.maximum(grid.to_numpy(float), FLOOR)))
            maps.append((label, grid, values))
        # one colour scale per column: the controllers' rows compare at a glance
        drawn = [v.compressed() for _, _, v in maps if v.count()]
        low, high = (min(d.min() for d in drawn), max(d.max() for d in drawn)) if drawn else (0, 1)
        for ax, (label, grid, values) in zip(axes[:, column], maps):
            failed = f" ({FAILED_EVERYWHERE})" if values.count() == 0 else ""
            image = ax.imshow(
                values, origin="lower", cmap="viridis", aspect="auto", vmin=low, vmax=high
            )
            for set_ticks, values in ((ax.set_xticks, grid.columns), (ax.set_yticks, grid.index)):
                every = -(-len(values) // MAX_TICKS)  # at most MAX_TICKS labels, legible
                ticks = range(0, len(values), every)
                set_ticks(ticks, [f"{values[k]:g}" for k in ticks])
            ax.set_xlabel(AXIS_LABELS[x])
            ax.set_ylabel(AXIS_LABELS[y])
            where = f"payload {value:g} kg" if across == "payload" else f"{across} {value:g}"
            ax.set_title(f"{label}{where}{failed}")
            figure.colorbar(image, ax=ax, label="log10 RMS error")
    figure.tight_layout()
    return figure


def _row_labels(table: Any) -> Any:
    """Each row's heat-map row: the values of the axes beside (Kp, Kv, payload) that vary, as
    'controller[ gamma G], [B bits, ][delay K, ]' ('' when none varies), so that no heat-map
    cell averages points of different encoders or delays."""
    import pandas

    def varies(column: str) -> bool:
        return column in table and table[column].nunique() > 1

    labels = pandas.Series("", index=table.index)
    if varies("controller") or varies("gamma"):
        if "controller" in table:
            labels = labels + table["controller"]
        if varies("gamma"):
            gammas = table["gamma"].map(lambda g: "" if pandas.isna(g) else f" gamma {g:g}")
            labels = labels + gammas
        labels = labels + ", "
    if varies("encoder_bits"):
        labels = labels + table["encoder_bits"].map(lambda b: f"{b:g} bits, ")
    if varies("delay"):
        labels = labels + table["delay"].map(lambda k: f"delay {k:g}, ")
    return labels
