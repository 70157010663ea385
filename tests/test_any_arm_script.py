"""scripts/any_arm.py: a reach with an obstacle on an arm it has never seen, its files, and
its one-line errors (exit code 2, nothing written)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
ARM = REPO / "tests" / "assets" / "iiwa_like.xml"
JOINTS = [f"joint{k}" for k in range(1, 8)]


def _script():
    spec = importlib.util.spec_from_file_location("any_arm", REPO / "scripts" / "any_arm.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_reach_writes_the_run(tmp_path):
    out = tmp_path / "run"
    rc = _script().main([str(ARM), "--joints", *JOINTS, "--palm-site", "palm", "--out",
                         str(out), "--no-render"])
    assert rc == 0
    doc = json.loads((out / "result.json").read_text())
    assert doc["success"] and doc["collisions"] == [] and doc["actuation"] == "position"
    assert [s["name"] for s in doc["subproblems"]] == ["Pa", "Pb"]
    # The default target: the start palm 0.25 m along +y and 0.15 m down; the arm gets
    # there within 2 mm (the servos track to ~0.01 deg).
    assert doc["final_palm_error_m"] < 2e-3
    traj = np.load(out / "trajectory.npz")
    assert {"time", "qpos", "qvel", "ctrl", "tracking_error", "palm"} <= set(traj.files)
    assert traj["palm"].shape == (len(traj["time"]), 1, 3)
    assert (out / "scene.xml").is_file() and not (out / "video.mp4").exists()


@pytest.mark.parametrize("args, field", [
    (["--joints", *JOINTS[:5], "--palm-site", "palm"], "at least 6"),
    (["--joints", *JOINTS[:6], "jointX", "--palm-site", "palm"], "--joints"),
    (["--joints", *JOINTS, "--palm-site", "nope"], "--palm-site"),
    (["--joints", *JOINTS, "--palm-site", "palm", "--obstacle", "0", "0", "0", "0", "1",
      "1"], "--obstacle"),
    (["--joints", *JOINTS, "--palm-site", "palm", "--keyframe", "nope"], "--keyframe"),
])
def test_bad_input_is_one_line_and_code_2(tmp_path, capsys, args, field):
    out = tmp_path / "run"
    assert _script().main([str(ARM), *args, "--out", str(out), "--no-render"]) == 2
    err = capsys.readouterr().err.strip()
    assert field in err and "\n" not in err
    assert not out.exists()


def test_reach_on_an_arm_whose_undriven_hand_is_curled(tmp_path):
    # ARoS's own MJCF through the any-arm path, its arm driven and its hand not: the start
    # keyframe curls the fingers (distal joints at 1.28 rad, qpos0 0.87); the planner's
    # finger spheres must sit there, else its plan passes a fingertip through the obstacle
    # (the verification found one 11 mm inside before the planner took the start posture).
    out = tmp_path / "run"
    rc = _script().main([str(REPO / "assets" / "aros.xml"), "--joints",
                         *[f"right_j{k}" for k in range(1, 8)], "--palm-site", "right_palm",
                         "--out", str(out), "--no-render"])
    doc = json.loads((out / "result.json").read_text())
    assert rc == 0 and doc["success"] and doc["collisions"] == [], doc["message"]
    assert doc["min_clearance_m"] > 0 and doc["actuation"] == "motor"
