"""Where a step's motion first passes a bound: the first entry of the cubic Hermite of a
coordinate over the step (from both ends' values and rates), and the regula falsi that puts the
integrator's own sub-step on the bound inside the bracket it gives. Used by
:class:`~robodyn.simulation.stops.Stops` for RK4, whose end states alone miss a stop passed
and left within one step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

#: The most a cubic Hermite on [0, 1] strays beyond its end values, per unit of end slope
#: (max of s (1 - s)^2 on [0, 1]).
REACH = 4.0 / 27.0


class Crossing(NamedTuple):
    """Where a joint first passes a stop in a step: ``row``, ``joint``, ``sign`` (+1 its upper
    stop, -1 its lower), ``s`` (the fraction of the step, the Hermite's root), and a bracket
    [inside, outside] of fractions with the Hermite inside and beyond the stop."""

    row: int
    joint: int
    sign: float
    s: float
    inside: float
    outside: float


def entry(
    g0: float, g1: float, m0: float, m1: float, tol: float
) -> tuple[float, float, float] | None:
    """(s, inside, outside) where the cubic Hermite g on [0, 1] with g(0) = g0, g(1) = g1,
    g'(0) = m0, g'(1) = m1 first goes above 0 (by more than tol, or at all at the end), with
    fractions before it (g <= 0) and after it (g > 0); None if it never does."""
    c3 = 2.0 * g0 + m0 - 2.0 * g1 + m1
    c2 = -3.0 * g0 - 2.0 * m0 + 3.0 * g1 - m1
    if g1 <= 0.0 and max(g0, g1) + REACH * (abs(m0) + abs(m1)) <= tol:
        return None
    roots = np.roots([c3, c2, m0, g0]) if c3 or c2 or m0 else np.zeros(0)
    inner = sorted(z.real for z in roots if abs(z.imag) < 1e-9 and 0.0 < z.real < 1.0)
    points = [0.0, *inner, 1.0]
    for k in range(len(points) - 1):
        lo, hi = points[k], points[k + 1]
        mid = 0.5 * (lo + hi)
        if ((c3 * mid + c2) * mid + m0) * mid + g0 > tol or (hi == 1.0 and g1 > 0.0):
            inside = 0.0 if k == 0 else 0.5 * (points[k - 1] + lo)
            return lo, inside, 1.0 if hi == 1.0 and g1 > 0.0 else mid
    return None


def falsi(
    beyond: Callable[[float], float],
    a: float,
    b: float,
    s: float,
    fa: float,
    fb: float,
    tol: float,
) -> float:
    """The fraction s in [a, b] with |beyond(s)| <= tol (at most 8 evaluations: regula falsi
    with the Illinois rule from the guess s), given fa = beyond(a) <= 0 < fb = beyond(b); a
    bracket that does not hold (the sub-steps disagree with the Hermite) returns s, one with
    fa = 0 returns a."""
    if fa == 0.0:
        return a
    if fa > 0.0 or fb <= 0.0:
        return s
    for _ in range(8):
        if not a < s < b:
            s = 0.5 * (a + b)
        fs = beyond(s)
        if abs(fs) <= tol:
            return s
        if fs < 0.0:
            a, fa = s, fs
            fb *= 0.5
        else:
            b, fb = s, fs
            fa *= 0.5
        s = (a * fb - b * fa) / (fb - fa)
    return s
