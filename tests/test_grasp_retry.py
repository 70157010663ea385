"""Where the chosen grasp's reach does not plan, the movement reaches for the piece another
way: the choice made again without that grasp (aros_sim.movements.reach_to_grasp), and
the report says which grasp was replaced and why; where no other grasp's reach plans
either, the movement fails as before."""

from __future__ import annotations

from dataclasses import replace

from aros_sim.execute import Executor
from aros_sim.movements import reach_to_grasp
from aros_sim.planning import MotionPlanner
from aros_sim.sweep import pick_and_place_scenario


def _failing_reaches(monkeypatch, failures: int) -> list[str]:
    """The first ``failures`` reaches to a chosen grasp fail (planted), whatever IPOPT says;
    returns the grips tried, in order."""
    reach, tried = MotionPlanner.reach_to_grasp, []

    def planted(self, side, data, q0, hand0, obj, kind, grip, obstacles, size=None, T=None,
                grasps=None):
        result = reach(self, side, data, q0, hand0, obj, kind, grip, obstacles, size, T,
                       grasps)
        tried.append(grip)
        if grasps is not None and len(tried) <= failures:
            return replace(result, success=False, message="planted: no bounce posture")
        return result

    monkeypatch.setattr(MotionPlanner, "reach_to_grasp", planted)
    return tried


def _plan_first_grasp(ex: Executor):
    mv = next(m for m in ex.scenario.movements if m.type == "reach_to_grasp")
    return ex.plan_movement(mv)


def test_a_grasp_whose_reach_fails_is_replaced_by_the_next_choice(monkeypatch):
    ex = Executor(pick_and_place_scenario(0, 0))
    _, first, _, _ = _plan_first_grasp(Executor(pick_and_place_scenario(0, 0)))
    chosen = first.grasp_choice["chosen"]
    tried = _failing_reaches(monkeypatch, 1)
    mv, res, _, planned = _plan_first_grasp(ex)
    assert planned is not None and res.plan_success
    assert len(tried) == 2
    doc = res.grasp_choice
    assert doc["chosen"] != chosen
    assert doc["replaced"] == {chosen: "its reach did not plan: planted: no bounce posture"}
    row = next(c for c in doc["candidates"] if c["name"] == chosen)
    assert row["why"].startswith("its reach did not plan")  # skipped in the new choice


def test_where_no_other_grasp_plans_the_movement_fails(monkeypatch):
    ex = Executor(pick_and_place_scenario(0, 0))
    tried = _failing_reaches(monkeypatch, 1 + reach_to_grasp.MORE_GRASPS)
    _, res, _, planned = _plan_first_grasp(ex)
    assert planned is None and not res.plan_success
    # the chosen grasp, then the next ones while the choice finds any, at most MORE_GRASPS
    assert 2 <= len(tried) <= 1 + reach_to_grasp.MORE_GRASPS
    assert res.message == "planted: no bounce posture"
    assert "replaced" not in res.grasp_choice
