"""Reference trajectories for tracking controllers.

A reference is any callable ``reference(t) -> (q_d, qd_d, qdd_d)``, each shape (n,), in
[rad] or [m] and their time derivatives, with t in [s]. Before t = 0 and after the end, the
references here hold their end points at rest (a sinusoid has no end).

Their points are finite and of norm at most MAX_INPUT, their times of magnitude at most
MAX_TIME and at least MIN_TIME apart, so that no output overflows to infinity or NaN; a time
``t`` outside [-MAX_TIME, MAX_TIME] (or NaN, or no number) is an InputError.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robodyn.checks import (
    MAX_INPUT,
    MIN_TIME,
    as_float_array,
    check_arm,
    check_time,
    checked_vector,
    refused,
    rigid_transform,
)
from robodyn.errors import InputError

if TYPE_CHECKING:
    from robodyn.manipulator import Manipulator

Array = NDArray[np.float64]
Reference = Callable[[float], tuple[Array, Array, Array]]

#: Largest magnitude of a time t that the references take, [s] (check_time's longest span).
MAX_TIME = 1e9


def _points(value: ArrayLike, name: str, n: int | None = None) -> Array:
    """A vector of shape (n,) (any length when n is None), finite, of norm <= MAX_INPUT."""
    x = as_float_array(value, name, ndmin=1)
    if x.ndim != 1 or (n is not None and x.shape != (n,)):
        expected = f"a finite vector of shape ({n if n is not None else 'n'},)"
        raise refused(
            name,
            expected,
            f"shape {x.shape}",
            f"{name} must be {expected}, got shape {x.shape}",
        )
    return checked_vector(x, name, len(x))


def _bad_time(t: object) -> InputError:
    return InputError(
        f"t must be a finite time in [-{MAX_TIME:g}, {MAX_TIME:g}] s, got {t!r:.40}",
        argument="t",
        expected=f"a number in [-{MAX_TIME:g}, {MAX_TIME:g}]",
        got=repr(t)[:40],
    )


def _time(t: Any) -> float:
    """A reference's time t as a float in [-MAX_TIME, MAX_TIME] [s], or an InputError."""
    if t.__class__ is float and -MAX_TIME <= t <= MAX_TIME:  # the integrators' times
        return t
    try:
        ok = (
            not isinstance(t, (bool, np.bool_, str, bytes))
            and np.ndim(t) == 0
            and -MAX_TIME <= t <= MAX_TIME
        )
    except (TypeError, ValueError, OverflowError):  # t is no number
        ok = False
    if not ok:
        raise _bad_time(t)
    return float(t)


def _per_joint(value: ArrayLike, name: str, n: int) -> Array:
    x = _points(value, name)
    if x.shape == (1,):
        return np.full(n, x[0])
    if x.shape != (n,):
        raise refused(
            name,
            f"scalar or shape ({n},)",
            f"shape {x.shape}",
            f"{name} must be a scalar or shape ({n},) like center, got shape {x.shape}",
        )
    return x


def default_goal(arm: Manipulator) -> tuple[Array, Array]:
    """(q0, q1), each shape (n,), of a demonstration motion (``robodyn simulate``): q0 in the
    middle of the limits (0 for unlimited angles); q1 moves joint i by a fraction
    (1, -0.75, 0.5, -0.6, 0.8, -0.4, 0.3, -0.9, repeating) of a quarter of its range (at most
    1 rad or 1 m), inside the limits, so that no two joints draw the same curve.

    Raises:
        InputError: arm is no arm (rd.Manipulator) or plant (rd.actuated).
    """
    check_arm(arm, "default_goal", plants=True)
    lower, upper = arm.position_limits
    finite = np.isfinite(lower) & np.isfinite(upper)
    q0 = np.where(finite, (lower + upper) / 2, 0.0)
    span = np.where(finite, upper - lower, 4.0)
    fractions = np.array([1.0, -0.75, 0.5, -0.6, 0.8, -0.4, 0.3, -0.9])
    step = fractions[np.arange(arm.n) % len(fractions)] * np.minimum(span / 4, 1.0)
    return q0, np.clip(q0 + step, lower, upper)


