"""Kinematics of a loaded arm (the book's Appendix A): frame poses, Jacobians, inverse kinematics.

Frames are the Pinocchio model's frames (one per link and per joint of the URDF, by name);
``frame=None`` is the tool: the model's last frame (the textbook arms' ``tool``, ur5's
``tool0``). Conventions, as mink states them:

- ``frame_pose(q)`` is T_wf, shape (4, 4): the frame's pose in the world, world <- frame.
- ``jacobian(q)`` is J, shape (6, n), with rows [vx vy vz wx wy wz]: the velocity of the frame's
  origin and the frame's angular velocity, both in world axes, ``[v; w] = J(q) qd``.
- ``jacobian_dot_qd(q, qd)`` is Jdot qd, shape (6,): the frame's classical acceleration (of
  its origin, and angular) at qdd = 0, in world axes, so ``[a; alpha] = J qdd + Jdot qd``.

The Manipulator computes poses and Jacobians itself (they are its fast path); this module holds
what stands on them: frame names, task axes, manipulability and inverse kinematics, computing in
the arm's own Pinocchio Data.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import (
    as_float_array,
    check_int,
    check_scalar,
    checked_vector,
    require_joints,
    rigid_transform,
)
from robodyn.errors import InputError, InverseKinematicsError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Task-space coordinate names, in the rows order of a Jacobian.
AXES = ("x", "y", "z", "rx", "ry", "rz")
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_placement: Callable[..., Any] = pin.updateFramePlacement


def frame_name(arm: Manipulator, fid: int) -> str:
    """The name of the frame of index fid."""
    return str(arm.model.frames[fid].name)


def frame_names(arm: Manipulator) -> list[str]:
    """Names of the model's frames, in Pinocchio's order (``"universe"`` first)."""
    return [str(frame.name) for frame in arm.model.frames]


def frame_id(arm: Manipulator, frame: str | None) -> int:
    """Pinocchio's index of ``frame`` (None: the tool, the model's last frame).

    Raises:
        InputError: no frame of that name (the message lists close matches).
    """
    model = arm.model
    if frame is None:
        return int(model.nframes - 1)
    if isinstance(frame, str) and model.existFrame(frame):
        return int(model.getFrameId(frame))
    names = frame_names(arm)
    close = difflib.get_close_matches(str(frame), names, n=3, cutoff=0.5)
    hint = f"did you mean {', '.join(map(repr, close))}? " if close else ""
    raise InputError(
        f"{arm.name} has no frame {frame!r}: {hint}arm.frames lists its {len(names)} frames "
        f"(frame=None is the tool, {names[-1]!r})",
        argument="frame",
        expected="a name of arm.frames, or None",
        got=repr(frame)[:60],
    )


def require_moving_frame(arm: Manipulator, fid: int, what: str) -> None:
    """Refuse, for ``what``, the frame of index fid when no joint moves it (it is fixed to the
    base: ``"universe"``, the base link).

    Raises:
        InputError: the frame's parent joint is the universe.
    """
    if arm.model.frames[fid].parentJoint == 0:
        name, tool = frame_name(arm, fid), frame_name(arm, arm.model.nframes - 1)
        raise InputError(
            f"frame {name!r} of {arm.name} moves with no joint (it is fixed to the base): {what} "
            f"needs a frame that the joints move, e.g. the tool {tool!r}",
            argument="frame",
            expected="a frame moved by the joints",
            got=repr(name),
        )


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
        raise InputError(
            f"axes must be a list of names from {', '.join(AXES)}, got {axes!r:.60}",
            argument="axes",
            expected=f"names from {AXES}",
            got=repr(axes)[:60],
        )
    bad = [a for a in names if a not in AXES]
    if bad or len(set(names)) != len(names):
        raise InputError(
            f"axes {list(names)!r} must be distinct names from {', '.join(AXES)}",
            argument="axes",
            expected=f"distinct names from {AXES}",
            got=repr(list(names))[:60],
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
        raise InputError(
            f"frame {frame_name(arm, fid)!r} of {arm.name} never translates (its origin stays on "
            f"the joint axes), so it has no default task axes: pass axes={turns!r}",
            argument="axes",
            expected=f"axes among {turns}",
            got="None",
        )
    return [i for i in moving if i < 3]


def sampling_box(lower: Vector, upper: Vector) -> tuple[Vector, Vector]:
    """(low, high), each (n,): where seeded states are drawn, within the joint limits: a finite
    limit's side of one turn (2 pi) when the other limit is infinite, [-pi, pi] when both are."""
    turn = 2.0 * np.pi
    low = np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), upper - turn, -np.pi))
    high = np.where(np.isfinite(upper), upper, low + turn)
    return low, high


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


