"""Return home (panel F): Pa + Pb back to the park posture, then a settle."""

from __future__ import annotations

from aros_sim.movements.request import execute  # the same two steps: move, settle
from aros_sim.movements.steps import (
    Planned,
    Step,
    accept,
    arm_scene,
    even_fingers,
    fingers_apart,
    keep_fingers,
)

__all__ = ["execute", "plan"]


def plan(ex, mv, res, chosen=None) -> Planned | None:
    side = mv.arm
    q0, hand0, exclude, obstacles, data = arm_scene(ex, side)
    # a hand that still holds something keeps its grip (the plan's fingers are the ones
    # that will run, and are verified so)
    result = ex.planner.return_home(side, data, q0, hand0, ex.home[side], obstacles,
                                    T=mv.duration_s, keep_hand=side in ex.held)
    if not accept(ex, side, res, result, exclude):
        return None
    steps = [Step(p.name, p) for p in result.phases]
    if side not in ex.held and fingers_apart(ex, side):
        # each finger where the release left it: kept so on the way, opened at home; or,
        # if a finger so comes too near something, the fingers evened out first (where the
        # withdraw left the hand, clear of the placed object) and the plan run as verified
        kept = keep_fingers(ex, side, result, data)
        even = None if kept is not None else even_fingers(ex, side)
        if kept is None and even is None:
            res.plan_success = False
            res.message = result.message
            return None
        steps = kept or [even, *steps]
    steps.append(Step("settle", seconds=ex.scenario.settings.settle_s))
    return Planned(mv, side, None, result, steps)
