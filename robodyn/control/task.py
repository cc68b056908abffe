"""Task-space controllers (the book's section 2.5): computed torque and PD with gravity
compensation on the coordinates ``axes`` of a frame."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from robodyn.checks import as_float_array, check_arm, check_scalar, refused, rigid_transform
from robodyn.control.base import (
    Array,
    Controller,
    finite_states_error,
    gain,
    joint_states,
    probe_reference,
)
from robodyn.errors import InputError
from robodyn.trajectory import Hold

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator


class _TaskTarget:
    """A task-space reference for the coordinates ``axes`` of a frame: any reference
    ``r(t) -> (y_d, yd_d, ydd_d)`` of shape (m,) or a fixed y (m,) for translations only, or a
    pose reference ``r(t) -> (T (4, 4), twist (6,), acceleration (6,))`` (or a fixed pose) for
    any axes. ``error(t, T)`` gives (e, yd_d, ydd_d), each (m,), with the orientation error
    log3(R_d R^T) in world axes."""

    def __init__(self, arm: Manipulator, target: Any, frame: str | None, axes: Any) -> None:
        from robodyn import kinematics

        names = arm.task_axes(frame) if axes is None else axes
        self.rows = kinematics.axis_indices(arm, names, frame)
        self.m = len(self.rows)
        fixed = None if callable(target) else as_float_array(target, "reference")
        if fixed is not None and fixed.shape == (4, 4):
            from robodyn.trajectory import pose_quintic

            pose = pose_quintic(rigid_transform(fixed, "reference"), fixed, 1.0)
            self.reference: Any = pose
        elif fixed is not None:
            self.reference = Hold(fixed)
        else:
            self.reference = target
        try:
            first = probe_reference(self.reference, None, pose=True)
        except InputError:
            first = probe_reference(self.reference, self.m)
        self.pose = np.shape(first[0]) == (4, 4)
        if not self.pose and (any(r >= 3 for r in self.rows) or np.shape(first[0]) != (self.m,)):
            raise refused(
                "reference",
                f"pose reference or shape ({self.m},)",
                f"shape {np.shape(first[0])}",
                f"the task reference gives shape {np.shape(first[0])}; axes "
                f"{[kinematics.AXES[r] for r in self.rows]} need a pose reference "
                "(rd.trajectory.pose_quintic, or a 4 x 4 pose) or, for translations only, a "
                f"reference of shape ({self.m},)",
            )

    def error(self, t: float, T: Array) -> tuple[Array, Array, Array]:
        desired, velocity, acceleration = self.reference(t)
        rows = self.rows
        if not self.pose:
            return desired - T[:3, 3][rows], velocity, acceleration
        import pinocchio as pin

        e = np.concatenate([desired[:3, 3] - T[:3, 3], pin.log3(desired[:3, :3] @ T[:3, :3].T)])
        return e[rows], velocity[rows], acceleration[rows]


class _TaskController(Controller):
    """What the task-space controllers share: the arm, the frame, the target and the gains.
    Stateless Controllers; stacked states (B, n) are answered row by row (``takes_rows``)."""

    takes_rows = True

    def __init__(
        self,
        arm: Manipulator,
        reference: Any,
        Kp: ArrayLike,
        Kv: ArrayLike,
        frame: str | None = None,
        axes: Any = None,
    ) -> None:
        check_arm(arm, type(self).__name__)
        self.arm, self.frame = arm, frame
        self.target = _TaskTarget(arm, reference, frame, axes)
        self.axes = [("x", "y", "z", "rx", "ry", "rz")[r] for r in self.target.rows]
        self.Kp = gain(Kp, "Kp", self.target.m)
        self.Kv = gain(Kv, "Kv", self.target.m)


class TaskSpaceComputedTorque(_TaskController):
    """Computed torque in task space (the book's section 2.5):
    tau = J^T (M_y (ydd_d + Kv e_dot + Kp e) + V_y + F_y + G_y), e = y_d - y, on the coordinates
    ``axes`` of ``frame`` (defaults: the tool, :meth:`Manipulator.task_axes`).

    On the exact model the task's closed loop is e_ddot + Kv e_dot + Kp e = 0. For a redundant
    arm (n > m) it adds, in the dynamically consistent null space (N^T = I - J^T Jbar^T, which
    leaves the task force untouched), N^T (G + F - null_damping M(q) qd): gravity and friction
    compensation of the self-motion (so that together with J^T (G_y + F_y) exactly G + F are
    compensated) and joint damping, so that the elbow neither sags nor drifts.

    Args:
        arm: the model used by the controller.
        reference: for translations, any reference ``r(t) -> (y_d, yd_d, ydd_d)`` of shape (m,)
            (e.g. ``rd.trajectory.quintic(y0, y1, T)``) or a fixed y; with rotations, a pose
            reference (``rd.trajectory.pose_quintic``) or a fixed 4 x 4 pose, world axes.
        Kp, Kv: gains, scalars or shape (m,), [1/s^2] and [1/s].
        frame, axes: the frame and its coordinates (names from x, y, z, rx, ry, rz).
        null_damping: the null-space damping rate, [1/s], >= 0.
    """

    def __init__(
        self,
        arm: Manipulator,
        reference: Any,
        Kp: ArrayLike,
        Kv: ArrayLike,
        frame: str | None = None,
        axes: Any = None,
        null_damping: float = 10.0,
    ) -> None:
        super().__init__(arm, reference, Kp, Kv, frame, axes)
        self.null_damping = check_scalar(null_damping, "null_damping", minimum=0.0)

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q, qd = joint_states(self, q, qd, self.arm.n)
        if q.ndim == 2:  # stacked states of simulate_batch: row by row
            return np.array([self(t, qi, qdi) for qi, qdi in zip(q, qd)])
        arm = self.arm
        ts = arm.task_space(q, qd, self.frame, self.axes)
        e, yd_d, ydd_d = self.target.error(t, arm.frame_pose(q, self.frame))
        command = ydd_d + self.Kv * (yd_d - ts.ydot) + self.Kp * e
        tau = ts.J.T @ (ts.M @ command + ts.V + ts.F + ts.G)
        if arm.n > self.target.m:  # the null space: hold it against gravity and friction, damp it
            rest = arm.G(q) + arm.F(qd) - self.null_damping * (arm.M(q) @ qd)
            tau = tau + rest - ts.J.T @ (ts.Jbar.T @ rest)
        return np.asarray(tau, dtype=np.float64)


class TaskSpacePD(_TaskController):
    """Task-space PD with gravity compensation: tau = J^T (Kp e + Kv (yd_d - ydot)) + G(q),
    e = y_d - y (the orientation error log3(R_d R^T), world axes).

    Args:
        arm: the arm whose G(q) is compensated.
        reference: a fixed target (y of shape (m,), or a 4 x 4 pose) or a reference, as for
            :class:`TaskSpaceComputedTorque`.
        Kp, Kv: gains, scalars or shape (m,), [N/m] or [N m/rad], and [N s/m] or [N m s/rad].
        frame, axes: the frame and its coordinates.
    """

    def __call__(self, t: float, q: Array, qd: Array) -> Array:
        q, qd = joint_states(self, q, qd, self.arm.n)
        if q.ndim == 2:  # stacked states of simulate_batch: row by row
            return np.array([self(t, qi, qdi) for qi, qdi in zip(q, qd)])
        arm = self.arm
        if not np.isfinite(qd).all():
            raise finite_states_error(self, q, qd)
        J = arm.jacobian(q, self.frame)[self.target.rows]
        e, yd_d, _ = self.target.error(t, arm.frame_pose(q, self.frame))
        f = self.Kp * e + self.Kv * (yd_d - J @ qd)
        return np.asarray(J.T @ f + arm.G(q), dtype=np.float64)
