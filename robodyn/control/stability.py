"""Whether a sampled PD-type law's velocity gain is stable on the arm it drives.

A joint of inertia m under tau = -Kp q - Kv qd, sampled every T seconds and held (zero-order
hold), steps x = (q, qd) by A = [[1 - a/2, T (1 - b/2)], [-a/T, 1 - b]] with a = Kp T^2 / m,
b = Kv T / m: trace 2 - a/2 - b, determinant 1 - b + a/2. Jury's test puts both poles inside
the unit circle iff a/2 < b < 2 (the third condition, b < 2 + a/2, follows): whatever Kp,
the loop is unstable once Kv T / m >= 2, and then chatters between +-effort under limits.
:func:`warn_unstable_gains` applies this per joint with m = M_jj(q0), the arm's own inertia
(the coupling through M's off-diagonal terms and the arm's own damping are left out).

Where every joint passes, :func:`loop_radius` checks the whole sampled loop: the arm
linearized at rest at q0 (M(q0) with its coupling, the joints' damping, the slope of G for a
law that does not cancel it), stepped exactly over a period with the torque held, the law
seeing the measurement ``delay`` samples late and, by default, the velocity as the encoder's
difference (y_k - y_(k-1)) / T (rd.Sensor), a PID's integral summed every period. Its spectral
radius >= 1 warns too, with the largest factor on the gains that makes it stable.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.control.joint import PD, PDGravity
from robodyn.control.pid import PID
from robodyn.errors import RobodynWarning, user_stacklevel

Array = NDArray[np.float64]

#: The laws whose Kv multiplies -qd straight into the torque (computed torque scales it by M).
SAMPLED_PD = (PD, PID)


def unstable_gains(Kv: Any, inertia: Array, period: float) -> tuple[Array, Array]:
    """(Kv T / M_jj, the largest stable gain 2 M_jj / T), each of inertia's shape ((n,) or
    (B, n)); Kv a scalar, (n,) or (B, n) [N m s/rad]. The loop at joint j is unstable where
    the first is > 2."""
    inertia = np.asarray(inertia, dtype=float)
    gain = np.broadcast_to(np.asarray(Kv, dtype=float), inertia.shape)
    return gain * period / inertia, 2.0 * inertia / period


def loop_radius(
    M: Array,
    damping: Array,
    stiffness: Array,
    gains: tuple[Array, Array, Array],
    period: float,
    delay: int = 0,
    differenced: bool = False,
) -> float:
    """The spectral radius of the sampled loop x_(k+1) = Phi x_k + Gamma u_k (exact over the
    period T, u held) of M qdd + D qd + K q = u, under u_k = -Kp y_k - Kv yd_k + Ki z_k with
    y_k = q_(k-delay), yd_k its velocity (the true one, or the difference (y_k - y_(k-1)) / T
    when ``differenced``) and z_(k+1) = z_k - T y_k. M, D, K: (n, n); gains (Kp, Kv, Ki), each
    (n,). The loop is stable iff the radius is < 1."""
    import scipy.linalg  # off the import of robodyn (tests/test_init.py)

    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.zeros((3 * n, 3 * n))  # d/dt (q, qd) = A (q, qd) + B u, u in the last block
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Minv @ stiffness
    A[n : 2 * n, n : 2 * n] = -Minv @ damping
    A[n : 2 * n, 2 * n :] = Minv
    step = scipy.linalg.expm(A * period)
    Phi, Gamma = step[: 2 * n, : 2 * n], step[: 2 * n, 2 * n :]
    Kp, Kv, Ki = (np.diag(np.asarray(g, dtype=float)) for g in gains)
    lag = delay + 1  # the states kept: x_k ... x_(k - lag), then z (for an integral gain)
    integral = n if np.any(Ki) else 0
    size = 2 * n * (lag + 1) + integral
    T = np.zeros((size, size))

    def x(i: int) -> slice:  # x_(k-i) in the stacked state
        return slice(2 * n * i, 2 * n * (i + 1))

    seen, before = 2 * n * delay, 2 * n * (delay + 1)  # where q_(k-delay), q_(k-delay-1) sit
    law = np.zeros((n, size))  # u_k = law @ state
    law[:, seen : seen + n] -= Kp
    if differenced:
        law[:, seen : seen + n] -= Kv / period
        law[:, before : before + n] += Kv / period
    else:
        law[:, seen + n : seen + 2 * n] -= Kv
    if integral:
        law[:, -n:] += Ki
    T[x(0), x(0)] = Phi
    T[x(0), :] += Gamma @ law
    for i in range(1, lag + 1):
        T[x(i), x(i - 1)] = np.eye(2 * n)
    if integral:
        T[-n:, -n:] = np.eye(n)
        T[-n:, seen : seen + n] -= period * np.eye(n)
    return float(np.abs(np.linalg.eigvals(T)).max())


def largest_stable_scale(radius: Any, low: float = 1e-4, steps: int = 40) -> float | None:
    """The largest s in (0, 1] with radius(s) < 1 by bisection (radius: the loop's spectral
    radius with the gains times s); None when even s = ``low`` is unstable."""
    if radius(low) >= 1.0:
        return None
    stable, unstable = low, 1.0
    for _ in range(steps):
        middle = np.sqrt(stable * unstable)
        stable, unstable = (middle, unstable) if radius(middle) < 1.0 else (stable, middle)
    return float(stable)


def warn_unstable_gains(
    model: Any,
    controller: Any,
    Q0: Array,
    period: float | None,
    models: Any = None,
    sensor: Any = None,
) -> None:
    """Warn (RobodynWarning) before a sampled run whose PD-type law (rd.control.PD,
    PDGravity, PID) has Kv T / M_jj(q0) > 2 at some joint of a bare arm, naming the joints and
    the largest stable gain 2 M_jj / T, or Kp T >= 2 Kv there (a/2 >= b: the loop oscillates
    whatever the inertia); nothing for continuous control, other laws or a plant (its inputs
    are no torques). Q0: the start rows, shape (B, n); models: one arm per row (a batch of
    variants), or None for ``model`` in every row; sensor: the run's rd.Sensor (its delay and
    velocity) or None. Where every joint passes, the whole sampled loop is checked
    (:func:`loop_radius`) for the first distinct start rows."""
    if period is None or not isinstance(controller, SAMPLED_PD):
        return
    if getattr(model, "actuators", None) is not None or not hasattr(model, "M"):
        return
    Q0 = np.asarray(Q0, dtype=float)
    if models is not None:
        diagonal = np.array([np.diag(arm.M(q)) for arm, q in zip(models, Q0)])
    else:
        starts, index = np.unique(Q0, axis=0, return_inverse=True)
        diagonal = np.array([np.diag(model.M(q)) for q in starts])[np.ravel(index)]  # (B, n)
    Kv = np.asarray(controller.Kv, dtype=float)
    Kp = np.asarray(controller.Kp, dtype=float)
    if any(K.ndim == 2 and K.shape[0] != diagonal.shape[0] for K in (Kv, Kp)):
        return  # per-run gains for another row count: the run refuses them itself
    _warn_oscillating(controller, Kp, Kv, diagonal.shape, period, model)
    ratio, largest = unstable_gains(Kv, diagonal, period)
    unstable = ratio > 2.0
    if not unstable.any():
        _warn_coupled(model, controller, Q0, period, models, sensor)
        return
    names = list(getattr(model, "joint_names", [f"joint {j}" for j in range(model.n)]))
    gain = np.broadcast_to(Kv, ratio.shape)
    phrases = []
    for j in np.flatnonzero(unstable.any(axis=0)):
        b = int(np.argmax(ratio[:, j]))
        rows = np.flatnonzero(unstable[:, j])
        shown = ", ".join(str(r) for r in rows[:10]) + (", ..." if rows.size > 10 else "")
        where = f" (rows {shown}: {rows.size} of {ratio.shape[0]})" if ratio.shape[0] > 1 else ""
        phrases.append(
            f"{names[j]}{where}: Kv T / M_jj(q0) = {gain[b, j]:.4g} x {period:g} / "
            f"{diagonal[b, j]:.4g} = {ratio[b, j]:.3g}; the largest stable Kv there is "
            f"2 M_jj / T = {largest[:, j].min():.4g}"
        )
    warnings.warn(
        f"{type(controller).__name__} sampled every T = {period:g} s is unstable on this arm "
        "(a sampled PD needs Kv T / M_jj < 2 on every joint, or it chatters: between "
        "+-effort under limits): " + "; ".join(phrases) + ". Scale the gains by each joint's "
        "inertia (Kv = c * np.diag(arm.M(q0)) with c T < 2), or sample faster",
        RobodynWarning,
        stacklevel=user_stacklevel(),
    )


def _warn_oscillating(
    controller: Any, Kp: Array, Kv: Array, shape: tuple[int, ...], period: float, model: Any
) -> None:
    """Warn where Kp T >= 2 Kv (a/2 >= b): the sampled loop is unstable at any inertia."""
    kp, kv = np.broadcast_to(Kp, shape), np.broadcast_to(Kv, shape)
    bad = (kp * period >= 2.0 * kv) & (kp > 0.0)
    if not bad.any():
        return
    names = list(getattr(model, "joint_names", [f"joint {j}" for j in range(shape[1])]))
    phrases = []
    for j in np.flatnonzero(bad.any(axis=0)):
        b = int(np.argmax(bad[:, j]))
        phrases.append(
            f"{names[j]}: Kp T = {kp[b, j]:.4g} x {period:g} = {kp[b, j] * period:.4g} >= "
            f"2 Kv = {2 * kv[b, j]:.4g}; the largest stable Kp there is 2 Kv / T = "
            f"{2 * kv[b, j] / period:.4g}"
        )
    warnings.warn(
        f"{type(controller).__name__} sampled every T = {period:g} s is unstable on this arm "
        "(a sampled PD needs Kp T < 2 Kv on every joint, whatever its inertia): "
        + "; ".join(phrases)
        + ". Raise Kv, lower Kp, or sample faster",
        RobodynWarning,
        stacklevel=user_stacklevel(),
    )


#: Most distinct start rows whose whole sampled loop is checked.
MAX_LOOP_ROWS = 16


def _warn_coupled(
    model: Any, controller: Any, Q0: Array, period: float, models: Any, sensor: Any
) -> None:
    """Warn when the whole sampled loop (:func:`loop_radius`) is unstable at a start row."""
    if not hasattr(model, "description") or not hasattr(model, "G"):
        return
    delay = int(getattr(sensor, "delay", 0)) if sensor is not None else 0
    differenced = sensor is not None and not getattr(sensor, "true_velocity", False)
    B, n = Q0.shape
    Kp, Kv = (
        np.broadcast_to(np.asarray(g, dtype=float), (B, n)) for g in (controller.Kp, controller.Kv)
    )
    Ki = np.broadcast_to(np.asarray(getattr(controller, "Ki", 0.0), dtype=float), (B, n))
    seen: set[bytes] = set()
    for b in range(B):
        arm = models[b] if models is not None else model
        key = Q0[b].tobytes() + Kp[b].tobytes() + Kv[b].tobytes() + Ki[b].tobytes()
        if models is None and key in seen:
            continue
        seen.add(key)
        if len(seen) > MAX_LOOP_ROWS:
            return
        M = np.asarray(arm.M(Q0[b]), dtype=float)
        D = np.diag(np.asarray(arm.description.damping, dtype=float))
        K = np.zeros((n, n)) if isinstance(controller, PDGravity) else _gravity_slope(arm, Q0[b])

        gains = (Kp[b], Kv[b], Ki[b])
        radius = _scaled(M, D, K, gains, period, delay, differenced)

        rho = radius(1.0)
        if rho < 1.0:
            continue
        scale = largest_stable_scale(radius)
        where = f" (row {b})" if B > 1 else ""
        late = f", seeing q {delay} samples late" if delay else ""
        velocity = ", the velocity from encoder differences" if differenced else ""
        fix = (
            f"the gains times {scale:.3g} are stable there"
            if scale is not None
            else "no smaller gains make it stable"
        )
        warnings.warn(
            f"{type(controller).__name__} sampled every T = {period:g} s{late}{velocity} is "
            f"unstable on this arm at q0{where}: every joint passes Kv T / M_jj < 2, but the "
            f"whole sampled loop (M(q0) with its coupling, the joints' damping) has spectral "
            f"radius {rho:.4g} >= 1; {fix}. Lower the gains, cut the delay, or sample faster",
            RobodynWarning,
            stacklevel=user_stacklevel(),
        )
        return


def _scaled(
    M: Array,
    D: Array,
    K: Array,
    gains: tuple[Array, Array, Array],
    period: float,
    delay: int,
    differenced: bool,
) -> Callable[[float], float]:
    """s -> the loop's radius with every gain times s."""
    return lambda s: loop_radius(M, D, K, tuple(s * g for g in gains), period, delay, differenced)  # type: ignore[arg-type]


