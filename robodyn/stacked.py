"""Stacked states: the Manipulator's dynamics and kinematics on N states at once.

Every method of the Manipulator that takes joint vectors also takes blocks of shape (N, n) (a
leading axis of states) and answers with a leading axis: ``arm.M(Q)`` is (N, n, n),
``arm.inverse_dynamics(Q, QD, QDD)`` is (N, n); the others (``task_space``, ``linearize``)
refuse a block with an InputError. Inputs are checked once per block (one ``np.isfinite`` over
it; a bad row is named by its index). RNEA-based quantities (ID, V, G) and ABA (FD) go through
Pinocchio's ``ModelPool`` with ``rneaInParallel`` / ``abaInParallel``; the rest loop over the
rows in Python (Pinocchio batches nothing else).

The dispatch is in one place, :func:`rows`: a method is written for one state, and its
argument check (``arm.joints.vector``) raises :class:`~robodyn.joints.Stacked` on the slow
path when it meets a block; the decorator catches it and answers for the block. A single state
never raises, so its cost is one thin call (a wrapper with the method's own signature).

Threads: :func:`set_threads` (default 1). With k > 1 each kind and size of call runs with k
threads or one, whichever measures faster now (:mod:`robodyn.parallel`): k threads where they
pay (large blocks, an idle machine), one where they do not (small blocks, a busy neighbour:
OpenMP's spinning threads made two threads 2.4-4x slower than one there).
"""

from __future__ import annotations

import functools
import inspect
import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar, cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from robodyn.checks import check_int
from robodyn.errors import SingularInertiaError
from robodyn.joints import Stacked
from robodyn.parallel import ThreadChoice

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Matrix = NDArray[np.float64]
Method = TypeVar("Method", bound=Callable[..., Any])
_THREADS = 1
#: one thread or _THREADS, whichever runs each kind and size of call faster now
_CHOICE = ThreadChoice()
#: Fewer rows run on one thread: two gained nothing at 16 rows here, and measuring them beside
#: a busy process (a thread waiting for a core costs more than the call) cost 15 %.
MIN_THREADED_ROWS = 64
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


def _pools(arm: Manipulator, count: int) -> dict[str, Any]:
    """The arm's ModelPools (with gravity, and a zero-gravity twin), made on first use, with
    at least ``count`` Datas (the thread count of the call: read once by the caller, so a
    ``set_threads`` from another Python thread cannot leave the pool smaller than the call)."""
    pools = _POOLS.get(arm)
    if pools is None:
        model = pin.Model(arm.model)
        free = pin.Model(model)
        free.gravity = pin.Motion.Zero()
        pools = {"gravity": pin.ModelPool(model, 1), "free": pin.ModelPool(free, 1), "size": 1}
        _POOLS[arm] = pools
    if pools["size"] < count:
        for key in ("gravity", "free"):
            pools[key].resize(count)
        pools["size"] = count
    return pools


def configurations(arm: Manipulator, Q: Matrix) -> Matrix:
    """Pinocchio's configurations of the rows of Q, shape (N, nq)."""
    if arm.joints.identity_map:
        return Q
    return np.array([arm.joints.to_config(q) for q in Q])


def rnea(arm: Manipulator, Q: Matrix, QD: Matrix, QDD: Matrix, gravity: bool = True) -> Matrix:
    """RNEA of every row (no friction), shape (N, n)."""
    pool = "gravity" if gravity else "free"
    return _in_parallel(arm, pool, "rnea", pin.rneaInParallel, Q, QD, QDD)


def _in_parallel(
    arm: Manipulator, pool: str, kind: str, call: Any, Q: Matrix, A: Matrix, B: Matrix
) -> Matrix:
    """``call(k, pool, configurations, A, B, out)`` (rneaInParallel, abaInParallel) on the rows,
    shape (N, n), with the thread count :data:`_CHOICE` picks for this ``kind`` and size of
    call (one below MIN_THREADED_ROWS rows)."""
    count = _THREADS if len(Q) >= MIN_THREADED_ROWS else 1  # read once: see _pools
    models = _pools(arm, count)[pool]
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


