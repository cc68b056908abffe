"""Plots of simulated motion (matplotlib, an optional dependency: pip install robodyn[viz])."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robodyn.checks import check_writable
from robodyn.errors import RobodynError
from robodyn.optional import require

if TYPE_CHECKING:
    from robodyn.simulation import Trajectory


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


def plot_trajectory(
    trajectory: Trajectory,
    path: Path,
    desired: np.ndarray | None = None,
    currents: tuple[list[str], np.ndarray] | None = None,
) -> Path:
    """Write a PNG with three panels: joint positions (dashed: the desired ones (N, n), if
    given), joint torques, and energy; a fourth with motor currents (names, (N, m) values [A])
    when given. A realistic run's records are marked where they say something: the spans in
    which a joint rests on a stop (grey, on the positions), the measured q (dotted), the
    saturated spans (red, on the torques) with the commanded torques (dotted). Returns the
    path written.

    Raises:
        MissingDependencyError: matplotlib is missing.
        RobodynError: the path's suffix is no image format, or the path cannot be written.
    """
    check_image_path(path)
    plt = pyplot("plotting")
    check_writable(path)
    t = trajectory.t
    names = trajectory.joint_names or [f"joint {i}" for i in range(trajectory.q.shape[1])]
    panels = 4 if currents is not None and len(currents[0]) else 3
    figure, axes = plt.subplots(panels, 1, figsize=(8, 2.7 * panels), sharex=True)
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
    try:
        figure.savefig(path, dpi=100)
    except OSError as err:
        raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
    finally:
        plt.close(figure)
    return path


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
