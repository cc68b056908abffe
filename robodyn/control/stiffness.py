"""Whether an RK4 run's loop is too stiff for RK4 at its step: :func:`warn_stiff_gains` warns
before a run whose loop (the arm's own, linearized at rest at a start row, or under a
continuous PD-type law's gains) has a decaying mode outside RK4's stability region at dt,
naming the cause (the joints' damping or the gains) and the largest dt that integrates it.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.control.joint import PDGravity
from robodyn.control.stability import MAX_LOOP_ROWS, SAMPLED_PD, gravity_slope, joint_damping
from robodyn.errors import RobodynWarning, user_stacklevel

Array = NDArray[np.float64]

#: RK4's stability region reaches |h lambda| = 2.785 on the negative real axis.
RK4_REAL_REACH = 2.785


def rk4_radius(A: Array, dt: float) -> float:
    """The spectral radius of RK4's step on x' = A x: R(dt A) with R(z) = 1 + z + z^2/2 +
    z^3/6 + z^4/24 (the integration is stable iff it is <= 1 for a stable A)."""
    Z = dt * A
    step = np.eye(len(A))
    term = np.eye(len(A))
    for k in range(1, 5):
        term = term @ Z / k
        step = step + term
    return float(np.abs(np.linalg.eigvals(step)).max())


def continuous_loop(M: Array, damping: Array, stiffness: Array, gains: tuple[Array, ...]) -> Array:
    """A of the linearized continuous loop x' = A x, x = (q, qd[, z]): M qdd + D qd + K q =
    -Kp q - Kv qd + Ki z, z' = -q (an integral gain adds z)."""
    n = M.shape[0]
    Kp, Kv, Ki = (np.diag(np.asarray(g, dtype=float)) for g in gains)
    Minv = np.linalg.inv(M)
    size = 3 * n if np.any(Ki) else 2 * n
    A = np.zeros((size, size))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Minv @ (Kp + stiffness)
    A[n : 2 * n, n : 2 * n] = -Minv @ (Kv + damping)
    if size > 2 * n:
        A[n : 2 * n, 2 * n :] = Minv @ Ki
        A[2 * n :, :n] = -np.eye(n)
    return A


#: A largest RK4 step below this is no practical step [s].
PRACTICAL_DT = 1e-9


def warn_stiff_gains(
    model: Any,
    controller: Any,
    Q0: Array,
    dt: float,
    method: str,
    period: float | None,
    models: Any = None,
) -> None:
    """Warn (RobodynWarning) before an RK4 run of a bare arm whose loop, linearized at a start
    row, is too stiff for RK4 at ``dt`` (its step's spectral radius > 1 on a decaying mode:
    the run would blow up), naming the cause and the largest dt that integrates it.

    The loop is the arm's own (its joints' damping, the slope of G) under a continuous
    PD-type law's gains (PD, PDGravity, PID), or alone: without a controller, and with a
    sampled one (its torque is held over each step). The cause: the joints' damping where the
    loop without the gains is already too stiff, else the gains (the fastest mode with and
    without them). A continuous law of another kind is not checked. One eigenvalue problem
    (O(n^3)) per distinct start row, the first :data:`MAX_LOOP_ROWS` of them, before the run.
    """
    if method != "rk4" or getattr(model, "actuators", None) is not None:
        return
    if not hasattr(model, "M") or not hasattr(model, "G"):
        return
    continuous = period is None and controller is not None
    if continuous and not isinstance(controller, SAMPLED_PD):
        return
    Q0 = np.asarray(Q0, dtype=float)
    B, n = Q0.shape
    arms = list(models) if models is not None else [model] * B
    gains = np.zeros((3, B, n))
    if continuous:
        for i, value in enumerate((controller.Kp, controller.Kv, getattr(controller, "Ki", 0))):
            gain = np.asarray(value, dtype=float)
            if gain.ndim == 2 and gain.shape[0] != B:
                return  # per-run gains for another row count: the run refuses them itself
            gains[i] = np.broadcast_to(gain, (B, n))
    verdicts: dict[bytes, Any] = {}
    stiff: list[int] = []  # the rows too stiff, of the first MAX_LOOP_ROWS distinct ones
    worst: tuple[float, int, Any] | None = None
    for b in range(B):
        key = Q0[b].tobytes() + gains[:, b].tobytes()
        key += b"" if arms[b] is model else str(b).encode()
        if key not in verdicts:
            if len(verdicts) >= MAX_LOOP_ROWS:
                continue
            try:
                verdict = _rk4_verdict(arms[b], controller, Q0[b], gains[:, b], dt, continuous)
            except np.linalg.LinAlgError:
                verdict = None  # M(q0) singular: the run stops that row itself
            verdicts[key] = verdict
        verdict = verdicts[key]
        if verdict is None:
            continue
        stiff.append(b)
        if worst is None or verdict[0] < worst[0]:
            worst = (verdict[0], b, verdict)
    if worst is None:
        return
    _, b, (largest, fastest, passive, joint) = worst
    names = list(getattr(model, "joint_names", [f"joint {j}" for j in range(n)]))
    shown = ", ".join(str(r) for r in stiff[:10]) + (", ..." if len(stiff) > 10 else "")
    where = f" (row {b})" if B > 1 else ""
    if len(stiff) > 1:
        where = f" (rows {shown}: {len(stiff)} of {B}; the numbers of row {b}, the stiffest)"
    damping = joint_damping(arms[b], n)
    inertia = float(np.asarray(arms[b].M(Q0[b]), dtype=float)[joint, joint])
    own = (
        f"{names[joint]}'s damping {damping[joint]:.4g} N m s/rad on M_jj(q0) = {inertia:.4g} "
        f"kg m^2, D / M_jj = {damping[joint] / inertia:.4g} 1/s"
    )
    kind = type(controller).__name__ if controller is not None else "the free arm"
    if passive[1]:  # the loop without the gains is already too stiff
        cause = (
            f"the joints' damping makes it so: without any gains its fastest mode has |lambda| "
            f"= {passive[0]:.4g} 1/s ({own})"
        )
        free = "free " if controller is None else ""
        under = f" under {kind}" if controller is not None else ""
        subject = f"The arm's joint damping makes the {free}run{where}{under}"
        lower = 'integrate damping this stiff implicitly: method="Radau" (MuJoCo\'s implicit'
        lower += " integrators do)"
    else:
        cause = (
            f"the gains make it so: without them its fastest mode has |lambda| = "
            f"{passive[0]:.4g} 1/s, which RK4 takes at this dt"
        )
        subject = f"{kind} with these gains makes the loop{where}"
        lower = (
            "lower the gains (scale them by each joint's inertia), or integrate with "
            'method="Radau"'
        )
    if not np.isfinite(largest) or largest < PRACTICAL_DT:
        step = (
            "No step is small enough: the rates overflow"
            if not np.isfinite(fastest)
            else f"No practical step is small enough (RK4 would need dt <= {largest:.3g} s): "
            "these gains are beyond RK4 at any practical dt"
        )
        advice = f"{step}; {lower}"
    else:
        advice = f"Take dt <= {largest:.4g} s, or {lower}"
    warnings.warn(
        f"{subject} too stiff for RK4 at dt = {dt:g} s: its fastest mode at q0 has |lambda| = "
        f"{fastest:.4g} 1/s, |lambda| dt = {fastest * dt:.3g} (RK4 needs about < "
        f"{RK4_REAL_REACH}); {cause}; the run would blow up. {advice}",
        RobodynWarning,
        stacklevel=user_stacklevel(),
    )


