"""Simulated motion: :class:`Trajectory` (one run) and :class:`BatchTrajectory` (B runs at
common times), their .npz and CSV files and plots; made by the recorder
(:mod:`robodyn.simulation.record`) or by hand, checked by one set of rules
(:mod:`robodyn.simulation.result_files`)."""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.checks import (
    check_bool,
    check_callable,
    check_path,
    check_writable,
    checked_vector,
    refused,
)
from robodyn.errors import RobodynError
from robodyn.simulation.result_files import (
    NAMES,
    REALISTIC,
    checked_arrays,
    checked_currents,
    checked_failures,
    failure_arrays,
    is_empty,
    read_record,
    with_defaults,
    write_record,
)

Array = NDArray[np.float64]
_KEYS = (
    "t",
    "q",
    "qd",
    "qdd",
    "tau",
    "energy",
    "u",
    "actuator_state",
    "controller_state",
    *REALISTIC,
)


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
        for key, value in with_defaults(out).items():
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
        return write_record(path, arrays, {key: getattr(self, key) for key in NAMES})

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a trajectory written by :meth:`save`, checking every array.

        Raises:
            FileNotFoundError: no file at path.
            RobodynError: the file is not a robodyn trajectory, or its arrays are inconsistent
                (shapes, NaN or infinity, times not increasing).
        """
        keys = (*cls._FIELDS, *cls._OPTIONAL)
        arrays, names, where = read_record(path, "trajectory", "Trajectory.save", keys, keys[:6])
        robot, names, state_names, controller_names = (names[key] for key in NAMES)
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
            raise RobodynError(
                f"cannot write {str(path)!r}: {err.strerror or err}",
                path=str(path),
                reason=str(err),
            ) from err
        return path

    def plot(
        self,
        path: str | Path | None = None,
        reference: Callable[[float], Any] | None = None,
        currents: tuple[list[str], Array] | None = None,
    ) -> Any:
        """A matplotlib Figure of joint positions (and the reference's q_d, if given), torques
        and energy, and of motor currents if given (names and values of shape (N, m), as
        ``Plant.motor_currents`` returns them); written to ``path`` (PNG, PDF, SVG) when given.

        Raises:
            InputError: a reference that is no callable t -> (q_d, qd_d, qdd_d) with finite q_d
                of shape (n,) at every sample, or currents that are not (names, finite values
                of shape (N, len(names))).
            RobodynError: matplotlib is missing, or the path's format is not an image format,
                or the path cannot be written.
        """
        from robodyn.viz.plotting import check_image_path, save_figure, trajectory_figure

        if path is not None:
            path = check_image_path(check_path(path, "path"))
        desired = None if reference is None else self._desired(reference)
        checked = checked_currents(currents, len(self.t))
        if path is not None:
            check_writable(path)
        return save_figure(trajectory_figure(self, desired, checked), path)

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
                raise refused(
                    "reference",
                    "t -> (q_d, qd_d, qdd_d)",
                    repr(out)[:60],
                    f"reference(t) must return (q_d, qd_d, qdd_d), got {out!r:.60} at t = {tk:g}",
                )
            rows.append(checked_vector(out[0], f"reference({tk:g})[0]", n))
        return np.array(rows).reshape(len(self.t), n)


@dataclass
class BatchTrajectory:
    """B simulated runs sampled at common times ``t``. Made by hand, it is checked as
    :meth:`load` checks a file (a RobodynError for what is wrong).

    Attributes:
        t: times, shape (N,), [s].
        q, qd, qdd, tau: shape (B, N, n).
        energy: T + P, shape (B, N), [J].
        failed: run index -> (time [s], reason) for the runs that stopped.
        robot, joint_names: as in :class:`Trajectory`.
        u: the inputs, shape (B, N, n) (tau for an arm); actuator_state (B, N, k) and
            controller_state (B, N, c) with their names, as in :class:`Trajectory`.
        tau_command, limit_torque, q_measured: shape (B, N, n), as in :class:`Trajectory`
            (defaults tau, zeros, q).
    """

    t: Array
    q: Array
    qd: Array
    qdd: Array
    tau: Array
    energy: Array
    failed: dict[int, tuple[float, str]] = field(default_factory=dict)
    robot: str = ""
    joint_names: list[str] = field(default_factory=list)
    u: Array = field(default_factory=lambda: np.zeros((0, 0, 0)))
    actuator_state: Array = field(default_factory=lambda: np.zeros((0, 0, 0)))
    actuator_state_names: list[str] = field(default_factory=list)
    controller_state: Array = field(default_factory=lambda: np.zeros((0, 0, 0)))
    controller_state_names: list[str] = field(default_factory=list)
    tau_command: Array = field(default_factory=lambda: np.zeros((0, 0, 0)))
    limit_torque: Array = field(default_factory=lambda: np.zeros((0, 0, 0)))
    q_measured: Array = field(default_factory=lambda: np.zeros((0, 0, 0)))

    def __post_init__(self) -> None:
        """Check the arrays, names and failed runs by the rules of :meth:`load` (float64 arrays
        that pass are kept uncopied); fill the defaults as :class:`Trajectory` does."""
        given = {key: getattr(self, key) for key in _KEYS}
        where = "what rd.BatchTrajectory was given"
        out = checked_arrays(
            {k: v for k, v in given.items() if k in _KEYS[:6] or not is_empty(v)},
            self.robot,
            self.joint_names,
            self.actuator_state_names,
            self.controller_state_names,
            where,
            what="batch",
        )
        out["failed"] = checked_failures(*failure_arrays(self.failed), out, where)
        for key, value in with_defaults(out).items():
            setattr(self, key, value)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def __getitem__(self, b: int) -> Trajectory:
        """Run b as a :class:`Trajectory`."""
        if (
            isinstance(b, bool)
            or not isinstance(b, (int, np.integer))
            or not -len(self) <= b < len(self)
        ):
            raise refused(
                "b",
                f"0 <= b < {len(self)}",
                repr(b)[:40],
                f"run index must be an integer in [0, {len(self)}), got {b!r:.40}",
            )
        return Trajectory(
            self.t,
            self.q[b],
            self.qd[b],
            self.qdd[b],
            self.tau[b],
            self.energy[b],
            self.robot,
            list(self.joint_names),
            u=self.u[b],
            actuator_state=self.actuator_state[b],
            actuator_state_names=list(self.actuator_state_names),
            controller_state=self.controller_state[b],
            controller_state_names=list(self.controller_state_names),
            tau_command=self.tau_command[b],
            limit_torque=self.limit_torque[b],
            q_measured=self.q_measured[b],
        )

    def plot(self, path: str | Path | None = None, spread: bool | None = None) -> Any:
        """A matplotlib Figure of q against t, one panel per joint, the rows overlaid (one thin
        line each) or, with ``spread`` (default: more than 20 rows), their median and min-max
        band; a failed row (:attr:`failed`) dashed up to its failure, marked there and labelled
        "row b failed at t = ..."; written to ``path`` (PNG, PDF, SVG) when given.

        Raises:
            InputError: spread is neither None nor a bool.
            RobodynError: matplotlib is missing, or the path's format is not an image format,
                or the path cannot be written.
        """
        from robodyn.viz.plotting import batch_figure, check_image_path, save_figure

        if path is not None:
            path = check_image_path(check_path(path, "path"))
            check_writable(path)
        spread = None if spread is None else check_bool(spread, "spread")
        return save_figure(batch_figure(self, spread), path)

    def save(self, path: str | Path) -> Path:
        """Write the batch to a .npz file; returns the path."""
        failed = np.array([[b, t] for b, (t, _) in self.failed.items()], dtype=float).reshape(-1, 2)
        reasons = np.array([r for _, r in self.failed.values()], dtype=str)
        arrays = {key: getattr(self, key) for key in _KEYS}
        names = {key: getattr(self, key) for key in NAMES}
        return write_record(path, {**arrays, "failed": failed, "reasons": reasons}, names)

    @classmethod
    def load(cls, path: str | Path) -> BatchTrajectory:
        """Read a batch written by :meth:`save`, checking every array as
        :meth:`Trajectory.load` does (numbers, finite, shapes, increasing t) and the failed
        runs (indices in range, times within t, reasons).

        Raises:
            FileNotFoundError: no file there.
            RobodynError: not a robodyn batch, or inconsistent arrays.
        """
        required = (*_KEYS[:6], "failed", "reasons")
        arrays, others, where = read_record(path, "batch", "BatchTrajectory.save", _KEYS, required)
        robot, names, state_names, controller_names = (others[key] for key in NAMES)
        failed, reasons = others.get("failed"), others.get("reasons")
        out = checked_arrays(
            arrays, robot, names, state_names, controller_names, where, what="batch"
        )
        out["failed"] = checked_failures(failed, reasons, out, where)
        return cls(**out)
