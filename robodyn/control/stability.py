"""Whether a sampled PD-type law's velocity gain is stable on the arm it drives.

A joint of inertia m under tau = -Kp q - Kv qd, sampled every T seconds and held (zero-order
hold), steps x = (q, qd) by A = [[1 - a/2, T (1 - b/2)], [-a/T, 1 - b]] with a = Kp T^2 / m,
b = Kv T / m: trace 2 - a/2 - b, determinant 1 - b + a/2. Jury's test puts both poles inside
the unit circle iff a/2 < b < 2 (the third condition, b < 2 + a/2, follows): whatever Kp,
the loop is unstable once Kv T / m >= 2, and then chatters between +-effort under limits.
:func:`warn_unstable_gains` applies this per joint with m = M_jj(q0), the arm's own inertia
(the coupling through M's off-diagonal terms and the arm's own damping are left out).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robodyn.control.joint import PD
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


def warn_unstable_gains(
    model: Any, controller: Any, Q0: Array, period: float | None, models: Any = None
) -> None:
    """Warn (RobodynWarning) before a sampled run whose PD-type law (rd.control.PD,
    PDGravity, PID) has Kv T / M_jj(q0) > 2 at some joint of a bare arm, naming the joints and
    the largest stable gain 2 M_jj / T, or Kp T >= 2 Kv there (a/2 >= b: the loop oscillates
    whatever the inertia); nothing for continuous control, other laws or a plant (its inputs
    are no torques). Q0: the start rows, shape (B, n); models: one arm per row (a batch of
    variants), or None for ``model`` in every row."""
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
