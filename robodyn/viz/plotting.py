"""Plots of simulated motion (matplotlib, an optional dependency: pip install robodyn[viz])."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robodyn.errors import RobodynError
from robodyn.optional import require

if TYPE_CHECKING:
    from robodyn.simulation import BatchTrajectory, Trajectory


#: File formats a plot can be written in, by suffix.
IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def check_image_path(path: Path) -> Path:
    """``path`` if its suffix names an image format robodyn writes.

    Raises:
        RobodynError: another suffix.
    """
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise RobodynError(
            f"cannot plot to {str(path)!r}: its suffix {path.suffix or '(none)'!r} is not an "
            f"image format; valid: {', '.join(IMAGE_SUFFIXES)}"
        )
    return path


def pyplot(feature: str) -> Any:
    """matplotlib.pyplot on the Agg backend (files, no window).

    Raises:
        MissingDependencyError: matplotlib is missing (the ``viz`` extra).
    """
    require("matplotlib", feature).use("Agg")
    return require("matplotlib.pyplot", feature)


def new_figure(feature: str, width: float, height: float) -> Any:
    """An empty matplotlib Figure of ``width`` x ``height`` inches, outside pyplot's registry
    (a loop of plots keeps no figures open; Jupyter shows it; ``fig.savefig`` writes it).

    Raises:
        MissingDependencyError: matplotlib is missing (the ``viz`` extra).
    """
    require("matplotlib", feature)  # its name in the message, even with matplotlib.figure loaded
    return require("matplotlib.figure", feature).Figure(figsize=(width, height))


def save_figure(figure: Any, path: Path | None) -> Any:
    """``figure``, written to ``path`` (100 dpi) when one is given.

    Raises:
        RobodynError: the path cannot be written.
    """
    if path is not None:
        try:
            figure.savefig(path, dpi=100)
        except OSError as err:
            raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
    return figure


def trajectory_figure(
    trajectory: Trajectory,
    desired: np.ndarray | None = None,
    currents: tuple[list[str], np.ndarray] | None = None,
) -> Any:
    """A Figure with three panels: joint positions (dashed: the desired ones (N, n), if
    given), joint torques, and energy; a fourth with motor currents (names, (N, m) values [A])
    when given. A realistic run's records are marked where they say something: the spans in
    which a joint rests on a stop (grey, on the positions), the measured q (dotted), the
    saturated spans (red, on the torques) with the commanded torques (dotted).

    Raises:
        MissingDependencyError: matplotlib is missing.
    """
    t = trajectory.t
    names = trajectory.joint_names or [f"joint {i}" for i in range(trajectory.q.shape[1])]
    panels = 4 if currents is not None and len(currents[0]) else 3
    figure = new_figure("plotting", 8, 2.7 * panels)
    axes = figure.subplots(panels, 1, sharex=True)
    ax_q, ax_tau, ax_e = axes[:3]
    if panels == 4:
        axes[3].plot(t, currents[1])  # type: ignore[index]
        axes[3].set_ylabel("motor current [A]")
        axes[3].legend(currents[0], loc="best", fontsize="small")  # type: ignore[index]
    lines = ax_q.plot(t, trajectory.q)
    for line, name in zip(lines, names):
        line.set_label(name)
    if desired is not None:
        for line, column in zip(lines, desired.T):
            ax_q.plot(t, column, "--", color=line.get_color(), linewidth=1)
    ax_q.set_ylabel("q [rad] or [m]")
    if not np.array_equal(trajectory.q_measured, trajectory.q):
        for line, column in zip(lines, trajectory.q_measured.T):
            ax_q.plot(t, column, ":", color=line.get_color(), linewidth=1)
    shade(ax_q, t, (trajectory.limit_torque != 0).any(axis=1), "grey", "at a stop")
    ax_q.legend(loc="best", fontsize="small")  # the joints' names, and the stops' span
    torque_lines = ax_tau.plot(t, trajectory.tau)
    saturated = (trajectory.tau != trajectory.tau_command).any(axis=1)
    if saturated.any():
        for line, column in zip(torque_lines, trajectory.tau_command.T):
            ax_tau.plot(t, column, ":", color=line.get_color(), linewidth=1)
        low, high = np.percentile(trajectory.tau, [0, 100])
        margin = 0.25 * (high - low or 1.0)
        ax_tau.set_ylim(low - margin, high + margin)  # the applied torques, not the asked
    shade(ax_tau, t, saturated, "red", "saturated (dotted: commanded)")
    if saturated.any():
        ax_tau.legend(loc="best", fontsize="small")
    ax_tau.set_ylabel("tau [N m] or [N]")
    ax_e.plot(t, trajectory.energy, color="black")
    ax_e.set_ylabel("energy [J]")
    axes[-1].set_xlabel("t [s]")
    title = f"{trajectory.robot}: {len(t) - 1} steps over {trajectory.duration:g} s"
    ax_q.set_title(title + (" (dashed: reference)" if desired is not None else ""))
    for ax in axes:
        ax.grid(True, alpha=0.3)
    figure.tight_layout()
    return figure


#: Rows a batch plot draws one line each for; more are drawn as their spread.
MAX_LINES = 20


def batch_figure(batch: BatchTrajectory, spread: bool | None = None) -> Any:
    """A Figure of q against t, one panel per joint: each of the B rows a thin line, or (with
    ``spread``, by default when B > :data:`MAX_LINES`) the rows' median and min-max band.
    A failed row (``batch.failed``) is drawn dashed up to its failure, marked there (x) and
    labelled "row b failed at t = ..." (its held samples after it are no motion: left out,
    of the band too); the title counts the failed rows.

    Raises:
        MissingDependencyError: matplotlib is missing.
    """
    B, _, n = batch.q.shape
    spread = B > MAX_LINES if spread is None else spread
    names = batch.joint_names or [f"joint {i}" for i in range(n)]
    columns = 1 if n <= 3 else 2
    rows = -(-n // columns)
    figure = new_figure("plotting", 6.5 * columns, 2.4 * rows + 0.6)
    axes = figure.subplots(rows, columns, sharex=True, squeeze=False).ravel()
    t = batch.t
    ends = failure_ends(batch)  # row -> samples up to its failure
    # the failed rows drawn one line each (over a band: the first MAX_LINES of them)
    drawn = dict(list(ends.items())[:MAX_LINES]) if spread else ends
    for j, ax in enumerate(axes[:n]):
        q = batch.q[:, :, j]  # (B, N)
        if spread:
            if ends:
                q = q.copy()
                for b, end in ends.items():
                    q[b, end:] = np.nan  # a failed row's held state is no motion
            finite = np.isfinite(q).any(axis=0)  # the times some row still runs at
            kept = q[:, finite]
            median = np.nanmedian(kept, axis=0)
            ax.fill_between(
                t[finite],
                np.nanmin(kept, axis=0),
                np.nanmax(kept, axis=0),
                alpha=0.3,
                label="min-max of the rows",
            )
            ax.plot(t[finite], median, color="C0", linewidth=1.5, label="median")
        else:
            for b in range(B):
                if b not in drawn:
                    ax.plot(t, q[b], linewidth=0.8, color=f"C{b % 10}")
        for b, end in drawn.items():
            ax.plot(
                t[:end],
                q[b, :end],
                "--",
                linewidth=1.0,
                color="black" if spread else f"C{b % 10}",
                marker="x",
                markevery=[end - 1],
                label=f"row {b} failed at t = {batch.failed[b][0]:.4g} s",
            )
        if ends and len(ends) < B:
            healthy_range(ax, np.delete(q, list(ends), axis=0))
        if j == 0 and (spread or drawn):
            ax.legend(loc="best", fontsize="small")
        ax.set_title(names[j], fontsize="medium")
        ax.set_ylabel("q [rad] or [m]")
        ax.grid(True, alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    for ax in axes[max(n - columns, 0) : n]:
        ax.set_xlabel("t [s]")
    how = "median and min-max band" if spread else "one line per row"
    failed = f"; {len(ends)} failed (dashed, x where they stopped)" if ends else ""
    title = f"{batch.robot}: {B} runs over {t[-1] - t[0]:g} s ({how}{failed})"
    figure.suptitle("\n".join(textwrap.wrap(title, int(11 * 6.5 * columns))), fontsize="medium")
    figure.tight_layout()
    return figure


def healthy_range(ax: Any, q: np.ndarray) -> None:
    """Limit ``ax``'s y-axis to the range of the rows that did not fail (``q``: (rows, N)),
    plus a margin: a failed row's diverged values (up to 1e300) would flatten the others; its
    line is drawn up to its failure and clipped at the axes."""
    finite = q[np.isfinite(q)]
    if not finite.size:
        return
    low, high = float(finite.min()), float(finite.max())
    span = high - low
    margin = 0.1 * span if span > 0 else 0.05 * max(abs(high), 1.0)
    ax.set_ylim(low - margin, high + margin)


def failure_ends(batch: BatchTrajectory) -> dict[int, int]:
    """Row -> the number of its samples up to its failure (t <= the failure time), for the
    rows of ``batch.failed``, in row order."""
    return {
        int(b): max(1, int(np.searchsorted(batch.t, time, "right")))
        for b, (time, _) in sorted(batch.failed.items())
    }


def shade(ax: Any, t: np.ndarray, mask: np.ndarray, color: str, label: str) -> None:
    """Shade the spans of ``t`` where ``mask`` (N,) holds, labelled once (for the legend the
    caller draws)."""
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    for start, stop in zip(edges[::2], edges[1::2]):
        end = t[min(stop, len(t) - 1)]
        ax.axvspan(
            t[start], end, color=color, alpha=0.15, label=label if start == edges[0] else None
        )
