"""Simulation of an arm under control: :func:`simulate` and the :class:`Trajectory` it returns.

The state x = [q; qd] follows xdot = [qd; FD(q, qd, tau + tau_d)], with the arm's friction in
FD. The default integrator is fixed-step RK4; any method of scipy's ``solve_ivp`` ("RK45",
"DOP853", "Radau", ...) is available for adaptive steps. With ``control_dt=None`` the control
law is part of the continuous dynamics (evaluated at every integrator stage, as the book's
simulations do); with a number it is sampled every ``control_dt`` seconds and held (a digital
controller). A singular M(q), a diverging state, or a state leaving the model (a radial
prismatic joint, one whose limits lie above 0 such as the polar arm's r, reaching 0) stops the
simulation with a :class:`~robodyn.errors.SimulationError` naming the time.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import check_time, check_writable
from robodyn.errors import InputError, RobodynError, SimulationError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]
Controller = Callable[[float, Any, Any], Any]  # (t, q, qd) -> tau, shape (n,)
Disturbance = Callable[[float], Any]  # t -> tau_d, shape (n,)
ADAPTIVE_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
#: Most steps of one run (10^4 s at 1 kHz; the trajectory keeps every step).
MAX_STEPS = 10_000_000


@dataclass
class Trajectory:
    """A simulated motion, sampled at times ``t``.

    Attributes:
        t: times, shape (N,), [s].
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
        """Write the trajectory to a .npz file; returns the path written."""
        path = Path(path)
        check_writable(path)
        arrays = {name: getattr(self, name) for name in self._FIELDS}
        with path.open("wb") as stream:
            np.savez(
                stream,
                **arrays,
                robot=np.array(self.robot),
                joint_names=np.array(self.joint_names, dtype=str),
            )
        return path

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a trajectory written by :meth:`save`.

        Raises:
            FileNotFoundError: no file at path.
            RobodynError: the file is not a robodyn trajectory.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [k for k in (*cls._FIELDS, "robot", "joint_names") if k not in data]
                if missing:
                    raise RobodynError(
                        f"{str(path)!r} is not a robodyn trajectory: it lacks {', '.join(missing)}"
                    )
                arrays = {k: np.asarray(data[k], dtype=float) for k in cls._FIELDS}
                robot, names = str(data["robot"]), [str(x) for x in data["joint_names"]]
        except (OSError, ValueError) as err:
            if isinstance(err, FileNotFoundError):
                raise
            raise RobodynError(f"cannot read {str(path)!r} as a trajectory (.npz): {err}") from err
        count, n = len(arrays["t"]), len(names)
        for k in ("q", "qd", "qdd", "tau"):
            if arrays[k].shape != (count, n):
                raise RobodynError(
                    f"{str(path)!r}: {k} has shape {arrays[k].shape}, expected ({count}, {n})"
                )
        return cls(**arrays, robot=robot, joint_names=names)

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per time: t, q_<joint>..., qd_..., qdd_..., tau_..., energy."""
        path = Path(path)
        check_writable(path)
        names = self.joint_names or [f"j{i}" for i in range(self.q.shape[1])]
        header = ["t"] + [f"{k}_{j}" for k in ("q", "qd", "qdd", "tau") for j in names]
        with path.open("w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow([*header, "energy"])
            table = np.column_stack([self.t, self.q, self.qd, self.qdd, self.tau, self.energy])
            writer.writerows(table.tolist())
        return path

    def plot(self, path: str | Path, reference: Callable[[float], Any] | None = None) -> Path:
        """Write a PNG of joint positions (and the reference, if given), torques and energy."""
        from robodyn.plotting import plot_trajectory

        return plot_trajectory(self, Path(path), reference)


def simulate(
    arm: Manipulator,
    q0: ArrayLike,
    qd0: ArrayLike,
    duration: float,
    dt: float = 1e-3,
    controller: Controller | None = None,
    control_dt: float | None = None,
    *,
    method: str = "rk4",
    disturbance: Disturbance | None = None,
    progress: bool = False,
    rtol: float = 1e-9,
    atol: float = 1e-9,
) -> Trajectory:
    """Simulate ``arm`` from (q0, qd0) for ``duration`` seconds.

    Args:
        arm: the arm.
        q0, qd0: initial joint positions and velocities, shape (n,).
        duration: simulated time, [s], > 0.
        dt: step of RK4 and spacing of the samples, [s]; the step used is
            duration / ceil(duration / dt) <= dt.
        controller: ``controller(t, q, qd) -> tau`` (shape (n,)); None applies no torque. It
            receives the integrator's own arrays: it must not modify q or qd.
        control_dt: None: the control law is evaluated at every integrator stage; a number:
            it is sampled every control_dt seconds (a whole multiple of the step) and held.
        method: "rk4" (fixed step) or a ``scipy.integrate.solve_ivp`` method.
        disturbance: ``tau_d(t) -> (n,)`` added to the controller's torque.
        progress: show a progress bar (tqdm) on stderr.
        rtol, atol: tolerances of the adaptive methods.

    Raises:
        InputError: a bad argument (shapes, times, method).
        SimulationError: M(q) singular, the state diverged or left the model; names the time.
    """
    start = arm._vector(q0, "q0").copy()
    start_velocity = arm._vector(qd0, "qd0").copy()
    duration = check_time(duration, "duration")
    dt = check_time(dt, "dt")
    ratio = duration / dt
    if ratio > MAX_STEPS:
        raise InputError(
            f"duration / dt = {ratio:.3g} steps; one run takes at most {MAX_STEPS:.0e}: "
            "use a larger dt or a shorter duration",
            argument="dt",
            expected=f"duration / dt <= {MAX_STEPS:.0e}",
            got=f"{ratio:.3g}",
        )
    steps = max(1, math.ceil(ratio - 1e-9))
    dt = duration / steps
    hold = _hold_steps(control_dt, dt)
    law = _checked_law(arm, controller)
    push = _checked_disturbance(arm, disturbance)
    if isinstance(method, str) and method.lower() == "rk4":
        t, X, QDD, TAU = _rk4(arm, start, start_velocity, steps, dt, law, hold, push, progress)
    elif method in ADAPTIVE_METHODS:
        t, X, QDD, TAU = _adaptive(
            arm, start, start_velocity, steps, dt, law, hold, push, method, rtol, atol
        )
    else:
        raise InputError(
            f"method {method!r} is unknown; valid: rk4, {', '.join(ADAPTIVE_METHODS)}",
            argument="method",
            expected="rk4 or a solve_ivp method",
            got=repr(method),
        )
    n = arm.n
    q, qd = X[:, :n].copy(), X[:, n:].copy()
    return Trajectory(t, q, qd, QDD, TAU, _energies(arm, q, qd), arm.name, list(arm.joint_names))


# --- integrators -------------------------------------------------------------------------------


def _rk4(
    arm: Manipulator,
    q0: Array,
    qd0: Array,
    steps: int,
    dt: float,
    law: Controller,
    hold: int | None,
    push: Disturbance | None,
    progress: bool,
) -> tuple[Any, Any, Any, Any]:
    """Classic RK4 on x = [q; qd], written in the stage accelerations a1..a4 alone (the stage
    velocities are qd + c a_i), which saves half the vector arithmetic of the textbook form:

        q2 = q + h/2 qd,             qd2 = qd + h/2 a1
        q3 = q2 + h^2/4 a1,          qd3 = qd + h/2 a2
        q4 = q + h qd + h^2/2 a2,    qd4 = qd + h a3
        q' = q + h qd + h^2/6 (a1 + a2 + a3),   qd' = qd + h/6 (a1 + 2 a2 + 2 a3 + a4)
    """
    n = arm.n
    aba, model, data = _fast_aba(arm)
    radial = _radial_joints(arm)
    Q, QD, QDD, TAU = [q0], [qd0], [], []  # appending beats writing rows into arrays
    h, half = dt, 0.5 * dt
    hh4, hh2, hh6, h6 = dt * dt / 4.0, dt * dt / 2.0, dt * dt / 6.0, dt / 6.0
    q, qd = q0, qd0
    continuous = hold is None
    period = hold or 1
    u = _first_torque(law, q0, qd0, n)
    for k in _progress(steps, progress, arm.name):
        t = k * h
        if k and (continuous or k % period == 0):
            u = _torque(law, t, q, qd)
        a1 = aba(model, data, q, qd, u if push is None else u + push(t))
        QDD.append(a1)
        TAU.append(u)
        # stage 2
        half_qd = half * qd
        q2 = q + half_qd
        qd2 = qd + half * a1
        tm = t + half
        u2 = _torque(law, tm, q2, qd2) if continuous else u
        a2 = aba(model, data, q2, qd2, u2 if push is None else u2 + push(tm))
        # stage 3
        q3 = q2 + hh4 * a1
        qd3 = qd + half * a2
        u3 = _torque(law, tm, q3, qd3) if continuous else u
        a3 = aba(model, data, q3, qd3, u3 if push is None else u3 + push(tm))
        # stage 4
        reach = q2 + half_qd  # q + h qd
        q4 = reach + hh2 * a2
        qd4 = qd + h * a3
        te = t + h
        u4 = _torque(law, te, q4, qd4) if continuous else u
        a4 = aba(model, data, q4, qd4, u4 if push is None else u4 + push(te))
        a23 = a2 + a3
        a123 = a1 + a23
        q = reach + hh6 * a123
        qd = qd + h6 * (a123 + a23 + a4)
        Q.append(q)
        QD.append(qd)
        total = sum(q.tolist()) + sum(qd.tolist())
        if total - total != 0.0 or (radial and _left_model(q, radial)):
            x_before = np.concatenate([Q[k], QD[k]])
            _stop(arm, x_before, t, np.concatenate([q, qd]), radial)
    t_end = steps * h
    TAU.append(_torque(law, t_end, q, qd) if continuous or steps % period == 0 else u)
    QDD.append(aba(model, data, q, qd, TAU[-1] if push is None else TAU[-1] + push(t_end)))
    X = np.hstack([np.array(Q), np.array(QD)])
    return np.arange(steps + 1) * h, X, np.array(QDD), np.array(TAU)


def _adaptive(
    arm: Manipulator,
    q0: Array,
    qd0: Array,
    steps: int,
    dt: float,
    law: Controller,
    hold: int | None,
    push: Disturbance | None,
    method: str,
    rtol: float,
    atol: float,
) -> tuple[Any, Any, Any, Any]:
    from scipy.integrate import solve_ivp

    n = arm.n
    _first_torque(law, q0, qd0, n)
    grid = np.arange(steps + 1) * dt
    radial = _radial_joints(arm)
    held: list[Array] = []  # the sampled torque of each control interval

    def rhs(t: float, x: Array) -> Array:
        q, qd = np.ascontiguousarray(x[:n]), np.ascontiguousarray(x[n:])
        u = held[-1] if hold else _torque(law, t, q, qd)
        qdd = arm._acceleration(q, qd, u if push is None else u + push(t))
        return np.concatenate([qd, qdd])

    # continuous control: one solve; sampled control: one solve per control interval
    edges = [*range(0, steps, hold), steps] if hold else [0, steps]
    x = np.concatenate([q0, qd0])
    pieces = [x[None, :]]
    for start, stop in zip(edges[:-1], edges[1:]):
        if hold:
            held.append(_torque(law, grid[start], x[:n].copy(), x[n:].copy()))
        solution = solve_ivp(
            rhs,
            (grid[start], grid[stop]),
            x,
            method=method,
            t_eval=grid[start : stop + 1],
            rtol=rtol,
            atol=atol,
        )
        states = solution.y.T
        ok = np.isfinite(states).all(axis=1)
        if radial:
            ok &= (states[:, radial] > 0.0).all(axis=1)
        if not solution.success or len(states) != stop - start + 1 or not ok.all():
            bad = int(np.argmin(ok)) if not ok.all() else len(states) - 1
            last = max(bad - 1, 0)
            _stop(arm, states[last], grid[start + last], states[bad], radial)
        pieces.append(states[1:])
        x = states[-1]
    X = np.vstack(pieces)
    TAU = np.empty((steps + 1, n))
    QDD = np.empty((steps + 1, n))
    for k, tk in enumerate(grid):
        q, qd = X[k, :n].copy(), X[k, n:].copy()
        if hold and not (k == steps and steps % hold == 0):
            TAU[k] = held[min(k // hold, len(held) - 1)]
        else:
            TAU[k] = _torque(law, tk, q, qd)
        QDD[k] = arm._acceleration(q, qd, TAU[k] if push is None else TAU[k] + push(tk))
    return grid, X, QDD, TAU


# --- pieces ------------------------------------------------------------------------------------


def _hold_steps(control_dt: float | None, dt: float) -> int | None:
    """Integrator steps per control sample, None for continuous control."""
    if control_dt is None:
        return None
    period = check_time(control_dt, "control_dt")
    ratio = period / dt
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > 1e-6 * ratio:
        raise InputError(
            f"control_dt = {period:g} s must be a whole multiple of the step dt = {dt:g} s",
            argument="control_dt",
            expected=f"k * {dt:g} s",
            got=f"{period:g} s",
        )
    return steps


def _zero_law(n: int) -> Controller:
    zero = np.zeros(n)
    return lambda t, q, qd: zero


def _checked_law(arm: Manipulator, controller: Controller | None) -> Controller:
    """The control law; its torque shape is checked at its first call (:func:`_first_torque`)."""
    if controller is None:
        return _zero_law(arm.n)
    if not callable(controller):
        raise InputError(
            f"controller must be a callable (t, q, qd) -> tau, got {type(controller).__name__}",
            argument="controller",
            expected="callable",
            got=type(controller).__name__,
        )
    return controller


def _first_torque(law: Controller, q0: Array, qd0: Array, n: int) -> Array:
    tau = _torque(law, 0.0, q0.copy(), qd0.copy())
    if tau.shape != (n,) or not np.isfinite(tau).all():
        raise InputError(
            f"controller(0, q0, qd0) returned shape {tau.shape}"
            f"{'' if tau.shape != (n,) else ' with NaN or infinity'}; expected a finite "
            f"torque of shape ({n},)",
            argument="controller",
            expected=f"shape ({n},)",
            got=f"shape {tau.shape}",
        )
    return tau


def _checked_disturbance(arm: Manipulator, disturbance: Disturbance | None):
    if disturbance is None:
        return None
    tau_d = np.asarray(disturbance(0.0), dtype=float) if callable(disturbance) else None
    if tau_d is None or tau_d.shape != (arm.n,) or not np.isfinite(tau_d).all():
        raise InputError(
            f"disturbance must be a callable t -> tau_d of shape ({arm.n},)",
            argument="disturbance",
            expected=f"t -> shape ({arm.n},)",
            got=type(disturbance).__name__ if tau_d is None else f"shape {tau_d.shape}",
        )

    def push(t: float) -> Any:
        return np.asarray(disturbance(t), dtype=float)

    return push


def _torque(law: Controller, t: float, q: Array, qd: Array) -> Any:
    tau = law(t, q, qd)
    if tau.__class__ is not np.ndarray or tau.dtype != np.float64:
        tau = np.asarray(tau, dtype=float)
    return tau


def _fast_aba(arm: Manipulator) -> tuple[Callable[..., Any], Any, Any]:
    """(aba, model, data) computing FD as ``aba(model, data, q, qd, tau)`` for the
    integrator's own states: Pinocchio's ABA itself where nothing (friction, continuous
    joints) needs adding, else the arm's unchecked ``_acceleration``."""
    if arm._identity_map and not (arm._has_damping or arm._has_coulomb):
        return pin.aba, arm.model, arm._data
    return (lambda model, data, q, qd, tau: arm._acceleration(q, qd, tau)), None, None