# --- inverse kinematics ------------------------------------------------------------------------


def inverse_kinematics(
    arm: Manipulator,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    frame: str | None = None,
    *,
    tolerance: float = 1e-10,
    max_iterations: int = 500,
    restarts: int = 20,
) -> Vector:
    """Joint positions q (shape (n,)) with ``frame_pose(q, frame) == target``.

    Levenberg-Marquardt (damped least squares with adaptive damping) on SE(3): the error is
    Pinocchio's log6 of the pose error in the frame, its Jacobian log6's times the frame
    Jacobian. A 3-vector target asks for the frame's position only (world axes). q stays
    within the joint limits (each step is projected onto them). Each start follows the target
    by continuation (four intermediate poses on the SE(3) geodesic from the start's pose, which
    avoids most local minima of a large first error: 25 of 30 random ur5 poses from one start
    against 14 without). From q0 (default: the middle of the limits), then from seeded random
    starts within the limits, until the error's norm is below ``tolerance`` ([m] and [rad]).

    Raises:
        InputError: the arm has no joints, the frame moves with none, target is neither a
            rigid transform (see checks.rigid_transform) nor a finite 3-vector, or q0 or an
            option is bad.
        InverseKinematicsError: no start converged (the target is out of reach, or beyond the
            joint limits); it says how close the best attempt came and keeps its q.
    """
    require_joints(arm, "inverse_kinematics")  # Pinocchio crashes on an arm without joints
    fid = frame_id(arm, frame)
    require_moving_frame(arm, fid, "inverse_kinematics")
    goal = _target(target)
    tolerance = check_scalar(tolerance, "tolerance", minimum=0.0, strict=True)
    max_iterations = check_int(max_iterations, "max_iterations", minimum=1, maximum=10**6)
    restarts = check_int(restarts, "restarts", minimum=0, maximum=10**4)
    lower, upper = arm.position_limits
    low, high = sampling_box(lower, upper)  # restarts: within the limits, one turn if unlimited
    start = (low + high) / 2
    if q0 is not None:
        start = np.clip(arm.joints.vector(q0, "q0"), lower, upper)
    rng = np.random.default_rng(0)
    problem = _Problem(arm, fid, lower, upper, max_iterations)
    best_q, best_error = start, math.inf
    for attempt in range(restarts + 1):
        q = start if attempt == 0 else rng.uniform(low, high)
        q, error = _continued(problem, goal, q, tolerance)
        if error < best_error:
            best_q, best_error = q, error
        if error <= tolerance:
            return q
    kind = "position" if isinstance(goal, np.ndarray) else "pose"
    raise InverseKinematicsError(
        f"inverse kinematics of {arm.name} found no q reaching the {kind} of "
        f"{frame_name(arm, fid)!r}: the best of {restarts + 1} starts stopped "
        f"{best_error:.3g} from it (tolerance {tolerance:g}); the target is out of reach or "
        "beyond the joint limits",
        q=best_q,
        residual=best_error,
    )


