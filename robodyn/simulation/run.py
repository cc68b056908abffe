"""The one run pipeline behind :func:`rd.simulate` and :func:`rd.simulate_batch`.

check the arguments -> the model's drive and its one system (one run, or B rows) -> the limits
and stops -> the controller wired in (:func:`~robodyn.simulation.closed_loop.close_loop`) ->
the impacts at the start, the sensor -> integrate (RK4, or solve_ivp for one run) -> record
(:func:`~robodyn.simulation.record.record`). A single run is the batch of one, unwrapped: it
steps a state (state_size,) through the single-state derivative and raises where a batch
stops only the run concerned.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import check_instance, check_time, refused
from robodyn.control.base import controller_layout
from robodyn.control.stability import warn_unstable_gains
from robodyn.control.stiffness import warn_stiff_gains
from robodyn.limits import Limits, warn_speeding
from robodyn.simulation import integrators
from robodyn.simulation.arguments import (
    MAX_RECORDED_VALUES,
    actuator_states,
    checked_disturbance,
    hold_steps,
    step_count,
)
from robodyn.simulation.batch_rows import Runs
from robodyn.simulation.closed_loop import close_loop, controller_period, sensed, started
from robodyn.simulation.limited import Limited
from robodyn.simulation.record import Samples, record
from robodyn.simulation.results import BatchTrajectory, Trajectory
from robodyn.simulation.stops import Stops
from robodyn.simulation.system import Disturbance, DrivenSystem

Array = NDArray[np.float64]


def run(
    model: Any,
    Q0: Array,
    QD0: Array,
    duration: float,
    dt: float,
    controller: Any,
    control_dt: float | None,
    *,
    batch: bool,
    method: str = "rk4",
    disturbance: Disturbance | None = None,
    progress: bool = False,
    rtol: float = 1e-9,
    atol: float = 1e-9,
    actuator_state0: ArrayLike | None = None,
    limits: Limits | None = None,
    sensor: Any = None,
    variants: list[Any] | None = None,
    compiled: bool = False,
) -> Trajectory | BatchTrajectory:
    """Run ``model`` (an arm or a plant) from the checked rows Q0, QD0 (B, n) (one run: B = 1,
    ``batch=False``); the other arguments as :func:`rd.simulate` takes them; ``variants``: one
    model per row (of the structure of ``model``, checked by the caller), or None;
    ``compiled``: the step loop as generated code (robodyn.compiled.runs), what it takes."""
    drive = model.drive()
    drives = [variant.drive() for variant in variants] if variants is not None else None
    B, n = Q0.shape
    duration, dt = check_time(duration, "duration"), check_time(dt, "dt")
    steps = step_count(duration, dt)
    dt = duration / steps
    period = controller_period(controller, control_dt)
    own = control_dt is None and period is not None  # the controller's own period
    name = f"{type(controller).__name__}.period" if own else "control_dt"
    hold = hold_steps(period, dt, steps, name)
    push = checked_disturbance(n, disturbance, runs=B if batch else None)
    S0 = actuator_states(drive, actuator_state0, B, batch)
    _check_size(controller, B, steps, n, drive.k, limits, sensor, batch)
    system = DrivenSystem(drive, push, B if batch else None, drives)
    limited, stops = limited_system(system, limits, dt)
    names = [f"joint {j}" for j in range(n)]
    names = list(getattr(model, "joint_names", names))
    speeds = limits.velocities(n) if limits is not None else None  # refused here if too long
    x0 = np.hstack([Q0, QD0, S0])
    x0 = x0 if batch else x0[0]
    if stops is not None:
        stops.check_start(x0)
    runs = Runs(B) if batch else None
    loop = started(close_loop(limited or system, controller, x0, hold, runs), stops)
    loop, reading = sensed(loop, sensor, dt, steps, rows=B if batch else None)
    # the warnings once every refusal is behind (no warning for a run that is refused)
    warn_unstable_gains(model, controller, Q0, period, variants, sensor)
    warn_stiff_gains(model, controller, Q0, dt, method, period, variants)
    if compiled:
        _check_compiled(model, batch, method, hold, limits, sensor, disturbance)
        from robodyn.compiled.runs import compiled_run

        t, X, U, XD = compiled_run(model, controller, loop.x0, steps, dt, loop.system)
    elif method == "rk4":
        guard = runs.guard(system) if runs is not None else None
        t, X, U, XD = integrators.rk4(
            loop.system, loop.x0, steps, dt, loop.law, hold, progress, loop.update, guard, stops
        )
    else:
        t, X, U, XD = integrators.adaptive(
            loop.system, loop.x0, steps, dt, loop.law, hold, method, rtol, atol, loop.update, stops
        )
    measured = None
    if reading is not None and hold is not None:  # a sensor needs sampled control
        measured = reading.measured(np.arange(len(t)) // hold)
        measured = measured if batch else measured[None]

    def row_limited(b: int) -> Any:
        return limited if not batch else Limited(system.row(b), limits, None)  # type: ignore[arg-type]

    traj = record(
        system,
        drive,
        loop,
        Samples.of(t, X, U, XD, batch),
        limited,
        stops,
        failed=runs.failed if runs is not None else None,
        measured=measured,
        row_limited=row_limited,
    )
    if speeds is not None:
        warn_speeding(traj, limits, names, batch)
    return traj


def _check_compiled(
    model: Any, batch: bool, method: str, hold: Any, limits: Any, sensor: Any, push: Any
) -> None:
    """Refuse, for compiled=True, what the generated loop does not take yet.

    Raises:
        RobodynError: naming it and what compiles.
    """
    from robodyn.compiled.runs import refusal

    if getattr(model, "actuators", None) is not None:
        raise refusal("an actuated plant")
    for present, what in (
        (batch, "a batch (simulate_batch)"),
        (method != "rk4", f"method={method!r}"),
        (hold is not None, "sampled control (control_dt or a controller's period)"),
        (limits is not None, "limits"),
        (sensor is not None, "a sensor"),
        (push is not None, "a disturbance"),
    ):
        if present:
            raise refusal(what)


def limited_system(
    system: Any, limits: Limits | None, dt: float
) -> tuple[Limited | None, Stops | None]:
    """The system with ``limits`` applied and the stops' event handler (None where there is
    nothing to apply).

    Raises:
        InputError: limits is not an rd.Limits, or does not fit the arm (see Limits.check).
    """
    if limits is None:
        return None, None
    check_instance(limits, Limits, "limits", "an rd.Limits (or None)")
    limited = Limited(system, limits, system.rows)
    return limited, Stops(limited, dt) if limited.stops else None


def _check_size(
    controller: Any, B: int, steps: int, n: int, k: int, limits: Any, sensor: Any, batch: bool
) -> None:
    """Refuse a run or batch whose record would exceed MAX_RECORDED_VALUES, before it runs.

    Raises:
        InputError: B runs x N samples x the record's columns is too large.
    """
    c = controller_layout(controller).size if controller is not None else 0
    # q, qd, qdd, tau, u, limit_torque; with limits tau_command, with a sensor q_measured
    extra = int(limits is not None) + int(sensor is not None)
    width = (6 + extra) * n + k + 1 + c
    if B * (steps + 1) * width > MAX_RECORDED_VALUES:
        what, kind = (f"{B} runs x ", "batch") if batch else ("", "run")
        raise refused(
            "Q0" if batch else "duration",
            f"B * N * {width} <= {MAX_RECORDED_VALUES:.0e}",
            f"{B * (steps + 1) * width:.3g}",
            f"{what}{steps + 1} samples x {width} values exceed the {MAX_RECORDED_VALUES:.0e} "
            f"values a {kind} may record; split the batch, shorten the run, use a larger dt or "
            "a smaller controller state",
        )
