"""Planning two movements at once against planning them one after the other (issue 17).

For each pair (a movement and the one with ``with`` after it) of the scenarios given (default:
the embedded bimanual demo's first pairs are reached by running the movements before them,
plus the planted crossing of tests/test_bimanual.py), in one process:

- apart: the first planned, then the second planned as if alone (the state as it is);
- together: the first planned, then the second as a pair plans it (in the world the first
  leaves, around the first's motion as moving spheres) and the two-arm check.

It prints the CPU seconds of each and their ratio (target: together <= 2x apart). Nothing
moves while a pair is planned; the movements before a pair are run to reach its state.

    python scripts/bench_pairs.py [SCENARIO.toml ...]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from aros_sim import concurrent as pairs
from aros_sim.execute import Executor
from aros_sim.scenario import embedded_scenario, load_scenario

CROSSING = Path(__file__).resolve().parent / "crossing.toml"  # the planted crossing


def _cpu() -> float:
    return time.process_time()


def bench(scenario, max_pairs: int) -> list[dict]:
    """Plan each pair of ``scenario`` both ways (up to ``max_pairs``), running the
    movements before it (as pairs) to reach its state."""
    ex = Executor(scenario)
    rows = []
    mv = scenario.movements
    k = 0
    while k < len(mv) and len(rows) < max_pairs:
        ex.index = k
        if k + 1 < len(mv) and mv[k + 1].with_ == mv[k].name:
            first, second = mv[k], mv[k + 1]
            t0 = _cpu()
            a, res_a, _, plan_a = ex.plan_movement(first)
            t_first = _cpu() - t0
            if plan_a is None:
                print(f"{first.name}: no plan ({res_a.message})", file=sys.stderr)
                break
            t0 = _cpu()
            alone = pairs._plan_second(ex, second, ex.data, {})
            t_alone = _cpu() - t0
            t0 = _cpu()
            tl_a = pairs.Timeline(ex, a.arm, plan_a.steps, pairs.handled(ex, plan_a))
            world = pairs.world_after(ex, tl_a)
            moving = {second.arm: (pairs.moving_of(ex, tl_a, 0.0),)}
            b, res_b, _, plan_b = pairs._plan_second(ex, second, world, moving)
            if plan_b is not None:
                tl_b = pairs.Timeline(ex, b.arm, plan_b.steps, pairs.handled(ex, plan_b))
                clearance, _ = pairs.pair_clearance(ex, tl_a, tl_b)
            else:
                clearance = None
            t_together = _cpu() - t0
            apart = t_first + t_alone
            together = t_first + t_together
            rows.append({"scenario": scenario.name, "pair": f"{first.name} + {second.name}",
                         "apart_cpu_s": apart, "together_cpu_s": together,
                         "ratio": together / apart, "planned": plan_b is not None
                         and alone[3] is not None, "clearance_m": clearance})
            ex.phase_log = []
            for r in pairs.run_pair(ex, first, second):  # on to the next pair's state
                if not r.success:
                    return rows
            k += 2
        else:
            r = ex.run_movement(mv[k])
            ex.take_inserted()
            if not r.success:
                break
            k += 1
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", help="scenario files (default: the crossing and "
                                                   "aros demo bimanual)")
    ap.add_argument("--pairs", type=int, default=3, help="pairs per scenario (default 3)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    scenarios = [load_scenario(Path(p)) for p in args.scenarios] or [
        load_scenario(CROSSING), embedded_scenario("bimanual")]
    rows = [row for s in scenarios for row in bench(s, args.pairs)]
    print(f"{'pair':58s} {'apart s':>8s} {'together s':>10s} {'ratio':>6s}")
    for r in rows:
        print(f"{r['scenario'] + ': ' + r['pair']:58s} {r['apart_cpu_s']:8.3f} "
              f"{r['together_cpu_s']:10.3f} {r['ratio']:6.2f}")
    if rows:
        total = sum(r["together_cpu_s"] for r in rows) / sum(r["apart_cpu_s"] for r in rows)
        print(f"all pairs: together / apart = {total:.2f} (target <= 2)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