def _rk4_verdict(
    arm: Any, controller: Any, q0: Array, gains: Array, dt: float, continuous: bool
) -> tuple[float, float, tuple[float, bool], int] | None:
    """None where RK4 takes the loop at q0 at ``dt``, else (the largest dt that takes it, its
    fastest decaying mode's |lambda|, (the loop without the gains' fastest |lambda|, whether
    that is too stiff alone), the joint that mode moves most)."""
    n = q0.size
    M = np.asarray(arm.M(q0), dtype=float)
    D = np.diag(joint_damping(arm, n))
    slope = gravity_slope(arm, q0)
    law_K = np.zeros((n, n)) if isinstance(controller, PDGravity) and continuous else slope
    with np.errstate(all="ignore"):
        loop = continuous_loop(M, D, law_K, (gains[0], gains[1], gains[2]))
        alone = continuous_loop(M, D, slope, (np.zeros(n),) * 3)
    if not np.isfinite(loop).all():
        return 0.0, float("inf"), (float(np.abs(np.linalg.eigvals(alone)).max()), False), 0
    modes, vectors = _decaying(loop)
    if not modes.size or _rk4_growth(modes, dt) <= 1.0 + 1e-9:
        return None
    fastest = float(np.abs(modes).max())
    free, free_vectors = _decaying(alone)
    stiff_alone = bool(free.size) and _rk4_growth(free, dt) > 1.0 + 1e-9
    which = free_vectors if stiff_alone else vectors
    rates = free if stiff_alone else modes
    joint = int(np.argmax(np.abs(which[:n, int(np.argmax(np.abs(rates)))])))
    speed = float(np.abs(np.linalg.eigvals(alone)).max())
    return _largest_rk4_dt(modes), fastest, (speed, stiff_alone), joint


def _decaying(A: Array) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """The decaying modes of x' = A x (Re lambda < 0) and their eigenvectors (columns): the
    loop's own growing modes are physics, not RK4's."""
    values, vectors = np.linalg.eig(A)
    keep = values.real < 0.0
    return values[keep].astype(np.complex128), vectors[:, keep].astype(np.complex128)


def _largest_rk4_dt(modes: NDArray[np.complex128]) -> float:
    """The largest h with |R(h lambda)| <= 1 on every mode: per mode the reach r of RK4's
    stability region along lambda's direction (bisection on r in [0, 3]: the region lies
    inside |z| < 3), over |lambda| (no underflow for huge rates)."""
    size = np.abs(modes)
    direction = modes / size
    low, high = np.zeros(size.shape), np.full(size.shape, 3.0)
    for _ in range(60):
        middle = 0.5 * (low + high)
        z = middle * direction
        inside = np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) <= 1.0 + 1e-12
        low, high = np.where(inside, middle, low), np.where(inside, high, middle)
    return float((low / size).min())


def _rk4_growth(modes: NDArray[np.complex128], dt: float) -> float:
    """max |R(dt lambda)| over the modes lambda (R: RK4's stability polynomial)."""
    z = dt * modes
    with np.errstate(all="ignore"):  # a huge rate: inf (or NaN), both beyond RK4
        growth = np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
    return float(np.nan_to_num(growth, nan=np.inf).max())
