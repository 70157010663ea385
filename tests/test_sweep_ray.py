"""``aros sweep --ray`` on a local Ray instance gives the scenes, verdicts and figures of the
local process engine for the same seed (only timings differ). Skipped without Ray
(``pip install -e ".[ray]"``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray")

# Measured times differ from run to run; everything else must match exactly.
RUN_TIMINGS = {"wall_s"}
MOVEMENT_TIMINGS = {"plan_cpu_s"}
SUMMARY_TIMINGS = {"planning_ms", "wall_s", "workers", "engine"}


def _sweep(out: Path, *engine: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}  # a local instance
    r = subprocess.run([sys.executable, "-m", "aros_sim.cli", "sweep", "--n", "2", "--seed", "0",
                        *engine, "--out", str(out)], capture_output=True, text=True, env=env,
                       timeout=900, check=False)
    assert r.returncode in (0, 1), r.stderr  # 1: below the 95 % target, still a full report
    assert "Traceback" not in r.stderr, r.stderr
    return json.loads((out / "sweep.json").read_text())


def _without_timings(run: dict) -> dict:
    out = {k: v for k, v in run.items() if k not in RUN_TIMINGS}
    out["movements"] = [{k: v for k, v in m.items() if k not in MOVEMENT_TIMINGS}
                        for m in run["movements"]]
    return out


@pytest.mark.slow
def test_ray_sweep_matches_local_processes(tmp_path: Path) -> None:
    local = _sweep(tmp_path / "processes", "--workers", "2")
    ray = _sweep(tmp_path / "ray", "--ray")
    assert local["summary"]["engine"] == "processes" and ray["summary"]["engine"] == "ray"
    assert ray["summary"]["workers"] >= 1  # the CPUs of the Ray instance
    assert [r["index"] for r in ray["runs"]] == [0, 1]
    # Something was planned and simulated, so the comparison below compares physics.
    assert all(r["movements"] for r in local["runs"]), local["runs"]
    assert [_without_timings(r) for r in ray["runs"]] == [
        _without_timings(r) for r in local["runs"]]
    summary = {k: v for k, v in local["summary"].items() if k not in SUMMARY_TIMINGS}
    assert {k: v for k, v in ray["summary"].items() if k not in SUMMARY_TIMINGS} == summary
