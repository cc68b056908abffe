"""Whether a sampled PD-type law's velocity gain is stable on the arm it drives.

A joint of inertia m under tau = -Kp q - Kv qd, sampled every T seconds and held (zero-order
hold), steps x = (q, qd) by A = [[1 - a/2, T (1 - b/2)], [-a/T, 1 - b]] with a = Kp T^2 / m,
b = Kv T / m: trace 2 - a/2 - b, determinant 1 - b + a/2. Jury's test puts both poles inside
the unit circle iff a/2 < b < 2 (the third condition, b < 2 + a/2, follows): whatever Kp,
the loop is unstable once Kv T / m >= 2, and then chatters between +-effort under limits.
:func:`joint_bounds` gives the same per joint with the joint's damping (m qdd + c qd = u).

:func:`warn_unstable_gains` takes the whole sampled loop as the authority, :func:`loop_radius`:
the arm linearized at rest at q0 (M(q0) with its coupling, the joints' damping, the slope of
G for a law that does not cancel it), stepped exactly over a period with the torque held, the
law seeing the measurement ``delay`` samples late and, by default, the velocity as the
encoder's difference (y_k - y_(k-1)) / T (rd.Sensor), a PID's integral summed every period.
It warns only where that radius is >= 1 (beyond :data:`MAX_LOOP_ROWS` distinct start rows, by
the per-joint rule with damping), naming the joints that fail the per-joint rule with their
largest stable gain, else the radius and the scales of the gains (together, or one alone)
that make it stable. :func:`warn_stiff_gains` warns before an RK4 run whose loop (the arm's
own, or under a continuous PD-type law's gains) is too stiff for RK4 at dt, naming the cause
(the joints' damping or the gains) and the largest dt.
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
Gains = tuple[Array, Array, Array]
Radius = Callable[[Gains], float]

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
    return _sampled_loop(M, damping, stiffness, period, delay, differenced)(gains)


def _sampled_loop(
    M: Array,
    damping: Array,
    stiffness: Array,
    period: float,
    delay: int,
    differenced: bool,
    drift: bool = False,
) -> Callable[[tuple[Array, Array, Array]], float]:
    """gains -> :func:`loop_radius` of the plant (M, D, K) sampled every ``period`` (the
    plant's step, one matrix exponential, computed once); with ``drift``, of the poles other
    than z = 1 (within :data:`DRIFT`): a joint without a restoring force (Kp = 0, no
    stiffness) drifts, it does not oscillate or grow."""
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
    lag = delay + 1  # the states kept: x_k ... x_(k - lag), then z (for an integral gain)

    def x(i: int) -> slice:  # x_(k-i) in the stacked state
        return slice(2 * n * i, 2 * n * (i + 1))

    seen, before = 2 * n * delay, 2 * n * (delay + 1)  # where q_(k-delay), q_(k-delay-1) sit

    def radius(gains: tuple[Array, Array, Array]) -> float:
        Kp, Kv, Ki = (np.diag(np.broadcast_to(np.asarray(g, dtype=float), (n,))) for g in gains)
        integral = n if np.any(Ki) else 0
        size = 2 * n * (lag + 1) + integral
        T = np.zeros((size, size))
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
        if not np.isfinite(T).all():
            return float("inf")
        poles = np.linalg.eigvals(T)
        if drift:
            poles = poles[np.abs(poles - 1.0) > DRIFT]
        return float(np.abs(poles).max()) if poles.size else 0.0

    return radius


#: Poles this close to z = 1 are a joint's drift (no restoring force), not instability.
DRIFT = 1e-7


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


def stable_scale(
    radius: Callable[[float], float], low: float = 1e-4, points: int = 25
) -> float | None:
    """The largest s in [low, 1) with radius(s) < 1 found on a log grid from 1 down to ``low``
    and refined by bisection towards the unstable grid point above it: the stable scales of
    one gain alone are an interval (too little Kv against Kp is unstable too), not all of
    (0, s]; None where no grid point is stable."""
    grid = np.geomspace(1.0, low, points)
    for above, s in zip(grid, grid[1:]):
        if radius(s) < 1.0:
            stable, unstable = float(s), float(above)
            for _ in range(30):
                middle = float(np.sqrt(stable * unstable))
                stable, unstable = (middle, unstable) if radius(middle) < 1.0 else (stable, middle)
            return stable
    return None


def joint_bounds(
    inertia: Array, damping: Array, Kp: Array, Kv: Array, period: float
) -> tuple[Array, Array]:
    """Per joint (arrays of one shape), the sampled PD on m qdd + c qd = u (m = M_jj, c the
    joint's damping, u held over T): (the largest stable Kv at its Kp, the largest stable Kp
    at its Kv). With x = c T / m, e = exp(-x), f1 = (1 - e) / x, f2 = (x - 1 + e) / x^2 the
    step is Phi = [[1, T f1], [0, e]], Gamma = [T^2 f2, T f1] / m; the closed loop's trace and
    determinant are linear in (Kp, Kv), and Jury's test gives 1 + tr + det > 0 (the Kv bound)
    and det < 1 (the Kp bound); at c = 0 they are 2 m / T and 2 Kv / T."""
    m, c = np.asarray(inertia, dtype=float), np.asarray(damping, dtype=float)
    x = c * period / m
    e = np.exp(-x)
    small = x < 1e-4
    safe = np.where(small, 1.0, x)
    f1 = np.where(small, 1.0 - x / 2 + x**2 / 6, -np.expm1(-safe) / safe)
    f2 = np.where(small, 0.5 - x / 6 + x**2 / 24, (safe + np.expm1(-safe)) / safe**2)
    phi12, gamma1, gamma2 = period * f1, period**2 * f2 / m, period * f1 / m
    c3 = phi12 * gamma2 - gamma1 * (1.0 + e)  # det + tr's Kp coefficient (<= 0)
    c4 = phi12 * gamma2 - gamma1 * e  # det's Kp coefficient (> 0)
    kv = (2.0 * (1.0 + e) + Kp * c3) / (2.0 * gamma2)
    kp = (1.0 - e + gamma2 * Kv) / c4
    return kv, kp


#: Most distinct start rows whose whole sampled loop is checked; the others get the
#: per-joint rule (each joint's own M_jj and damping).
MAX_LOOP_ROWS = 16

#: A damped joint's bound within this fraction of the undamped one is named by its formula.
_NEGLIGIBLE = 1e-2


def warn_unstable_gains(
    model: Any,
    controller: Any,
    Q0: Array,
    period: float | None,
    models: Any = None,
    sensor: Any = None,
) -> None:
    """Warn (RobodynWarning) before a sampled run whose PD-type law (rd.control.PD,
    PDGravity, PID) on a bare arm makes the loop unstable; nothing for continuous control,
    other laws or a plant (its inputs are no torques).

    The whole sampled loop (:func:`loop_radius`: M(q0) with its coupling, the joints'
    damping, the slope of G for a law that does not cancel it, the sensor's delay and
    differenced velocity, a PID's integral) is the authority for the first
    :data:`MAX_LOOP_ROWS` distinct start rows; the rows beyond them get the per-joint rule
    (:func:`joint_bounds`: each joint's M_jj(q0) and damping). An unstable row's joints that
    fail the per-joint rule are named with the largest stable gain there (Kv T / M_jj < 2, or
    Kp T < 2 Kv, without damping); an unstable row whose joints all pass gets the whole loop's
    radius and the scales of the gains that make it stable. Q0: the start rows, shape (B, n);
    models: one arm per row (a batch of variants), or None for ``model`` in every row; sensor:
    the run's rd.Sensor (its delay and velocity) or None."""
    if period is None or not isinstance(controller, SAMPLED_PD):
        return
    if getattr(model, "actuators", None) is not None or not hasattr(model, "M"):
        return
    Q0 = np.asarray(Q0, dtype=float)
    B, n = Q0.shape
    arms = list(models) if models is not None else [model] * B
    if models is not None:
        diagonal = np.array([np.diag(arm.M(q)) for arm, q in zip(arms, Q0)])
    else:
        starts, index = np.unique(Q0, axis=0, return_inverse=True)
        diagonal = np.array([np.diag(model.M(q)) for q in starts])[np.ravel(index)]  # (B, n)
    damping = np.array([_damping(arm, n) for arm in arms])  # (B, n)
    raw = [np.asarray(g, dtype=float) for g in (controller.Kp, controller.Kv)]
    if any(K.ndim == 2 and K.shape[0] != B for K in raw):
        return  # per-run gains for another row count: the run refuses them itself
    Kp, Kv = (np.broadcast_to(K, (B, n)) for K in raw)
    Ki = np.broadcast_to(np.asarray(getattr(controller, "Ki", 0.0), dtype=float), (B, n))
    with np.errstate(all="ignore"):  # M_jj = 0 (a singular start: the run refuses it)
        kv_bound, kp_bound = joint_bounds(diagonal, damping, Kp, Kv, period)
    kv_bad: NDArray[np.bool_] = np.asarray(Kv > kv_bound)
    kp_bad: NDArray[np.bool_] = np.asarray((Kp >= kp_bound) & (Kp > 0.0))
    unstable: NDArray[np.bool_] = np.asarray(
        (kv_bad | kp_bad).any(axis=1)
    )  # the per-joint rule: rows beyond the checked
    coupled = _whole_loops(model, controller, arms, Q0, (Kp, Kv, Ki), damping, period, sensor)
    for rows, (rho, _, _) in coupled:
        unstable[rows] = rho >= 1.0
    kv_bad &= unstable[:, None]
    kp_bad &= unstable[:, None]
    names = list(getattr(model, "joint_names", [f"joint {j}" for j in range(n)]))
    kind, where_rows = type(controller).__name__, B > 1
    if kp_bad.any():
        _warn_joints(
            kind,
            period,
            names,
            kp_bad,
            Kp,
            Kp * period,
            kp_bound,
            2.0 * Kv / period,
            damping,
            where_rows,
            "Kp",
        )
    if kv_bad.any():
        _warn_joints(
            kind,
            period,
            names,
            kv_bad,
            Kv,
            Kv * period / diagonal,
            kv_bound,
            2.0 * diagonal / period,
            damping,
            where_rows,
            "Kv",
            diagonal,
        )
    for rows, (rho, radius, gains) in coupled:
        if rho >= 1.0 and not (kv_bad[rows].any() or kp_bad[rows].any()):
            _warn_coupled(kind, period, sensor, int(rows[0]), B, rho, radius, gains)
            return


def _damping(arm: Any, n: int) -> Array:
    """The arm's joint damping (n,) [N m s/rad], zeros where it has no description."""
    description = getattr(arm, "description", None)
    values = getattr(description, "damping", None)
    if values is None:
        return np.zeros(n)
    return np.array(np.broadcast_to(np.asarray(values, dtype=float), (n,)))


def _warn_joints(
    kind: str,
    period: float,
    names: list[str],
    bad: NDArray[np.bool_],
    gain: Array,
    ratio: Array,
    bound: Array,
    undamped: Array,
    damping: Array,
    rows: bool,
    which: str,
    inertia: Array | None = None,
) -> None:
    """One warning naming the joints (and rows) ``bad`` (B, n) fails: Kv T / M_jj and the
    largest stable Kv (``which`` "Kv"), or Kp T against 2 Kv and the largest stable Kp
    ("Kp"); ``bound`` the damped joint's largest stable gain, ``undamped`` its formula's."""
    phrases = []
    damped = False
    for j in np.flatnonzero(bad.any(axis=0)):
        hit = np.flatnonzero(bad[:, j])
        b = int(hit[np.argmax(ratio[hit, j])]) if which == "Kv" else int(hit[0])
        shown = ", ".join(str(r) for r in hit[:10]) + (", ..." if hit.size > 10 else "")
        where = f" (rows {shown}: {hit.size} of {bad.shape[0]})" if rows else ""
        largest, formula = float(bound[hit, j].min()), float(undamped[hit, j].min())
        if which == "Kv":
            assert inertia is not None
            head = (
                f"{names[j]}{where}: Kv T / M_jj(q0) = {gain[b, j]:.4g} x {period:g} / "
                f"{inertia[b, j]:.4g} = {ratio[b, j]:.3g}"
            )
            rule = "2 M_jj / T"
        else:
            head = (
                f"{names[j]}{where}: Kp T = {gain[b, j]:.4g} x {period:g} = "
                f"{ratio[b, j]:.4g} >= 2 Kv = {undamped[b, j] * period:.4g}"
            )
            rule = "2 Kv / T"
        if abs(largest - formula) <= _NEGLIGIBLE * abs(formula) or not damping[b, j]:
            phrases.append(f"{head}; the largest stable {which} there is {rule} = {formula:.4g}")
        else:
            damped = True
            phrases.append(
                f"{head}; with its damping {damping[b, j]:.4g} N m s/rad the largest stable "
                f"{which} there is {largest:.4g} ({rule} = {formula:.4g} without it)"
            )
    if which == "Kv":
        need = "a sampled PD needs Kv T / M_jj < 2 on every joint"
        need += ", a little more with its damping" if damped else ""
        warnings.warn(
            f"{kind} sampled every T = {period:g} s is unstable on this arm ({need}, or it "
            "chatters: between +-effort under limits): " + "; ".join(phrases) + ". Scale the "
            "gains by each joint's inertia (Kv = c * np.diag(arm.M(q0)) with c T < 2), or "
            "sample faster",
            RobodynWarning,
            stacklevel=user_stacklevel(),
        )
        return
    need = "a sampled PD needs Kp T < 2 Kv on every joint, whatever its inertia"
    need += ", more with its damping" if damped else ""
    warnings.warn(
        f"{kind} sampled every T = {period:g} s is unstable on this arm ({need}): "
        + "; ".join(phrases)
        + ". Raise Kv, lower Kp, or sample faster",
        RobodynWarning,
        stacklevel=user_stacklevel(),
    )


def _whole_loops(
    model: Any,
    controller: Any,
    arms: list[Any],
    Q0: Array,
    gains: tuple[Array, Array, Array],
    damping: Array,
    period: float,
    sensor: Any,
) -> list[tuple[NDArray[np.intp], tuple[float, Radius, Gains]]]:
    """For the first :data:`MAX_LOOP_ROWS` distinct rows (start, gains; each variant its own):
    (the rows alike, (the whole loop's radius, gains -> its radius))."""
    if not hasattr(model, "G"):
        return []
    delay = int(getattr(sensor, "delay", 0)) if sensor is not None else 0
    differenced = sensor is not None and not getattr(sensor, "true_velocity", False)
    B, n = Q0.shape
    Kp, Kv, Ki = gains
    groups: dict[bytes, list[int]] = {}
    for b in range(B):
        key = Q0[b].tobytes() + Kp[b].tobytes() + Kv[b].tobytes() + Ki[b].tobytes()
        key = key if arms[b] is model else key + str(b).encode()
        if key in groups:
            groups[key].append(b)
        elif len(groups) < MAX_LOOP_ROWS:
            groups[key] = [b]
    out = []
    for rows in groups.values():
        b = rows[0]
        arm = arms[b]
        M = np.asarray(arm.M(Q0[b]), dtype=float)
        K = np.zeros((n, n)) if isinstance(controller, PDGravity) else _gravity_slope(arm, Q0[b])
        try:
            radius = _sampled_loop(M, np.diag(damping[b]), K, period, delay, differenced, True)
        except np.linalg.LinAlgError:
            continue  # M(q0) singular: the run stops that row itself
        gains_b = (Kp[b], Kv[b], Ki[b])
        out.append((np.array(rows, dtype=np.intp), (radius(gains_b), radius, gains_b)))
    return out


def _warn_coupled(
    kind: str,
    period: float,
    sensor: Any,
    b: int,
    B: int,
    rho: float,
    radius: Radius,
    gains: Gains,
) -> None:
    """Warn that the whole sampled loop of row b is unstable though every joint passes, with
    the scales of the gains (together, or one of them alone) that make it stable."""
    delay = int(getattr(sensor, "delay", 0)) if sensor is not None else 0
    differenced = sensor is not None and not getattr(sensor, "true_velocity", False)
    where = f" (row {b})" if B > 1 else ""
    late = f", seeing q {delay} samples late" if delay else ""
    velocity = ", the velocity from encoder differences" if differenced else ""
    fix = _stable_scales(radius, gains)
    warnings.warn(
        f"{kind} sampled every T = {period:g} s{late}{velocity} is unstable on this arm at "
        f"q0{where}: every joint passes Kv T / M_jj < 2, but the whole sampled loop (M(q0) "
        f"with its coupling, the joints' damping) has spectral radius {rho:.4g} >= 1; {fix}. "
        "Lower the gains, cut the delay, or sample faster",
        RobodynWarning,
        stacklevel=user_stacklevel(),
    )


def _stable_scales(radius: Radius, gains: Gains) -> str:
    """The advice: the largest stable scale (:func:`stable_scale`) of the gains together and
    of each alone (radius: gains -> the loop's radius; gains: the run's (Kp, Kv, Ki))."""
    found = []
    names = ("Kp", "Kv", "Ki") if np.any(gains[2]) else ("Kp", "Kv")
    together = stable_scale(lambda s: radius((s * gains[0], s * gains[1], s * gains[2])))
    for i, name in enumerate(names):

        def alone(s: float, i: int = i) -> float:
            scaled = list(gains)
            scaled[i] = s * gains[i]
            return radius((scaled[0], scaled[1], scaled[2]))

        scale = stable_scale(alone)
        if scale is not None:
            found.append(f"{name} alone times {scale:.3g}")
    if together is not None:
        alone_too = f" (or {', or '.join(found)}, the others kept)" if found else ""
        return f"the gains times {together:.3g} are stable there{alone_too}"
    if found:
        return f"{', or '.join(found)} (the others kept) is stable there"
    return (
        "no scale of the gains, together or of Kp, Kv or Ki alone, down to 1e-4 makes it "
        "stable (other gains may)"
    )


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
    damping = _damping(arms[b], n)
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
    D = np.diag(_damping(arm, n))
    slope = _gravity_slope(arm, q0)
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
