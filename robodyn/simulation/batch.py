"""Many runs at once: :func:`simulate_batch` and the :class:`BatchTrajectory` it returns.

B runs of one arm or plant step together through the integrator that :func:`rd.simulate` uses
(RK4 on states of shape (B, state_size)), their forward dynamics in one ``abaInParallel`` per
stage (:class:`~robodyn.simulation.system.Rows`). Controllers get (t, Q, QD) of shape (B, n) and
return (B, n): robodyn's PD, PDGravity, ComputedTorque and controllers with memory work
unchanged (through the stacked dynamics). Each row equals ``rd.simulate`` of that row. A run
that diverges (NaN or infinite state, singular M, a bad controller row, a radius reaching 0)
stops alone: its samples from then on repeat its last good state, and ``batch.failed`` says
when and why; the other runs go on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.actuators.plant import Plant, plant_kernels
from robodyn.checks import MAX_INPUT, check_arm, check_path, check_time
from robodyn.errors import InputError, RobodynError
from robodyn.simulation import integrators
from robodyn.simulation.closed_loop import close_loop, controller_period, sensed, started
from robodyn.simulation.record import (
    REALISTIC,
    Trajectory,
    checked_arrays,
    is_empty,
    write_npz,
)
from robodyn.simulation.simulate import (
    checked_actuator_state0,
    checked_disturbance,
    hold_steps,
    limited_system,
    plant_system,
    step_count,
)
from robodyn.simulation.stops import Limited, Stops
from robodyn.simulation.system import Disturbance, Rows

if TYPE_CHECKING:
    from robodyn.limits import Limits
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]
#: Most values a batch may record (B runs x N samples x its columns): 4 GB of float64.
MAX_BATCH_VALUES = 500_000_000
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
        out["failed"] = _checked_failures(*self._failure_arrays(self.failed), out, where)
        B, N = out["q"].shape[:2]
        out.setdefault("u", np.array(out["tau"]))
        out.setdefault("actuator_state", np.zeros((B, N, len(out["actuator_state_names"]))))
        out.setdefault("controller_state", np.zeros((B, N, len(out["controller_state_names"]))))
        out.setdefault("tau_command", out["tau"])
        out.setdefault("limit_torque", np.zeros_like(out["tau"]))
        out.setdefault("q_measured", out["q"])
        for key, value in out.items():
            setattr(self, key, value)

    @staticmethod
    def _failure_arrays(failed: Any) -> tuple[Any, Any]:
        """failed {run: (time, reason)} as a file holds it: (K, 2) [run, time] and (K,)
        reasons; (None, None) for anything else (which the check refuses)."""
        entries = list(failed.items()) if isinstance(failed, dict) else None
        real = (int, float, np.integer, np.floating)
        if entries is None or not all(
            isinstance(b, (int, np.integer))
            and not isinstance(b, bool)
            and isinstance(entry, tuple)
            and len(entry) == 2
            and isinstance(entry[0], real)
            and not isinstance(entry[0], bool)
            and isinstance(entry[1], str)
            for b, entry in entries
        ):
            return None, None
        try:
            rows = np.array([(b, time) for b, (time, _) in entries], dtype=float).reshape(-1, 2)
        except OverflowError:  # a run index beyond a float
            return None, None
        return rows, np.array([reason for _, (_, reason) in entries], dtype=str)

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def __getitem__(self, b: int) -> Trajectory:
        """Run b as a :class:`Trajectory`."""
        if (
            isinstance(b, bool)
            or not isinstance(b, (int, np.integer))
            or not -len(self) <= b < len(self)
        ):
            raise InputError(
                f"run index must be an integer in [0, {len(self)}), got {b!r:.40}",
                argument="b",
                expected=f"0 <= b < {len(self)}",
                got=repr(b)[:40],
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

    def save(self, path: str | Path) -> Path:
        """Write the batch to a .npz file; returns the path."""
        failed = np.array([[b, t] for b, (t, _) in self.failed.items()], dtype=float).reshape(-1, 2)
        reasons = np.array([r for _, r in self.failed.values()], dtype=str)
        return write_npz(
            path,
            **{key: getattr(self, key) for key in _KEYS},
            failed=failed,
            reasons=reasons,
            robot=np.array(self.robot),
            joint_names=np.array(self.joint_names, dtype=str),
            actuator_state_names=np.array(self.actuator_state_names, dtype=str),
            controller_state_names=np.array(self.controller_state_names, dtype=str),
        )

    @classmethod
    def load(cls, path: str | Path) -> BatchTrajectory:
        """Read a batch written by :meth:`save`, checking every array as
        :meth:`Trajectory.load` does (numbers, finite, shapes, increasing t) and the failed
        runs (indices in range, times within t, reasons).

        Raises:
            FileNotFoundError: no file there.
            RobodynError: not a robodyn batch, or inconsistent arrays.
        """
        import zipfile

        path = check_path(path, "path")
        if not path.exists():
            raise FileNotFoundError(f"no batch file at {str(path)!r}")
        where = repr(str(path))
        if not path.is_file():
            raise RobodynError(f"cannot read {where} as a robodyn batch: not a regular file")
        required = ("t", "q", "qd", "qdd", "tau", "energy", "failed", "reasons", "robot")
        try:
            with np.load(path, allow_pickle=False) as data:
                if not isinstance(data, np.lib.npyio.NpzFile):
                    raise TypeError("not an .npz archive")
                missing = [k for k in (*required, "joint_names") if k not in data]
                arrays = {k: np.asarray(data[k]) for k in _KEYS if k in data}
                failed, reasons = (
                    np.asarray(data[k]) if k in data else None for k in ("failed", "reasons")
                )
                robot, names = data.get("robot"), data.get("joint_names")
                empty = np.zeros(0, dtype=str)
                state_names = data.get("actuator_state_names", empty)
                controller_names = data.get("controller_state_names", empty)
        except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile) as err:
            raise RobodynError(
                f"cannot read {where} as a robodyn batch (.npz written by BatchTrajectory.save):"
                f" {type(err).__name__}: {err}"
            ) from err
        if missing:
            raise RobodynError(f"{where} is not a robodyn batch: it lacks {', '.join(missing)}")
        out = checked_arrays(
            arrays, robot, names, state_names, controller_names, where, what="batch"
        )
        out["failed"] = _checked_failures(failed, reasons, out, where)
        return cls(**out)


def _checked_failures(failed: Any, reasons: Any, out: dict[str, Any], where: str) -> Any:
    """The failed runs of a loaded batch, {run: (time, reason)}, or a RobodynError."""
    B, t = len(out["q"]), out["t"]
    ok = (
        failed is not None
        and reasons is not None
        and failed.dtype.kind in "iuf"
        and failed.ndim == 2
        and failed.shape[1] == 2
        and reasons.shape == (len(failed),)
        and (reasons.size == 0 or reasons.dtype.kind == "U")
        and bool(np.isfinite(failed).all())
    )
    runs = failed[:, 0] if ok else np.zeros(0)
    if ok:
        ok = bool(
            (runs == np.round(runs)).all()
            and ((runs >= 0) & (runs < B)).all()
            and len(set(runs.tolist())) == len(runs)
            and ((failed[:, 1] >= t[0]) & (failed[:, 1] <= t[-1])).all()
        )
    if not ok:
        raise RobodynError(
            f"{where} is not a valid robodyn batch: failed must list distinct runs in [0, {B}) "
            f"with times within [{t[0]:g}, {t[-1]:g}] s and one reason each"
        )
    return {int(b): (float(time), str(r)) for (b, time), r in zip(failed, reasons)}


def simulate_batch(
    arm: Manipulator | Plant,
    Q0: ArrayLike,
    QD0: ArrayLike,
    duration: float,
    dt: float = 1e-3,
    controller: Any = None,
    control_dt: float | None = None,
    actuator_state0: ArrayLike | None = None,
    *,
    disturbance: Disturbance | None = None,
    limits: Limits | None = None,
    sensor: Any = None,
) -> BatchTrajectory:
    """B runs of ``arm`` (or a plant) from the rows of Q0, QD0 (shape (B, n)) for ``duration``
    [s], RK4 with step dt [s], as :func:`rd.simulate` runs each row.

    Args:
        arm: an arm, or a plant (``rd.actuated``).
        Q0, QD0: initial states, shape (B, n), B >= 1.
        duration, dt: as for :func:`rd.simulate`.
        controller: ``controller(t, Q, QD) -> (B, n)`` (None: no input), or an
            :class:`rd.control.Controller` on stacked states (its state (B, c)); evaluated at
            every stage or sampled every control_dt seconds (or its own ``period``).
        actuator_state0: a plant's initial actuator states, (k,) for every run or (B, k).
        disturbance: ``tau_d(t) -> (n,) or (B, n)`` added to the joint torques.
        limits: :class:`rd.Limits` for every run, as for :func:`rd.simulate` (torques clipped,
            joints stopped; ``batch.tau_command``, ``batch.limit_torque``). An impact in one
            run splits the step of all runs there (each row stays an RK4 solution).
        sensor: :class:`rd.Sensor` for every run (sampled control), with independent noise
            per run; what each saw in ``batch.q_measured``.

    Raises:
        InputError: bad arguments (shapes, times, B = 0, a batch too large to record, a
            controller that is no callable or returns the wrong shape at t = 0, limits not an
            rd.Limits or a run starting beyond a stop, a sensor not an rd.Sensor or on
            continuous control).
    """
    check_arm(arm, "simulate_batch", plants=True)
    Q = arm.joints.rows(Q0, "Q0")
    QD = arm.joints.rows(QD0, "QD0", len(Q))
    B = len(Q)
    if B == 0:
        raise InputError(
            "Q0 holds no run; a batch needs at least one row (B >= 1)",
            argument="Q0",
            expected="shape (B, n), B >= 1",
            got="shape (0, n)",
        )
    duration, dt = check_time(duration, "duration"), check_time(dt, "dt")
    steps = step_count(duration, dt)
    dt = duration / steps
    hold = hold_steps(controller_period(controller, control_dt, dt), dt, steps)
    push = checked_disturbance(arm.n, disturbance, runs=B)
    one, _ = plant_system(arm, None, None)
    system = Rows(one, push)
    Z0 = _actuator_states(arm, actuator_state0, B)
    # q, qd, qdd, tau, u, limit_torque; with limits tau_command, with a sensor q_measured
    extra = int(limits is not None) + int(sensor is not None)
    width = (6 + extra) * arm.n + Z0.shape[1] + 1 + int(getattr(controller, "state_size", 0) or 0)
    if B * (steps + 1) * width > MAX_BATCH_VALUES:
        raise InputError(
            f"{B} runs x {steps + 1} samples x {width} values exceed the {MAX_BATCH_VALUES:.0e} "
            "values a batch may record; split the batch or use a larger dt",
            argument="Q0",
            expected=f"B * N * {width} <= {MAX_BATCH_VALUES:.0e}",
            got=f"{B * (steps + 1) * width:.3g}",
        )
    limited, stops = limited_system(system, limits, dt, rows=B)
    X0 = np.hstack([Q, QD, Z0])
    if stops is not None:
        stops.check_start(X0)
    runs = _Runs(B, arm.n)
    loop = started(close_loop(limited or system, controller, X0, hold, batch=runs), stops)
    loop, reading = sensed(loop, sensor, dt, steps, rows=B)
    t, X, U, XD = integrators.rk4(
        loop.system,
        loop.x0,
        steps,
        dt,
        loop.law,
        hold,
        False,
        loop.update,
        runs.guard(system),
        events=stops,
    )
    batch = _record(arm, system, loop.m, loop.state_names, runs, t, X, U, XD, limited)
    if stops is not None and limits is not None:
        batch.limit_torque = _reactions(arm, push, limits, stops, runs, t, X, U, loop.m)
    if reading is not None and hold is not None:  # a sensor needs sampled control
        batch.q_measured = reading.measured(np.arange(len(t)) // hold)
    return batch


def _actuator_states(arm: Any, value: ArrayLike | None, B: int) -> Array:
    k = int(getattr(arm, "k", 0))
    if value is None:
        return np.zeros((B, k))
    if not isinstance(arm, Plant):
        raise InputError(
            "actuator_state0 is for actuated plants (rd.actuated); this is a bare arm",
            argument="actuator_state0",
            expected="None",
            got=type(value).__name__,
        )
    return checked_actuator_state0(arm, value, runs=B)


class _Runs:
    """Which runs of a batch still go on, and why the others stopped: the batch's law wrapper
    (a controller refusing one run stops that run only) and the integrator's step guard."""

    def __init__(self, B: int, n: int) -> None:
        self.B, self.n = B, n
        self.alive = np.ones(B, dtype=bool)
        self.failed: dict[int, tuple[float, str]] = {}

    def fail(self, b: int, t: float, reason: str) -> None:
        if self.alive[b]:
            self.alive[b] = False
            self.failed[b] = (t, reason)

    def law(self, controller: Any, m: int) -> Callable[[float, Array], Array]:
        """The law of a controller without memory, ``controller(t, Q, QD) -> (B, m)``."""
        n = self.n
        if controller is None:
            zero = np.zeros((self.B, m))
            zero.flags.writeable = False
            return lambda t, X: zero

        def stacked(t: float, X: Array) -> Any:
            return controller(t, X[:, :n], X[:, n : 2 * n])

        def row(t: float, x: Array) -> Any:
            return controller(t, x[:n], x[n : 2 * n])

        return self.rows(stacked, m, row)

    def rows(
        self, f: Callable[[float, Array], Any], width: int, row: Any = None
    ) -> Callable[[float, Array], Array]:
        """``f(t, X) -> (B, width)`` checked; when it refuses (a RobodynError) the runs are
        taken one by one (``row(t, x) -> (width,)``, default f on one row) and the refused
        ones stop; rows with NaN or infinity stop too. Stopped runs get zeros."""
        B = self.B
        one = row if row is not None else (lambda t, x: np.asarray(f(t, x[None, :]))[0])

        def law(t: float, X: Array) -> Array:
            try:
                out = np.asarray(f(t, X), dtype=np.float64)
            except RobodynError:
                if t == 0.0:
                    raise
                out = np.zeros((B, width))
                for b in np.flatnonzero(self.alive):
                    try:
                        out[b] = one(t, X[b])
                    except RobodynError as err:
                        self.fail(int(b), t, f"the controller refused the state: {err}")
            except (TypeError, ValueError) as err:
                if t == 0.0:
                    raise InputError(
                        f"controller(0, Q0, QD0) failed on stacked states: {err}",
                        argument="controller",
                        expected="(t, Q, QD) -> (B, n)",
                        got=type(err).__name__,
                    ) from err
                raise
            if out.shape != (B, width):
                raise InputError(
                    f"controller returned shape {out.shape} at t = {t:g} s; expected "
                    f"({B}, {width})",
                    argument="controller",
                    expected=f"shape ({B}, {width})",
                    got=f"shape {out.shape}",
                )
            bad = ~np.isfinite(out).all(axis=1) & self.alive
            for b in np.flatnonzero(bad):
                self.fail(int(b), t, "the controller returned NaN or infinity")
            return np.where(self.alive[:, None], out, 0.0)

        return law

    def rows_update(self, f: Callable[[float, Array], Array], size: int, k: int) -> Any:
        """A sampled controller's update ``f(t, X) -> X`` (its k states after the ``size``
        of the plant) on every live run; stopped runs keep their state."""
        states = self.rows(lambda t, X: f(t, X)[:, size:], k)

        def update(t: float, X: Array) -> Array:
            return np.where(self.alive[:, None], np.hstack((X[:, :size], states(t, X))), X)

        return update

    def guard(self, system: Rows) -> Callable[[float, Array, Array], Array]:
        """The integrator's check of each step: runs that diverge or leave the model stop and
        keep their state before the step."""

        def guard(t: float, X: Array, after: Array) -> Array:
            finite: Any = (np.abs(after) <= MAX_INPUT).all(axis=1)
            bad = (~finite | system.outside(after)) & self.alive
            for b in np.flatnonzero(bad):
                reason = system.stop_reason(t, after[b]) if finite[b] else None
                self.fail(int(b), t, reason or system.failure(t, X[b]))
            return np.where(self.alive[:, None], after, X)

        return guard