def _radial_joints(arm: Manipulator) -> list[int]:
    """Prismatic joints whose whole range lies above zero: radii, where the model ends at 0."""
    lower, _ = arm.position_limits
    return [i for i, kind in enumerate(arm.joint_types) if kind == "prismatic" and lower[i] > 0]


def _left_model(x: Array, radial: list[int]) -> bool:
    return any(x[i] <= 0.0 for i in radial)


def _stop(arm: Manipulator, x_before: Array, t: float, x_after: Array, radial: list[int]) -> None:
    """Raise the SimulationError for a step from x_before (at time t) that went wrong."""
    n = arm.n
    q, qd = np.array(x_before[:n]), np.array(x_before[n:])
    left = [arm.joint_names[i] for i in radial if not x_after[i] > 0.0]
    if not np.isfinite(arm._acceleration(q, qd, np.zeros(n))).all():
        reason = "M(q) is singular"
    elif left:
        reason = f"{', '.join(left)} reached 0, where the model ends (a radius must stay > 0)"
    else:
        reason = "the state diverged (NaN, infinity, or a step the integrator could not take)"
    raise SimulationError(
        f"simulation of {arm.name} stopped at t = {t:.6g} s: {reason}; "
        f"q = {np.array2string(q, precision=4)}, qd = {np.array2string(qd, precision=4)}",
        t=t,
        q=q,
        qd=qd,
    )


def _energies(arm: Manipulator, q: Array, qd: Array) -> Array:
    """T + P at every sample, shape (N,), [J]."""
    model, data, energy = arm.model, arm._data, pin.computeMechanicalEnergy
    to_config = (lambda x: x) if arm._identity_map else arm.to_pinocchio
    return np.array([energy(model, data, to_config(a), b) for a, b in zip(q, qd)])


def _progress(steps: int, show: bool, name: str) -> Iterator[int] | range:
    if not show:
        return range(steps)
    from tqdm import tqdm

    return iter(
        tqdm(
            range(steps),
            desc=f"simulate {name}",
            unit="step",
            leave=False,
            disable=None,
            miniters=max(1, steps // 100),
        )
    )
