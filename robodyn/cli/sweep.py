"""robodyn sweep ARM: a robustness study on Dask (gains x payloads), as a table and a heat map."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from robodyn.checks import MAX_INPUT, check_path, check_scalar, check_time
from robodyn.cli.common import EXIT_OK, output_paths, require_modules
from robodyn.errors import RobodynError

#: The simulation step of every point [s] (rd.simulate's default).
DT = 1e-3
#: Largest payload [kg] (what with_payload takes).
MAX_PAYLOAD = 1e9
#: Smallest RMS error a heat map draws (an exact track is drawn there, not left blank).
FLOOR = 1e-16


def add_parser(commands: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Register the command."""
    sweep = commands.add_parser(
        "sweep",
        help="tracking error and peak torque over gains x payloads (Dask)",
        description="Simulate ARM under a controller designed on the nominal arm while the "
        "simulated arm carries a payload at its tool, for every combination of Kp, Kv and "
        "payload, on a Dask cluster (local processes by default); print the table.",
    )
    sweep.add_argument("arm", metavar="ARM", help="a name rd.load takes")
    sweep.add_argument(
        "--controller", default="computed-torque", choices=("computed-torque", "pd-gravity", "pd")
    )
    sweep.add_argument("--Kp", type=float, nargs="+", default=[25.0, 100.0, 400.0])
    sweep.add_argument("--Kv", type=float, nargs="+", default=[10.0, 20.0, 40.0])
    sweep.add_argument("--payload", type=float, nargs="+", default=[0.0, 0.5, 1.0], help="[kg]")
    sweep.add_argument("--duration", type=float, default=2.0, help="simulated time per point [s]")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786)")
    sweep.add_argument("--out", metavar="SWEEP.csv", help="write the table as CSV")
    sweep.add_argument("--plot", metavar="SWEEP.png", help="heat maps of the RMS error")
    sweep.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from robodyn.loading import load
    from robodyn.simulation.simulate import step_count
    from robodyn.sweep import robustness, sweep
    from robodyn.viz.plotting import check_image_path

    require_modules(args, "dask.distributed", "pandas", plot="matplotlib")
    output_paths(args, "out", "plot")
    if args.plot is not None:
        check_image_path(check_path(args.plot, "--plot"))
    for flag, most in (("Kp", MAX_INPUT), ("Kv", MAX_INPUT), ("payload", MAX_PAYLOAD)):
        for value in getattr(args, flag):
            check_scalar(value, f"--{flag}", minimum=0.0, maximum=most)
    step_count(check_time(args.duration, "--duration"), DT)
    load(args.arm)  # a bad name fails here, not in every worker
    grid = {
        "robot": [args.arm],
        "controller": [args.controller],
        "Kp": args.Kp,
        "Kv": args.Kv,
        "payload": args.payload,
        "duration": [args.duration],
    }
    table = sweep(robustness, grid, client=args.scheduler, progress=sys.stderr.isatty())
    if "rms_error" not in table:
        raise RobodynError(f"every point of the sweep failed; first: {table['error'].iloc[0]}")
    shown = table.drop(columns=["robot", "controller", "duration"])
    print(shown.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    if args.out is not None:
        table.to_csv(args.out, index=False)
        print(f"wrote {args.out}")
    if args.plot is not None:
        print(f"wrote {heat_maps(table, args.plot)}")
    return EXIT_OK


def heat_maps(table: Any, path: str) -> str:
    """Write :func:`heat_map_figure` of ``table`` to ``path``; returns the path."""
    from robodyn.viz.plotting import pyplot

    figure = heat_map_figure(table)
    figure.savefig(path, dpi=100)
    pyplot("robodyn sweep --plot").close(figure)
    return path


def heat_map_figure(table: Any) -> Any:
    """One heat map of log10 RMS error over (Kp, Kv) per payload (a pandas DataFrame with
    columns Kp, Kv, payload, rms_error); failed points are blank, an exact track is drawn at
    log10 FLOOR."""
    from robodyn.viz.plotting import pyplot

    plt = pyplot("robodyn sweep --plot")
    payloads = sorted(table["payload"].unique())
    figure, axes = plt.subplots(1, len(payloads), figsize=(4 * len(payloads), 3.6), squeeze=False)
    for ax, payload in zip(axes[0], payloads):
        part = table[table["payload"] == payload]
        grid = part.pivot_table(index="Kv", columns="Kp", values="rms_error", dropna=False)
        values = np.ma.masked_invalid(np.log10(np.maximum(grid.to_numpy(float), FLOOR)))
        image = ax.imshow(values, origin="lower", cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(grid.columns)), [f"{v:g}" for v in grid.columns])
        ax.set_yticks(range(len(grid.index)), [f"{v:g}" for v in grid.index])
        ax.set_xlabel("Kp")
        ax.set_ylabel("Kv")
        ax.set_title(f"payload {payload:g} kg")
        figure.colorbar(image, ax=ax, label="log10 RMS error")
    figure.tight_layout()
    return figure