def _record(
    arm: Any,
    system: Rows,
    m: int,
    names: list[str],
    runs: _Runs,
    t: Array,
    X: Array,
    U: Array,
    XD: Array,
    limited: Limited | None = None,
) -> BatchTrajectory:
    """The BatchTrajectory of the samples (N, B, ...) of the integrator (the applied inputs
    clipped by ``limited``, the commands in tau_command)."""
    n, S = arm.n, system.state_size
    states = np.transpose(X, (1, 0, 2))  # (B, N, columns)
    command = np.ascontiguousarray(np.transpose(U, (1, 0, 2))[:, :, :m])
    inputs = command if limited is None else limited.applied(command)
    qdd = np.nan_to_num(np.transpose(XD[:, :, n : 2 * n], (1, 0, 2)))
    Q, QD = states[:, :, :n].copy(), states[:, :, n : 2 * n].copy()
    Z = states[:, :, 2 * n : S].copy()
    plant = arm if isinstance(arm, Plant) else None
    if plant is None:
        tau = inputs
    else:  # the integrator's samples (a failed run may hold NaN): the unchecked form
        joint_torques_of = plant_kernels(plant).joint_torques_of
        tau = np.array([joint_torques_of(qd, z, u) for qd, z, u in zip(QD, Z, inputs)])
    extra = {} if limited is None else {"tau_command": command if plant is None else tau}
    return BatchTrajectory(
        t,
        Q,
        QD,
        np.ascontiguousarray(qdd),
        tau,
        system.energy(states[:, :, :S]),
        dict(sorted(runs.failed.items())),
        arm.name,
        list(arm.joint_names),
        u=inputs,
        actuator_state=Z,
        actuator_state_names=[] if plant is None else list(plant.actuator_state_names),
        controller_state=states[:, :, S:].copy(),
        controller_state_names=names,
        **extra,
    )


