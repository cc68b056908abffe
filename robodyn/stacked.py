"""Stacked states: the Manipulator's dynamics and kinematics on N states at once.

Every method of the Manipulator that takes joint vectors also takes blocks of shape (N, n) (a
leading axis of states) and answers with a leading axis: ``arm.M(Q)`` is (N, n, n),
``arm.inverse_dynamics(Q, QD, QDD)`` is (N, n); the others (``task_space``, ``linearize``)
refuse a block with an InputError. Inputs are checked once per block (one ``np.isfinite`` over
it; a bad row is named by its index). RNEA-based quantities (ID, V, G) and ABA (FD) go through
Pinocchio's ``ModelPool`` with ``rneaInParallel`` / ``abaInParallel``; the rest loop over the
rows (Pinocchio batches nothing else), in a Data of the arm's :class:`Pools`, never in the
arm's own Data.

The decision is made once, by the argument check: ``arm.joints.single(x, name)`` (and
``single_config``, ``singles``) answers a checked vector for one state and None for a block; a
method given None sends its arguments here, to :func:`answer`, which checks them as blocks and
calls the function of this module that computes the rows. One state costs one ``is None``.

Threads: :func:`set_threads` (default 1). With k > 1 each kind and size of call runs with k
threads or one, whichever measures faster now (:mod:`robodyn.parallel`): k threads where they
pay (large blocks, an idle machine), one where they do not (small blocks, a busy neighbour:
OpenMP's spinning threads made two threads 2.4-4x slower than one there).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.checks import check_int, require_joints
from robodyn.errors import SingularInertiaError
from robodyn.friction import friction_law
from robodyn.parallel import ThreadChoice

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Matrix = NDArray[np.float64]
Answer = TypeVar("Answer")
_THREADS = 1
#: one thread or _THREADS, whichever runs each kind and size of call faster now
_CHOICE = ThreadChoice()
#: Fewer rows run on one thread: two gained nothing at 16 rows here, and measuring them beside
#: a busy process (a thread waiting for a core costs more than the call) cost 15 %.
MIN_THREADED_ROWS = 64
_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def set_threads(count: int) -> int:
    """Use ``count`` threads (>= 1) for stacked RNEA and ABA; returns the previous count.

    Raises:
        InputError: not an integer in 1..256.
    """
    global _THREADS
    previous, _THREADS = _THREADS, check_int(count, "count", minimum=1, maximum=256)
    return previous


def threads() -> int:
    """The thread count of stacked RNEA and ABA."""
    return _THREADS


class Pools:
    """One arm's machinery for stacked rows, owned by the arm (``arm.pools``, made on first
    use): Pinocchio ModelPools of its model, with gravity and a zero-gravity twin, for the
    parallel RNEA and ABA, and a Data of its own for the row-by-row loops.

    Attributes:
        model: the arm's model (the loops compute with it, in :attr:`data`).
        data: the Data of the row-by-row loops (not the arm's).
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()
        free = pin.Model(model)
        free.gravity = pin.Motion.Zero()
        self._pools = {True: pin.ModelPool(pin.Model(model), 1), False: pin.ModelPool(free, 1)}
        self._size = 1

    def pool(self, gravity: bool, count: int) -> Any:
        """The ModelPool with (``gravity``) or without gravity, holding at least ``count``
        Datas (the thread count of the call: read once by the caller, so a ``set_threads``
        from another Python thread cannot leave the pool smaller than the call)."""
        if self._size < count:
            for pool in self._pools.values():
                pool.resize(count)
            self._size = count
        return self._pools[gravity]


def answer(
    rows: Callable[..., Answer],
    arm: Any,
    values: Sequence[Any],
    names: Sequence[str],
    *rest: Any,
    width: int = 1,
) -> Answer:
    """``rows(arm, *blocks, *rest)`` for the stacked arguments ``values`` of a method (named
    ``names``), checked as blocks (N, width * n) with the first one's N.

    Raises:
        InputError: a value that is not such a block, or a bad row (named by its index).
    """
    first = arm.joints.rows(values[0], names[0], width=width)
    blocks = [first]
    blocks += [
        arm.joints.rows(v, name, len(first), width) for v, name in zip(values[1:], names[1:])
    ]
    return rows(arm, *blocks, *rest)


def configurations(arm: Manipulator, Q: Matrix) -> Matrix:
    """Pinocchio's configurations of the rows of Q, shape (N, nq)."""
    if arm.joints.identity_map:
        return Q
    return np.array([arm.joints.to_config(q) for q in Q])


def to_pinocchio(arm: Manipulator, Q: Matrix) -> Matrix:
    """Pinocchio's configurations of the rows of Q, shape (N, nq), a fresh array."""
    return np.array(configurations(arm, Q), dtype=np.float64)


# --- RNEA and ABA in parallel -----------------------------------------------------------------


def rnea(arm: Manipulator, Q: Matrix, QD: Matrix, QDD: Matrix, gravity: bool = True) -> Matrix:
    """RNEA of every row (no friction), shape (N, n)."""
    return _in_parallel(arm, gravity, "rnea", pin.rneaInParallel, Q, QD, QDD)


def _in_parallel(
    arm: Manipulator, gravity: bool, kind: str, call: Any, Q: Matrix, A: Matrix, B: Matrix
) -> Matrix:
    """``call(k, pool, configurations, A, B, out)`` (rneaInParallel, abaInParallel) on the rows,
    shape (N, n), with the thread count :data:`_CHOICE` picks for this ``kind`` and size of
    call (one below MIN_THREADED_ROWS rows)."""
    count = _THREADS if len(Q) >= MIN_THREADED_ROWS else 1  # read once: see Pools.pool
    models = arm.pools.pool(gravity, count)
    out = np.empty_like(A)
    config = configurations(arm, Q).T
    _CHOICE.run(
        (kind, len(Q).bit_length()),
        count,
        lambda k: call(k, models, config, A.T, B.T, out.T),
    )
    return out


def coriolis_vector(arm: Manipulator, Q: Matrix, QD: Matrix) -> Matrix:
    """V of every row, shape (N, n): RNEA at qdd = 0 on the zero-gravity twin."""
    return rnea(arm, Q, QD, np.zeros_like(QD), gravity=False)


def gravity(arm: Manipulator, Q: Matrix) -> Matrix:
    """G of every row, shape (N, n): RNEA at rest."""
    zero = np.zeros_like(Q)
    return rnea(arm, Q, zero, zero)


def friction(arm: Manipulator, QD: Matrix) -> Matrix:
    """F of every row, shape (N, n)."""
    law = friction_law(arm.damping, arm.friction)
    return np.zeros_like(QD) if law is None else np.asarray(law(QD), dtype=np.float64)


def inverse_dynamics(arm: Manipulator, Q: Matrix, QD: Matrix, QDD: Matrix) -> Matrix:
    """tau of every row, shape (N, n)."""
    law = friction_law(arm.damping, arm.friction)
    tau = rnea(arm, Q, QD, QDD)
    return tau if law is None else tau + law(QD)


def forward_dynamics(arm: Manipulator, Q: Matrix, QD: Matrix, TAU: Matrix) -> Matrix:
    """qdd of every row, shape (N, n).

    Raises:
        SingularInertiaError: M is singular at some row (the first is named).
    """
    out = accelerations(arm, Q, QD, TAU)
    bad = np.flatnonzero(~np.isfinite(out).all(axis=1))
    if len(bad):
        raise _singular(arm, Q, int(bad[0]))
    return out


def accelerations(arm: Manipulator, Q: Matrix, QD: Matrix, TAU: Matrix) -> Matrix:
    """qdd of every row without the singularity check: non-finite rows where M is singular
    (for batch integrators that stop those runs alone)."""
    law = friction_law(arm.damping, arm.friction)
    torque = np.ascontiguousarray(TAU if law is None else TAU - law(QD))
    return _in_parallel(arm, True, "aba", pin.abaInParallel, Q, QD, torque)


def _singular(arm: Manipulator, Q: Matrix, row: int) -> SingularInertiaError:
    """The error for M being singular at row ``row`` of Q."""
    error = SingularInertiaError.at(arm.name, Q[row])
    return SingularInertiaError(f"row {row}: {error}", q=Q[row])


# --- row by row, in the pools' Data -----------------------------------------------------------


def _loop(arm: Manipulator, function: Any, Q: Matrix, *blocks: Matrix) -> Matrix:
    """``function(model, data, config, *row)`` on every row, in the pools' Data, stacked."""
    pools = arm.pools
    model, data = pools.model, pools.data
    configs = configurations(arm, Q)
    return np.array(
        [function(model, data, config, *row) for config, *row in zip(configs, *blocks)],
        dtype=np.float64,
    )


def inertia(arm: Manipulator, Q: Matrix) -> Matrix:
    """M of every row, shape (N, n, n): CRBA row by row."""
    return _loop(arm, pin.crba, Q)


def coriolis(arm: Manipulator, Q: Matrix, QD: Matrix) -> Matrix:
    """C of every row, shape (N, n, n)."""
    return _loop(arm, pin.computeCoriolisMatrix, Q, QD)


def kinetic_energy(arm: Manipulator, Q: Matrix, QD: Matrix) -> Matrix:
    """T of every row, shape (N,), [J] (the armature's rotor energy included)."""
    return _loop(arm, pin.computeKineticEnergy, Q, QD)


def potential_energy(arm: Manipulator, Q: Matrix) -> Matrix:
    """P of every row, shape (N,), [J]."""
    return _loop(arm, pin.computePotentialEnergy, Q)


def inverse_inertia(arm: Manipulator, Q: Matrix) -> Matrix:
    """M^-1 of every row, shape (N, n, n), symmetric.

    Raises:
        SingularInertiaError: M is singular at some row (the first is named).
    """
    upper = _loop(arm, pin.computeMinverse, Q).reshape(len(Q), arm.n, arm.n)
    bad = np.flatnonzero(~np.isfinite(upper).all(axis=(1, 2)))
    if len(bad):
        raise _singular(arm, Q, int(bad[0]))
    upper = np.triu(upper)  # Pinocchio fills the upper triangle
    return np.asarray(upper + np.triu(upper, 1).swapaxes(1, 2), dtype=np.float64)


def frame_pose(arm: Manipulator, Q: Matrix, fid: int) -> Matrix:
    """T_wf of frame ``fid`` at every row, shape (N, 4, 4)."""

    def pose(model: Any, data: Any, config: Matrix) -> Any:
        pin.forwardKinematics(model, data, config)
        return pin.updateFramePlacement(model, data, fid).homogeneous

    return _loop(arm, pose, Q)


def jacobian(arm: Manipulator, Q: Matrix, fid: int) -> Matrix:
    """J of frame ``fid`` at every row, shape (N, 6, n), world axes."""
    J = _loop(arm, lambda m, d, c: pin.computeFrameJacobian(m, d, c, fid, _WORLD), Q)
    return J.reshape(len(Q), 6, arm.n)  # Pinocchio gives one joint's J as (6,)


def jacobian_dot_qd(arm: Manipulator, Q: Matrix, QD: Matrix, fid: int) -> Matrix:
    """Jdot qd of frame ``fid`` at every row, shape (N, 6), world axes."""

    def classical(model: Any, data: Any, config: Matrix, qd: Matrix) -> Any:
        pin.forwardKinematics(model, data, config, qd, np.zeros(arm.n))
        acceleration = pin.getFrameClassicalAcceleration(model, data, fid, _WORLD)
        return np.concatenate([acceleration.linear, acceleration.angular])

    return _loop(arm, classical, Q, QD)


def manipulability(arm: Manipulator, Q: Matrix, fid: int, rows: Sequence[int]) -> Matrix:
    """sqrt(det(J J^T)) of the rows ``rows`` of J at every row of Q, shape (N,)."""
    require_joints(arm, "manipulability")
    J = jacobian(arm, Q, fid)[:, list(rows)]
    return np.asarray(np.sqrt(np.maximum(np.linalg.det(J @ J.swapaxes(1, 2)), 0.0)))


def regressor(arm: Manipulator, Q: Matrix, *blocks: Matrix) -> Matrix:
    """W (regressor: blocks QD, QDD) or Y (reference_regressor: QD, QD_r, QDD_r) of every row,
    shape (N, n, 13 n), from robodyn.identification, in the pools' Data."""
    from robodyn import identification

    data = arm.pools.data
    if len(blocks) == 2:
        QD, QDD = blocks
        W = [identification.regressor(arm, *row, data=data) for row in zip(Q, QD, QDD)]
    else:
        QD, QD_R, QDD_R = blocks
        W = [
            identification.reference_regressor(arm, *row, data=data)
            for row in zip(Q, QD, QD_R, QDD_R)
        ]
    return np.array(W, dtype=np.float64)


# --- the state-variable forms (robodyn.statespace), from the blocks above ---------------------


def state_space(arm: Manipulator, X: Matrix) -> tuple[Matrix, Matrix]:
    """(f, g) of every state row x = [q; qd]: shapes (N, 2n) and (N, 2n, n)."""
    n = arm.n
    Q, QD = np.ascontiguousarray(X[:, :n]), np.ascontiguousarray(X[:, n:])
    f = np.hstack([QD, forward_dynamics(arm, Q, QD, np.zeros_like(QD))])
    g = np.concatenate([np.zeros((len(X), n, n)), inverse_inertia(arm, Q)], axis=1)
    return f, g


def momentum(arm: Manipulator, Q: Matrix, QD: Matrix) -> Matrix:
    """p = M qd of every row, shape (N, n)."""
    return np.asarray(np.einsum("kij,kj->ki", inertia(arm, Q), QD), dtype=np.float64)


def hamiltonian(arm: Manipulator, Q: Matrix, P: Matrix) -> Matrix:
    """H = p^T M^-1 p / 2 + P(q) of every row, shape (N,), [J]."""
    kinetic = 0.5 * np.einsum("ki,kij,kj->k", P, inverse_inertia(arm, Q), P)
    return np.asarray(kinetic + potential_energy(arm, Q), dtype=np.float64)


def hamiltonian_dynamics(
    arm: Manipulator, Q: Matrix, P: Matrix, TAU: Matrix
) -> tuple[Matrix, Matrix]:
    """(qdot, pdot) of every row, each (N, n): qdot = M^-1 p, pdot = C^T qdot - G + tau - F."""
    QDOT = np.einsum("kij,kj->ki", inverse_inertia(arm, Q), P)
    CT_qdot = np.einsum("kji,kj->ki", coriolis(arm, Q, QDOT), QDOT)
    PDOT = CT_qdot - gravity(arm, Q) + TAU - friction(arm, QDOT)
    return np.asarray(QDOT, dtype=np.float64), np.asarray(PDOT, dtype=np.float64)