def _gravity_slope(arm: Any, q: Array, step: float = 1e-6) -> Array:
    """dG/dq at q by central differences, (n, n) [N m/rad]."""
    n = q.size
    slope = np.empty((n, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = step
        slope[:, j] = (np.asarray(arm.G(q + dq)) - np.asarray(arm.G(q - dq))) / (2 * step)
    return slope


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


def warn_stiff_gains(
    model: Any, controller: Any, Q0: Array, dt: float, method: str, period: float | None
) -> None:
    """Warn (RobodynWarning) before a run whose continuous PD-type law (PD, PDGravity, PID)
    makes the loop, linearized at the first start row, too stiff for RK4 at ``dt`` (its step's
    spectral radius > 1: the run would blow up), with the largest dt that integrates it."""
    if period is not None or method != "rk4" or not isinstance(controller, SAMPLED_PD):
        return
    if getattr(model, "actuators", None) is not None or not hasattr(model, "description"):
        return
    q0 = np.asarray(Q0, dtype=float)[0]
    n = q0.size
    gains = []
    for value in (controller.Kp, controller.Kv, getattr(controller, "Ki", 0.0)):
        gain = np.asarray(value, dtype=float)
        gains.append(np.broadcast_to(gain if gain.ndim < 2 else gain[0], (n,)))
    M = np.asarray(model.M(q0), dtype=float)
    D = np.diag(np.asarray(model.description.damping, dtype=float))
    K = np.zeros((n, n)) if isinstance(controller, PDGravity) else _gravity_slope(model, q0)
    A = continuous_loop(M, D, K, tuple(gains))
    modes: NDArray[np.complex128] = np.linalg.eigvals(A).astype(np.complex128)
    modes = modes[modes.real < 0.0]  # the loop's own growing modes are physics, not RK4's
    if not modes.size or _rk4_growth(modes, dt) <= 1.0 + 1e-9:
        return
    fastest = float(np.abs(modes).max())
    low, high = 0.0, dt
    for _ in range(50):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if _rk4_growth(modes, middle) <= 1.0 + 1e-9 else (low, middle)
    warnings.warn(
        f"{type(controller).__name__} with these gains makes the loop too stiff for RK4 at "
        f"dt = {dt:g} s: its fastest mode at q0 has |lambda| = {fastest:.4g} 1/s, |lambda| dt "
        f"= {fastest * dt:.3g} (RK4 needs about < {RK4_REAL_REACH}); the run would blow up. "
        f"Take dt <= {low:.3g} s, lower the gains (scale them by each joint's inertia), or "
        'integrate with method="Radau"',
        RobodynWarning,
        stacklevel=user_stacklevel(),
    )


def _rk4_growth(modes: NDArray[np.complex128], dt: float) -> float:
    """max |R(dt lambda)| over the modes lambda (R: RK4's stability polynomial)."""
    z = dt * modes
    return float(np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24).max())
