"""Shared fixtures: the shipped models, loaded once per session."""

from __future__ import annotations

import mujoco
import pytest

from aros_sim import model as aros_model


@pytest.fixture(scope="session")
def scene_model() -> mujoco.MjModel:
    return aros_model.load_scene()


@pytest.fixture(scope="session")
def robot_model() -> mujoco.MjModel:
    return aros_model.load_robot()