def _target(target: ArrayLike) -> pin.SE3 | Vector:
    """The goal: a pose T_wf (4, 4) as an SE3, or a position (3,) in world axes [m]."""
    value = as_float_array(target, "target")
    if value.shape == (4, 4):
        return pin.SE3(rigid_transform(value, "target"))
    if value.shape == (3,):
        return checked_vector(value, "target", 3)
    raise InputError(
        f"target has shape {value.shape}, expected a 4 x 4 pose T_wf (world <- frame, shape "
        "(4, 4)) or a position of shape (3,) [m]",
        argument="target",
        expected="(4, 4) rigid transform or (3,) position",
        got=f"shape {value.shape}",
    )


def _residual(
    arm: Manipulator, fid: int, goal: pin.SE3 | Vector, q: Vector
) -> tuple[Vector, Matrix]:
    """(error, its Jacobian in q) of the frame at q against the goal."""
    model, data, n = arm.model, arm.data, arm.n
    pin.computeJointJacobians(model, data, arm.joints.to_config(q))  # and the kinematics
    placement = _placement(model, data, fid)
    # reshaped: Pinocchio hands a one-joint arm's (6, 1) Jacobian out as a vector (6,)
    if isinstance(goal, np.ndarray):
        J = np.reshape(pin.getFrameJacobian(model, data, fid, _WORLD), (6, n))[:3]
        return np.array(placement.translation) - goal, J
    J = np.reshape(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL), (6, n))
    error_pose = goal.actInv(placement)  # T_goal^-1 T_frame
    return np.array(pin.log6(error_pose).vector), pin.Jlog6(error_pose) @ J


#: Intermediate targets of the continuation (the last is the target itself).
CONTINUATION_STEPS = 4


@dataclass(frozen=True)
class _Problem:
    """An inverse-kinematics problem: the frame, the joint limits, the iteration budget."""

    arm: Manipulator
    fid: int
    lower: Vector
    upper: Vector
    max_iterations: int


def _continued(
    problem: _Problem, goal: pin.SE3 | Vector, q: Vector, tolerance: float
) -> tuple[Vector, float]:
    """:func:`_solve` towards targets on the way from the frame's pose at q to the goal (loosely,
    to 1e-6), then to the goal itself."""
    start = pin.SE3(frame_pose(problem.arm, q, frame_name(problem.arm, problem.fid)))
    if isinstance(goal, np.ndarray):
        origin = np.array(start.translation)
        way: list[pin.SE3 | Vector] = [
            origin + s * (goal - origin) for s in np.linspace(0, 1, CONTINUATION_STEPS + 1)[1:-1]
        ]
    else:
        twist = pin.log6(start.actInv(goal))
        way = [start * pin.exp6(twist * s) for s in np.linspace(0, 1, CONTINUATION_STEPS + 1)[1:-1]]
    for target in way:
        q, _ = _solve(problem, target, q, max(tolerance, 1e-6))
    return _solve(problem, goal, q, tolerance)


def _solve(
    problem: _Problem, goal: pin.SE3 | Vector, q: Vector, tolerance: float
) -> tuple[Vector, float]:
    """Levenberg-Marquardt from q; returns (q, norm of its error)."""
    arm, fid, lower, upper = problem.arm, problem.fid, problem.lower, problem.upper
    error, J = _residual(arm, fid, goal, q)
    norm, damping = float(np.linalg.norm(error)), 1e-3
    for _ in range(problem.max_iterations):
        if norm <= tolerance:
            break
        H = J.T @ J
        step = np.linalg.solve(
            H + damping * (np.diag(np.diag(H)) + 1e-9 * np.eye(arm.n)), J.T @ error
        )
        trial = np.clip(q - step, lower, upper)
        trial_error, trial_J = _residual(arm, fid, goal, trial)
        trial_norm = float(np.linalg.norm(trial_error))
        if trial_norm < norm:
            q, error, J, norm = trial, trial_error, trial_J, trial_norm
            damping = max(damping / 3.0, 1e-12)
        else:
            damping *= 4.0
            if damping > 1e12:
                break
    return q, norm
