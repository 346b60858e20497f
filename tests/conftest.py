"""Shared fixtures: one compiled model per test session (compiling takes about 0.3 s)."""

from __future__ import annotations

import mujoco
import pytest

from workcell.model import load_model
from workcell.workcell import Workcell


@pytest.fixture(scope="session")
def scene_model() -> mujoco.MjModel:
    return load_model()


@pytest.fixture
def workcell(scene_model: mujoco.MjModel) -> Workcell:
    """A fresh workcell at the home keyframe, sharing the compiled model."""
    return Workcell(model=scene_model)
