"""What a real arm will not do: :class:`Limits` (joint stops, torque and velocity limits).

``rd.simulate(arm, ..., limits=rd.Limits(...))`` clips the applied torque to +-effort and
stops each joint at its position limits as a stop does (an impact inside the step, the
impulses of all joints on their stops solved together as a complementarity problem through
M(q), resting there while pushed into it: a stop pushes and never pulls); see
:mod:`robodyn.simulation.stops` and :mod:`robodyn.simulation.contacts` for how. Velocity
limits are never enforced: a run beyond them warns once afterwards (:func:`warn_speeding`).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import (
    MAX_INPUT,
    as_float_array,
    check_arm,
    check_bool,
    check_int,
    check_scalar,
    refused,
)
from robodyn.errors import VelocityLimitWarning, user_stacklevel

Array = NDArray[np.float64]

#: URDF values at or beyond this magnitude mean "no limit" (Pinocchio's continuous joints).
_UNLIMITED = 1e10


class Limits:
    """Joint stops, torque and velocity limits, each per joint or one value for all, None
    where absent.

    Args:
        lower, upper: the stops' positions, [rad] or [m], scalar or shape (n,); -inf / +inf
            (or None) for a joint without that stop. lower < upper where both are finite.
        effort: the largest |applied torque| per joint, [N m] or [N], > 0, scalar or (n,);
            +inf (or None) for no limit. The controller's command is clipped to +-effort
            (``traj.tau`` is what was applied, ``traj.tau_command`` what was asked). A plant's
            actuators keep their own limits (voltage, valve travel): effort is for bare arms.
        restitution: e in [0, 1], the ratio of the joint's speed after an impact to before
            (0: it stays at the stop; 1: it bounces back elastically).
        velocity: the largest |qd| per joint, [rad/s] or [m/s], > 0, scalar or (n,); +inf (or
            None) for no limit. Never clipped (a real drive's speed limit is its controller's
            business): a run (``rd.simulate``, ``rd.simulate_batch``) whose |qd| exceeds it
            warns once afterwards (an rd.VelocityLimitWarning, a RobodynWarning, naming the
            joints, the peak |qd| / limit, the first time beyond it and, for a batch, the rows).

    The joint count is checked when a run uses the limits (``check(n)``). The values are
    read-only (properties and read-only arrays): a run cannot meet limits changed past the
    checks (make new Limits instead).
    """

    __slots__ = ("_effort", "_lower", "_restitution", "_upper", "_velocity")

    def __init__(
        self,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        effort: ArrayLike | None = None,
        restitution: float = 0.0,
        velocity: ArrayLike | None = None,
    ) -> None:
        self._lower = _bound(lower, "lower", -np.inf)
        self._upper = _bound(upper, "upper", np.inf)
        self._effort = _bound(effort, "effort", np.inf, positive=True)
        self._restitution = check_scalar(restitution, "restitution", minimum=0.0, maximum=1.0)
        self._velocity = _bound(velocity, "velocity", np.inf, positive=True)
        given = [(k, getattr(self, k)) for k in ("lower", "upper", "effort", "velocity")]
        sized = [(k, v.size) for k, v in given if v.ndim]
        if len({size for _, size in sized}) > 1:
            (first, n), (other, m) = sized[0], next(x for x in sized if x[1] != sized[0][1])
            raise refused(
                other,
                f"a scalar or shape ({n},)",
                f"shape ({m},)",
                f"Limits.{first} has {n} entries and Limits.{other} {m}: give one per joint "
                "(the same count for each) or one value for all",
            )
        _check_room(*np.broadcast_arrays(self.lower, self.upper))

    @property
    def lower(self) -> Array:
        """The lower stops [rad or m], 0-d or (n,), read-only; -inf: none."""
        return self._lower

    @property
    def upper(self) -> Array:
        """The upper stops [rad or m], 0-d or (n,), read-only; +inf: none."""
        return self._upper

    @property
    def effort(self) -> Array:
        """The torque limits [N m or N], 0-d or (n,), read-only; +inf: none."""
        return self._effort

    @property
    def velocity(self) -> Array:
        """The velocity limits [rad/s or m/s], 0-d or (n,), read-only; +inf: none."""
        return self._velocity

    @property
    def restitution(self) -> float:
        """The coefficient of restitution e in [0, 1]."""
        return self._restitution

    @classmethod
    def from_arm(cls, arm: Any, restitution: float = 0.0) -> Limits:
        """The URDF's position limits (a continuous joint has none, nor one whose <limit>
        leaves lower >= upper, as one without lower and upper does), its velocity limits
        (``<limit velocity=...>``) and, for a bare arm, its effort limits (a value <= 0, as
        URDFs write for joints without one, means none, for velocity too); a plant
        (``rd.actuated``) gets no effort limits: its actuators limit its inputs.

        Raises:
            InputError: arm is no arm or plant, restitution outside [0, 1].
        """
        check_arm(arm, "Limits.from_arm", plants=True)
        joints = arm.joints
        lower = np.where(np.abs(joints.lower) < _UNLIMITED, joints.lower, -np.inf)
        upper = np.where(np.abs(joints.upper) < _UNLIMITED, joints.upper, np.inf)
        empty = ~(lower < upper)  # a URDF <limit> without lower and upper reads 0 and 0
        lower, upper = np.where(empty, -np.inf, lower), np.where(empty, np.inf, upper)
        effort: Array | None = None
        if getattr(arm, "actuators", None) is None:
            raw = np.asarray(arm.model.effortLimit, dtype=float)
            effort = np.where((raw > 0) & (raw < _UNLIMITED), raw, np.inf)
        velocity: Array | None = None
        model = getattr(arm, "model", None)
        if model is not None and hasattr(model, "velocityLimit"):
            raw = np.asarray(model.velocityLimit, dtype=float)
            velocity = np.where((raw > 0) & (raw < _UNLIMITED), raw, np.inf)
        return cls(lower, upper, effort, restitution, velocity)

    @property
    def has_stops(self) -> bool:
        """Whether any joint has a finite stop."""
        return bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())

    @property
    def has_velocity(self) -> bool:
        """Whether any joint's velocity is limited."""
        return bool(np.isfinite(self.velocity).any())

    def velocities(self, n: int) -> Array:
        """The velocity limits, shape (n,), for a run of an n-joint arm (+inf: none).

        Raises:
            InputError: a per-joint value of another length.
        """
        n = check_int(n, "n", 1)
        _check_count("velocity", self.velocity, n)
        return np.broadcast_to(self.velocity, (n,)).astype(float)

    @property
    def has_effort(self) -> bool:
        """Whether any joint's torque is limited."""
        return bool(np.isfinite(self.effort).any())

    def check(self, n: int, plant: bool = False) -> tuple[Array, Array, Array]:
        """(lower, upper, effort), each of shape (n,), for a run of an n-joint arm (a plant
        with ``plant=True``).

        Raises:
            InputError: a per-joint value of another length, lower >= upper at a joint, or an
                effort limit on a plant.
        """
        n, plant = check_int(n, "n", 1), check_bool(plant, "plant")
        out = []
        for name in ("lower", "upper", "effort"):
            value = getattr(self, name)
            _check_count(name, value, n)
            out.append(np.broadcast_to(value, (n,)).astype(float))
        lower, upper, effort = out
        _check_room(lower, upper)
        if plant and np.isfinite(effort).any():
            raise refused(
                "effort",
                "None for a plant",
                np.array2string(effort, precision=4),
                "Limits.effort is for bare arms: a plant's inputs are its actuators' (volts, "
                "valve openings), which keep their own limits; give effort=None (as "
                "Limits.from_arm(plant) does)",
            )
        return lower, upper, effort

    def __repr__(self) -> str:
        def show(x: Array) -> str:
            return np.array2string(x, precision=4) if x.ndim else f"{float(x):g}"

        return (
            f"Limits(lower={show(self.lower)}, upper={show(self.upper)}, "
            f"effort={show(self.effort)}, restitution={self.restitution:g}"
            + (f", velocity={show(self.velocity)})" if self.has_velocity else ")")
        )