class Quintic:
    """Rest-to-rest quintic from q0 to q1 over ``duration`` [s]: zero velocity and
    acceleration at both ends; s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / duration."""

    def __init__(self, q0: ArrayLike, q1: ArrayLike, duration: float) -> None:
        self.q0 = _points(q0, "q0")
        self.q1 = _points(q1, "q1", len(self.q0))
        self.duration = check_time(duration, "duration")
        self._delta = self.q1 - self.q0
        self._zero = np.zeros_like(self.q0)

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        T = self.duration
        try:
            if 0.0 < t < T:
                s = t / T
                s2 = s * s
                s3 = s2 * s
                position = s3 * (10.0 - 15.0 * s + 6.0 * s2)
                velocity = s2 * (30.0 - 60.0 * s + 30.0 * s2) / T
                acceleration = s * (60.0 - 180.0 * s + 120.0 * s2) / (T * T)
                d = self._delta
                return self.q0 + position * d, velocity * d, acceleration * d
            if T <= t <= MAX_TIME:
                return self.q1.copy(), self._zero.copy(), self._zero.copy()
            if -MAX_TIME <= t <= 0.0:
                return self.q0.copy(), self._zero.copy(), self._zero.copy()
        except (TypeError, ValueError):  # t is no number (a str, None, an array)
            pass
        raise _bad_time(t)

    def __repr__(self) -> str:
        return f"quintic(q0={self.q0.tolist()}, q1={self.q1.tolist()}, duration={self.duration})"


class Hold:
    """Hold q at rest."""

    def __init__(self, q: ArrayLike) -> None:
        self.q = _points(q, "q")
        self.duration = 0.0

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        _time(t)
        zero = np.zeros_like(self.q)
        return self.q.copy(), zero, zero.copy()


class Sinusoid:
    """q_d = center + amplitude sin(2 pi frequency t + phase), per joint."""

    def __init__(
        self, center: ArrayLike, amplitude: ArrayLike, frequency: ArrayLike, phase: ArrayLike = 0.0
    ) -> None:
        self.center = _points(center, "center")
        n = len(self.center)
        self.amplitude, self.frequency, self.phase = (
            _per_joint(v, name, n)
            for v, name in ((amplitude, "amplitude"), (frequency, "frequency"), (phase, "phase"))
        )
        self._omega = 2.0 * np.pi * self.frequency
        self.duration = math.inf

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        angle = self._omega * _time(t) + self.phase
        s, c = np.sin(angle), np.cos(angle)
        w = self._omega
        return (
            self.center + self.amplitude * s,
            self.amplitude * w * c,
            -self.amplitude * w * w * s,
        )


class ViaPoints:
    """A C2 cubic spline through ``points`` at ``times``, at rest at the first and last point."""

    def __init__(self, times: Sequence[float], points: ArrayLike) -> None:
        from scipy.interpolate import CubicSpline

        self.times = as_float_array(times, "times", ndmin=1)
        if self.times.ndim != 1 or not np.abs(self.times).max(initial=0.0) <= MAX_TIME:
            raise refused(
                "times",
                f"shape (k,), |t| <= {MAX_TIME:g}",
                np.array2string(self.times, precision=4, threshold=10),
                f"times must be finite times within [-{MAX_TIME:g}, {MAX_TIME:g}] s, shape (k,), "
                f"got {np.array2string(self.times, precision=4, threshold=10)}",
            )
        values = as_float_array(points, "points")
        if values.ndim != 2 or values.shape[0] != len(self.times) or len(self.times) < 2:
            raise refused(
                "points",
                "(len(times), n)",
                f"shape {values.shape}",
                f"points must have shape (len(times), n) with at least 2 points, got "
                f"{values.shape} for {len(self.times)} times",
            )
        if not np.abs(values).max() <= MAX_INPUT:
            raise refused(
                "points",
                f"finite numbers of magnitude <= {MAX_INPUT:g}",
                np.array2string(values, precision=4, threshold=20),
                f"points hold NaN, infinity or values beyond {MAX_INPUT:g}; expected finite "
                "joint positions",
            )
        if not np.all(np.diff(self.times) > 0):
            raise refused(
                "times",
                "increasing",
                str(self.times.tolist()),
                "times must increase strictly",
            )
        if not np.diff(self.times).min() >= MIN_TIME:
            raise refused(
                "times",
                f"steps >= {MIN_TIME:g} s",
                str(self.times.tolist())[:80],
                f"times must be at least {MIN_TIME:g} s apart (closer points make the spline's "
                f"acceleration overflow), got {str(self.times.tolist())[:80]}",
            )
        self.points = values
        self.duration = float(self.times[-1])
        self._spline = CubicSpline(self.times, values, bc_type="clamped")
        self._velocity = self._spline.derivative(1)
        self._acceleration = self._spline.derivative(2)

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        first, last = self.times[0], self.times[-1]
        t = _time(t)
        try:
            if first < t < last:
                return self._spline(t), self._velocity(t), self._acceleration(t)
            if last <= t <= MAX_TIME or -MAX_TIME <= t <= first:
                end = self.points[0] if t <= first else self.points[-1]
                zero = np.zeros_like(end)
                return end.copy(), zero, zero.copy()
        except (TypeError, ValueError):  # t is no number
            pass
        raise _bad_time(t)


