"""The arms the outside checks run on: example-robot-data's fixed-base robots, loaded by name
with their simplification warnings silenced (a robot rd.load refuses is skipped, naming why:
three hands carry inertias no rigid body has)."""

from __future__ import annotations

import warnings

import pytest

import robodyn as rd

robots_loader = pytest.importorskip("example_robot_data.robots_loader")

#: example-robot-data's robots fixed to the world there (free_flyer False), as rd.load names them.
FIXED_BASE = sorted(
    name
    for name in rd.available()
    if name in robots_loader.ROBOTS and not robots_loader.ROBOTS[name].free_flyer
)


def load(name: str) -> rd.Manipulator:
    """rd.load(name), the <mimic>/<equality> warnings silenced; a refusal skips the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rd.RobodynWarning)
        try:
            return rd.load(name)
        except rd.RobodynError as err:
            pytest.skip(f"rd.load refuses {name}: {type(err).__name__}")
