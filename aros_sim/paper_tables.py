"""The paper's Tables 2 and 3 beside ours: problem sizes, objectives and CPU times of P1-P4.

The published numbers are package data, ``aros_sim/data/paper_tables.toml`` (its ``[source]``
names the paper and the tables); ours come from :func:`aros_sim.bench.planner_table`. Our
sizes and objective are those of the ``paper`` setting's solve (the full transcription, the
paper's problem statement); the CPU times of both settings are given. Where and why the
objectives differ: ``docs/paper_comparison.md``.
"""

from __future__ import annotations

import functools
import tomllib
from importlib import resources

#: The subproblems compared, in the order printed: Table 3's, then Table 2's.
PROBLEMS = ("P1b", "P2b", "P3b", "P4b", "P2a", "P3a1", "P3a2", "P4a")
FIELDS = ("N", "N_T", "M_eq", "M_ineq", "n_eq", "n_ineq")


@functools.cache
def published() -> dict:
    """The data file as read: ``{"source": {...}, "problems": {"P2a": {...}, ...}}``."""
    text = resources.files("aros_sim").joinpath("data/paper_tables.toml").read_text("utf-8")
    return tomllib.loads(text)


def _ours(stats: dict | None, cpu_ms: float | None) -> dict | None:
    if not stats:
        return None
    return {**{f: stats[f] for f in FIELDS}, "obj": stats["obj"], "cpu_ms": cpu_ms}


def comparison(table: dict[str, dict]) -> dict:
    """Per problem of :data:`PROBLEMS`: ``published`` (the paper's row, CPU in ms), ``ours``
    (the paper setting's sizes and objective, CPU of that setting), ``ours_fast`` (the fast
    setting's) and ``obj_ratio`` (ours / published); None where a side has no such problem.

    Args:
        table: :func:`aros_sim.bench.planner_table`'s result.
    """
    rows = {}
    for key in PROBLEMS:
        paper = published()["problems"].get(key)
        entry = table.get(key, {})
        ours = _ours(entry.get("paper_stats"), entry.get("paper_ms"))
        fast = _ours(entry.get("ours_stats"), entry.get("ours_ms"))
        pub = None if paper is None else {
            **{f: paper.get(f) for f in FIELDS}, "obj": paper["obj"],
            "cpu_ms": 1000.0 * paper["cpu_s"]}
        ratio = None
        if ours and pub and pub["obj"] > 0:
            ratio = ours["obj"] / pub["obj"]
        rows[key] = {"published": pub, "ours": ours, "ours_fast": fast, "obj_ratio": ratio}
    return {"source": dict(published()["source"]), "problems": rows}


def _num(value: float | None) -> str:
    if value is None:
        return "-"
    if value == 0 or 1e-3 <= abs(value) < 1e4:
        return f"{value:.4g}"
    return f"{value:.2e}"


def _pair(ours: dict | None, pub: dict | None, key: str) -> str:
    a = "-" if not ours or ours.get(key) is None else str(ours[key])
    b = "-" if not pub or pub.get(key) is None else str(pub[key])
    return f"{a}/{b}"


def format_comparison(doc: dict) -> str:
    """:func:`comparison` as a text table: each size as ours/paper, then the objectives, their
    ratio, and CPU ms (ours fast, ours in the paper setting, the paper's)."""
    head = (f"{'problem':8s} " + " ".join(f"{f:>10s}" for f in FIELDS)
            + f" {'Obj ours':>10s} {'Obj paper':>10s} {'ratio':>9s}"
            + f" {'ms fast':>8s} {'ms full':>8s} {'ms paper':>8s}")
    lines = [head]
    for key, row in doc["problems"].items():
        ours, pub, fast = row["ours"], row["published"], row["ours_fast"]
        lines.append(
            f"{key:8s} " + " ".join(f"{_pair(ours, pub, f):>10s}" for f in FIELDS)
            + f" {_num(ours and ours['obj']):>10s} {_num(pub and pub['obj']):>10s}"
            + f" {_num(row['obj_ratio']):>9s}"
            + "".join(f" {_ms(r and r['cpu_ms']):>8s}" for r in (fast, ours, pub)))
    src = doc["source"]
    lines += [f"paper: {src['paper']},", f"  {src['tables']};", f"  {src['machine']}.",
              "Sizes ours/paper (ours: the paper setting's full transcription); ratio = Obj ours"
              " / Obj paper; why they differ: docs/paper_comparison.md."]
    return "\n".join(lines)


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"

