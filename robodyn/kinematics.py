"""Kinematics of a loaded arm (the book's Appendix A): frame poses, Jacobians, task axes,
manipulability; inverse kinematics is :mod:`robodyn.inverse_kinematics`, frame names
:mod:`robodyn.frames` (both re-exported here).

Frames are the Pinocchio model's frames (one per link and per joint of the URDF, by name);
``frame=None`` is the tool: the model's last frame (the textbook arms' ``tool``, ur5's
``tool0``). Conventions, as mink states them:

- ``frame_pose(q)`` is T_wf, shape (4, 4): the frame's pose in the world, world <- frame.
- ``jacobian(q)`` is J, shape (6, n), with rows [vx vy vz wx wy wz]: the velocity of the frame's
  origin and the frame's angular velocity, both in world axes, ``[v; w] = J(q) qd``.
- ``jacobian_dot_qd(q, qd)`` is Jdot qd, shape (6,): the frame's classical acceleration (of
  its origin, and angular) at qdd = 0, in world axes, so ``[a; alpha] = J qdd + Jdot qd``.

The Manipulator computes poses and Jacobians itself (they are its fast path); this module holds
what stands on them: task axes and manipulability.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import refused, require_joints, shown
from robodyn.frames import frame_id as frame_id
from robodyn.frames import frame_name as frame_name
from robodyn.frames import frame_names as frame_names
from robodyn.frames import require_moving_frame as require_moving_frame
from robodyn.inverse_kinematics import inverse_kinematics as inverse_kinematics
from robodyn.inverse_kinematics import sampling_box as sampling_box

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Task-space coordinate names, in the rows order of a Jacobian.
AXES = ("x", "y", "z", "rx", "ry", "rz")


def frame_pose(arm: Manipulator, q: ArrayLike, frame: str | None = None) -> Matrix:
    """T_wf, shape (4, 4): the pose of ``frame`` in the world at q (world <- frame)."""
    return arm.frame_pose(q, frame)


def jacobian(arm: Manipulator, q: ArrayLike, frame: str | None = None) -> Matrix:
    """J, shape (6, n): rows [v; w] of the frame's origin velocity and angular velocity, world
    axes (LOCAL_WORLD_ALIGNED): ``[v; w] = J(q) qd``."""
    return arm.jacobian(q, frame)


def axis_indices(arm: Manipulator, axes: Any, frame: str | None) -> list[int]:
    """Rows of J for ``axes`` (names from AXES; None: all six when n >= 6, else the
    translations the frame moves along).

    Raises:
        InputError: unknown or repeated names.
    """
    if axes is None:
        return default_axes(arm, frame)
    names = [axes] if isinstance(axes, str) else axes
    if not isinstance(names, (list, tuple)) or not names:
        raise refused(
            "axes",
            f"names from {AXES}",
            shown(axes),
            f"axes must be a list of names from {', '.join(AXES)}, got {axes!r:.60}",
        )
    bad = [a for a in names if a not in AXES]
    if bad or len(set(names)) != len(names):
        raise refused(
            "axes",
            f"distinct names from {AXES}",
            shown(list(names)),
            f"axes {list(names)!r} must be distinct names from {', '.join(AXES)}",
        )
    return sorted(AXES.index(a) for a in names)


def default_axes(arm: Manipulator, frame: str | None) -> list[int]:
    """All six rows when n >= 6; else the translations along which the frame moves at some of
    eight seeded states within the limits (x and z for the planar textbook arms).

    Raises:
        InputError: the arm has no joints, the frame moves with none, or it never translates
            (the message names the rotations to ask for instead).
    """
    require_joints(arm, "task_axes (the default axes of task_space and manipulability)")
    fid = frame_id(arm, frame)
    require_moving_frame(arm, fid, "a task space (task_space, task_axes, manipulability)")
    if arm.n >= 6:
        return list(range(6))
    rng = np.random.default_rng(0)
    low, high = sampling_box(*arm.position_limits)
    reach = np.zeros(6)
    for _ in range(8):
        reach = np.maximum(reach, np.abs(jacobian(arm, rng.uniform(low, high), frame)).max(1))
    moving = [i for i in range(6) if reach[i] > 1e-9 * max(1.0, reach.max())]
    if not any(i < 3 for i in moving):
        turns = [AXES[i] for i in moving]
        raise refused(
            "axes",
            f"axes among {turns}",
            "None",
            f"frame {frame_name(arm, fid)!r} of {arm.name} never translates (its origin stays on "
            f"the joint axes), so it has no default task axes: pass axes={turns!r}",
        )
    return [i for i in moving if i < 3]


def manipulability(
    arm: Manipulator, q: ArrayLike, frame: str | None = None, axes: Any = None
) -> float:
    """Yoshikawa's measure sqrt(det(J J^T)) of the rows ``axes`` of J (default as in
    :func:`axis_indices`: for the elbow arm, x and z give a1 a2 |sin(theta2)|).

    Raises:
        InputError: the arm has no joints, or bad axes.
    """
    require_joints(arm, "manipulability")
    J = jacobian(arm, q, frame)[axis_indices(arm, axes, frame)]
    return math.sqrt(max(float(np.linalg.det(J @ J.T)), 0.0))
