"""The textbook arms' closed forms as NumPy functions, from robodyn's own derivation of them
(rd.symbolic.textbook: Lagrange's equation on their energies), for the tests' oracles:
``closed_form(name)`` -> (M, C, V, G, T, P), each ``f(q, qd, params)`` with params in
rd.arms' argument order. test_symbolic.py checks that derivation independently."""

from __future__ import annotations

from functools import cache

import sympy as sp

from robodyn.symbolic import textbook


@cache
def closed_form(name):
    d = textbook(name)
    args = (d.q, d.qd, d.parameters)
    return tuple(sp.lambdify(args, getattr(d, k), "numpy") for k in ("M", "C", "V", "G", "T", "P"))