def quintic(q0: ArrayLike, q1: ArrayLike, duration: float) -> Quintic:
    """Rest-to-rest quintic from q0 to q1 (shape (n,)) over ``duration`` [s]."""
    return Quintic(q0, q1, duration)


def hold(q: ArrayLike) -> Hold:
    """Hold q (shape (n,)) at rest."""
    return Hold(q)


def sinusoid(
    center: ArrayLike, amplitude: ArrayLike, frequency: ArrayLike, phase: ArrayLike = 0.0
) -> Sinusoid:
    """center + amplitude sin(2 pi frequency t + phase); amplitude [rad] or [m], frequency
    [Hz], phase [rad]: scalars or shape (n,)."""
    return Sinusoid(center, amplitude, frequency, phase)


def via_points(times: Sequence[float], points: ArrayLike) -> ViaPoints:
    """A C2 spline through points (shape (k, n)) at increasing times (shape (k,)) [s]."""
    return ViaPoints(times, points)


class PoseQuintic:
    """Rest-to-rest motion of a frame from pose T0 to pose T1 (each (4, 4), world <- frame) over
    ``duration`` [s]: the position along the straight line and the orientation about the fixed
    axis of log(R0^T R1), both with the quintic time law s(t) of :class:`Quintic`.

    ``reference(t) -> (T (4, 4), twist (6,), acceleration (6,))``: the twist is [v; w] of the
    frame's origin in world axes, the acceleration its classical [a; alpha], world axes.
    """

    def __init__(self, T0: ArrayLike, T1: ArrayLike, duration: float) -> None:
        self.T0, self.T1 = rigid_transform(T0, "T0"), rigid_transform(T1, "T1")
        self.duration = check_time(duration, "duration")
        self._timing = Quintic([0.0], [1.0], self.duration)
        R0 = self.T0[:3, :3]
        self._p0, self._dp = self.T0[:3, 3], self.T1[:3, 3] - self.T0[:3, 3]
        self._axis_local = _log3(R0.T @ self.T1[:3, :3])  # rotation vector, in T0's axes
        self._axis_world = R0 @ self._axis_local  # R(s) = R0 exp(s w^), w(t) = R0 w sdot

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        (s,), (sd,), (sdd,) = self._timing(t)
        T = np.eye(4)
        T[:3, :3] = self.T0[:3, :3] @ _exp3(s * self._axis_local)
        T[:3, 3] = self._p0 + s * self._dp
        twist = np.concatenate([sd * self._dp, sd * self._axis_world])
        acceleration = np.concatenate([sdd * self._dp, sdd * self._axis_world])
        return T, twist, acceleration

    def __repr__(self) -> str:
        return f"pose_quintic(duration={self.duration})"


def pose_quintic(T0: ArrayLike, T1: ArrayLike, duration: float) -> PoseQuintic:
    """Rest-to-rest pose motion from T0 to T1 (each (4, 4)) over ``duration`` [s]; see
    :class:`PoseQuintic`."""
    return PoseQuintic(T0, T1, duration)


def _log3(R: Array) -> Array:
    import pinocchio as pin

    return np.array(pin.log3(R), dtype=np.float64)


def _exp3(w: Array) -> Array:
    import pinocchio as pin

    return np.array(pin.exp3(w), dtype=np.float64)