def _check_count(name: str, value: Array, n: int) -> None:
    """Refuse a per-joint limit (shape (m,)) whose count m is not the arm's n joints, saying
    what was given and what is valid: one value as a scalar, or n values."""
    if value.ndim != 1 or value.shape == (n,):
        return
    m = value.shape[0]
    shown = np.array2string(value, precision=4, threshold=8)
    scalar = f" ({name}={float(value[0]):g})" if m == 1 else ""
    raise refused(
        name,
        f"a scalar or shape ({n},)",
        f"shape ({m},)",
        f"Limits.{name} = {shown:.80} has {m} {'entry' if m == 1 else 'entries'}; the arm has "
        f"{n} joints: give one value for all joints as a scalar{scalar}, or {n} values, one "
        "per joint",
    )


def _check_room(lower: Array, upper: Array) -> None:
    """Refuse a joint whose stops leave no room: lower >= upper (arrays of one shape)."""
    crossed = np.flatnonzero(~(np.atleast_1d(lower) < np.atleast_1d(upper)))
    if crossed.size:
        i = int(crossed[0])
        low, high = float(np.atleast_1d(lower)[i]), float(np.atleast_1d(upper)[i])
        joint = f"joint {i}" if np.ndim(lower) else "every joint"
        raise refused(
            "lower",
            "lower < upper",
            f"{low:g} >= {high:g}",
            f"Limits: {joint} has lower = {low:g} >= upper = {high:g}; the stops must leave "
            "room to move",
        )