def _reactions(
    arm: Any,
    push: Disturbance | None,
    limits: Limits,
    stops: Stops,
    runs: _Runs,
    t: Array,
    X: Array,
    U: Array,
    m: int,
) -> Array:
    """The stops' reactions (B, N, n) at the samples where a run rests on a stop, each as
    :func:`rd.simulate` records that run's (its own disturbance row); zero for a failed run
    from its failure on (its held state is no motion)."""
    sides = stops.sides(len(t))  # (B, N, n)
    B, N, n = sides.shape
    out = np.zeros((B, N, n))
    S = arm.n * 2 + int(getattr(arm, "k", 0))
    one, _ = plant_system(arm, None, None)
    for b in map(int, np.flatnonzero(sides.any(axis=(1, 2)))):
        failure = runs.failed.get(b)
        end = N if failure is None else int(np.searchsorted(t, [failure[0]], "right")[0])
        resting = np.flatnonzero(sides[b, :end].any(axis=1))
        if not resting.size:
            continue
        row_push = None if push is None else _row_of(push, b, B, n)
        limited = Limited(Rows(one, row_push), limits, rows=1)
        for k in resting:
            out[b, k] = limited.reaction(t[k], X[k, b, :S], U[k, b, :m], sides[b, k])
    return out


def _row_of(push: Disturbance, b: int, B: int, n: int) -> Disturbance:
    """Run b's disturbance, (n,), of a batch's ``push(t) -> (n,) or (B, n)``."""
    return lambda t: np.broadcast_to(push(t), (B, n))[b]
