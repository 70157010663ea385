"""The ``aros`` command line: help, info, and hostile input (one line, exit 2, nothing written)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

VALID_OBJECT = """
[[objects]]
name = "cube"
kind = "box"
pos = [-0.55, 0.35, 0.93]
size = [0.05, 0.05, 0.06]
"""
VALID_MOVE = """
[[movements]]
type = "reach_to_grasp"
object = "cube"
"""


def aros(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aros_sim.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300, check=False)


def test_help_and_info() -> None:
    r = aros("--help")
    assert r.returncode == 0 and "demo" in r.stdout and "run" in r.stdout and "info" in r.stdout
    r = aros("info")
    assert r.returncode == 0
    assert "right_j1" in r.stdout and "left_f3" in r.stdout and "MUJOCO_GL" in r.stdout


HOSTILE = {
    "missing_file": (None, "does not exist"),
    "malformed": ("[[objects]\nname = 'x'\n", "not valid TOML"),
    "unknown_key": ("colour = 'red'\n" + VALID_OBJECT + VALID_MOVE, "unknown key(s) colour"),
    "unknown_kind": (VALID_OBJECT.replace('"box"', '"teapot"') + VALID_MOVE, "objects[0].kind"),
    "nan_pose": (VALID_OBJECT.replace("0.93]", "nan]") + VALID_MOVE, "objects[0].pos[2]"),
    "inf_pose": (VALID_OBJECT.replace("0.93]", "inf]") + VALID_MOVE, "objects[0].pos[2]"),
    "inside_table": (VALID_OBJECT.replace("0.93]", "0.86]") + VALID_MOVE, "'cube' starts inside"),
    "inside_obstacle": (
        VALID_OBJECT + '[[obstacles]]\nname = "crate"\nkind = "box"\npos = [-0.55, 0.35, 0.95]\n'
        'size = [0.2, 0.2, 0.1]\n' + VALID_MOVE, "'cube' starts inside"),
    "unknown_slot": (VALID_OBJECT + '[[movements]]\ntype = "transport"\nobject = "cube"\n'
                     'slot = "roof_slot"\n', "movements[0].slot"),
    "zero_duration": ("[settings]\nduration_s = 0\n" + VALID_OBJECT + VALID_MOVE,
                      "settings.duration_s"),
    "negative_duration": ("[settings]\nduration_s = -2.0\n" + VALID_OBJECT + VALID_MOVE,
                          "settings.duration_s"),
    "no_movements": (VALID_OBJECT, "at least one [[movements]]"),
    "unknown_object": (VALID_OBJECT + VALID_MOVE.replace('"cube"', '"ghost"'),
                       "movements[0].object = 'ghost'"),
    "unknown_arm": (VALID_OBJECT + VALID_MOVE + 'arm = "middle"\n', "movements[0].arm"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_scenarios_get_one_line_and_exit_2(case: str, tmp_path: Path) -> None:
    text, fragment = HOSTILE[case]
    path = tmp_path / f"{case}.toml"
    if text is not None:
        path.write_text(text)
    out = tmp_path / "out"
    r = aros("run", str(path), "--out", str(out), "--no-render")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aros: error:"), r.stderr
    assert fragment in lines[0]
    assert "Traceback" not in r.stderr
    assert not out.exists()
    assert not list(tmp_path.glob(".out.partial-*"))


@pytest.mark.parametrize(
    ("args", "fragment"),
    [(["--size", "3x3"], "--size"), (["--size", "big"], "WIDTHxHEIGHT"),
     (["--camera", "nowhere"], "nowhere")],
)
def test_bad_render_options(args: list[str], fragment: str, tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(VALID_OBJECT + VALID_MOVE)
    r = aros("run", str(path), "--out", str(tmp_path / "out"), *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]
    if "camera" in args:
        assert "front" in lines[0]  # the cameras that do exist are listed
    assert not (tmp_path / "out").exists()
