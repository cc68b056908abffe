"""Symbolic derivation of the dynamics (book section 2.2): closed forms of any arm, the book's
examples derived its way, and its printed forms compared entry by entry (the errata)."""

from robodyn.symbolic.derive import Derivation, LambdifiedDynamics, derive
from robodyn.symbolic.errata import Erratum, errata
from robodyn.symbolic.textbook import substitute, textbook

__all__ = [
    "Derivation",
    "Erratum",
    "LambdifiedDynamics",
    "derive",
    "errata",
    "substitute",
    "textbook",
]
