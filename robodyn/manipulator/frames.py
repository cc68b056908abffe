"""An arm's frames: poses, Jacobians, manipulability, task space (robodyn.taskspace) and
inverse kinematics (robodyn.kinematics). Poses and Jacobians take one state or stacked rows
(robodyn.stacked); rows [v; w] of a Jacobian are world-aligned."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn import kinematics, stacked, taskspace
from robodyn.checks import require_joints
from robodyn.manipulator.algorithms import WORLD as _WORLD
from robodyn.manipulator.algorithms import classical_acceleration as _classical
from robodyn.manipulator.algorithms import forward_kinematics as _kinematics
from robodyn.manipulator.algorithms import frame_jacobian as _frame_jacobian
from robodyn.manipulator.algorithms import frame_placement as _placement
from robodyn.manipulator.core import ArmCore

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_Q, _QQD = ("q",), ("q", "qd")


class Frames(ArmCore):
    """Kinematics and task space of an arm (see the module); ``frame=None`` is the tool."""

    @property
    def frames(self) -> list[str]:
        """Names of the model's frames (links and joints of the URDF); ``frame=None`` in the
        methods below means the last of them, the tool."""
        return kinematics.frame_names(self)  # type: ignore[arg-type]

    def frame_pose(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        """T_wf, shape (4, 4): the pose of ``frame`` (None: the tool) in the world at joint
        positions q (shape (n,)); world <- frame, [m]. (N, 4, 4) for stacked rows."""
        fid = self._tool_id if frame is None else self.frame_index(frame)
        config = self._single_config(q, "q")
        if config is None:
            return stacked.answer(stacked.frame_pose, self, (q,), _Q, fid)
        _kinematics(self._model, self._data, config)
        pose: Matrix = _placement(self._model, self._data, fid).homogeneous  # a fresh array
        return pose

    def jacobian(self, q: ArrayLike, frame: str | None = None) -> Matrix:
        """J, shape (6, n), rows [vx vy vz wx wy wz]: the velocity of the frame's origin and its
        angular velocity, both in world axes: ``[v; w] = J(q) qd``. (N, 6, n) for stacked
        rows."""
        fid = self._tool_id if frame is None else self.frame_index(frame)
        config = self._single_config(q, "q")
        if config is None:
            return stacked.answer(stacked.jacobian, self, (q,), _Q, fid)
        J = _frame_jacobian(self._model, self._data, config, fid, _WORLD)
        return J if J.ndim == 2 else J.reshape(6, 1)  # Pinocchio gives one joint's J as (6,)

    def jacobian_dot_qd(self, q: ArrayLike, qd: ArrayLike, frame: str | None = None) -> Vector:
        """Jdot qd, shape (6,): the frame's classical acceleration at qdd = 0 (origin, then
        angular), world axes, [m/s^2] and [rad/s^2]. (N, 6) for stacked rows."""
        fid = self._tool_id if frame is None else self.frame_index(frame)
        config = self._single_config(q, "q")
        if config is None or (velocity := self._single(qd, "qd")) is None:
            answer = stacked.answer(stacked.jacobian_dot_qd, self, (q, qd), _QQD, fid)
            return answer
        _kinematics(self._model, self._data, config, velocity, self.joints.zeros)
        acceleration = _classical(self._model, self._data, fid, _WORLD)
        return np.concatenate([acceleration.linear, acceleration.angular])

    def frame_index(self, frame: str | None) -> int:
        """Pinocchio's index of ``frame`` (None: the tool, :attr:`tool`).

        Raises:
            InputError: no frame of that name (the message lists close matches).
        """
        try:
            return self._frame_ids[frame]
        except (KeyError, TypeError):
            pass
        fid = kinematics.frame_id(self, frame)  # type: ignore[arg-type]
        self._frame_ids[frame] = fid
        return fid

    def manipulability(self, q: ArrayLike, frame: str | None = None, axes: Any = None) -> Any:
        """sqrt(det(J J^T)) of the rows ``axes`` of J (default: :meth:`task_axes`): a float;
        (N,) for stacked states (N, n)."""
        single = self._single(q, "q")
        if single is None:
            require_joints(self, "manipulability")
            fid = self._tool_id if frame is None else self.frame_index(frame)
            rows = kinematics.axis_indices(self, self._axes(frame, axes), frame)  # type: ignore[arg-type]
            return stacked.answer(stacked.manipulability, self, (q,), _Q, fid, rows)
        return kinematics.manipulability(self, single, frame, self._axes(frame, axes))  # type: ignore[arg-type]

    def task_axes(self, frame: str | None = None) -> list[str]:
        """The default task coordinates of ``frame``: all six when n >= 6, else the translations
        the frame moves along (``["x", "z"]`` for the planar textbook arms)."""
        return list(self._axes(frame, None))

    def task_space(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        frame: str | None = None,
        axes: Any = None,
        *,
        expressed_in: ArrayLike | None = None,
    ) -> taskspace.TaskSpace:
        """The dynamics of ``frame``'s coordinates ``axes`` (default :meth:`task_axes`) at
        (q, qd): ``M_y ydd + V_y + F_y + G_y = M_y J M^-1 tau`` (robodyn.taskspace).
        ``expressed_in``: T_wc (4, 4) of a fixed camera whose axes the coordinates use. One
        state only.

        Raises:
            SingularJacobianError: J is rank-deficient at q.
            SingularInertiaError: M(q) is singular.
        """
        fid = self._tool_id if frame is None else self.frame_index(frame)
        key = axes if not isinstance(axes, list) else tuple(axes)
        try:
            rows = self._rows[fid, key]
        except (KeyError, TypeError):
            rows = tuple(kinematics.axis_indices(self, self._axes(frame, axes), frame))  # type: ignore[arg-type]
            try:
                self._rows[fid, key] = rows
            except TypeError:  # unhashable axes: resolved, not kept
                pass
        return taskspace.task_space(self, q, qd, fid, rows, expressed_in)  # type: ignore[arg-type]

    def inverse_kinematics(
        self,
        T: ArrayLike,
        q0: ArrayLike | None = None,
        frame: str | None = None,
        *,
        tolerance: float = 1e-10,
        max_iterations: int = 500,
        restarts: int = 20,
        follow: bool = False,
    ) -> Vector:
        """q, shape (n,), with ``frame_pose(q, frame) == T`` (a (4, 4) pose, or a (3,)
        position), within the joint limits, to ``tolerance``; stacked targets (N, 4, 4) or
        (N, 3) give (N, n), one seed per row (q0 (n,) or (N, n)), or with ``follow=True``
        each row seeded by the previous answer (see robodyn.kinematics.inverse_kinematics).

        Raises:
            InverseKinematicsError: out of reach (it says how close it came).
        """
        options = dict(tolerance=tolerance, max_iterations=max_iterations, restarts=restarts)
        return kinematics.inverse_kinematics(self, T, q0, frame, follow=follow, **options)  # type: ignore[arg-type]

    def _axes(self, frame: str | None, axes: Any) -> Any:
        """axes, or the frame's default axes (names), computed once per frame."""
        if axes is not None:
            return axes
        key = kinematics.frame_id(self, frame)  # type: ignore[arg-type]
        if key not in self._default_axes:
            rows = kinematics.default_axes(self, frame)  # type: ignore[arg-type]
            self._default_axes[key] = [kinematics.AXES[i] for i in rows]
        return self._default_axes[key]
