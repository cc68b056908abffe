"""The demonstration controllers of ``robodyn simulate --controller``."""

from __future__ import annotations

from typing import Any

import numpy as np

from robodyn.checks import check_arm, check_time, refused
from robodyn.control.adaptive import SlotineLi
from robodyn.control.base import Array, check_period
from robodyn.control.joint import PD, ComputedTorque, PDGravity
from robodyn.control.passivity import PassivityBased
from robodyn.control.robust import Robust
from robodyn.control.task import TaskSpaceComputedTorque
from robodyn.trajectory import Reference, quintic

#: The controllers of ``robodyn simulate --controller``.
CONTROLLERS = (
    "computed-torque",
    "pd-gravity",
    "pd",
    "task-space",
    "passivity",
    "slotine-li",
    "robust",
    "none",
)


def demo_controller(
    arm: Any, kind: str, q0: Array, q1: Array, duration: float, *, period: float | None = None
) -> tuple[Any, Reference | None, str]:
    """(controller, joint reference or None, description) of a demonstration run from q0 to q1
    (shape (n,)) over ``duration`` [s]: computed torque (Kp = 100, Kv = 20: critically damped
    at 10 rad/s) tracking a quintic that arrives at 3/4 of the duration; PD or PD plus gravity
    with gains 100 and 20 scaled by M(q0)'s diagonal (each joint's inertia), regulating to q1;
    task-space computed torque (the same gains) moving the tool along a straight-line quintic
    (a pose quintic with six axes) from its pose at q0 to its pose at q1; passivity-based,
    Slotine-Li or robust control (Lambda = 10 1/s, Kd = 20 M(q0)'s diagonal: s decays at about
    20 1/s; Slotine-Li's Gamma = 10, the robust bound rho = ||G(q1)|| with a boundary layer of
    0.1 rad/s) tracking the quintic; or no control. Every law uses the model ``arm``.
    ``period`` (None, or the run's control sample [s]) is given to the law with memory
    (Slotine-Li's estimate steps by it); the others are sampled by the run's control_dt.

    Raises:
        InputError: arm is no arm or plant, kind none of CONTROLLERS, q0 or q1 no finite
            vector of shape (n,), duration no time >= 1 ns, period neither None nor a time;
            each checked whatever the kind.
    """
    check_arm(arm, "demo_controller", plants=True)
    if not isinstance(kind, str) or kind not in CONTROLLERS:
        raise refused(
            "controller",
            " | ".join(CONTROLLERS),
            repr(kind)[:40],
            f"controller {kind!r:.40} is unknown; valid: {', '.join(CONTROLLERS)}",
        )
    q0, q1 = arm.joints.vector(q0, "q0"), arm.joints.vector(q1, "q1")
    duration = check_time(duration, "duration")
    period = check_period(period)
    if kind == "computed-torque":
        reference = quintic(q0, q1, 0.75 * duration)
        controller = ComputedTorque(arm, reference, Kp=100.0, Kv=20.0)
        return (
            controller,
            reference,
            f"computed torque tracking a quintic to q1 in {0.75 * duration:g} s",
        )
    if kind in ("passivity", "slotine-li", "robust"):
        reference = quintic(q0, q1, 0.75 * duration)
        Lambda, Kd = 10.0, 20.0 * np.diag(arm.M(q0))  # at the start, where the gain check looks
        law: Any
        if kind == "passivity":
            law, what = PassivityBased(arm, reference, Lambda, Kd), "passivity-based control"
        elif kind == "slotine-li":
            law = SlotineLi(arm, reference, Lambda, Kd, 10.0, period=period)
            what = "Slotine-Li adaptive control"
        else:
            rho = float(np.linalg.norm(arm.G(q1)))
            law = Robust(arm, reference, Lambda, Kd, rho, boundary_layer=0.1)
            what = "robust control"
        return law, reference, f"{what} tracking a quintic to q1 in {0.75 * duration:g} s"
    if kind in ("pd", "pd-gravity"):
        scale = np.diag(arm.M(q0))  # gains sized to each joint's inertia at the start
        if kind == "pd":
            return PD(100.0 * scale, 20.0 * scale, q1), None, "pd regulating to q1"
        return PDGravity(arm, 100.0 * scale, 20.0 * scale, q1), None, "pd-gravity regulating to q1"
    if kind == "task-space":
        from robodyn.trajectory import pose_quintic

        axes = arm.task_axes()
        T0, T1 = arm.frame_pose(q0), arm.frame_pose(q1)
        rows = ["x", "y", "z"]
        if all(a in rows for a in axes):
            index = [rows.index(a) for a in axes]
            task: Any = quintic(T0[index, 3], T1[index, 3], 0.75 * duration)
        else:
            task = pose_quintic(T0, T1, 0.75 * duration)
        # a plant: its mechanical part, so that the torques are what the actuators must add
        tracker = TaskSpaceComputedTorque(getattr(arm, "equivalent", arm), task, Kp=100.0, Kv=20.0)
        what = f"task-space computed torque moving the tool ({', '.join(axes)}) along a quintic"
        return tracker, None, f"{what} in {0.75 * duration:g} s"
    return None, None, "free motion"
