"""Shared models and seeded random states for the tests."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

import robodyn as rd

# CI replays the same examples every run (a failure there is reproducible); local runs explore.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
MODEL_FILES = sorted(MODELS_DIR.glob("*.urdf"))
#: example-robot-data robots every identity is checked on; the double pendulum has continuous
#: joints (Pinocchio stores them as cos/sin).
EXAMPLE_ROBOTS = ["ur5", "panda", "double_pendulum_continuous"]
MODEL_IDS = [p.stem for p in MODEL_FILES] + EXAMPLE_ROBOTS


def _load(model_id: str) -> rd.Manipulator:
    if model_id in EXAMPLE_ROBOTS:
        return rd.load(model_id)
    return rd.load(MODELS_DIR / f"{model_id}.urdf")


_CACHE: dict[str, rd.Manipulator] = {}


@pytest.fixture(params=MODEL_IDS)
def arm(request: pytest.FixtureRequest) -> rd.Manipulator:
    """Every model in models/ and a few example-robot-data robots."""
    if request.param not in _CACHE:
        _CACHE[request.param] = _load(request.param)
    return _CACHE[request.param]


def random_state(
    arm: rd.Manipulator, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q inside the joint limits (continuous joints in [-pi, pi]), qd and qdd ~ N(0, 1)."""
    lower, upper = arm.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    q = rng.uniform(lower, upper)
    return q, rng.standard_normal(arm.n), rng.standard_normal(arm.n)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
