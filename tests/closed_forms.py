"""The textbook arms' closed forms, derived by sympy from their kinetic and potential energies
(Lagrange's equation: M = d^2 T / d qd^2, V = C qd with C from the Christoffel symbols of M,
G = dP/dq): the oracle the tests compare robodyn against, never typed in."""

from __future__ import annotations

from functools import cache

import sympy as sp


def lagrange(q, qd, masses, positions, params, rotor_inertia=0):
    """(M, V, G) of point masses at ``positions(q)`` plus ``rotor_inertia`` on joint 0."""
    g = sp.Symbol("g")
    qdv = sp.Matrix(qd)
    T = rotor_inertia * qd[0] ** 2 / 2
    P = 0
    for m, p in zip(masses, positions):
        v = p.jacobian(q) * qdv
        T += m * (v.T * v)[0] / 2
        P += m * g * p[2]  # height is the world's z
    n = len(q)
    M = sp.hessian(sp.expand(T), qd).applyfunc(sp.simplify)
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sum(
                (sp.diff(M[k, j], q[i]) + sp.diff(M[k, i], q[j]) - sp.diff(M[i, j], q[k]))
                * qd[i]
                / 2
                for i in range(n)
            )
    V = (C * qdv).applyfunc(sp.simplify)
    G = sp.Matrix([sp.diff(P, qi) for qi in q])
    args = (q, qd, params + [g])
    return (
        sp.lambdify(args, M, "numpy"),
        sp.lambdify(args, C, "numpy"),
        sp.lambdify(args, V, "numpy"),
        sp.lambdify(args, G, "numpy"),
        sp.lambdify(args, T, "numpy"),
        sp.lambdify(args, P, "numpy"),
    )


@cache
def closed_form(name):
    if name == "polar":
        th, r = sp.symbols("theta r")
        thd, rd_ = sp.symbols("thetad rd")
        m = sp.Symbol("m")
        p = sp.Matrix([r * sp.cos(th), 0, r * sp.sin(th)])
        return lagrange([th, r], [thd, rd_], [m], [p], [m])
    if name == "elbow":
        t1, t2, t1d, t2d = sp.symbols("theta1 theta2 theta1d theta2d")
        m1, m2, a1, a2 = sp.symbols("m1 m2 a1 a2")
        p1 = sp.Matrix([a1 * sp.cos(t1), 0, a1 * sp.sin(t1)])
        p2 = p1 + sp.Matrix([a2 * sp.cos(t1 + t2), 0, a2 * sp.sin(t1 + t2)])
        return lagrange([t1, t2], [t1d, t2d], [m1, m2], [p1, p2], [m1, m2, a1, a2])
    if name == "cylindrical":
        th, h, r, thd, hd, rd_ = sp.symbols("theta h r thetad hd rd")
        J, m1, m2 = sp.symbols("J m1 m2")
        p1 = sp.Matrix([0, 0, h])
        p2 = sp.Matrix([r * sp.cos(th), r * sp.sin(th), h])
        return lagrange([th, h, r], [thd, hd, rd_], [m1, m2], [p1, p2], [J, m1, m2], J)
    raise KeyError(name)
