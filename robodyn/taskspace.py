"""The arm's dynamics in task-space coordinates y (the book's section 2.5): :class:`TaskSpace`.

With y the coordinates ``axes`` of a frame (its position x, y, z and orientation rx, ry, rz in
world axes, or in a fixed camera's axes), ydot = J qd and ydd = J qdd + Jdot qd. From
M qdd + V + F + G = tau:

    M_y ydd + V_y + F_y + G_y = M_y J M^-1 tau,    M_y = (J M^-1 J^T)^-1,
    V_y = Jbar^T V - M_y Jdot qd,   F_y = Jbar^T F,   G_y = Jbar^T G,   Jbar = M^-1 J^T M_y.

Jbar is the dynamically consistent generalized inverse of J. For a square J (as many axes as
joints) Jbar^T = J^-T, M_y = J^-T M J^-1, and the right-hand side is the force f = J^-T tau: the
book's form. For a redundant arm (more joints than axes) it is the operational-space form; the
torque ``J^T f`` then produces f and leaves the null space of Jbar^T free.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from robodyn import kinematics
from robodyn.checks import checked_vector, require_joints, rigid_transform
from robodyn.errors import SingularInertiaError, SingularJacobianError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_jacobian: Callable[..., Matrix] = pin.computeFrameJacobian
_kinematics: Callable[..., Any] = pin.forwardKinematics
_classical: Callable[..., Any] = pin.getFrameClassicalAcceleration
_minverse: Callable[..., Matrix] = pin.computeMinverse
_gravity: Callable[..., Vector] = pin.computeGeneralizedGravity
_nle: Callable[..., Vector] = pin.nonLinearEffects
#: J counts as rank-deficient when the task-space mobility J M^-1 J^T has an eigenvalue at most
#: this fraction of its largest (about a singular value of J below 1e-6 of its largest, for a
#: well-conditioned M), or J has more rows than the arm has joints: beyond it M_y is rounding.
SINGULAR_RTOL = 1e-12


@dataclass(slots=True)
class TaskSpace:
    """The dynamics of one frame's task-space coordinates at one state (see the module).

    Attributes:
        J: task Jacobian, shape (m, n): ydot = J qd.
        M: task-space inertia M_y = (J M^-1 J^T)^-1, shape (m, m), symmetric positive definite.
        V: Coriolis and centripetal force V_y, shape (m,) (includes -M_y Jdot qd).
        F: friction F_y, shape (m,).
        G: gravity G_y, shape (m,).
        Jbar: dynamically consistent inverse M^-1 J^T M_y, shape (n, m).
        Jdot_qd: Jdot qd, shape (m,): ydd at qdd = 0.
        ydot: task velocity J qd, shape (m,).
        axes: the coordinates, names from x, y, z (frame origin, [m]), rx, ry, rz (angular, [rad]).
        frame: the frame's name.
    """

    J: Matrix
    M: Matrix
    V: Vector
    F: Vector
    G: Vector
    Jbar: Matrix
    Jdot_qd: Vector
    ydot: Vector
    axes: tuple[str, ...]
    frame: str

    def force(self, tau: ArrayLike) -> Vector:
        """The task force of joint torques tau (shape (n,)): Jbar^T tau, shape (m,) (J^-T tau
        for a square J)."""
        return np.asarray(
            self.Jbar.T @ checked_vector(tau, "tau", self.J.shape[1]), dtype=np.float64
        )

    def torque(self, f: ArrayLike) -> Vector:
        """Joint torques J^T f, shape (n,), producing the task force f (shape (m,))."""
        return np.asarray(self.J.T @ checked_vector(f, "f", self.J.shape[0]), dtype=np.float64)

    def kinetic_energy(self) -> float:
        """ydot^T M_y ydot / 2, [J]: the arm's kinetic energy when J is square."""
        return 0.5 * float(self.ydot @ self.M @ self.ydot)


