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


@pytest.fixture(autouse=True)
def _own_structures(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test's planners build their own NLP structures: planners of the same arm share
    them process-wide (``planners.planner._STRUCTURES``), and a test that counts a planner's
    structures must not see those of the tests before it."""
    monkeypatch.setattr("planners.planner._STRUCTURES", {})
