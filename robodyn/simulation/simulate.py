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

from robodyn.actuators.plant import Plant
from robodyn.checks import as_float_array, check_arm, check_time, checked_vector, vector_check
from robodyn.errors import InputError, SimulationError
from robodyn.simulation import integrators
from robodyn.simulation.integrators import Law
from robodyn.simulation.record import Trajectory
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
) -> Trajectory:
    """Simulate ``arm`` (or an actuated plant) from (q0, qd0) for ``duration`` seconds.

    Args:
        arm: the arm, or a plant from ``rd.actuated`` (then the controller returns the
            actuator inputs: volts, valve openings, torques for bare joints).
        q0, qd0: initial joint positions and velocities, shape (n,).
        duration: simulated time, [s], > 0.
        dt: step of RK4 and spacing of the samples, [s]; the step used is
            duration / ceil(duration / dt) <= dt.
        controller: ``controller(t, q, qd) -> tau`` (shape (n,)); None applies no torque. q and
            qd are read-only arrays; its output is checked at every call.
        control_dt: None: the control law is evaluated at every integrator stage; a number:
            it is sampled every control_dt seconds (a whole multiple of the step) and held.
        method: "rk4" (fixed step) or a ``scipy.integrate.solve_ivp`` method.
        disturbance: ``tau_d(t) -> (n,)`` added to the controller's torque.
        progress: show a progress bar (tqdm) on stderr.
        rtol, atol: tolerances of the adaptive methods, > 0.
        actuator_state0: a plant's initial actuator states, shape (k,) (default zeros).
            Stiff electrics (an L / R near the step) need dt well below L / R with RK4 (dt <=
            L / R is stable, L / (5 R) accurate) or ``method="Radau"``; a diverging run stops
            with a SimulationError saying so.

    Raises:
        InputError: a bad argument (shapes, times, method, tolerances).
        SimulationError: M(q) singular, the state diverged or left the model, or the controller
            returned a bad torque; names the time.
    """
    check_arm(arm, "simulate", plants=True)
    q0 = arm.joints.vector(q0, "q0")
    qd0 = arm.joints.vector(qd0, "qd0")
    plant = arm if isinstance(arm, Plant) else None
    if plant is None and actuator_state0 is not None:
        raise InputError(
            "actuator_state0 is for actuated plants (rd.actuated); this is a bare arm",
            argument="actuator_state0",
            expected="None",
            got=type(actuator_state0).__name__,
        )
    duration = check_time(duration, "duration")
    dt = check_time(dt, "dt")
    method = integrators.check_method(method)
    rtol, atol = integrators.check_tolerances(rtol, atol)
    steps = step_count(duration, dt)
    dt = duration / steps
    hold = hold_steps(control_dt, dt)
    push = checked_disturbance(arm.n, disturbance)
    system: ArmSystem | PlantSystem
    if not isinstance(arm, Plant):
        system, z0 = ArmSystem(arm, push), np.zeros(0)
    else:
        system = PlantSystem(arm, push)
        z0 = np.zeros(arm.k) if actuator_state0 is None else _state0(arm, actuator_state0)
    law = controller_law(controller, arm.n, system.name, wants_state=plant is not None)
    x0 = np.concatenate([q0, qd0, z0])
    if method == "rk4":
        t, X, U, XD = integrators.rk4(system, x0, steps, dt, law, hold, progress)
    else:
        t, X, U, XD = integrators.adaptive(system, x0, steps, dt, law, hold, method, rtol, atol)
    n = arm.n
    Q, QD, Z = X[:, :n].copy(), X[:, n : 2 * n].copy(), X[:, 2 * n :].copy()
    tau = U if plant is None else plant.joint_torques_of(QD, Z, U)
    return Trajectory(
        t,
        Q,
        QD,
        XD[:, n : 2 * n].copy(),
        tau,
        system.energy(X),
        arm.name,
        list(arm.joint_names),
        u=U,
        actuator_state=Z,
        actuator_state_names=[] if plant is None else list(plant.actuator_state_names),
    )


def _state0(plant: Plant, value: ArrayLike) -> Array:
    z = as_float_array(value, "actuator_state0")
    if z.shape != (plant.k,) or not np.isfinite(z).all():
        raise InputError(
            f"actuator_state0 must be a finite vector of shape ({plant.k},): "
            f"{', '.join(plant.actuator_state_names) or 'the plant has no actuator states'}",
            argument="actuator_state0",
            expected=f"shape ({plant.k},)",
            got=f"shape {z.shape}",
        )
    return z


def step_count(duration: float, dt: float) -> int:
    """Steps of at most dt [s] covering duration [s].

    Raises:
        InputError: more than MAX_STEPS steps.
    """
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


def hold_steps(control_dt: float | None, dt: float) -> int | None:
    """Integrator steps per control sample, None for continuous control.

    Raises:
        InputError: control_dt is not a whole multiple of dt.
    """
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


def controller_law(
    controller: Controller | None, m: int, name: str, wants_state: bool = False
) -> Law:
    """The input law ``law(t, x) -> u`` of ``controller(t, q, qd) -> u`` (shape (m,)), with
    q = x[:n] and qd = x[n:2n] read-only views; every output is checked (a float64 array of
    shape (m,) passes in ~0.2 us), and a bad one raises SimulationError naming the time."""
    if controller is None:
        zero = np.zeros(m)
        zero.flags.writeable = False
        return lambda t, x: zero
    if not callable(controller):
        raise InputError(
            f"controller must be a callable (t, q, qd) -> tau, got {type(controller).__name__}",
            argument="controller",
            expected="callable",
            got=type(controller).__name__,
        )
    n = m
    output = vector_check(m, lambda u, name: checked_vector(u, name, m))

    with_state = wants_state and bool(getattr(controller, "needs_actuator_state", False))

    def law(t: float, x: Array) -> Array:
        if with_state:  # a controller of actuator states (a current loop) gets them too
            u = controller(t, x[:n], x[n : 2 * n], x[2 * n :])  # type: ignore[call-arg]
        else:
            u = controller(t, x[:n], x[n : 2 * n])
        try:
            return output(u, "controller output")
        except InputError as err:
            got = "None" if u is None else err.got
            raise SimulationError(
                f"simulation of {name} stopped at t = {t:.6g} s: the controller returned "
                f"{got}; expected finite torques of shape ({m},)",
                t=t,
                q=np.array(x[:n]),
                qd=np.array(x[n : 2 * n]),
            ) from err

    return law


def checked_disturbance(n: int, disturbance: Disturbance | None) -> Disturbance | None:
    """``disturbance`` with its output made float64 and checked at every call.

    Raises:
        InputError: not a callable, or tau_d(0) is not a finite vector of shape (n,).
    """
    if disturbance is None:
        return None
    if not callable(disturbance):
        raise InputError(
            f"disturbance must be a callable t -> tau_d of shape ({n},), got "
            f"{type(disturbance).__name__}",
            argument="disturbance",
            expected=f"t -> shape ({n},)",
            got=type(disturbance).__name__,
        )

    def push(t: float) -> Array:
        tau_d = as_float_array(disturbance(t), "disturbance")
        if tau_d.shape != (n,) or not np.isfinite(tau_d).all():
            raise InputError(
                f"disturbance({t:g}) returned shape {tau_d.shape}; expected finite torques "
                f"of shape ({n},)",
                argument="disturbance",
                expected=f"t -> finite, shape ({n},)",
                got=f"shape {tau_d.shape}",
            )
        return tau_d

    push(0.0)
    return push
