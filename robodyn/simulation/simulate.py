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

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from robodyn.checks import check_arm, check_bool
from robodyn.limits import Limits
from robodyn.simulation import integrators
from robodyn.simulation.arguments import MAX_STEPS, step_count
from robodyn.simulation.results import Trajectory
from robodyn.simulation.run import run
from robodyn.simulation.system import Disturbance

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.manipulator import Manipulator

Controller = Callable[[float, Any, Any], Any]  # (t, q, qd) -> tau, shape (n,)
__all__ = ["MAX_STEPS", "simulate", "step_count"]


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
    compiled: bool = False,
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
        compiled: run the RK4 step loop as generated code (``rd.compile``'s expressions, the
            law inside; the compiled extra): the same Trajectory; for now a bare arm under no
            controller or rd.control.PD, PDGravity or ComputedTorque holding a set point,
            continuous, without limits, sensor or disturbance (anything else: a RobodynError
            naming what compiles).

    Raises:
        InputError: a bad argument (shapes, times, method, tolerances, a period that is not a
            whole multiple of the step, a controller of actuator states on a bare arm).
        SimulationError: M(q) singular, the state diverged or left the model, or the controller
            returned a bad torque; names the time.
    """
    check_arm(arm, "simulate", plants=True)
    q0 = arm.joints.vector(q0, "q0")
    qd0 = arm.joints.vector(qd0, "qd0")
    method = integrators.check_method(method)
    rtol, atol = integrators.check_tolerances(rtol, atol)
    traj = run(
        arm,
        q0[None, :],
        qd0[None, :],
        duration,
        dt,
        controller,
        control_dt,
        batch=False,
        method=method,
        disturbance=disturbance,
        progress=progress,
        rtol=rtol,
        atol=atol,
        actuator_state0=actuator_state0,
        limits=limits,
        sensor=sensor,
        compiled=check_bool(compiled, "compiled"),
    )
    assert isinstance(traj, Trajectory)
    return traj