def task_space(
    arm: Manipulator,
    q: ArrayLike,
    qd: ArrayLike,
    fid: int,
    rows: tuple[int, ...],
    expressed_in: ArrayLike | None = None,
) -> TaskSpace:
    """The task-space dynamics of frame ``fid``'s coordinates ``rows`` (indices into x, y, z,
    rx, ry, rz) at (q, qd); :meth:`Manipulator.task_space` resolves names and defaults.

    Args:
        q, qd: joint positions and velocities, shape (n,).
        fid: Pinocchio's frame index.
        rows: distinct, sorted indices of the task coordinates.
        expressed_in: T_wc, shape (4, 4), a fixed frame (a camera) whose axes the coordinates
            are expressed in (a rigid transform, see checks.rigid_transform); None: world axes.

    Raises:
        SingularJacobianError: J is rank-deficient at q (see SINGULAR_RTOL).
        SingularInertiaError: M(q) is singular.
        InputError: bad arguments, an arm without joints, a frame that no joint moves.
    """
    require_joints(arm, "task_space")
    q, qd = arm.joints.vector(q, "q"), arm.joints.vector(qd, "qd")
    model, data, config = arm.model, arm.data, arm.joints.to_config(q)
    # reshaped: Pinocchio hands a one-joint arm's (6, 1) Jacobian out as a vector (6,)
    J6 = np.reshape(_jacobian(model, data, config, fid, _WORLD), (6, arm.n))
    _kinematics(model, data, config, qd, arm.joints.zeros)
    acceleration = _classical(model, data, fid, _WORLD)
    Jdot6 = np.concatenate([acceleration.linear, acceleration.angular])
    if expressed_in is not None:
        R = rigid_transform(expressed_in, "expressed_in")[:3, :3]
        J6 = np.vstack([R.T @ J6[:3], R.T @ J6[3:]])
        Jdot6 = np.concatenate([R.T @ Jdot6[:3], R.T @ Jdot6[3:]])
    J, Jdot_qd = (J6, Jdot6) if len(rows) == 6 else (J6[list(rows)], Jdot6[list(rows)])
    X = _minverse(model, data, config) @ J.T  # M^-1 J^T (Pinocchio 4 fills M^-1 whole)
    # the task-space mobility J M^-1 J^T; eigh reads its lower triangle: M_y comes out symmetric
    values, vectors = np.linalg.eigh(J @ X)
    if len(rows) > arm.n or not values[0] > SINGULAR_RTOL * values[-1]:
        if not np.isfinite(X).all():
            raise SingularInertiaError.at(arm.name, q)
        kinematics.require_moving_frame(arm, fid, "task_space")  # not the axes' fault
        raise _singular(arm, J, q, [kinematics.AXES[i] for i in rows])
    M_y = (vectors / values) @ vectors.T
    Jbar = X @ M_y
    G = _gravity(model, data, config)
    V = _nle(model, data, config, qd) - G  # C qd + G, less G
    return TaskSpace(
        J=J,
        M=M_y,
        V=Jbar.T @ V - M_y @ Jdot_qd,
        F=Jbar.T @ arm.F(qd),
        G=Jbar.T @ G,
        Jbar=Jbar,
        Jdot_qd=Jdot_qd,
        ydot=J @ qd,
        axes=_names(rows),
        frame=_frame_name(model, fid),
    )


@functools.lru_cache(maxsize=64)
def _names(rows: tuple[int, ...]) -> tuple[str, ...]:
    return tuple(kinematics.AXES[i] for i in rows)


def _frame_name(model: pin.Model, fid: int) -> str:
    return str(model.frames[fid].name)


def _singular(arm: Manipulator, J: Matrix, q: Vector, axes: list[str]) -> SingularJacobianError:
    m, n = J.shape
    values = np.linalg.svd(J, compute_uv=False)
    smallest = float(values.min()) if m <= n else 0.0
    why = (
        f"{m} task axes but only {n} joints"
        if m > n
        else f"its smallest singular value is {smallest:.3g} (largest {values.max():.3g})"
    )
    return SingularJacobianError(
        f"J of {arm.name} for axes {', '.join(axes)} is rank-deficient at q = "
        f"{np.array2string(q, precision=6)}: {why}; the task-space inertia (J M^-1 J^T)^-1 "
        f"needs J M^-1 J^T's eigenvalues above {SINGULAR_RTOL:g} of its largest: move away "
        "from the singularity or choose fewer axes",
        q=q.copy(),
        smallest_singular_value=smallest,
    )
