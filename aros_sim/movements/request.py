"""The request gesture (panel A): the open hand held out toward the partner.

While the partner holds an object, the request is a hand-over's: the gesture ends grasp-ready
at the hand-over place for the grasp the arm's next reach will take (chosen with its
placement in view), and the partner brings the object into the open hand on the way
(:meth:`aros_sim.planning.MotionPlanner.handover_request`). Steps: the gesture, a settle.
"""

from __future__ import annotations

import numpy as np

from aros_sim.movements import choice
from aros_sim.movements.steps import Planned, Step, add_cost, run
from aros_sim.planning import HANDOVER_PLACE


def plan(ex, mv, res, chosen=None) -> Planned | None:
    side = mv.arm
    q0, _, _ = ex.measured_state(side)
    hand0 = ex.hand_state(side)
    exclude = ex._exclude(side, ex.held.get(side))
    obstacles = ex.planner.obstacles(ex.data, side, exclude)
    data = ex.planner.without(ex.data, exclude)
    handover = ex.handover_object(mv)
    if handover is None:
        result = ex.planner.request(side, data, q0, hand0, obstacles, T=mv.duration_s)
    else:
        spec, grip, grasp_mv = handover
        obj = ex.model.body(spec.name).id
        place = np.asarray(mv.pos if mv.pos is not None else HANDOVER_PLACE[side], float)
        grasps = None
        if grasp_mv is not None and ex.scenario.settings.grasp_choice:
            # grasp-ready for the grasp the reach will take, chosen with its placement in
            # view as if the object were at the hand-over place already
            rot = ex.data.xmat[obj].reshape(3, 3).copy()
            there = ex.planner.moved(ex.data, {obj: (place, rot)})
            best, res.grasp_choice = choice.choose_grasp(ex, grasp_mv, side, there)
            res.plan_cpu_s += res.grasp_choice["cpu_s"]
            grasps = None if best is None else [best]
        result = ex.planner.handover_request(side, data, q0, hand0, obj, spec.kind, grip,
                                             place, obstacles, spec.size, T=mv.duration_s,
                                             grasps=grasps)
    add_cost(res, result)
    res.plan_success = result.success
    res.min_clearance_m = result.min_clearance_m
    if not result.success:
        res.message = result.message or "planning failed"
        return None
    steps = [Step(p.name, p, handover=result.handover if k == 0 else None)
             for k, p in enumerate(result.phases)]
    steps.append(Step("settle", seconds=ex.scenario.settings.settle_s))
    return Planned(mv, side, None, result, steps)


def execute(ex, p: Planned, res):
    _, v0, a0 = ex.measured_state(p.side)
    moving = [s for s in p.steps if s.phase is not None]
    errs = run(ex, p.side, moving, v0, a0)
    res.t_motion_end = ex.data.time
    settle = run(ex, p.side, p.steps[len(moving):])
    return ex.judge(p, res, errs, settle)
