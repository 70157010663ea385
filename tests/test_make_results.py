"""``scripts/make_results.py``: docs/results.md from small synthetic bench and sweep JSON."""

from __future__ import annotations

import copy
import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "make_results.py"

BENCH = {
    "machine": {"cpus": 2, "load_average": 0.5},
    "planner": {
        "P1b": {"ours_ms": 4.0, "ours_p90_ms": 5.0, "paper_ms": 100.0, "paper_p90_ms": 120.0,
                "ratio": 25.0, "ours_stats": {"iterations": 2, "status": "Solve_Succeeded"},
                "paper_stats": {"iterations": 11, "status": "Solve_Succeeded"}},
        "P2a": {"ours_ms": 2.5, "ours_p90_ms": 3.0, "paper_ms": 30.0, "paper_p90_ms": 40.0,
                "ratio": 12.0, "ours_stats": {"iterations": 0, "status": "Solve_Succeeded"},
                "paper_stats": {"iterations": 16, "status": "Solve_Succeeded"}},
    },
    "planner_summary": {"pa_median_ms": 2.5, "pb_median_ms": 4.0, "min_ratio": 12.0,
                        "min_ratio_problem": "P2a"},
    "targets": {"pa_median_ms": 5.0, "pb_median_ms": 25.0, "min_ratio": 10.0,
                "aim_ratio": 20.0, "sequence_s": 2.0, "realtime_factor": 20.0},
    "physics_realtime_factor": 21.5,
    "sequence_s": 7.25,
    "realtime_factor": 15.5,
    "sequence": {"plan_cpu_s": 0.8, "movements_ok": 9, "movements": 10},
    "render_fps": {"fast": 61.0, "pretty": 12.0},
    "env_steps_per_s": 2500.0,
}

SWEEP = {
    "summary": {"runs": 4, "success_rate_pct": 50.0, "reachable_runs": 3,
                "reachable_success_rate_pct": 66.7,
                "success_rate_by_type_pct": {"reach_to_grasp": 100.0, "transport": 75.0},
                "collision_rate_pct": 0.0, "grasp_success_pct": 100.0,
                "placement_success_pct": 75.0,
                "planning_ms": {"median": 55.0, "p90": 90.0, "max": 300.0},
                "verified_free_but_collided": 0, "errors": 0, "seed": 7, "workers": 1,
                "engine": "processes", "wall_s": 42.0},
    "runs": [{"reachable": True, "success": True}, {"reachable": True, "success": True},
             {"reachable": True, "success": False}, {"reachable": False, "success": False}],
}


@pytest.fixture(scope="module")
def make_results():
    spec = importlib.util.spec_from_file_location("make_results", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(make_results, tmp_path: Path, bench: dict, sweep: dict | str) -> tuple[int, Path]:
    (tmp_path / "bench.json").write_text(json.dumps(bench))
    (tmp_path / "sweep.json").write_text(sweep if isinstance(sweep, str) else json.dumps(sweep))
    out = tmp_path / "docs" / "results.md"
    rc = make_results.main(["--bench", str(tmp_path / "bench.json"), "--bench-command",
                            "aros bench --json b.json", "--sweep", str(tmp_path / "sweep.json"),
                            "--sweep-command", "aros sweep --n 4 --seed 7", "--out", str(out)])
    return rc, out


def test_page_has_date_machine_commands_and_numbers(make_results, tmp_path):
    rc, out = _run(make_results, tmp_path, BENCH, SWEEP)
    assert rc == 0
    page = out.read_text()
    for text in ("- generated: ", "- machine: ", "logical CPUs", "`aros bench --json b.json`",
                 "`aros sweep --n 4 --seed 7`", "| P2a | 2.5 | 3.0 | 30.0 | 40.0 | 12.0x | 0 / 16",
                 "smallest ratio 12.0x on P2a", "7.2 s wall", "9 of 10 movements",
                 "fast 61.0, pretty 12.0", "2500 steps/s",
                 "| reachable scenes (no movement's plan failed) | 3 of 4 |",
                 "55 / 90 / 300 ms", "A small sweep"):
        assert text in page, text
    # The headline counts the reachable successes from the runs (2 of 3), not from a rate.
    assert "sweep: 2 of 3 reachable scenes succeed, 0 collided after a verified plan" in page


def test_quick_no_render_bench_says_what_was_not_measured(make_results, tmp_path):
    bench = dict(BENCH, sequence_s=None, render_fps=None)
    del bench["sequence"]
    rc, out = _run(make_results, tmp_path, bench, SWEEP)
    assert rc == 0
    page = out.read_text()
    assert "whole sequence: not measured" in page and "rendering: not measured" in page


@pytest.mark.parametrize("which, key", [
    ("bench", "planner_summary.min_ratio"),
    ("bench", "env_steps_per_s"),
    ("sweep", "summary.planning_ms"),
    ("sweep", "summary.planning_ms.median"),
    ("bench", "targets.aim_ratio"),
])
def test_missing_key_is_one_line_exit_2_and_nothing_written(make_results, tmp_path, capsys,
                                                            which, key):
    docs = {"bench": copy.deepcopy(BENCH), "sweep": copy.deepcopy(SWEEP)}
    *parents, last = key.split(".")
    table = docs[which]
    for part in parents:
        table = table[part]
    del table[last]
    rc, out = _run(make_results, tmp_path, docs["bench"], docs["sweep"])
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert err.count("\n") == 1 and f"{which}.json: missing key {key!r}" in err


def test_not_json_is_one_line_exit_2(make_results, tmp_path, capsys):
    rc, out = _run(make_results, tmp_path, BENCH, "{not json")
    assert rc == 2 and not out.exists()
    assert "sweep.json: not JSON" in capsys.readouterr().err


def test_demo_result_adds_its_human_likeness_table(make_results, tmp_path):
    hl = {"movement_units": 1, "normalized_jerk": 19.5, "path_length_m": 0.12,
          "straight_distance_m": 0.1, "peak_to_mean_speed": 1.9, "max_joint_speed_rad_s": 0.2}
    demo = {"movements": [
        {"name": "P2 grasp wheel", "arm": "right", "success": True, "human_likeness": hl,
         "phases": [{"name": "reach", "human_likeness": hl}]},
        {"name": "P3 insert wheel", "arm": "right", "success": True, "human_likeness": hl,
         "phases": [{"name": "insert", "human_likeness": {**hl, "normalized_jerk": 21.0}}]},
        {"name": "skipped one", "arm": "auto", "success": False}]}
    (tmp_path / "demo.json").write_text(json.dumps(demo))
    (tmp_path / "bench.json").write_text(json.dumps(BENCH))
    (tmp_path / "sweep.json").write_text(json.dumps(SWEEP))
    out = tmp_path / "results.md"
    rc = make_results.main(["--bench", str(tmp_path / "bench.json"), "--bench-command", "b",
                            "--sweep", str(tmp_path / "sweep.json"), "--sweep-command", "s",
                            "--demo", str(tmp_path / "demo.json"), "--demo-command",
                            "aros demo --no-render --out D", "--out", str(out)])
    page = out.read_text()
    assert rc == 0 and "## Human-likeness of the embedded sequence" in page
    assert "| P2 grasp wheel | right | yes | 1 | 19.5 | 0.120 |" in page
    assert "its `insert` phase" in page and "21.0" in page
    assert "skipped one" not in page and "its `reach` phase" not in page
