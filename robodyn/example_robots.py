"""The robots of the installed example-robot-data that robodyn loads by name: their URDFs."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def example_robot_names() -> list[str]:
    """Names of the URDF robots of the installed example-robot-data, sorted."""
    return sorted(_example_robot_loaders())


def example_robot_path(name: str) -> Path:
    """Path of the URDF file of example-robot-data's robot ``name``.

    Raises:
        KeyError: example-robot-data has no URDF robot of that name.
    """
    loader = _example_robot_loaders()[name]
    from example_robot_data.utils import getModelPath

    subpath = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    model_dir = loader.model_path or getModelPath(subpath)
    return Path(model_dir, subpath).resolve()  # no ../.. of the wheel's layout in messages


def _example_robot_loaders() -> dict[str, Any]:
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:  # pragma: no cover - a declared dependency
        return {}
    return {
        name: loader
        for name, loader in ROBOTS.items()
        if getattr(loader, "urdf_filename", "") and not getattr(loader, "sdf_filename", "")
    }
