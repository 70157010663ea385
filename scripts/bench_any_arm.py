"""Pa and Pb CPU times of ``ArmPlanner.reach`` on arms other than ARoS, beside ARoS's.

    python scripts/bench_any_arm.py [--repeats N] [--arms NAME ...] [--aros-bench FILE.json]

In one process (so that the machine's load weighs on both alike): first ARoS's medians as
``aros bench`` computes them (:func:`aros_sim.bench.planner_table`, fast mode only, P1-P4
``--repeats`` times; Pa: the median of P2a, P3a1, P3a2; Pb: of P1b, P2b, P3b, P4b), then
for the Panda-like and iiwa-like test arms (``tests/assets``) the reach of
``scripts/any_arm.py`` (a box half way, 0.05 m below the straight line) to four palm
targets around the start (``OFFSETS``: 0.25 m to either side and 0.15 m down; 0.2 m to
the right, 0.1 m out or in, 0.1 m down), each planned ``--repeats`` times by one planner
(structures built once, as in a run). Prints per arm the median and p90 CPU times of the
Pa and Pb solves (``SubproblemStats.cpu_s``, fast mode), their ratio to ARoS's median
(issue 16's target: at most 2), the iterations, and the first plan of each planner apart
(it pays one-time costs the later ones do not). ``--aros-bench`` (``aros bench --json
FILE``) takes ARoS's medians from that file instead of measuring them.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ARMS = {
    "panda_like": ("tcp", ("finger_joint1", "finger_joint2")),
    "iiwa_like": ("palm", ()),
}
OFFSETS = ([0.0, 0.25, -0.15], [0.0, -0.25, -0.15], [0.1, -0.2, -0.1], [-0.1, -0.2, -0.1])


def _any_arm():
    spec = importlib.util.spec_from_file_location("any_arm", REPO / "scripts" / "any_arm.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def bench_arm(name: str, repeats: int) -> dict[str, list[float]]:
    """CPU seconds of every successful Pa and Pb solve after each planner's first plan
    (``Pa``, ``Pb``), their iterations (``Pa_it``, ``Pb_it``), the first plans' solves
    (``first``) and the failed plans (``failed``)."""
    from planners import ArmPlanner, PlannerSettings
    from planners.obstacles import from_names

    tool = _any_arm()
    palm, gripper = ARMS[name]
    times: dict[str, list[float]] = {"Pa": [], "Pb": [], "Pa_it": [], "Pb_it": [],
                                     "first": [], "failed": []}
    for offset in OFFSETS:
        args = tool.parse([str(REPO / "tests" / "assets" / f"{name}.xml"), "--joints",
                           *[f"joint{k}" for k in range(1, 8)], "--palm-site", palm,
                           *(["--gripper", *gripper] if gripper else []), "--no-render"])
        spec = tool.load_spec(args)
        model = spec.compile()
        start = tool.start_state(model, None)
        args.target = list(start.site(palm).xpos + offset)
        target, centre, half = tool.task(args, start, model.site(palm).id)
        model = tool.place_obstacle(spec, centre, half)
        data = tool.start_state(model, None)
        planner = ArmPlanner(model, tool.describe(model, args), PlannerSettings(T=2.0),
                             qpos=data.qpos)
        obstacles = from_names(model, data, [tool.OBSTACLE])
        q0 = planner.variables_from_qpos(data.qpos)
        for k in range(repeats):
            plan = planner.reach(q0, target, obstacles, data)
            if not plan.success:
                times["failed"].append(1.0)
                continue
            for s in plan.stats:
                if k == 0:
                    times["first"].append(s.cpu_s)
                else:
                    times[s.name].append(s.cpu_s)
                    times[f"{s.name}_it"].append(s.iterations)
    return times


def aros_medians(repeats: int) -> dict[str, float]:
    """ARoS's medians [ms] as ``aros bench`` computes them, fast mode only."""
    from aros_sim import bench

    table = bench.planner_table(repeats, modes=("fast",))
    summary = bench.planner_summary(table)
    return {"Pa": summary["pa_median_ms"], "Pb": summary["pb_median_ms"],
            "P2a": table["P2a"]["ours_ms"], "P2b": table["P2b"]["ours_ms"]}


def _row(label: str, values: list[float], iterations: list[float], aros_ms: float) -> str:
    if not values:
        return f"  {label:4s} no successful solves"
    median = 1e3 * statistics.median(values)
    p90 = 1e3 * float(np.percentile(values, 90))
    return (f"  {label:4s} median {median:7.1f} ms   p90 {p90:7.1f} ms   "
            f"{median / aros_ms:4.1f} x ARoS   iterations median "
            f"{statistics.median(iterations):4.0f}   ({len(values)} solves)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=5, help="plans per planner (default 5)")
    p.add_argument("--arms", nargs="+", choices=sorted(ARMS), default=list(ARMS))
    p.add_argument("--aros-bench", type=Path, help="JSON written by aros bench --json")
    args = p.parse_args()
    if args.repeats < 2:
        p.error("--repeats: at least 2 (the first plan of each planner is reported apart)")
    if args.aros_bench:
        aros = _aros_medians(json.loads(args.aros_bench.read_text()))
        source = str(args.aros_bench)
    else:
        aros = aros_medians(args.repeats)
        source = "measured now"
    print(f"ARoS (aros bench, fast; {source}), medians:",
          ", ".join(f"{k} {v:.1f} ms" for k, v in aros.items()))
    for name in args.arms:
        t = bench_arm(name, args.repeats)
        first = 1e3 * statistics.median(t["first"]) if t["first"] else float("nan")
        print(f"{name}: {len(t['failed'])} failed plans; first plan per planner: median "
              f"{first:.1f} ms a solve ({len(t['first'])} solves, left out below)")
        print(_row("Pa", t["Pa"], t["Pa_it"], aros["Pa"]))
        print(_row("Pb", t["Pb"], t["Pb_it"], aros["Pb"]))


def _aros_medians(doc: dict) -> dict[str, float]:
    """ARoS's medians [ms] from an ``aros bench`` JSON: over all its Pa and Pb solves
    (``planner_summary``) and of the reach-to-grasp (P2a, P2b), fast mode."""
    summary, planner = doc["planner_summary"], doc["planner"]
    return {"Pa": summary["pa_median_ms"], "Pb": summary["pb_median_ms"],
            "P2a": planner["P2a"]["ours_ms"], "P2b": planner["P2b"]["ours_ms"]}


if __name__ == "__main__":
    main()
