"""Stacked states: the Manipulator's dynamics and kinematics on N states at once.

Every method of the Manipulator that takes joint vectors also takes blocks of shape (N, n) (a
leading axis of states) and answers with a leading axis: ``arm.M(Q)`` is (N, n, n),
``arm.inverse_dynamics(Q, QD, QDD)`` is (N, n). Inputs are checked once per block (one
``np.isfinite`` over it; a bad row is named by its index). RNEA-based quantities (ID, V, G) and
ABA (FD) go through Pinocchio's ``ModelPool`` with ``rneaInParallel`` / ``abaInParallel``; the
rest loop over the rows in Python (Pinocchio batches nothing else).

Threads: :func:`set_threads` (default 1: on this 2-core machine OpenMP's spin-wait made two
threads 3-10x slower than one for N <= 1000).
"""

from __future__ import annotations

import weakref
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.checks import check_int
from robodyn.errors import SingularInertiaError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Matrix = NDArray[np.float64]
_THREADS = 1
_POOLS: weakref.WeakKeyDictionary[Any, dict[str, Any]] = weakref.WeakKeyDictionary()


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


def _pools(arm: Manipulator) -> dict[str, Any]:
    """The arm's ModelPools (with gravity, and a zero-gravity twin), made on first use."""
    pools = _POOLS.get(arm)
    if pools is None:
        model = pin.Model(arm.model)
        free = pin.Model(model)
        free.gravity = pin.Motion.Zero()
        pools = {"gravity": pin.ModelPool(model, 1), "free": pin.ModelPool(free, 1), "size": 1}
        _POOLS[arm] = pools
    if pools["size"] < _THREADS:
        for key in ("gravity", "free"):
            pools[key].resize(_THREADS)
        pools["size"] = _THREADS
    return pools


def configurations(arm: Manipulator, Q: Matrix) -> Matrix:
    """Pinocchio's configurations of the rows of Q, shape (N, nq)."""
    if arm.joints.identity_map:
        return Q
    return np.array([arm.joints.to_config(q) for q in Q])


def rnea(arm: Manipulator, Q: Matrix, QD: Matrix, QDD: Matrix, gravity: bool = True) -> Matrix:
    """RNEA of every row (no friction), shape (N, n)."""
    pool = _pools(arm)["gravity" if gravity else "free"]
    out = np.empty_like(QD)
    pin.rneaInParallel(_THREADS, pool, configurations(arm, Q).T, QD.T, QDD.T, out.T)
    return out


def friction(arm: Manipulator, QD: Matrix) -> Matrix:
    """F of every row, shape (N, n)."""
    return np.asarray(arm.damping * QD + arm.friction * np.sign(QD), dtype=np.float64)


def _has_friction(arm: Manipulator) -> bool:
    return bool(arm.damping.any() or arm.friction.any())


def inverse_dynamics(arm: Manipulator, Q: Matrix, QD: Matrix, QDD: Matrix) -> Matrix:
    tau = rnea(arm, Q, QD, QDD)
    return tau + friction(arm, QD) if _has_friction(arm) else tau


def forward_dynamics(arm: Manipulator, Q: Matrix, QD: Matrix, TAU: Matrix) -> Matrix:
    """qdd of every row, shape (N, n).

    Raises:
        SingularInertiaError: M is singular at some row (the first is named).
    """
    out = accelerations(arm, Q, QD, TAU)
    bad = np.flatnonzero(~np.isfinite(out).all(axis=1))
    if len(bad):
        row = int(bad[0])
        error = SingularInertiaError.at(arm.name, Q[row])
        raise SingularInertiaError(f"row {row}: {error}", q=Q[row]) from None
    return out


def accelerations(arm: Manipulator, Q: Matrix, QD: Matrix, TAU: Matrix) -> Matrix:
    """qdd of every row without the singularity check: non-finite rows where M is singular
    (for batch integrators that stop those runs alone)."""
    out = np.empty_like(QD)
    torque = np.ascontiguousarray(TAU - friction(arm, QD) if _has_friction(arm) else TAU)
    pool = _pools(arm)["gravity"]
    pin.abaInParallel(_THREADS, pool, configurations(arm, Q).T, QD.T, torque.T, out.T)
    return out


def inertia(arm: Manipulator, Q: Matrix) -> Matrix:
    """M of every row, shape (N, n, n): CRBA in a loop without per-row checks."""
    model, data, crba = arm.model, arm.data, pin.crba
    return np.array([crba(model, data, config) for config in configurations(arm, Q)])


def coriolis(arm: Manipulator, Q: Matrix, QD: Matrix) -> Matrix:
    """C of every row, shape (N, n, n)."""
    model, data, coriolis_matrix = arm.model, arm.data, pin.computeCoriolisMatrix
    return np.array(
        [coriolis_matrix(model, data, config, qd) for config, qd in zip(configurations(arm, Q), QD)]
    )


def each(function: Any, *blocks: Matrix) -> NDArray[Any]:
    """``function`` on every row of the blocks, stacked: (N, ...)."""
    return np.array([function(*row) for row in zip(*blocks)], dtype=np.float64)
