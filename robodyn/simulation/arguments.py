"""The checks of a run's arguments that :func:`rd.simulate` and :func:`rd.simulate_batch`
share: steps, control periods, disturbances, initial actuator states, limits."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import MAX_INPUT, as_float_array, check_callable, check_time, refused
from robodyn.simulation.system import Disturbance

Array = NDArray[np.float64]
#: Most steps of one run (10^4 s at 1 kHz; the trajectory keeps every step).
MAX_STEPS = 10_000_000
#: Most values a run or batch may record (B runs x N samples x its columns): 4 GB of float64.
MAX_RECORDED_VALUES = 500_000_000


def actuator_states(drive: Any, value: ArrayLike | None, runs: int, batch: bool) -> Array:
    """The model's initial actuator states of every run, (B, k): zeros for None; given, (k,)
    (a batch: (k,) for every run, or (B, k)), finite, of magnitude <= MAX_INPUT.

    Raises:
        InputError: states for a bare arm, or anything else, saying what came.
    """
    k = drive.k
    if value is None:
        return np.zeros((runs, k))
    if not drive.actuated:
        raise refused(
            "actuator_state0",
            "None",
            type(value).__name__,
            "actuator_state0 is for actuated plants (rd.actuated); this is a bare arm",
        )
    z = as_float_array(value, "actuator_state0")
    shapes = [(k,), (runs, k)] if batch else [(k,)]
    valid = " or ".join(map(str, shapes))
    names = ", ".join(drive.state_names) or "the plant has no actuator states"
    if z.shape not in shapes or not (np.abs(z) <= MAX_INPUT).all():
        got = f"shape {z.shape}" if z.shape not in shapes else "NaN, infinity or |z| > 1e50"
        raise refused(
            "actuator_state0",
            f"shape {valid}",
            got,
            f"actuator_state0 must be finite (magnitude <= {MAX_INPUT:g}), of shape {valid} "
            f"({names}); got {got}",
        )
    return z if z.ndim == 2 else np.tile(z, (runs, 1))


def step_count(duration: float, dt: float) -> int:
    """Steps of at most dt [s] covering duration [s].

    Raises:
        InputError: more than MAX_STEPS steps, or a step longer than the duration.
    """
    if dt > duration:
        raise refused(
            "dt",
            f"dt <= {duration:g} s",
            f"{dt:g} s",
            f"dt = {dt:g} s is longer than the duration {duration:g} s: a run takes at least one "
            "full step; give dt <= duration",
        )
    ratio = duration / dt
    if not ratio <= MAX_STEPS:
        raise refused(
            "dt",
            f"duration / dt <= {MAX_STEPS:.0e}",
            f"{ratio:.3g}",
            f"duration / dt = {ratio:.3g} steps; one run takes at most {MAX_STEPS:.0e}: "
            "use a larger dt or a shorter duration",
        )
    return max(1, math.ceil(ratio - 1e-9))


def hold_steps(
    control_dt: float | None, dt: float, steps: int, name: str = "control_dt"
) -> int | None:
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
        raise refused(
            name,
            f"<= {steps * dt:g} s",
            f"{period:g} s",
            f"the control period {period:g} s is longer than the run ({steps * dt:g} s): the "
            "control would be sampled once and held; give a period <= the duration",
        )
    ratio = period / dt
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > 1e-6 * ratio:
        raise refused(
            name,
            f"k * {dt:g} s",
            f"{period:g} s",
            f"{name} = {period:g} s must be a whole multiple of the step dt = {dt:g} s",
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
            raise refused(
                "disturbance",
                f"t -> finite, shape {valid}",
                got,
                f"disturbance({t:g}) returned {got} ({np.array2string(tau_d, precision=4)!s:.60});"
                f" expected finite torques of shape {valid}",
            )
        return tau_d

    push(0.0)
    return push
