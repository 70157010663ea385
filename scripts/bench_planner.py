"""Benchmark of the human-like planner on the paper's problems P1-P4 in the ARoS scene.

Prints the paper's Tables 2 and 3 for the ``fast`` (ours: screened transcriptions, exact
Hessian for Pa started at a Newton answer, Pb's derivatives from one sample's, warm starts)
and ``paper`` (L-BFGS, IPOPT defaults, cold start) settings side by side, with the ratio,
then both next to the paper's published Tables 2 and 3 (:mod:`aros_sim.paper_tables`).
The problems live in :mod:`aros_sim.bench` (also behind ``aros bench``). Run it with the
checkout first on the path (``PYTHONPATH=.``) to time that checkout rather than an
installed copy.

    PYTHONPATH=. python scripts/bench_planner.py [--repeats N]
"""

from __future__ import annotations

import argparse

from aros_sim.bench import planner_table
from aros_sim.paper_tables import comparison, format_comparison


def _fmt(v: float) -> str:
    return f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"


def print_table(rows: dict[str, dict]) -> None:
    fields = ("N", "N_T", "M_eq", "M_ineq", "n_eq", "n_ineq")
    print(f"{'problem':8s} " + " ".join(f"{f:>6s}" for f in fields)
          + f" {'Obj ours':>10s} {'Obj paper':>10s} {'ms ours':>9s} {'ms paper':>9s}"
          + f" {'ratio':>6s} {'it o/p':>8s}  status ours / paper")
    for key, e in rows.items():
        o, p = e.get("ours_stats"), e.get("paper_stats")
        s = o or p
        cols = []
        for f in fields:
            vals = {x[f] for x in (o, p) if x}
            cols.append(f"{s[f]:6d}" if len(vals) == 1 else f"{o[f]}/{p[f]}".rjust(6))
        it = f"{o['iterations'] if o else '-'}/{p['iterations'] if p else '-'}"
        print(f"{key:8s} " + " ".join(cols)
              + f" {_fmt(o['obj']) if o else '-':>10s} {_fmt(p['obj']) if p else '-':>10s}"
              + f" {e.get('ours_ms', float('nan')):9.1f} {e.get('paper_ms', float('nan')):9.1f}"
              + f" {e.get('ratio', float('nan')):6.2f} {it:>8s}"
              + f"  {o['status'] if o else '-'} / {p['status'] if p else '-'}")
    print("CPU ms: median over repeats of the subproblem's process time (its IK seeds and "
          "retries included; ours also its Newton start and screening numerics); "
          "a/b = ours/paper where the transcriptions differ in size or one setting re-solved "
          "Pb with N_T = 20. A Pb row is the solve that produced the plan: where the dense "
          "check sent Pb to N_T = 20 (P2b), the N_T = 10 solve before it is not counted, in "
          "either setting.")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="solves per setting (median)")
    args = ap.parse_args()
    table = planner_table(args.repeats)
    print_table(table)
    print()
    print(format_comparison(comparison(table)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
