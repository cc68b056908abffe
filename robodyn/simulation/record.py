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

from robodyn.checks import (
    as_float_array,
    check_callable,
    check_path,
    check_writable,
    checked_vector,
)
from robodyn.errors import InputError, RobodynError

Array = NDArray[np.float64]
#: Most samples a loaded trajectory may hold (a 10^4 s run at 1 kHz).
MAX_SAMPLES = 10_000_001
#: The records of a realistic run (rd.Limits, rd.Sensor), each (N, n), optional in files.
REALISTIC = ("tau_command", "limit_torque", "q_measured")


@dataclass
class Trajectory:
    """A simulated motion, sampled at times ``t``. Made by hand, it is checked as
    :meth:`load` checks a file (:func:`checked_arrays`: a RobodynError for what is wrong).

    Attributes:
        t: times, shape (N,), [s], increasing.
        q, qd, qdd: joint positions, velocities, accelerations, shape (N, n).
        tau: the joint torques, shape (N, n), [N m] or [N]: the controller's (an arm), or the
            actuators' at the joints (a plant); disturbances excluded.
        energy: energy, shape (N,), [J]: T + P (an arm), plus the actuators' stored energy.
        robot: the arm's name.
        joint_names: the arm's joint names (n of them).
        u: the inputs, shape (N, n): tau for an arm; volts, valve openings, torques for a plant.
        actuator_state: shape (N, k): motor currents [A], cylinder pressures [Pa], valve
            openings, in joint order (k = 0 for an arm).
        actuator_state_names: their names, e.g. ``"theta1.i"``.
        controller_state: the controller's own state z, shape (N, c) (c = 0 without one): at
            a sample time, the state its output used there.
        controller_state_names: their names (``Controller.state_names``).
        tau_command: what the controller asked, shape (N, n) (= tau unless ``rd.Limits``
            clipped it; a plant's: the actuators' joint torques, as tau).
        limit_torque: the joint stops' reactions on the joints, shape (N, n), [N m] or [N]
            (zero off the stops and without ``rd.Limits``; impacts are impulses, not here).
        q_measured: q as the controller saw it, shape (N, n) (= q without an ``rd.Sensor``;
            between control samples, the last sample's measurement).
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tau: Array
    energy: Array
    robot: str = ""
    joint_names: list[str] = field(default_factory=list)
    u: Array = field(default_factory=lambda: np.zeros((0, 0)))
    actuator_state: Array = field(default_factory=lambda: np.zeros((0, 0)))
    actuator_state_names: list[str] = field(default_factory=list)
    controller_state: Array = field(default_factory=lambda: np.zeros((0, 0)))
    controller_state_names: list[str] = field(default_factory=list)
    tau_command: Array = field(default_factory=lambda: np.zeros((0, 0)))
    limit_torque: Array = field(default_factory=lambda: np.zeros((0, 0)))
    q_measured: Array = field(default_factory=lambda: np.zeros((0, 0)))

    _FIELDS = ("t", "q", "qd", "qdd", "tau", "energy")
    _OPTIONAL = ("u", "actuator_state", "controller_state", *REALISTIC)

    def __post_init__(self) -> None:
        """Check the arrays and names by the rules of :meth:`load` (float64 arrays that pass
        are kept uncopied, so the simulator's records cost one finiteness pass); fill the
        defaults: u = tau, zero actuator and controller states."""
        given = {key: getattr(self, key) for key in (*self._FIELDS, *self._OPTIONAL)}
        out = checked_arrays(
            {k: v for k, v in given.items() if k in self._FIELDS or not is_empty(v)},
            self.robot,
            self.joint_names,
            self.actuator_state_names,
            self.controller_state_names,
            "what rd.Trajectory was given",
        )
        N = len(out["t"])
        out.setdefault("u", np.array(out["tau"]))
        out.setdefault("actuator_state", np.zeros((N, len(out["actuator_state_names"]))))
        out.setdefault("controller_state", np.zeros((N, len(out["controller_state_names"]))))
        out.setdefault("tau_command", out["tau"])
        out.setdefault("limit_torque", np.zeros_like(out["tau"]))
        out.setdefault("q_measured", out["q"])
        for key, value in out.items():
            setattr(self, key, value)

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
        arrays = {name: getattr(self, name) for name in (*self._FIELDS, *self._OPTIONAL)}
        return write_npz(
            path,
            **arrays,
            robot=np.array(self.robot),
            joint_names=np.array(self.joint_names, dtype=str),
            actuator_state_names=np.array(self.actuator_state_names, dtype=str),
            controller_state_names=np.array(self.controller_state_names, dtype=str),
        )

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
                kept = (*cls._FIELDS, *cls._OPTIONAL)
                arrays = {k: np.asarray(data[k]) for k in kept if k in data}
                robot, names = data.get("robot"), data.get("joint_names")
                state_names = data.get("actuator_state_names", np.zeros(0, dtype=str))
                controller_names = data.get("controller_state_names", np.zeros(0, dtype=str))
        except (OSError, ValueError, EOFError, TypeError, KeyError, zipfile.BadZipFile) as err:
            raise RobodynError(
                f"cannot read {where} as a robodyn trajectory (.npz written by "
                f"Trajectory.save): {type(err).__name__}: {err}"
            ) from err
        if missing:
            raise RobodynError(
                f"{where} is not a robodyn trajectory: it lacks {', '.join(missing)}"
            )
        return cls(**checked_arrays(arrays, robot, names, state_names, controller_names, where))

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per time: t, q_<joint>..., qd_..., qdd_..., tau_..., energy, then (for a
        plant) u_<input>... and the actuator states, then the controller's states, then (a
        realistic run's, where they differ from tau, zero and q) tau_command_<joint>...,
        limit_torque_..., q_measured_....

        Raises:
            RobodynError: the path cannot be written (also a full disk).
        """
        path = check_path(path, "path")
        check_writable(path)
        names = self.joint_names or [f"j{i}" for i in range(self.q.shape[1])]
        header = ["t"] + [f"{k}_{j}" for k in ("q", "qd", "qdd", "tau") for j in names]
        columns = [self.t, self.q, self.qd, self.qdd, self.tau, self.energy]
        header.append("energy")
        if self.actuator_state_names:  # a plant: its inputs and actuator states too
            header += [f"u_{j}" for j in names] + list(self.actuator_state_names)
            columns += [self.u, self.actuator_state]
        if self.controller_state_names:
            header += [f"controller_{c}" for c in self.controller_state_names]
            columns.append(self.controller_state)
        for key, default in (
            ("tau_command", self.tau),
            ("limit_torque", np.zeros_like(self.tau)),
            ("q_measured", self.q),
        ):  # a realistic run's records, where they say something
            value = getattr(self, key)
            if not np.array_equal(value, default):
                header += [f"{key}_{j}" for j in names]
                columns.append(value)
        table = np.column_stack(columns)
        try:
            with path.open("w", newline="") as stream:
                writer = csv.writer(stream)
                writer.writerow(header)
                writer.writerows(table.tolist())
        except BrokenPipeError:
            raise  # a reader that closed its pipe (--csv /dev/stdout | head): not an error here
        except OSError as err:
            raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
        return path

    def plot(
        self,
        path: str | Path,
        reference: Callable[[float], Any] | None = None,
        currents: tuple[list[str], Array] | None = None,
    ) -> Path:
        """Write a PNG (or PDF, SVG) of joint positions (and the reference's q_d, if given),
        torques and energy, and of motor currents if given (names and values of shape (N, m),
        as ``Plant.motor_currents`` returns them).

        Raises:
            InputError: a reference that is no callable t -> (q_d, qd_d, qdd_d) with finite q_d
                of shape (n,) at every sample, or currents that are not (names, finite values
                of shape (N, len(names))).
            RobodynError: matplotlib is missing, or the path's format is not an image format.
        """
        from robodyn.viz.plotting import check_image_path, plot_trajectory

        path = check_image_path(check_path(path, "path"))
        desired = None if reference is None else self._desired(reference)
        return plot_trajectory(self, path, desired, _checked_currents(currents, len(self.t)))

    def _desired(self, reference: Callable[[float], Any]) -> Array:
        """The reference's q_d at every sample, (N, n).

        Raises:
            InputError: reference is no callable, or returns anything but (q_d, ...) with q_d
                finite of shape (n,).
        """
        check_callable(reference, "reference", "t -> (q_d, qd_d, qdd_d)")
        n = self.q.shape[1]
        rows = []
        for tk in self.t.tolist():
            out = reference(tk)
            if not isinstance(out, (tuple, list)) or not out:
                raise InputError(
                    f"reference(t) must return (q_d, qd_d, qdd_d), got {out!r:.60} at t = {tk:g}",
                    argument="reference",
                    expected="t -> (q_d, qd_d, qdd_d)",
                    got=repr(out)[:60],
                )
            rows.append(checked_vector(out[0], f"reference({tk:g})[0]", n))
        return np.array(rows).reshape(len(self.t), n)


def _checked_currents(currents: Any, N: int) -> tuple[list[str], Array] | None:
    """Motor currents to plot, (names, values (N, m)), as a list of str and a float64 array.

    Raises:
        InputError: anything else, saying what came.
    """
    if currents is None:
        return None
    expected = f"(names, values): a list of m str and finite values of shape ({N}, m)"

    def refuse(message: str, got: str) -> InputError:
        return InputError(f"currents{message}", argument="currents", expected=expected, got=got)

    if not isinstance(currents, (tuple, list)) or len(currents) != 2:
        raise refuse(f" must be {expected}, got {currents!r:.60}", repr(currents)[:60])
    names, values = currents
    if not isinstance(names, (tuple, list)) or not all(isinstance(x, str) for x in names):
        raise refuse(f"' names must be a list of str, got {names!r:.60}", repr(names)[:60])
    try:
        values = as_float_array(values, "currents")
    except InputError as err:
        got = repr(values)[:60]
        raise refuse(f"' values must hold real numbers, got {got}", got) from err
    if values.shape != (N, len(names)):
        raise refuse(
            f"' values have shape {values.shape}, expected {(N, len(names))}: one column per "
            "name, one row per sample",
            f"shape {values.shape}",
        )
    if not np.isfinite(values).all():
        raise refuse("' values hold NaN or infinity", "non-finite values")
    return list(names), values


def is_empty(value: Any) -> bool:
    """True for an optional array left at its default: an array with every axis of length
    0 (a (N, 0) or (0, n) array is a wrong shape, for the check to refuse)."""
    return isinstance(value, np.ndarray) and value.ndim > 0 and not any(value.shape)


def write_npz(path: str | Path, **arrays: Any) -> Path:
    """Write ``arrays`` to a .npz file at ``path``; returns the path.

    Raises:
        RobodynError: the path cannot be written (a missing folder, a full disk, ...).
    """
    path = check_path(path, "path")
    check_writable(path)
    try:
        with path.open("wb") as stream:
            np.savez(stream, **arrays)
    except OSError as err:
        raise RobodynError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
    return path


def checked_arrays(
    arrays: dict[str, Any],
    robot: Any,
    names: Any,
    state_names: Any,
    controller_names: Any,
    where: str,
    what: str = "trajectory",
) -> dict[str, Any]:
    """The arrays of a trajectory (or batch: with ``what="batch"`` every array but t has a
    leading run axis (B, ...)) as float64, and its names as str and lists of str, or a
    RobodynError naming what is wrong: the one set of rules for files and constructors.

    Args:
        arrays: t and q, qd, qdd, tau, energy, and any of u, actuator_state, controller_state
            (arrays as a file holds them, or anything array-like).
        robot, names, state_names, controller_names: a str (or 0-d str array) and lists (or
            1-D str arrays) of str.
        where: what the arrays come from, for the message (a path, a constructor).
    """

    kind = what

    def bad(what: str) -> RobodynError:
        return RobodynError(f"{where} is not a valid robodyn {kind}: {what}")

    if isinstance(robot, np.ndarray) and robot.shape == () and robot.dtype.kind == "U":
        robot = str(robot)
    if not isinstance(robot, str):
        raise bad("robot must be a name")
    out: dict[str, Any] = {"robot": robot}
    for key, value in (
        ("joint_names", names),
        ("actuator_state_names", state_names),
        ("controller_state_names", controller_names),
    ):
        if isinstance(value, np.ndarray) and value.ndim == 1:
            value = value.tolist() if value.size and value.dtype.kind == "U" else value
            value = [] if isinstance(value, np.ndarray) and not value.size else value
        if not isinstance(value, (list, tuple)) or not all(isinstance(x, str) for x in value):
            raise bad(f"{key} must be a list of names")
        if len(set(value)) != len(value):  # the CSV's columns would collide
            repeated = sorted({x for x in value if list(value).count(x) > 1})
            raise bad(f"{key} must be distinct, got {', '.join(map(repr, repeated))} twice")
        out[key] = list(value)
    for key, value in arrays.items():
        if not isinstance(value, (np.ndarray, list, tuple)):
            raise bad(
                f"{key} must hold real numbers (an array or a list), got {type(value).__name__}"
            )
        if not isinstance(value, np.ndarray):
            try:
                value = as_float_array(value, key)  # lists: real numbers only (no bools)
            except InputError as err:
                raise bad(str(err)) from err
        if value.dtype.kind not in "iuf":
            raise bad(f"{key} holds {value.dtype} values, expected numbers")
        value = np.asarray(value, dtype=np.float64)  # float64 stays uncopied
        if not np.isfinite(value).all():
            raise bad(f"{key} holds NaN or infinity")
        out[key] = value
    t, q, axes = out["t"], out["q"], 3 if kind == "batch" else 2
    # joints without names (a trajectory built by hand): as many as q's columns
    n = len(out["joint_names"]) or (q.shape[-1] if q.ndim == axes else 0)
    if t.ndim != 1 or not 1 <= len(t) <= MAX_SAMPLES:
        raise bad(f"t has shape {t.shape}, expected (N,) with 1 <= N <= {MAX_SAMPLES}")
    if (np.diff(t) <= 0).any():
        raise bad("t must increase from sample to sample")
    count = len(t)
    runs: tuple[int, ...] = ()
    if kind == "batch":
        first = q.shape[:1] if q.ndim == 3 else None
        if not first or first[0] < 1:
            raise bad(f"q has shape {q.shape}, expected (B, {count}, {n or 'n'}) with B >= 1")
        runs = first
    k = len(out["actuator_state_names"])
    c = len(out["controller_state_names"])
    expected = {
        **{key: (*runs, count, n) for key in ("q", "qd", "qdd", "tau", "u", *REALISTIC)},
        "energy": (*runs, count),
        "actuator_state": (*runs, count, k),
        "controller_state": (*runs, count, c),
    }
    for key, names in (("actuator_state", k), ("controller_state", c)):
        if names and key not in out:  # zeros in its place would be a silent wrong record
            raise bad(f"{key} is missing for its {names} names ({key}_names)")
    for key, shape in expected.items():
        if key in out and out[key].shape != shape:
            raise bad(f"{key} has shape {out[key].shape}, expected {shape}")
    return out
