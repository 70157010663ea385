"""Work in a worker process (aros_sim.jobs): results come back, errors name themselves."""

from __future__ import annotations

import math

import pytest

from aros_sim import jobs
from aros_sim.errors import ArosError


def test_a_job_returns_its_result() -> None:
    assert jobs.start(math.hypot, 3.0, 4.0).wait() == 5.0


def test_a_failing_job_raises_with_its_error_line() -> None:
    with pytest.raises(ArosError, match="math domain error"):
        jobs.start(math.sqrt, -1.0).wait()
