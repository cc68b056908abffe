"""A simulated motion: :class:`Trajectory`, its .npz and CSV files, its plot."""

from __future__ import annotations

import csv
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import check_path, check_writable
from robodyn.errors import RobodynError

Array = NDArray[np.float64]
#: Most samples a loaded trajectory may hold (a 10^4 s run at 1 kHz).
MAX_SAMPLES = 10_000_001


@dataclass
class Trajectory:
    """A simulated motion, sampled at times ``t``.

    Attributes:
        t: times, shape (N,), [s], increasing.
        q, qd, qdd: joint positions, velocities, accelerations, shape (N, n).
        tau: the controller's joint torques, shape (N, n), [N m] or [N] (disturbances excluded).
        energy: mechanical energy T + P, shape (N,), [J].
        robot: the arm's name.
        joint_names: the arm's joint names (n of them).
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tau: Array
    energy: Array
    robot: str = ""
    joint_names: list[str] = field(default_factory=list)

    _FIELDS = ("t", "q", "qd", "qdd", "tau", "energy")

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Simulated time span, [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def save(self, path: str | Path) -> Path:
        """Write the trajectory to a .npz file; returns the path written.

        Raises:
            RobodynError: the path cannot be written.
        """
        path = check_path(path, "path")
        check_writable(path)
        arrays = {name: getattr(self, name) for name in self._FIELDS}
        try:
            with path.open("wb") as stream:
                np.savez(
                    stream,
                    **arrays,
                    robot=np.array(self.robot),
                    joint_names=np.array(self.joint_names, dtype=str),
                )
        except OSError as err:
            raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a trajectory written by :meth:`save`, checking every array.

        Raises:
            FileNotFoundError: no file at path.
            RobodynError: the file is not a robodyn trajectory, or its arrays are inconsistent
                (shapes, NaN or infinity, times not increasing).
        """
        path = check_path(path, "path")
        if not path.exists():
            raise FileNotFoundError(f"no trajectory file at {str(path)!r}")
        if not path.is_file():
            raise RobodynError(f"cannot read {str(path)!r} as a trajectory: not a regular file")
        where = repr(str(path))
        try:
            with np.load(path, allow_pickle=False) as data:
                if not isinstance(data, np.lib.npyio.NpzFile):
                    raise TypeError("not an .npz archive")
                missing = [k for k in (*cls._FIELDS, "robot", "joint_names") if k not in data]
                arrays = {k: np.asarray(data[k]) for k in cls._FIELDS if k not in missing}
                robot, names = data.get("robot"), data.get("joint_names")
        except (OSError, ValueError, EOFError, TypeError, KeyError, zipfile.BadZipFile) as err:
            raise RobodynError(
                f"cannot read {where} as a robodyn trajectory (.npz written by "
                f"Trajectory.save): {type(err).__name__}: {err}"
            ) from err
        if missing:
            raise RobodynError(
                f"{where} is not a robodyn trajectory: it lacks {', '.join(missing)}"
            )
        return cls(**_checked_arrays(arrays, robot, names, where))

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per time: t, q_<joint>..., qd_..., qdd_..., tau_..., energy.

        Raises:
            RobodynError: the path cannot be written (also a full disk).
        """
        path = check_path(path, "path")
        check_writable(path)
        names = self.joint_names or [f"j{i}" for i in range(self.q.shape[1])]
        header = ["t"] + [f"{k}_{j}" for k in ("q", "qd", "qdd", "tau") for j in names]
        table = np.column_stack([self.t, self.q, self.qd, self.qdd, self.tau, self.energy])
        try:
            with path.open("w", newline="") as stream:
                writer = csv.writer(stream)
                writer.writerow([*header, "energy"])
                writer.writerows(table.tolist())
        except OSError as err:
            raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
        return path

    def plot(self, path: str | Path, reference: Callable[[float], Any] | None = None) -> Path:
        """Write a PNG (or PDF, SVG) of joint positions (and the reference, if given), torques
        and energy.

        Raises:
            RobodynError: matplotlib is missing, or the path's format is not an image format.
        """
        from robodyn.viz.plotting import plot_trajectory

        return plot_trajectory(self, check_path(path, "path"), reference)


def _checked_arrays(arrays: dict[str, Any], robot: Any, names: Any, where: str) -> dict[str, Any]:
    """The arrays of a loaded trajectory as float64, or a RobodynError naming what is wrong."""

    def bad(what: str) -> RobodynError:
        return RobodynError(f"{where} is not a valid robodyn trajectory: {what}")

    if robot is None or robot.shape != () or robot.dtype.kind != "U":
        raise bad("robot must be a name")
    if names is None or names.ndim != 1 or (names.size and names.dtype.kind != "U"):
        raise bad("joint_names must be a list of names")
    out: dict[str, Any] = {"robot": str(robot), "joint_names": [str(x) for x in names]}
    for key, value in arrays.items():
        if value.dtype.kind not in "iuf":
            raise bad(f"{key} holds {value.dtype} values, expected numbers")
        value = value.astype(float)
        if not np.isfinite(value).all():
            raise bad(f"{key} holds NaN or infinity")
        out[key] = value
    t, n = out["t"], len(out["joint_names"])
    if t.ndim != 1 or not 1 <= len(t) <= MAX_SAMPLES:
        raise bad(f"t has shape {t.shape}, expected (N,) with 1 <= N <= {MAX_SAMPLES}")
    if (np.diff(t) <= 0).any():
        raise bad("t must increase from sample to sample")
    count = len(t)
    for key in ("q", "qd", "qdd", "tau"):
        if out[key].shape != (count, n):
            raise bad(f"{key} has shape {out[key].shape}, expected ({count}, {n})")
    if out["energy"].shape != (count,):
        raise bad(f"energy has shape {out['energy'].shape}, expected ({count},)")
    return out
