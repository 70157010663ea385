"""Write ``docs/results.md`` from the output of ``aros bench --json FILE`` and ``aros sweep``.

    python scripts/make_results.py --bench /tmp/bench.json \\
        --bench-command "aros bench --no-render --repeats 3 --json /tmp/bench.json" \\
        --sweep /tmp/sweep0/sweep.json \\
        --sweep-command "aros sweep --n 6 --seed 0 --workers 1 --out /tmp/sweep0"

The page states when each input was written (its file time), the machine this script runs
on (run it where the measurements ran), the commands and the numbers, nothing else. A missing
key is one line naming the file and the key (exit code 2), and nothing is written.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import sys
from pathlib import Path

SMALL_SWEEP = 20  # fewer scenes than this: the page says the rates are rough


class ResultsError(Exception):
    """An input that is not the output it should be (missing file, key, bad JSON)."""


class _Table:
    """A JSON object whose lookups (dotted keys too, and those of the objects inside it)
    name the file and the full key when one is missing."""

    def __init__(self, data: dict, path: Path, what: str, prefix: str = "") -> None:
        self.data, self.path, self.what, self.prefix = data, path, what, prefix

    def _wrap(self, key: str, value):
        return _Table(value, self.path, self.what, f"{key}.") if isinstance(value, dict) else value

    def __getitem__(self, key: str):
        value, full = self.data, self.prefix + key
        for part in key.split("."):
            if not isinstance(value, dict) or part not in value:
                raise ResultsError(f"{self.path}: missing key {full!r} (expected the output "
                                   f"of {self.what})")
            value = value[part]
        return self._wrap(full, value)

    def get(self, key: str, default=None):
        return self[key] if key in self.data else default

    def items(self):
        return [(k, self._wrap(self.prefix + k, v)) for k, v in self.data.items()]

    def __len__(self) -> int:
        return len(self.data)


class _Doc(_Table):
    """A JSON file (an object at the top) and when it was written."""

    def __init__(self, path: Path, what: str) -> None:
        try:
            data = json.loads(path.read_text())
        except OSError as exc:
            raise ResultsError(f"{path}: cannot read it ({exc.strerror})") from None
        except json.JSONDecodeError as exc:
            raise ResultsError(f"{path}: not JSON ({exc})") from None
        if not isinstance(data, dict):
            raise ResultsError(f"{path}: not a JSON object (expected the output of {what})")
        super().__init__(data, path, what)
        self.written = dt.datetime.fromtimestamp(path.stat().st_mtime, dt.UTC)


def _fmt(value, digits: int = 1, unit: str = "") -> str:
    return "-" if value is None else f"{value:.{digits}f}{unit}"


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else platform's processor string."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine_lines() -> list[str]:
    return [f"- machine: {cpu_model()}, {os.cpu_count()} logical CPUs, {platform.platform()}, "
            f"Python {platform.python_version()}"]


def headline(bench: _Doc, sweep: _Doc) -> str:
    """The sentence the README quotes."""
    s = sweep["summary"]
    ok = sum(1 for r in sweep["runs"] if r.get("reachable") and r.get("success"))
    return (f"planner {bench['planner_summary.min_ratio']:.1f}x faster than the paper's "
            f"setting at worst ({bench['planner_summary.min_ratio_problem']}), Pa median "
            f"{bench['planner_summary.pa_median_ms']:.1f} ms, Pb median "
            f"{bench['planner_summary.pb_median_ms']:.1f} ms; whole sequence "
            f"{_fmt(bench['sequence_s'])} s plan + simulate; sweep: {ok} of "
            f"{s['reachable_runs']} reachable scenes succeed, "
            f"{s['verified_free_but_collided']} collided after a verified plan")


def planner_section(bench: _Doc) -> list[str]:
    rows = ["| problem | ours median ms | ours p90 ms | paper median ms | paper p90 ms | ratio "
            "| iterations ours / paper | status ours / paper |",
            "| --- | ---: | ---: | ---: | ---: | ---: | --- | --- |"]
    for name, e in bench["planner"].items():
        o, p = e.get("ours_stats", {}), e.get("paper_stats", {})
        rows.append(f"| {name} | {_fmt(e.get('ours_ms'))} | {_fmt(e.get('ours_p90_ms'))} | "
                    f"{_fmt(e.get('paper_ms'))} | {_fmt(e.get('paper_p90_ms'))} | "
                    f"{_fmt(e.get('ratio'))}x | {o.get('iterations', '-')} / "
                    f"{p.get('iterations', '-')} | {o.get('status', '-')} / "
                    f"{p.get('status', '-')} |")
    goal = bench["targets"]
    rows += ["", f"Pa median {bench['planner_summary.pa_median_ms']:.1f} ms (target <= "
             f"{goal['pa_median_ms']:g}), Pb median {bench['planner_summary.pb_median_ms']:.1f} "
             f"ms (target <= {goal['pb_median_ms']:g}), smallest ratio "
             f"{bench['planner_summary.min_ratio']:.1f}x on "
             f"{bench['planner_summary.min_ratio_problem']} (target >= {goal['min_ratio']:g}x, "
             f"aim {goal['aim_ratio']:g}x). CPU time of each subproblem's whole call (process "
             "time), medians and p90 over the repeats (after one untimed run that builds the "
             "NLP structures)."]
    return rows


def speed_section(bench: _Doc) -> list[str]:
    goal = bench["targets"]
    rows = []
    if bench["sequence_s"] is not None:
        workers = bench["sequence"].get("plan_workers")
        rows.append(f"- whole sequence (the embedded scenario, plan + simulate): "
                    f"{bench['sequence_s']:.1f} s wall, planning "
                    f"{bench['sequence.plan_cpu_s']:.2f} s CPU"
                    + (f" (grasp choices in {workers} processes, as `aros demo` runs them)"
                       if workers else "")
                    + f", {bench['sequence.movements_ok']} of {bench['sequence.movements']} "
                    f"movements ok (target <= {goal['sequence_s']:g} s)")
        if bench.get("sequence_handover"):
            rows.append(f"- the same with the nut handed over (`toy_vehicle_handover`, no "
                        f"regrasp to plan): {bench['sequence_handover.sequence_s']:.1f} s "
                        f"wall, planning {bench['sequence_handover.plan_cpu_s']:.2f} s CPU, "
                        f"{bench['sequence_handover.vs_bare']:.2f}x its bare `mj_step` time")
    else:
        rows.append("- whole sequence: not measured (`--quick`)")
    rows.append(f"- real-time factor of the physics in the executor's loop: "
                f"{bench['realtime_factor']:.1f}x; physics with PD control alone: "
                f"{bench['physics_realtime_factor']:.1f}x (target >= {goal['realtime_factor']:g}x)")
    fps = bench["render_fps"]
    rows.append("- rendering: not measured (`--no-render`)" if not fps else
                "- rendering, frames/s at 640x480: "
                + ", ".join(f"{k} {v:.1f}" for k, v in fps.items()))
    rows.append(f"- ReachGrasp environment: {bench['env_steps_per_s']:.0f} steps/s on one core")
    if "physics_loop_vs_bare" in bench.data:  # benches since the loops were set beside bare
        rows.append(f"- against bare `mj_step` of the same states: physics loop with control "
                    f"{bench['physics_loop_vs_bare']:.2f}x bare speed (target >= "
                    f"{goal['physics_loop_vs_bare']:g}x), sequence plan + simulate "
                    f"{_fmt(bench['sequence_vs_bare'], 2)}x bare time (target <= "
                    f"{goal['sequence_vs_bare']:g}x), environment's bare physics "
                    f"{bench['env_bare_steps_per_s']:.0f} steps/s")
    return rows


def sweep_section(sweep: _Doc) -> list[str]:
    s = sweep["summary"]
    n, plan = s["runs"], s["planning_ms"]
    rows = [f"{n} scenes, seed {s['seed']}, {s['workers']} worker(s) ({s['engine']}), "
            f"{s['wall_s']:.0f} s wall."]
    if n < SMALL_SWEEP:
        rows[-1] += (f" A small sweep (fewer than {SMALL_SWEEP} scenes): one scene moves a "
                     f"rate by {100 / max(n, 1):.0f} points.")
    rows += ["", "| measure | value |", "| --- | ---: |",
             f"| success (all scenes) | {_fmt(s['success_rate_pct'], unit=' %')} |",
             f"| reachable scenes (no movement's plan failed) | {s['reachable_runs']} of {n} |",
             f"| success of the reachable scenes | "
             f"{_fmt(s['reachable_success_rate_pct'], unit=' %')} |"]
    if "insertion_scenes" in s.data:  # sweeps since slot insertions were drawn
        rows += [f"| slot insertions: scenes, reachable | {s['insertion_scenes']}, "
                 f"{s['insertion_reachable']} |",
                 f"| success of the reachable insertions | "
                 f"{_fmt(s['insertion_success_rate_pct'], unit=' %')} |"]
    rows += [f"| success of {kind} movements | {_fmt(pct, unit=' %')} |"
             for kind, pct in s["success_rate_by_type_pct"].items()]
    rows += [f"| movements with a collision | {_fmt(s['collision_rate_pct'], unit=' %')} |",
             f"| grasps that hold (planned ones) | {_fmt(s['grasp_success_pct'], unit=' %')} |",
             f"| placements in tolerance (planned ones) | "
             f"{_fmt(s['placement_success_pct'], unit=' %')} |",
             f"| planning per movement, median / p90 / max | {_fmt(plan['median'], 0)} / "
             f"{_fmt(plan['p90'], 0)} / {_fmt(plan['max'], 0)} ms |",
             f"| collided after a verified plan | {s['verified_free_but_collided']} |",
             f"| scenes that raised an error | {s['errors']} |"]
    return rows


def human_likeness_section(demo: _Doc) -> list[str]:
    """The demo's movements and their insertions, measured on the simulated motion."""
    rows = ["| movement | arm | ok | units | norm. jerk | path m | straight m | peak / mean "
            "| max joint rad/s |", "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for m in demo["movements"]:
        hl = m.get("human_likeness")
        if hl is None:
            continue
        rows.append(f"| {m['name']} | {m['arm']} | {'yes' if m['success'] else 'no'} "
                    f"| {hl['movement_units']} | {_fmt(hl['normalized_jerk'])} "
                    f"| {_fmt(hl['path_length_m'], 3)} | {_fmt(hl['straight_distance_m'], 3)} "
                    f"| {_fmt(hl['peak_to_mean_speed'], 2)} "
                    f"| {_fmt(hl['max_joint_speed_rad_s'], 2)} |")
        for ph in m.get("phases", []):
            if "insert" in ph["name"] and "human_likeness" in ph:
                h = ph["human_likeness"]
                rows.append(f"| ... its `{ph['name']}` phase | | | {h['movement_units']} "
                            f"| {_fmt(h['normalized_jerk'])} | {_fmt(h['path_length_m'], 3)} "
                            f"| {_fmt(h['straight_distance_m'], 3)} "
                            f"| {_fmt(h['peak_to_mean_speed'], 2)} "
                            f"| {_fmt(h['max_joint_speed_rad_s'], 2)} |")
    return [*rows, "", "A minimum-jerk straight reach: 1 unit, normalised jerk 18.97, peak / "
            "mean 1.875. Definitions: `aros_sim/metrics.py` (a window runs from the "
            "movement's start to the end of its planned motion)."]


def render_page(bench: _Doc, sweep: _Doc, bench_command: str, sweep_command: str,
                now: dt.datetime, demo: _Doc | None = None, demo_command: str = "") -> str:
    """The whole page; raises :class:`ResultsError` on a missing key before anything is
    written."""
    day = "%Y-%m-%d %H:%M UTC"
    lines = ["# Measured results", "",
             "Generated by `scripts/make_results.py` from the output of `aros bench --json` "
             "and `aros sweep`; do not edit by hand, run the commands below and the script "
             "again.", "",
             f"- generated: {now.strftime(day)}", *machine_lines(),
             f"- load average (1 min) when the bench started: "
             f"{bench['machine.load_average']:.2f} on {bench['machine.cpus']} CPUs", "",
             "Headline: " + headline(bench, sweep) + ".", "",
             "## Planner: ours vs the paper's setting on P1-P4", "",
             f"`{bench_command}`, written {bench.written.strftime(day)}", "",
             *planner_section(bench), "",
             "## Sequence, physics, rendering, environment", "",
             f"From the same run of `{bench_command}`.", "",
             *speed_section(bench), "",
             "## Randomised scenes", "",
             f"`{sweep_command}`, written {sweep.written.strftime(day)}", "",
             *sweep_section(sweep), ""]
    if demo is not None:
        lines += ["## Human-likeness of the embedded sequence", "",
                  f"`{demo_command}`, written {demo.written.strftime(day)}", "",
                  *human_likeness_section(demo), ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bench", type=Path, required=True, help="aros bench --json output")
    p.add_argument("--bench-command", required=True, help="the command that wrote --bench")
    p.add_argument("--sweep", type=Path, required=True, help="aros sweep's sweep.json")
    p.add_argument("--sweep-command", required=True, help="the command that wrote --sweep")
    p.add_argument("--demo", type=Path, help="a run's result.json (aros demo), optional")
    p.add_argument("--demo-command", default="", help="the command that wrote --demo")
    p.add_argument("--out", type=Path, default=Path("docs/results.md"),
                   help="the page to write (default: %(default)s)")
    args = p.parse_args(argv)
    try:
        page = render_page(_Doc(args.bench, "aros bench --json FILE"),
                           _Doc(args.sweep, "aros sweep (its sweep.json)"),
                           args.bench_command, args.sweep_command, dt.datetime.now(dt.UTC),
                           None if args.demo is None else _Doc(args.demo, "aros demo"),
                           args.demo_command)
    except ResultsError as exc:
        print(f"make_results: error: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(page)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
