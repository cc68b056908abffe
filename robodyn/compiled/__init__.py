"""Compiled dynamics: an arm's M, V, G, inverse and forward dynamics as CasADi functions
(``rd.compile``; the ``compiled`` extra)."""

from robodyn.compiled.dynamics import Compiled, compile

__all__ = ["Compiled", "compile"]