def _bound(value: ArrayLike | None, name: str, default: float, positive: bool = False) -> Array:
    """A limit as a float array (0-d or (n,)), ``default`` for None; +-inf is "none"."""
    if value is None:
        return np.array(default)
    x = as_float_array(value, name)
    sign = "> 0" if positive else "a finite number or +-inf"
    if x.ndim > 1 or x.size == 0 and x.ndim == 1:
        raise refused(
            name,
            "a scalar or shape (n,)",
            f"shape {x.shape}",
            f"Limits.{name} must be a scalar or one value per joint, shape (n,); got shape "
            f"{x.shape}",
        )
    finite = np.isfinite(x)
    bad = np.isnan(x) | (finite & (np.abs(x) > MAX_INPUT))
    if positive:
        bad |= ~(x > 0) | (x == -np.inf)
    elif name == "lower":
        bad |= x == np.inf
    else:
        bad |= x == -np.inf
    if bad.any():
        shown = np.array2string(x, precision=4)
        raise refused(
            name,
            sign,
            shown[:80],
            f"Limits.{name} must be {sign}"
            f"{'' if positive else (' (-inf: none)' if name == 'lower' else ' (+inf: none)')} "
            f"with magnitude <= {MAX_INPUT:g}; got {shown:.80}",
        )
    out = np.array(x, dtype=float)
    out.flags.writeable = False
    return out


def speeding(t: Array, qd: Array, limit: Array, names: list[str], rows: bool) -> list[str]:
    """Per joint whose |qd| exceeded its velocity limit, one phrase: the peak |qd| / limit,
    the first time beyond it and, with ``rows`` (qd of shape (B, N, n)), the rows that did;
    [] within the limits. qd (N, n) for one run; t (N,), limit (n,) (+inf: none)."""
    speed = np.abs(np.asarray(qd, dtype=float))
    speed = speed if rows else speed[None]
    with np.errstate(invalid="ignore"):
        over = speed > limit  # NaN (a failed row's tail) is never over
    out = []
    for j in np.flatnonzero(over.any(axis=(0, 1))):
        hit = over[:, :, j]
        peak = float(np.nanmax(np.where(hit, speed[:, :, j], 0.0)))
        first = float(t[int(np.argmax(hit.any(axis=0)))])
        phrase = (
            f"{names[j]} peak |qd| / limit = {peak:.4g} / {limit[j]:.4g} = "
            f"{peak / limit[j]:.3g}, first beyond it at t = {first:.4g} s"
        )
        if rows:
            which = np.flatnonzero(hit.any(axis=1))
            shown = ", ".join(str(b) for b in which[:10]) + (", ..." if which.size > 10 else "")
            phrase += f" (rows {shown}: {which.size} of {speed.shape[0]})"
        out.append(phrase)
    return out


def warn_speeding(traj: Any, limits: Limits | None, names: list[str], rows: bool) -> None:
    """Warn once (rd.VelocityLimitWarning) when a run's (or a batch's) |qd| exceeded ``limits``'
    velocity limits; nothing without them. A failed row's samples from its failure on (the
    diverged state, then held) are left out."""
    if limits is None or not limits.has_velocity:
        return
    qd = traj.qd
    failed = getattr(traj, "failed", None) if rows else None
    if failed:
        qd = np.array(qd, dtype=float)
        for b, (time, _) in failed.items():
            qd[int(b), traj.t >= time] = np.nan  # NaN is never over a limit
    phrases = speeding(traj.t, qd, limits.velocities(len(names)), names, rows)
    if phrases:
        warnings.warn(
            "the run exceeded the velocity limits (Limits.velocity is never enforced, only "
            "reported): " + "; ".join(phrases),
            VelocityLimitWarning,
            stacklevel=user_stacklevel(),
        )
