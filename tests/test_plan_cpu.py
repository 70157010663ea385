"""A plan's CPU counts every solve it ran: a Pb solved again with more samples that failed,
the first answer kept, still cost its CPU (the bimanual demo's requests lost 77 s of 80 so,
before 2026-12-24)."""

from types import SimpleNamespace

import mujoco
import numpy as np
from test_planner_models import aros_like_xml

from aros_sim.robot import arm_description
from planners.nlp import SubproblemResult, SubproblemStats
from planners.plan import MovementPlan
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings


def _result(name: str, cpu: float, ok: bool) -> SubproblemResult:
    stats = SubproblemStats(name, 9, 10, 0, 9, 0, 9, 1.0, cpu, cpu, 5,
                            "Solve_Succeeded" if ok else "Infeasible_Problem_Detected", ok, 0.0)
    return SubproblemResult(np.zeros(9), np.zeros(0), np.zeros(9), stats)


def test_a_failed_retry_of_pb_counts_in_the_kept_plans_cpu(monkeypatch):
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = ArmPlanner(model, arm_description(model, "right"), PlannerSettings(),
                         verify=False)
    rounds = iter([_result("Pb", 0.25, True), _result("Pb", 4.0, False)])
    grazing = SimpleNamespace(collision_free=False, min_clearance=-1.0,
                              where=("reach", 0.5, "x", "table"))

    def finish(kind, results, phases, data, message="", n_t=None, **kw):  # noqa: ANN001, ANN202
        ok = all(r.success for r in results)
        # the first answer's dense check fails (asks for more samples); its NLP converged
        return MovementPlan(kind, False, (), tuple(r.stats for r in results),
                            verification=grazing if ok else None)

    monkeypatch.setattr(planner, "_finish", finish)
    earlier = [_result("Pa", 0.5, True)]
    plan = planner._bounce("reach", lambda n_t, x0: (next(rounds), []), None, earlier)
    assert [s.name for s in plan.stats] == ["Pa", "Pb"] and plan.stats[-1].cpu_s == 0.25
    assert plan.unused_cpu_s == 4.0
    assert abs(plan.cpu_s - 4.75) < 1e-12
