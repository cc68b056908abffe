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
that make it stable. The check of an RK4 run's stiffness is :mod:`robodyn.control.stiffness`.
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
    damping = np.array([joint_damping(arm, n) for arm in arms])  # (B, n)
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


def joint_damping(arm: Any, n: int) -> Array:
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
        K = np.zeros((n, n)) if isinstance(controller, PDGravity) else gravity_slope(arm, Q0[b])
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


def gravity_slope(arm: Any, q: Array, step: float = 1e-6) -> Array:
    """dG/dq at q by central differences, (n, n) [N m/rad]."""
    n = q.size
    slope = np.empty((n, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = step
        slope[:, j] = (np.asarray(arm.G(q + dq)) - np.asarray(arm.G(q - dq))) / (2 * step)
    return slope
