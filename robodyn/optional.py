"""Optional dependencies: :func:`require` imports one where it is used, or raises a
:class:`~robodyn.errors.MissingDependencyError` that names the extra to install."""

from __future__ import annotations

import importlib
from types import ModuleType

from robodyn.errors import MissingDependencyError

#: The extra that installs each optional module (its top-level package name).
EXTRAS = {
    "casadi": "compiled",
    "sympy": "symbolic",
    "dask": "distributed",
    "distributed": "distributed",
    "pandas": "distributed",
    "meshcat": "viz",
    "matplotlib": "viz",
    "mujoco": "bench",
    "tomllib": "toml",
    "tomli": "toml",
}


def require(module: str, feature: str, extra: str | None = None) -> ModuleType:
    """The module ``module`` (e.g. ``"sympy"``, ``"dask.distributed"``), imported.

    Args:
        module: the dotted module name.
        feature: what needs it, for the message ("the symbolic derivation").
        extra: the extra that installs it; default from :data:`EXTRAS` by its top-level name.

    Raises:
        MissingDependencyError: the module is not installed (or fails to import).
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        top = module.split(".")[0]
        name = extra or EXTRAS.get(top, top)
        raise MissingDependencyError(
            f"{feature} needs {top}, which is not installed; you can install it by "
            f'`pip install "robodyn[{name}]"` (or `pip install {top}`)',
            module=module,
            extra=name,
        ) from err