def to_pinocchio(arm: Manipulator, Q: Matrix) -> Matrix:
    """Pinocchio's configurations of the rows of Q, shape (N, nq), a fresh array."""
    return np.array(configurations(arm, Q), dtype=np.float64)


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
    torque = np.ascontiguousarray(TAU - friction(arm, QD) if _has_friction(arm) else TAU)
    return _in_parallel(arm, "gravity", "aba", pin.abaInParallel, Q, QD, torque)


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


def each(function: Any, *blocks: Matrix) -> Any:
    """``function`` on every row of the blocks, stacked: (N, ...); a function returning a
    tuple of arrays gives the tuple of their stacks."""
    results = [function(*row) for row in zip(*blocks)]
    if results and isinstance(results[0], tuple):
        return tuple(np.array(part, dtype=np.float64) for part in zip(*results))
    return np.array(results, dtype=np.float64)


def rows(
    *names: str, batch: Callable[..., Any] | None = None, width: int = 1, inline: bool = False
) -> Callable[[Method], Method]:
    """Decorator: the Manipulator method it wraps, written for one state, also takes stacked
    rows of its first arguments ``names`` (shape (N, width * n) each) and answers with a
    leading axis of N: ``batch(arm, *blocks, *rest)`` where given, else the method row by row.

    The wrapper has the method's own signature (keywords and defaults included): on one state
    it costs one Python call; only a block reaches the dispatch, through the Stacked that the
    method's argument check raises. With ``inline=True`` (the hot paths M, V, C, G, ID, FD,
    where even that call shows) there is no wrapper: the method is returned as it is, with the
    dispatch as its attribute ``stacked``, and catches the Stacked itself:
    ``except Stacked: return stacked.dispatch(Manipulator.M, self, q)``.
    """

    def decorate(single: Method) -> Method:
        count = len(names)

        def answer(arm: Manipulator, *args: Any) -> Any:
            blocks = checked_blocks(arm, args[:count], names, width)
            rest = args[count:]
            if batch is not None:
                return batch(arm, *blocks, *rest)
            return each(lambda *row: single(arm, *row, *rest), *blocks)

        if inline:
            single.stacked = answer  # type: ignore[attr-defined]
            return single
        return _thin_wrapper(single, answer)

    return decorate


def dispatch(method: Any, arm: Any, *args: Any) -> NDArray[np.float64]:
    """The stacked answer of an ``inline`` method (see :func:`rows`) for these arguments."""
    return cast(NDArray[np.float64], method.stacked(arm, *args))


def checked_blocks(
    arm: Manipulator, values: Any, names: tuple[str, ...], width: int = 1
) -> tuple[Matrix, ...]:
    """Checked blocks (N, width * n) of stacked arguments, all with the first one's N.

    Raises:
        InputError: a value that is not such a block, or a bad row (named by its index).
    """
    first = arm.joints.rows(values[0], names[0], width=width)
    rest = [arm.joints.rows(v, name, len(first), width) for v, name in zip(values[1:], names[1:])]
    return (first, *rest)


def _thin_wrapper(single: Method, answer: Callable[..., Any]) -> Method:
    """``single`` behind a function of the same signature that sends a Stacked to ``answer``
    (called with every argument, positionally). Written out as source because a generic
    ``*args, **kwargs`` wrapper costs ~0.2 us per call on the fast path, and this one ~0.02."""
    parameters = list(inspect.signature(single).parameters.values())
    if any(p.kind is not p.POSITIONAL_OR_KEYWORD for p in parameters):
        raise TypeError(f"{single.__name__}: stacked.rows takes plain parameters only")
    defaults = {f"_default_{p.name}": p.default for p in parameters if p.default is not p.empty}
    signature = ", ".join(
        p.name if p.default is p.empty else f"{p.name}=_default_{p.name}" for p in parameters
    )
    arguments = ", ".join(p.name for p in parameters)
    source = (
        f"def {single.__name__}({signature}):\n"
        f"    try:\n"
        f"        return _single({arguments})\n"
        f"    except _Stacked:\n"
        f"        return _answer({arguments})\n"
    )
    namespace = {"_single": single, "_answer": answer, "_Stacked": Stacked, **defaults}
    exec(source, namespace)  # noqa: S102 - source built above from the method's own names
    wrapper = functools.wraps(single)(namespace[single.__name__])
    return cast(Method, wrapper)
