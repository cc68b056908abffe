"""Many runs at once: :func:`simulate_batch` and the :class:`BatchTrajectory` it returns.

B runs of one arm or plant step together through the one pipeline :func:`rd.simulate` runs
(:mod:`robodyn.simulation.run`: RK4 on states of shape (B, state_size), their forward dynamics
in one ``abaInParallel`` per stage). A controller is called per row (t, q, qd of shape (n,))
unless it declares ``takes_rows = True`` (robodyn's own laws do; a plain callable may carry the
attribute): then once per stage on stacked rows (t, Q, QD of shape (B, n)), returning (B, n).
Each row equals ``rd.simulate`` of that row. A run
that diverges (NaN or infinite state, singular M, a bad controller row, a radius reaching 0)
stops alone: its samples from then on repeat its last good state, and ``batch.failed`` says
when and why; the other runs go on.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import check_arm, refused
from robodyn.simulation.results import BatchTrajectory
from robodyn.simulation.run import run
from robodyn.simulation.system import Disturbance

if TYPE_CHECKING:
    from robodyn.actuators.plant import Plant
    from robodyn.limits import Limits
    from robodyn.manipulator import Manipulator


def simulate_batch(
    arm: Manipulator | Plant | Sequence[Manipulator | Plant],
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
    [s], RK4 with step dt [s], as :func:`rd.simulate` runs each row; or B runs of B arms of one
    structure (``[arm.with_payload(m) for m in masses]``: payloads, inertias, joint dynamics
    differing), row b of arm b.

    Args:
        arm: an arm, or a plant (``rd.actuated``).
        Q0, QD0: initial states, shape (B, n), B >= 1; QD0 of shape (n,) starts every run
            so, and so does Q0 with a list of arms (B = their number).
        duration, dt: as for :func:`rd.simulate`.
        controller: ``controller(t, q, qd) -> (n,)`` called per row, or with ``takes_rows
            = True`` ``controller(t, Q, QD) -> (B, n)`` on stacked rows (None: no input), or an
            :class:`rd.control.Controller` (its state (B, c)); evaluated at every stage or
            sampled every control_dt seconds (or its own ``period``).
        actuator_state0: a plant's initial actuator states, (k,) for every run or (B, k).
        disturbance: ``tau_d(t) -> (n,) or (B, n)`` added to the joint torques.
        limits: :class:`rd.Limits` for every run, as for :func:`rd.simulate` (torques clipped,
            joints stopped; ``batch.tau_command``, ``batch.limit_torque``). Each run's impacts
            are resolved alone, so each row equals its single run.
        sensor: :class:`rd.Sensor` for every run (sampled control), with independent noise
            per run; what each saw in ``batch.q_measured``.

    Raises:
        InputError: bad arguments (shapes, times, B = 0, a batch too large to record, a
            controller that is no callable or returns the wrong shape at t = 0, limits not an
            rd.Limits or a run starting beyond a stop, a sensor not an rd.Sensor or on
            continuous control).
    """
    model, variants = _models(arm)
    if variants is not None and _ndim(Q0) == 1:  # one start for every arm of the list
        Q0 = np.tile(model.joints.vector(Q0, "Q0"), (len(variants), 1))
    Q = model.joints.rows(Q0, "Q0")
    if _ndim(QD0) == 1:  # one start velocity for every run
        QD0 = np.tile(model.joints.vector(QD0, "QD0"), (len(Q), 1))
    QD = model.joints.rows(QD0, "QD0", len(Q))
    if variants is not None and len(Q) != len(variants):
        raise refused(
            "Q0",
            f"shape ({len(variants)}, {model.n}): one row per arm",
            f"{len(Q)} rows",
            f"Q0 has {len(Q)} rows for {len(variants)} arms; a batch of arms takes one row per arm",
        )
    if len(Q) == 0:
        raise refused(
            "Q0",
            "shape (B, n), B >= 1",
            "shape (0, n)",
            "Q0 holds no run; a batch needs at least one row (B >= 1)",
        )
    batch = run(
        model,
        Q,
        QD,
        duration,
        dt,
        controller,
        control_dt,
        batch=True,
        disturbance=disturbance,
        actuator_state0=actuator_state0,
        limits=limits,
        sensor=sensor,
        variants=variants,
    )
    assert isinstance(batch, BatchTrajectory)
    return batch


def _ndim(value: Any) -> int:
    """``value``'s number of dimensions, or -1 when it is no array (ragged lists, say: the
    joint space's checks refuse it clearly)."""
    try:
        return int(np.ndim(value))
    except (ValueError, TypeError):
        return -1


def _models(given: Any) -> tuple[Any, list[Any] | None]:
    """(the model, the models of the rows or None) of simulate_batch's ``arm``: one arm or plant,
    or a list of arms (or plants) of one structure.

    Raises:
        InputError: not an arm, an empty list, or arms of different structures (joints, joint
            types, actuator states, inputs).
    """
    if not isinstance(given, (list, tuple)):
        check_arm(given, "simulate_batch", plants=True)
        return given, None
    if not given:
        raise refused("arm", "an arm or a list of B >= 1 arms", "an empty list")
    for model in given:
        check_arm(model, "simulate_batch", plants=True)
    first = given[0]
    for b, model in enumerate(given):
        if _structure(model) != _structure(first):
            raise refused(
                "arm",
                "arms of one structure (variants of one arm)",
                f"arm {b} ({model.name}: {', '.join(model.joint_names)})",
                f"the arms of a batch must share one structure (joints, their types, actuator "
                f"states, inputs): arm {b} ({model!r}) differs from arm 0 ({first!r})",
            )
    return first, list(given)


def _structure(model: Any) -> tuple[Any, ...]:
    drive = model.drive()
    return (
        tuple(model.joint_names),
        tuple(model.joint_types),
        tuple(model.radius_joints),
        drive.actuated,
        tuple(drive.state_names),
        tuple(drive.input_names),
    )
