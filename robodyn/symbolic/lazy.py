"""sympy, imported on first use: ``import robodyn.symbolic`` (and ``dir``, ``help``) works
without it, and the first computation that needs it raises a
:class:`~robodyn.errors.MissingDependencyError` naming the ``symbolic`` extra."""

from __future__ import annotations

from types import ModuleType
from typing import Any

from robodyn.optional import require


def load() -> ModuleType:
    """The sympy module.

    Raises:
        MissingDependencyError: sympy is not installed (``pip install "robodyn[symbolic]"``).
    """
    return require("sympy", "the symbolic derivation (rd.symbolic)", extra="symbolic")


class _Sympy:
    """Stands for the sympy module: each attribute is looked up in :func:`load`'s module once,
    then kept."""

    def __getattr__(self, name: str) -> Any:
        value = getattr(load(), name)
        setattr(self, name, value)
        return value


#: The modules of robodyn.symbolic write ``sp.Matrix`` etc. through this at run time.
sympy = _Sympy()
