"""The ``aros`` command line: help, info, hostile input (one line, exit 2, nothing written) and
Ctrl-C (one line, exit 130, no files, no processes left)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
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


def _session_pids(sid: int) -> list[int]:
    """Live processes of session ``sid`` (Linux /proc)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            state, _ppid, _pgrp, session = stat.read_text().rsplit(")", 1)[1].split()[:4]
        except (OSError, IndexError):
            continue
        if int(session) == sid and state != "Z":
            pids.append(int(stat.parent.name))
    return pids


def _sigint_as_from_a_terminal() -> None:
    """In the child before it starts: SIGINT's default action, as under a terminal. A shell
    without job control starts its background jobs with SIGINT ignored and their children
    inherit that; Python then installs no KeyboardInterrupt handler, and a suite run so
    (``pytest &``) would find every Ctrl-C lost."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(args: list[str], *, ready, group: bool) -> tuple[subprocess.CompletedProcess, int]:
    """Start ``aros ARGS`` in a session of its own, wait for ``ready(pid)``, then Ctrl-C it:
    SIGINT to the whole process group as a terminal does, or (``group=False``) to the main
    process only, as ``kill -INT`` does."""
    p = subprocess.Popen([sys.executable, "-m", "aros_sim.cli", *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=_sigint_as_from_a_terminal)
    try:
        deadline = time.monotonic() + 240
        while not ready(p.pid):
            assert p.poll() is None, p.communicate()
            assert time.monotonic() < deadline, "never got going"
            time.sleep(0.1)
        if group:
            os.killpg(p.pid, signal.SIGINT)
        else:
            p.send_signal(signal.SIGINT)
        # The old process pool waited for the scenes still running (15-40 s here).
        out, err = p.communicate(timeout=15)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
    return subprocess.CompletedProcess(p.args, p.returncode, out, err), p.pid


def _assert_clean_interrupt(r: subprocess.CompletedProcess, sid: int) -> None:
    assert r.returncode == 130, r.stderr
    assert r.stderr == "aros: interrupted\n", r.stderr
    deadline = time.monotonic() + 5
    while _session_pids(sid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _session_pids(sid), "processes left running"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("group", [True, False], ids=["ctrl-c", "kill-int"])
def test_ctrl_c_stops_a_parallel_sweep_at_once(group: bool, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    started = {}

    def workers_busy(pid: int) -> bool:  # the main process and its two workers, for 3 s
        if len(_session_pids(pid)) >= 3:
            started.setdefault("t", time.monotonic())
        return "t" in started and time.monotonic() - started["t"] > 3.0

    r, sid = _interrupt(["sweep", "--n", "4", "--workers", "2", "--out", str(out)],
                        ready=workers_busy, group=group)
    _assert_clean_interrupt(r, sid)
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_ctrl_c_stops_a_demo_without_leaving_files(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    t0 = time.monotonic()
    r, sid = _interrupt(["demo", "--out", str(out), "--no-render"],
                        ready=lambda pid: time.monotonic() - t0 > 6.0, group=True)
    _assert_clean_interrupt(r, sid)
    assert list(tmp_path.iterdir()) == []  # neither the folder nor a hidden partial one


STICKY_SCRIPT = """
import contextlib, os, signal, sys, threading, time
import casadi as ca
from aros_sim.interrupt import sticky_interrupts
x = ca.SX.sym("x", 1000)
f = ca.sum1(100 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2)
def solver(max_iter):  # tol 1e-30 never converges: a solve runs all its iterations
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter, "ipopt.tol": 1e-30}
    return ca.nlpsol("s", "ipopt", {"x": x, "f": f}, opts)
# The first solve runs for minutes, so the Ctrl-C 0.5 s in lands in it on any machine; the
# second is short and shows whether the program went on.
solvers = [solver(10 ** 7), solver(20)]
guard = sticky_interrupts() if sys.argv[1] == "sticky" else contextlib.nullcontext()
try:
    with guard:
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        for s in solvers:
            s(x0=[-1.2] * 1000)
            print(s.stats()["return_status"])
except KeyboardInterrupt:
    print("interrupted")
"""


def test_ctrl_c_is_not_lost_in_an_ipopt_solve() -> None:
    plain = subprocess.run([sys.executable, "-c", STICKY_SCRIPT, "plain"], capture_output=True,
                           text=True, timeout=120, check=False,
                           preexec_fn=_sigint_as_from_a_terminal)
    # CasADi catches the KeyboardInterrupt: the solve fails, a warning, and the loop goes on.
    assert plain.stdout.split() == ["NonIpopt_Exception_Thrown", "Maximum_Iterations_Exceeded"], (
        plain.stdout + plain.stderr)
    assert "KeyboardInterruptException" in plain.stderr
    sticky = subprocess.run([sys.executable, "-c", STICKY_SCRIPT, "sticky"], capture_output=True,
                            text=True, timeout=120, check=False,
                            preexec_fn=_sigint_as_from_a_terminal)
    assert sticky.stdout.split() == ["interrupted"], sticky.stdout + sticky.stderr
    assert sticky.stderr == ""


def test_bench_summary_is_stated_as_the_targets_are() -> None:
    # `aros bench` prints, and writes under planner_summary, the medians of our Pa and Pb
    # times and the smallest ratio to the paper setting: the quantities issue 3 names.
    from aros_sim.bench import TARGETS, planner_summary

    def row(ours: float, paper: float) -> dict:
        return {"ours_ms": ours, "paper_ms": paper, "ratio": paper / ours}

    table = {"P1b": row(4.0, 100.0), "P2a": row(2.0, 40.0), "P2b": row(16.0, 240.0),
             "P3a1": row(3.0, 300.0), "P3a2": row(1.0, 60.0), "P3b": row(12.0, 150.0),
             "P4b": row(5.0, 90.0)}
    got = planner_summary(table)
    assert got["pa_median_ms"] == 2.0  # of 2, 3, 1
    assert got["pb_median_ms"] == 8.5  # of 4, 16, 12, 5
    assert got["min_ratio_problem"] == "P3b" and got["min_ratio"] == 12.5
    assert planner_summary({}) == {"pa_median_ms": None, "pb_median_ms": None,
                                   "min_ratio": None, "min_ratio_problem": None}
    assert TARGETS["pa_median_ms"] == 5.0 and TARGETS["min_ratio"] == 10.0


def test_demo_list_names_the_embedded_scenarios(tmp_path: Path) -> None:
    """`aros demo --list` names every embedded scenario; an unknown one is one line, exit 2,
    nothing written."""
    from aros_sim.scenario import embedded_names

    r = aros("demo", "--list")
    assert r.returncode == 0, r.stderr
    listed = [line.split()[0] for line in r.stdout.splitlines() if line.strip()]
    assert listed == list(embedded_names()) and "toy_vehicle" in listed
    r = aros("demo", "teapot", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert r.returncode == 2 and "allowed: " in r.stderr and "toy_vehicle" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not list(tmp_path.iterdir())
