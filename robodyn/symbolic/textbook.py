"""The book's three example arms derived its way (Examples 2.2-1, 2.2-2, Exercise 2.2-3): from
the kinetic and potential energy of point masses through Lagrange's equation,

    d/dt dL/dqd - dL/dq = tau,   L = T - P,

so that M = d^2 T / dqd^2, V = C qd with the Christoffel symbols of M,
C_kj = sum_i (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i / 2, and G = dP/dq, in the book's
symbols: polar (m, g; theta, r), elbow (m1, m2, a1, a2, g; theta1, theta2), cylindrical (J,
m1, m2, g; theta, h, r). Heights are the book's vertical coordinate (y in its planar figures,
the world's z in robodyn's models).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from robodyn.checks import MAX_INPUT, refused
from robodyn.symbolic import lazy
from robodyn.symbolic.derive import Derivation

if TYPE_CHECKING:
    import sympy as sp
else:
    sp = lazy.sympy

#: The book's arms and their parameter symbols, in the order of rd.arms' arguments.
PARAMETERS = {
    "polar": ("m", "g"),
    "elbow": ("m1", "m2", "a1", "a2", "g"),
    "cylindrical": ("J", "m1", "m2", "g"),
}


def lagrange(
    name: str,
    q: Sequence[sp.Symbol],
    qd: Sequence[sp.Symbol],
    T: sp.Expr,
    P: sp.Expr,
    parameters: Sequence[sp.Symbol],
) -> Derivation:
    """M, V, C, G of kinetic energy T(q, qd) and potential energy P(q) by Lagrange's equation."""
    n = len(q)
    qdv = sp.Matrix(qd)
    M = sp.hessian(sp.expand(T), qd).applyfunc(sp.simplify)
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sp.simplify(
                sum(
                    (sp.diff(M[k, j], q[i]) + sp.diff(M[k, i], q[j]) - sp.diff(M[i, j], q[k]))
                    * qd[i]
                    for i in range(n)
                )
                / 2
            )
    V = (C * qdv).applyfunc(sp.simplify)
    G = sp.Matrix([sp.simplify(sp.diff(P, qi)) for qi in q])
    return Derivation(name, list(q), list(qd), M, V, C, G, T, P, list(parameters), {})


def textbook(name: str) -> Derivation:
    """The book's derivation of arm ``name`` ("polar", "elbow" or "cylindrical"), with its
    symbols (see the module); substitute numbers with :func:`substitute`.

    Raises:
        InputError: another name.
        MissingDependencyError: sympy is not installed (the ``symbolic`` extra).
    """
    if not isinstance(name, str) or name not in PARAMETERS:
        raise refused(
            "name",
            " | ".join(PARAMETERS),
            repr(name)[:40],
            f"textbook arm {name!r} is unknown; valid: {', '.join(PARAMETERS)}",
        )
    p = sp.symbols(PARAMETERS[name], positive=True)
    if name == "polar":
        m, g = p
        q, qd = _joints("theta r")
        (theta, r), (thetad, rd) = q, qd
        T = m * r**2 * thetad**2 / 2 + m * rd**2 / 2
        P = m * g * r * sp.sin(theta)
    elif name == "elbow":
        m1, m2, a1, a2, g = p
        q, qd = _joints("theta1 theta2")
        (t1, t2), (t1d, t2d) = q, qd
        x2, y2 = a1 * sp.cos(t1) + a2 * sp.cos(t1 + t2), a1 * sp.sin(t1) + a2 * sp.sin(t1 + t2)
        x2d, y2d = (sp.diff(c, t1) * t1d + sp.diff(c, t2) * t2d for c in (x2, y2))
        T = m1 * a1**2 * t1d**2 / 2 + m2 * (x2d**2 + y2d**2) / 2
        P = m1 * g * a1 * sp.sin(t1) + m2 * g * y2
    else:
        J, m1, m2, g = p
        q, qd = _joints("theta h r")
        (theta, h, r), (thetad, hd, rd) = q, qd
        T = J * thetad**2 / 2 + m1 * hd**2 / 2 + m2 * (rd**2 + r**2 * thetad**2 + hd**2) / 2
        P = (m1 + m2) * g * h
    return lagrange(name, q, qd, T, P, p)


def substitute(derivation: Derivation, **values: Any) -> Derivation:
    """The derivation with its parameter symbols replaced by numbers (by name), e.g.
    ``substitute(textbook("elbow"), m1=1.0, m2=1.0, a1=1.0, a2=1.0, g=9.81)``; the parameters
    left keep their :attr:`~Derivation.values`.

    Values: real finite numbers of magnitude <= MAX_INPUT (int, float, NumPy or sympy numbers
    such as ``sympy.pi``), positive for the book's parameters (declared positive). Floats enter
    as the exact decimal they print as (9.81 -> 981/100).

    Raises:
        InputError: not a Derivation, a name that is not one of its parameters, or a value that
            is no such number (a string, None, a bool, NaN, infinity, a symbol, ...).
    """
    if not isinstance(derivation, Derivation):
        raise refused(
            "derivation",
            "rd.symbolic.Derivation",
            type(derivation).__name__,
            "substitute needs a Derivation (from rd.symbolic.derive or textbook), got "
            f"{type(derivation).__name__}",
        )
    by_name = {str(s): s for s in derivation.parameters}
    unknown = [k for k in values if k not in by_name]
    if unknown:
        raise refused(
            "values",
            ", ".join(by_name),
            ", ".join(unknown),
            f"{', '.join(unknown)} are not parameters of {derivation.name}; its parameters: "
            f"{', '.join(by_name) or 'none'}",
        )
    subs = {by_name[k]: _exact(v, k, by_name[k]) for k, v in values.items()}
    forms = [getattr(derivation, k).subs(subs) for k in ("M", "V", "C", "G", "T", "P")]
    left = [s for s in derivation.parameters if s not in subs]
    kept = {s: v for s, v in derivation.values.items() if s not in subs}
    M, V, C, G, T, P = forms
    return Derivation(derivation.name, derivation.q, derivation.qd, M, V, C, G, T, P, left, kept)


def _exact(value: Any, name: str, symbol: sp.Symbol) -> sp.Expr:
    """value as an exact sympy number for parameter ``name`` (see :func:`substitute`)."""
    if isinstance(value, sp.Basic):
        finite = bool(value.is_number and value.is_extended_real and value.is_finite)
        number = value if finite and abs(float(value)) <= MAX_INPUT else None
    elif isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        number = sp.Integer(int(value)) if abs(int(value)) <= MAX_INPUT else None
    elif isinstance(value, (float, np.floating)):
        x = float(value)
        number = sp.Rational(repr(x)) if math.isfinite(x) and abs(x) <= MAX_INPUT else None
    else:
        number = None
    if number is None:
        raise refused(
            name,
            f"real finite number, magnitude <= {MAX_INPUT:g}",
            repr(value)[:40],
            f"{name} must be a real finite number of magnitude <= {MAX_INPUT:g} (int, float or "
            f"a sympy number), got {value!r:.40}",
        )
    positive = bool(symbol.is_positive)
    if positive and not bool(number.is_positive):
        raise refused(
            name,
            "a number > 0",
            repr(value)[:40],
            f"{name} must be > 0 (a positive parameter), got {value!r:.40}",
        )
    return number


def _joints(names: str) -> tuple[list[sp.Symbol], list[sp.Symbol]]:
    q = list(sp.symbols(names, real=True))
    return q, [sp.Symbol(f"{s}_dot", real=True) for s in q]
