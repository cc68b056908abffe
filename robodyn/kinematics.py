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

from robodyn.checks import as_float_array, check_int, check_scalar
from robodyn.errors import InputError, InverseKinematicsError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Task-space coordinate names, in the rows order of a Jacobian.
AXES = ("x", "y", "z", "rx", "ry", "rz")
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_jacobian: Callable[..., Matrix] = pin.computeFrameJacobian
_kinematics: Callable[..., Any] = pin.forwardKinematics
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
    eight seeded states within the limits (x and z for the planar textbook arms)."""
    if arm.n >= 6:
        return list(range(6))
    rng = np.random.default_rng(0)
    lower, upper = arm.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    reach = np.zeros(3)
    for _ in range(8):
        reach = np.maximum(
            reach, np.abs(jacobian(arm, rng.uniform(lower, upper), frame)[:3]).max(1)
        )
    return [i for i in range(3) if reach[i] > 1e-9 * max(1.0, reach.max())]


def manipulability(
    arm: Manipulator, q: ArrayLike, frame: str | None = None, axes: Any = None
) -> float:
    """Yoshikawa's measure sqrt(det(J J^T)) of the rows ``axes`` of J (default as in
    :func:`axis_indices`: for the elbow arm, x and z give a1 a2 |sin(theta2)|)."""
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
        InputError: target is neither a 4 x 4 pose nor a 3-vector, or q0 is bad.
        InverseKinematicsError: no start converged (the target is out of reach, or beyond the
            joint limits); it says how close the best attempt came and keeps its q.
    """
    fid = frame_id(arm, frame)
    goal = _target(target)
    tolerance = check_scalar(tolerance, "tolerance", minimum=0.0, strict=True)
    max_iterations = check_int(max_iterations, "max_iterations", minimum=1, maximum=10**6)
    restarts = check_int(restarts, "restarts", minimum=0, maximum=10**4)
    lower, upper = arm.position_limits
    low, high = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)  # one turn covers all
    start = np.clip(np.where(np.isfinite(lower + upper), (lower + upper) / 2, 0.0), lower, upper)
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
    value = as_float_array(target, "target")
    if value.shape == (3,) and np.isfinite(value).all():
        return value
    if value.shape == (4, 4) and np.isfinite(value).all():
        rotation = value[:3, :3]
        if np.abs(rotation.T @ rotation - np.eye(3)).max() < 1e-6 and np.linalg.det(rotation) > 0:
            return pin.SE3(value)
    raise InputError(
        f"target must be a 4 x 4 pose (a rotation and a position) or a position of shape (3,), "
        f"got shape {value.shape}"
        + (" that is no rigid transform" if value.shape == (4, 4) else ""),
        argument="target",
        expected="(4, 4) homogeneous transform or (3,) position",
        got=f"shape {value.shape}",
    )


def _residual(
    arm: Manipulator, fid: int, goal: pin.SE3 | Vector, q: Vector
) -> tuple[Vector, Matrix]:
    """(error, its Jacobian in q) of the frame at q against the goal."""
    model, data = arm.model, arm.data
    pin.computeJointJacobians(model, data, arm.joints.to_config(q))  # and the kinematics
    placement = _placement(model, data, fid)
    if isinstance(goal, np.ndarray):
        J = pin.getFrameJacobian(model, data, fid, _WORLD)[:3]
        return np.array(placement.translation) - goal, J
    J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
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
