"""Simulation of an arm under control: :func:`simulate`.

The state x = [q; qd] follows xdot = [qd; FD(q, qd, tau + tau_d)], with the arm's friction in
FD (:class:`~robodyn.simulation.system.ArmSystem`). The default integrator is fixed-step RK4;
any method of scipy's ``solve_ivp`` ("RK45", "DOP853", "Radau", ...) is available for adaptive
steps. With ``control_dt=None`` the control law is part of the continuous dynamics (evaluated at
every integrator stage, as the book's simulations do); with a number it is sampled every
``control_dt`` seconds and held (a digital controller). A singular M(q), a diverging state, a
radius joint reaching 0, or a controller returning a bad torque stops the simulation with a
:class:`~robodyn.errors.SimulationError` naming the time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.actuators.plant import Plant, plant_kernels
from robodyn.checks import MAX_INPUT, as_float_array, check_arm, check_callable, check_time
from robodyn.errors import InputError
from robodyn.limits import Limits
from robodyn.simulation import integrators
from robodyn.simulation.closed_loop import (
    Loop,
    close_loop,
    controller_period,
    sensed,
    started,
)
from robodyn.simulation.record import Trajectory
from robodyn.simulation.stops import Limited, Stops
from robodyn.simulation.system import ArmSystem, Disturbance, PlantSystem

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]
Controller = Callable[[float, Any, Any], Any]  # (t, q, qd) -> tau, shape (n,)
#: Most steps of one run (10^4 s at 1 kHz; the trajectory keeps every step).
MAX_STEPS = 10_000_000


def simulate(
    arm: Manipulator | Plant,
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
    actuator_state0: ArrayLike | None = None,
    limits: Limits | None = None,
    sensor: Any = None,
) -> Trajectory:
    """Simulate ``arm`` (or an actuated plant) from (q0, qd0) for ``duration`` seconds.

    Args:
        arm: the arm, or a plant from ``rd.actuated`` (then the controller returns the
            actuator inputs: volts, valve openings, torques for bare joints).
        q0, qd0: initial joint positions and velocities, shape (n,).
        duration: simulated time, [s], > 0.
        dt: step of RK4 and spacing of the samples, [s]; the step used is
            duration / ceil(duration / dt) <= dt.
        controller: ``controller(t, q, qd) -> tau`` (shape (n,)), or an
            :class:`rd.control.Controller` with memory (its state z integrated with the plant at
            every stage, or updated at its sample times; recorded in
            ``traj.controller_state``); None applies no torque. q and qd are read-only arrays;
            every output is checked at every call.
        control_dt: None: the control law is evaluated at every integrator stage; a number:
            it is sampled every control_dt seconds (a whole multiple of the step) and held.
            A controller's own ``period`` does the same (both given: they must agree).
        method: "rk4" (fixed step) or a ``scipy.integrate.solve_ivp`` method.
        disturbance: ``tau_d(t) -> (n,)`` added to the controller's torque.
        progress: show a progress bar (tqdm) on stderr.
        rtol, atol: tolerances of the adaptive methods, > 0.
        actuator_state0: a plant's initial actuator states, shape (k,) (default zeros).
            Stiff electrics (an L / R near the step) need dt well below L / R with RK4 (dt <=
            L / R is stable, L / (5 R) accurate) or ``method="Radau"``; a diverging run stops
            with a SimulationError saying so.
        limits: :class:`rd.Limits`: the applied torque clipped to +-effort (``traj.tau``, the
            command in ``traj.tau_command``), joints stopped at their position limits (impacts
            located inside the step, an impulse through M(q) with the restitution, resting
            there while pushed in: the reaction in ``traj.limit_torque``). None: no limits.
        sensor: :class:`rd.Sensor`: what a sampled controller sees (quantized, noisy, delayed
            q; qd from differences), recorded in ``traj.q_measured``. None: the true state.

    Raises:
        InputError: a bad argument (shapes, times, method, tolerances, a period that is not a
            whole multiple of the step, a controller of actuator states on a bare arm).
        SimulationError: M(q) singular, the state diverged or left the model, or the controller
            returned a bad torque; names the time.
    """
    check_arm(arm, "simulate", plants=True)
    q0 = arm.joints.vector(q0, "q0")
    qd0 = arm.joints.vector(qd0, "qd0")
    duration = check_time(duration, "duration")
    dt = check_time(dt, "dt")
    method = integrators.check_method(method)
    rtol, atol = integrators.check_tolerances(rtol, atol)
    steps = step_count(duration, dt)
    dt = duration / steps
    hold = hold_steps(controller_period(controller, control_dt, dt), dt, steps)
    system, z0 = plant_system(arm, checked_disturbance(arm.n, disturbance), actuator_state0)
    limited, stops = limited_system(system, limits, dt)
    x0 = np.concatenate([q0, qd0, z0])
    if stops is not None:
        stops.check_start(x0)
    loop = started(close_loop(limited or system, controller, x0, hold), stops)
    loop, reading = sensed(loop, sensor, dt, steps)
    if method == "rk4":
        t, X, U, XD = integrators.rk4(
            loop.system, loop.x0, steps, dt, loop.law, hold, progress, loop.update, events=stops
        )
    else:
        t, X, U, XD = integrators.adaptive(
            loop.system, loop.x0, steps, dt, loop.law, hold, method, rtol, atol, loop.update, stops
        )
    traj = record(arm, system, loop, t, X, U, XD, limited, stops)
    if reading is not None:
        traj.q_measured = reading.measured(np.arange(len(t)) // (hold or 1))
    return traj


def limited_system(
    system: Any, limits: Limits | None, dt: float, rows: int | None = None
) -> tuple[Limited | None, Stops | None]:
    """The system with ``limits`` applied and the stops' event handler (None where there is
    nothing to apply).

    Raises:
        InputError: limits is not an rd.Limits, or does not fit the arm (see Limits.check).
    """
    if limits is None:
        return None, None
    if not isinstance(limits, Limits):
        raise InputError(
            f"limits must be an rd.Limits (or None), got {type(limits).__name__}",
            argument="limits",
            expected="rd.Limits(lower, upper, effort, restitution) or rd.Limits.from_arm(arm)",
            got=type(limits).__name__,
        )
    limited = Limited(system, limits, rows)
    return limited, Stops(limited, dt) if limited.stops else None


def plant_system(
    arm: Manipulator | Plant, push: Disturbance | None, actuator_state0: ArrayLike | None
) -> tuple[ArmSystem | PlantSystem, Array]:
    """The system of an arm or a plant, and the plant's initial actuator states (k,).

    Raises:
        InputError: actuator states for a bare arm, or of the wrong shape.
    """
    if not isinstance(arm, Plant):
        if actuator_state0 is not None:
            raise InputError(
                "actuator_state0 is for actuated plants (rd.actuated); this is a bare arm",
                argument="actuator_state0",
                expected="None",
                got=type(actuator_state0).__name__,
            )
        return ArmSystem(arm, push), np.zeros(0)
    if actuator_state0 is None:
        return PlantSystem(arm, push), np.zeros(arm.k)
    z0 = checked_actuator_state0(arm, actuator_state0)
    return PlantSystem(arm, push), z0


def record(
    arm: Manipulator | Plant,
    system: ArmSystem | PlantSystem,
    loop: Loop,
    t: Array,
    X: Array,
    U: Array,
    XD: Array,
    limited: Limited | None = None,
    stops: Stops | None = None,
) -> Trajectory:
    """The Trajectory of a run's samples: times (N,), states (N, 2n + k + c), the law's
    outputs (N, m + c) and the state derivatives (N, 2n + k + c)."""
    n, S, m = arm.n, system.state_size, loop.m
    Q, QD, Z = X[:, :n].copy(), X[:, n : 2 * n].copy(), X[:, 2 * n : S].copy()
    command = U[:, :m].copy() if U.shape[1] != m else U
    inputs = command if limited is None else limited.applied(command)
    plant = arm if isinstance(arm, Plant) else None
    tau = inputs if plant is None else plant_kernels(plant).joint_torques_of(QD, Z, inputs)
    extra: dict[str, Array] = {}
    if limited is not None:
        extra["tau_command"] = command if plant is None else tau
        extra["limit_torque"] = np.zeros_like(tau)
    if stops is not None and limited is not None:
        sides = stops.sides(len(t))
        for k in np.flatnonzero(sides.any(axis=1)):
            extra["limit_torque"][k] = limited.reaction(t[k], X[k, :S], command[k], sides[k])
    return Trajectory(
        t,
        Q,
        QD,
        XD[:, n : 2 * n].copy(),
        tau,
        system.energy(X[:, :S]),
        arm.name,
        list(arm.joint_names),
        u=inputs,
        actuator_state=Z,
        actuator_state_names=[] if plant is None else list(plant.actuator_state_names),
        controller_state=X[:, S:].copy(),
        controller_state_names=loop.state_names,
        **extra,
    )


def checked_actuator_state0(plant: Plant, value: ArrayLike, runs: int | None = None) -> Array:
    """A plant's initial actuator states: (k,), or with ``runs`` = B (k,) for every run or
    (B, k); finite, of magnitude <= MAX_INPUT.

    Raises:
        InputError: anything else, saying what came.
    """
    k = plant.k
    z = as_float_array(value, "actuator_state0")
    shapes = [(k,)] if runs is None else [(k,), (runs, k)]
    valid = " or ".join(map(str, shapes))
    names = ", ".join(plant.actuator_state_names) or "the plant has no actuator states"
    if z.shape not in shapes or not (np.abs(z) <= MAX_INPUT).all():
        got = f"shape {z.shape}" if z.shape not in shapes else "NaN, infinity or |z| > 1e50"
        raise InputError(
            f"actuator_state0 must be finite (magnitude <= {MAX_INPUT:g}), of shape {valid} "
            f"({names}); got {got}",
            argument="actuator_state0",
            expected=f"shape {valid}",
            got=got,
        )
    return z if runs is None or z.ndim == 2 else np.tile(z, (runs, 1))


def step_count(duration: float, dt: float) -> int:
    """Steps of at most dt [s] covering duration [s].

    Raises:
        InputError: more than MAX_STEPS steps, or a step longer than the duration.
    """
    if dt > duration:
        raise InputError(
            f"dt = {dt:g} s is longer than the duration {duration:g} s: a run takes at least one "
            "full step; give dt <= duration",
            argument="dt",
            expected=f"dt <= {duration:g} s",
            got=f"{dt:g} s",
        )
    ratio = duration / dt
    if not ratio <= MAX_STEPS:
        raise InputError(
            f"duration / dt = {ratio:.3g} steps; one run takes at most {MAX_STEPS:.0e}: "
            "use a larger dt or a shorter duration",
            argument="dt",
            expected=f"duration / dt <= {MAX_STEPS:.0e}",
            got=f"{ratio:.3g}",
        )
    return max(1, math.ceil(ratio - 1e-9))


def hold_steps(control_dt: float | None, dt: float, steps: int) -> int | None:
    """Integrator steps per control sample, None for continuous control (the run has
    ``steps`` steps of dt [s]).

    Raises:
        InputError: control_dt is not a whole multiple of dt, or longer than the run (the
            control would be sampled once, at t = 0, and held: open loop).
    """
    if control_dt is None:
        return None
    period = check_time(control_dt, "control_dt")
    if period > steps * dt * (1 + 1e-9):
        raise InputError(
            f"the control period {period:g} s is longer than the run ({steps * dt:g} s): the "
            "control would be sampled once and held; give a period <= the duration",
            argument="control_dt",
            expected=f"<= {steps * dt:g} s",
            got=f"{period:g} s",
        )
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


def checked_disturbance(
    n: int, disturbance: Disturbance | None, runs: int | None = None
) -> Disturbance | None:
    """``disturbance`` with its output made float64 and checked at every call: finite torques
    of shape (n,), or with ``runs`` = B (a batch) also (B, n), one row per run.

    Raises:
        InputError: not a callable of one argument t, or tau_d(0) is not finite torques of
            those shapes (the message shows what came).
    """
    if disturbance is None:
        return None
    shapes = [(n,)] if runs is None else [(n,), (runs, n)]
    valid = " or ".join(
        f"({', '.join(map(str, shape))},)" if len(shape) == 1 else str(shape) for shape in shapes
    )
    check_callable(disturbance, "disturbance", f"t -> tau_d of shape {valid}", 1)

    def push(t: float) -> Array:
        tau_d = as_float_array(disturbance(t), "disturbance")
        if tau_d.shape not in shapes or not np.isfinite(tau_d).all():
            got = f"shape {tau_d.shape}" if tau_d.shape not in shapes else "NaN or infinity"
            raise InputError(
                f"disturbance({t:g}) returned {got} ({np.array2string(tau_d, precision=4)!s:.60});"
                f" expected finite torques of shape {valid}",
                argument="disturbance",
                expected=f"t -> finite, shape {valid}",
                got=got,
            )
        return tau_d

    push(0.0)
    return push
