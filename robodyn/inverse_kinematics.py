"""Inverse kinematics of a loaded arm (the book's Appendix A): joint positions q that put a
frame at a target pose T_wf (4, 4) or position (3,), within the joint limits.

Levenberg-Marquardt on SE(3) after full Gauss-Newton steps, then continuation along the
geodesic and seeded restarts (see :func:`inverse_kinematics`); every solve computes in the
arm's own Pinocchio Data.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import (
    as_float_array,
    check_bool,
    check_int,
    check_scalar,
    checked_vector,
    refused,
    require_joints,
    rigid_transform,
)
from robodyn.errors import InverseKinematicsError
from robodyn.frames import frame_id, frame_name, require_moving_frame

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_placement: Callable[..., Any] = pin.updateFramePlacement


def inverse_kinematics(
    arm: Manipulator,
    target: ArrayLike,
    q0: ArrayLike | None = None,
    frame: str | None = None,
    *,
    tolerance: float = 1e-10,
    max_iterations: int = 500,
    restarts: int = 20,
    follow: bool = False,
) -> Vector:
    """Joint positions q (shape (n,)) with ``frame_pose(q, frame) == target``; for stacked
    targets (N, 4, 4) or (N, 3), one q per row, shape (N, n).

    Levenberg-Marquardt (damped least squares with adaptive damping) on SE(3): the error is
    Pinocchio's log6 of the pose error in the frame, its Jacobian log6's times the frame
    Jacobian. A 3-vector target asks for the frame's position only (world axes). q stays
    within the joint limits (the seed and each step are projected onto them: wrapped by whole
    turns where a revolute joint's range spans one, else clipped). First full Gauss-Newton
    steps from q0 (default: the middle of the limits), as Pinocchio's IK example takes them,
    stopped after NEWTON_STALL steps without progress; then Levenberg-Marquardt from q0,
    stopped early when it stalls (the error not halved in ten steps); then by continuation
    from q0 (four intermediate poses on the SE(3) geodesic from the start's pose, which avoids
    most local minima of a large first error); then from seeded random starts within the
    limits (each straight, then by continuation), until the error's norm is below
    ``tolerance`` ([m] and [rad]). The hard cases pay for the fallbacks, not the easy ones.

    Args:
        q0: the seed, shape (n,); for stacked targets (n,) for every row or (N, n) one per row.
        follow: stacked targets: seed each row with the previous row's answer (the first
            with q0), for a path of nearby poses.

    Raises:
        InputError: the arm has no joints, the frame moves with none, target is neither a
            rigid transform (see checks.rigid_transform) nor a finite 3-vector (nor a stack of
            them), or q0 or an option is bad.
        InverseKinematicsError: no start converged (the target is out of reach, or beyond the
            joint limits); it says how close the best attempt came (and for stacked targets
            which row) and keeps its q.
    """
    require_joints(arm, "inverse_kinematics")  # Pinocchio crashes on an arm without joints
    fid = frame_id(arm, frame)
    require_moving_frame(arm, fid, "inverse_kinematics")
    value = as_float_array(target, "target")
    rows = value.ndim == 3 or (value.ndim == 2 and value.shape != (4, 4))
    goals = [_target(row, f"target[{k}]") for k, row in enumerate(value)] if rows else None
    goal = None if rows else _target(value)
    tolerance = check_scalar(tolerance, "tolerance", minimum=0.0, strict=True)
    max_iterations = check_int(max_iterations, "max_iterations", minimum=1, maximum=10**6)
    restarts = check_int(restarts, "restarts", minimum=0, maximum=10**4)
    follow = check_bool(follow, "follow")
    lower, upper = arm.position_limits
    problem = _Problem(arm, fid, (lower, upper), max_iterations, tolerance, restarts)
    if goals is None:
        start = problem.middle if q0 is None else problem.project(arm.joints.vector(q0, "q0"))
        return _attempts(problem, goal, start)
    if not goals:
        raise refused(
            "target",
            "N >= 1 rows",
            f"shape {value.shape}",
            "target holds no row; stacked targets are (N, 4, 4) or (N, 3) with N >= 1",
        )
    seeds = _seeds(arm, q0, len(goals), follow, problem.middle)
    out = np.empty((len(goals), arm.n))
    for k, row in enumerate(goals):
        seed = out[k - 1] if follow and k else seeds[k]
        try:
            out[k] = _attempts(problem, row, problem.project(seed))
        except InverseKinematicsError as err:
            raise InverseKinematicsError(
                f"row {k} of {len(goals)}: {err}{_THREE_BY_THREE if value.shape == (3, 3) else ''}",
                q=err.q,
                residual=err.residual,
            ) from None
    return out


#: What a failing (3, 3) target is told: three positions, not a rotation.
_THREE_BY_THREE = (
    " (a (3, 3) target is three stacked positions, one per row, not a rotation: a pose is a "
    "(4, 4) T_wf)"
)


def _seeds(arm: Manipulator, q0: ArrayLike | None, N: int, follow: bool, middle: Vector) -> Any:
    """One seed per row of N stacked targets: q0 (n,) for every row, (N, n) one per row."""
    if q0 is None:
        return np.tile(middle, (N, 1))
    seeds = as_float_array(q0, "q0")
    if seeds.ndim == 2 and not follow:
        return arm.joints.rows(seeds, "q0", N)
    if seeds.ndim == 2:
        raise refused(
            "q0",
            f"shape ({arm.n},)",
            f"shape {seeds.shape}",
            "follow=True seeds each row with the previous answer: give one seed q0 of shape "
            f"({arm.n},) for the first row, not {seeds.shape}",
        )
    return np.tile(arm.joints.vector(seeds, "q0"), (N, 1))


def _attempts(problem: _Problem, goal: pin.SE3 | Vector, start: Vector) -> Vector:
    """q reaching ``goal``: straight from start, by continuation, then from random starts.

    Raises:
        InverseKinematicsError: none converged.
    """
    tolerance = problem.tolerance
    best_q, best_error = _newton(problem, goal, start, tolerance)
    if best_error <= tolerance:
        return best_q
    q, error = _solve(problem, goal, start, tolerance)
    if error <= tolerance:
        return q
    if error < best_error:
        best_q, best_error = q, error
    rng = None
    for attempt in range(problem.restarts + 1):
        if attempt:
            rng = rng or np.random.default_rng(0)
            start = rng.uniform(*problem.box)
            q, error = _solve(problem, goal, start, tolerance)
            if error <= tolerance:
                return q
            if error < best_error:
                best_q, best_error = q, error
        q, error = _continued(problem, goal, start, tolerance)
        if error <= tolerance:
            return q
        if error < best_error:
            best_q, best_error = q, error
    arm = problem.arm
    kind = "position" if isinstance(goal, np.ndarray) else "pose"
    why = "the target is out of reach or beyond the joint limits"
    if best_error < ROUNDING:
        why = (
            "so close that the rest is floating-point rounding: the target is reached, the "
            f"tolerance is too fine; give tolerance >= {ROUNDING:g}"
        )
    raise InverseKinematicsError(
        f"inverse kinematics of {arm.name} found no q reaching the {kind} of "
        f"{frame_name(arm, problem.fid)!r}: the best of {problem.restarts + 1} starts stopped "
        f"{best_error:.3g} from it (tolerance {tolerance:g}); {why}",
        q=best_q,
        residual=best_error,
    )


def _target(target: ArrayLike, name: str = "target") -> pin.SE3 | Vector:
    """The goal: a pose T_wf (4, 4) as an SE3, or a position (3,) in world axes [m]."""
    value = as_float_array(target, name)
    if value.shape == (4, 4):
        return pin.SE3(rigid_transform(value, name))
    if value.shape == (3,):
        return checked_vector(value, name, 3)
    raise refused(
        "target",
        "(4, 4) rigid transform, (3,) position, (N, 4, 4) or (N, 3)",
        f"shape {value.shape}",
        f"{name} has shape {value.shape}, expected a 4 x 4 pose T_wf (world <- frame, shape "
        "(4, 4)) or a position of shape (3,) [m], or a stack of them, (N, 4, 4) or (N, 3)",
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


#: A best error below this [m, rad] failed only a tolerance finer than rounding reaches.
ROUNDING = 1e-13
#: Intermediate targets of the continuation (the last is the target itself).
CONTINUATION_STEPS = 4


class _Problem:
    """An inverse-kinematics problem: the frame, the joint limits, the budgets, the
    tolerance; ``box`` is where starts are drawn (computed when first asked)."""

    def __init__(
        self,
        arm: Manipulator,
        fid: int,
        limits: tuple[Vector, Vector],
        max_iterations: int,
        tolerance: float,
        restarts: int,
    ) -> None:
        self.arm, self.fid, self.max_iterations = arm, fid, max_iterations
        self.lower, self.upper = limits
        self.tolerance, self.restarts = tolerance, restarts
        revolute = np.array([kind == "revolute" for kind in arm.joints.types])
        #: revolute joints whose range spans a turn: a step beyond a limit wraps by 2 pi (the
        #: same pose) instead of stopping at the limit
        self.wraps = revolute & (self.upper - self.lower >= _TURN)
        self.any_wraps = bool(self.wraps.any())
        self._lower, self._upper = self.lower.tolist(), self.upper.tolist()

    def project(self, q: Vector) -> Vector:
        """q within the limits: wrapped by whole turns where a joint :attr:`wraps`, else
        clipped."""
        lower, upper = self.lower, self.upper
        if all(a <= v <= b for v, a, b in zip(q.tolist(), self._lower, self._upper)):
            return q  # the common case, in Python floats (the numpy below costs 4 us)
        if self.any_wraps:
            wraps = self.wraps
            q = np.where(wraps & (q > upper), q - _TURN * np.ceil((q - upper) / _TURN), q)
            q = np.where(wraps & (q < lower), q + _TURN * np.ceil((lower - q) / _TURN), q)
        return np.minimum(np.maximum(q, lower), upper)

    @functools.cached_property
    def box(self) -> tuple[Vector, Vector]:
        """(low, high): :func:`sampling_box` of the limits."""
        return sampling_box(self.lower, self.upper)

    @property
    def middle(self) -> Vector:
        """The middle of the box, the default start, shape (n,)."""
        low, high = self.box
        return (low + high) / 2


#: A straight attempt stalls when its error has not halved over this many accepted steps.
STALL_STEPS = 10
#: Gauss-Newton steps (the first attempt) stop when the error has not improved for this many.
NEWTON_STALL = 15
_TURN = 2.0 * math.pi


def _newton(
    problem: _Problem, goal: pin.SE3 | Vector, q: Vector, tolerance: float
) -> tuple[Vector, float]:
    """Full Gauss-Newton steps (damping 1e-12, every step taken, as Pinocchio's IK example)
    from q, projected onto the limits; stopped when the error has not improved for
    NEWTON_STALL steps. Fast where it converges (most targets); returns (best q, its error)."""
    arm, fid = problem.arm, problem.fid
    error, J = _residual(arm, fid, goal, q)
    norm = math.sqrt(error @ error)
    best_q, best, since = q, norm, 0
    regular = 1e-12 * np.eye(len(error))
    solve, project, sqrt = np.linalg.solve, problem.project, math.sqrt
    for _ in range(min(problem.max_iterations, 10 * NEWTON_STALL)):
        if norm <= tolerance:
            break
        q = project(q - J.T @ solve(J @ J.T + regular, error))
        error, J = _residual(arm, fid, goal, q)
        norm = sqrt(error @ error)
        if norm < best:
            best_q, best, since = q, norm, 0
        else:
            since += 1
            if since >= NEWTON_STALL:
                break
    return best_q, best


def _continued(
    problem: _Problem, goal: pin.SE3 | Vector, q: Vector, tolerance: float
) -> tuple[Vector, float]:
    """:func:`_solve` towards targets on the way from the frame's pose at q to the goal (loosely,
    to 1e-6), then to the goal itself."""
    start = pin.SE3(problem.arm.frame_pose(q, frame_name(problem.arm, problem.fid)))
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
    """Levenberg-Marquardt from q, stopped when it stalls (the error not halved over
    STALL_STEPS accepted steps, or the damping beyond 1e12); returns (q, norm of its error)."""
    arm, fid, project = problem.arm, problem.fid, problem.project
    error, J = _residual(arm, fid, goal, q)
    norm, damping = math.sqrt(error @ error), 1e-3
    history = [norm]
    diagonal = slice(None, None, arm.n + 1)  # the diagonal of a flattened n x n matrix
    solve, sqrt = np.linalg.solve, math.sqrt
    for _ in range(problem.max_iterations):
        if norm <= tolerance:
            break
        H = J.T @ J
        A = H.copy()
        A.flat[diagonal] += damping * (H.flat[diagonal] + 1e-9)
        trial = project(q - solve(A, J.T @ error))
        trial_error, trial_J = _residual(arm, fid, goal, trial)
        trial_norm = sqrt(trial_error @ trial_error)
        if trial_norm < norm:
            q, error, J, norm = trial, trial_error, trial_J, trial_norm
            damping = max(damping / 3.0, 1e-12)
            history.append(norm)
            if len(history) > STALL_STEPS and norm > 0.5 * history[-STALL_STEPS - 1]:
                break  # stalled: a local minimum, or crawling along a limit
        else:
            damping *= 4.0
            if damping > 1e12:
                break
    return q, norm


def sampling_box(lower: Vector, upper: Vector) -> tuple[Vector, Vector]:
    """(low, high), each (n,): where seeded states are drawn, within the joint limits: a finite
    limit's side of one turn (2 pi) when the other limit is infinite, [-pi, pi] when both are."""
    turn = 2.0 * np.pi
    low = np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), upper - turn, -np.pi))
    high = np.where(np.isfinite(upper), upper, low + turn)
    return low, high
