"""The request gesture (panel A): the open hand held out toward the partner.

While the partner holds an object, or when the request names one, the request is a
hand-over's: the gesture ends grasp-ready at the hand-over place for the grasp the arm's next
reach will take (chosen with its placement in view), and the partner brings the object into
the open hand on the way (:meth:`aros_sim.planning.MotionPlanner.handover_request`). A named
object the partner does not hold yet it first fetches from the table, presenting it turned
the way it will go in (:mod:`aros_sim.partner`), while the robot waits.

Steps: (the partner's reach and carry,) the gesture, a settle.
"""

from __future__ import annotations

import numpy as np

from aros_sim import names
from aros_sim import partner as human
from aros_sim.movements import choice
from aros_sim.movements.steps import (
    Planned,
    Step,
    add_cost,
    check_carried,
    run_movement_steps,
)
from aros_sim.planning import handover_path
from aros_sim.robot import HANDOVER_PLACE

# Heights added to the hand-over place, tried in turn while the piece's way to the hand is
# not clear (a column presented upright reaches 0.17 m below its centre) [m].
RAISE_M = (0.0, 0.08, 0.16)


def plan(ex, mv, res, chosen=None) -> Planned | None:
    side = mv.arm
    q0, _, _ = ex.measured_state(side)
    hand0 = ex.hand_state(side)
    exclude = ex._exclude(side, ex.held.get(side))
    handover = ex.handover_object(mv)
    steps: list[Step] = []
    if handover is None:
        obstacles = ex.planner.obstacles(ex.data, side, exclude)
        result = ex.planner.request(side, ex.planner.without(ex.data, exclude), q0, hand0,
                                    obstacles, T=mv.duration_s)
        add_cost(res, result)
        check_carried(ex, side, result, exclude)
    else:
        spec, grip, grasp_mv = handover
        obj = ex.model.body(spec.name).id
        place = np.asarray(mv.pos if mv.pos is not None else HANDOVER_PLACE[side], float)
        for rise in RAISE_M:  # a tall piece is handed over higher, clear of the base
            result, fetched = _handover(ex, mv, res, obj, spec, grip, grasp_mv,
                                        place + [0.0, 0.0, rise], q0, hand0, exclude)
            if fetched is None or result.success or mv.pos is not None:
                break
        if fetched is None:
            return None
        steps += fetched
    res.plan_success = result.success
    res.min_clearance_m = result.min_clearance_m
    if not result.success:
        res.message = result.message or "planning failed"
        return None
    steps += [Step(p.name, p, handover=result.handover if k == 0 else None)
              for k, p in enumerate(result.phases)]
    steps.append(Step("settle", seconds=ex.scenario.settings.settle_s))
    return Planned(mv, side, None, result, steps)


def _handover(ex, mv, res, obj: int, spec, grip: str, grasp_mv, place: np.ndarray, q0,
              hand0, exclude) -> tuple:
    """The hand-over's request at ``place``: (its plan, the partner's steps before it), or
    (None, None) if the partner cannot fetch the piece (``res.message`` says why)."""
    side = mv.arm
    data, steps = ex.data, []
    if ex.human_holds not in (None, obj):  # a piece from an earlier request: back with it
        back = _put_back(ex, res, ex.human_holds)
        if back is None:
            return None, None
        steps, data = back
    if ex.human_holds != obj:
        fetch = _fetch(ex, mv, res, obj, place, grasp_mv, data)
        if fetch is None:
            return None, None
        steps += [Step("partner reach", partner=fetch.reach, takes=obj),
                  Step("partner carry", partner=fetch.carry)]
        ex.partner_fetched[obj] = ((data.xpos[obj].copy(),
                                    data.xmat[obj].reshape(3, 3).copy()), fetch.ready[0])
        data = _after(ex, obj, fetch, data)
    obstacles = ex.planner.obstacles(data, side, exclude)
    grasps = None
    if grasp_mv is not None and ex.scenario.settings.grasp_choice:
        # grasp-ready for the grasp the reach will take, chosen with its placement in view
        # as if the object were at the hand-over place already
        rot = data.xmat[obj].reshape(3, 3).copy()
        there = ex.planner.moved(data, {obj: (place, rot)})
        best, res.grasp_choice = choice.choose_grasp(ex, grasp_mv, side, there)
        res.plan_cpu_s += res.grasp_choice["cpu_s"]
        grasps = None if best is None else [best]
    result = ex.planner.handover_request(side, ex.planner.without(data, exclude), q0, hand0,
                                         obj, spec.kind, grip, place, obstacles, spec.size,
                                         T=mv.duration_s, grasps=grasps)
    add_cost(res, result)
    if result.success:
        _check_arrival(ex, data, obj, result)
    return result, steps


def _put_back(ex, res, held: int) -> tuple[list[Step], object] | None:
    """The partner puts back the piece it fetched for an earlier request that did not take
    it (a failed grasp): its steps and the state after them; None (``res.message`` says why)
    if it cannot (or the piece was never on the table)."""
    name = ex.model.body(held).name
    if held not in ex.partner_fetched:
        res.message = f"the partner still holds '{name}', which it did not take from the table"
        return None
    origin, ready = ex.partner_fetched[held]
    path = human.plan_put_back(ex.model, ex.data, ex.model.body(names.HUMAN_HAND).id, held,
                               origin, ready, _partner_bodies(ex))
    if isinstance(path, str):
        res.message = path
        return None
    data = ex.planner.moved(ex.data, {held: origin})
    mocap = ex.model.body_mocapid[ex.model.body(names.HUMAN_HAND).id]
    data.mocap_pos[mocap], data.mocap_quat[mocap] = path[0][-1], path[1][-1]
    return [Step(f"partner puts {name} back", partner=path, releases=held)], data


def _fetch(ex, mv, res, obj: int, place: np.ndarray, grasp_mv, data) -> human.Fetch | None:
    """The partner's fetch of ``obj`` from the table (in the state ``data``), presented turned
    as the slot of its next transport (as it lies if it has none); None (``res.message``
    says why) if a robot hand holds it or no route is clear."""
    name = ex.model.body(obj).name
    if obj in ex.held.values():
        res.message = f"'{name}' is in a robot hand: the partner cannot hand it over"
        return None
    rot = data.xmat[obj].reshape(3, 3).copy()
    nxt = None if grasp_mv is None else choice.next_transport(ex, grasp_mv, mv.arm)
    if nxt is not None and nxt.slot is not None:
        rot = ex._seat_pose(nxt, obj)[1]
    fetch = human.plan_fetch(ex.model, data, ex.model.body(names.HUMAN_HAND).id, obj,
                             human.ready_pose(float(place[1]), rot), _partner_bodies(ex))
    if isinstance(fetch, str):
        res.message = fetch
        return None
    return fetch


def _after(ex, obj: int, fetch: human.Fetch, data):
    """The state after the partner's fetch: the piece at the ready pose, the hand with it."""
    data = ex.planner.moved(data, {obj: fetch.ready})
    mocap = ex.model.body_mocapid[ex.model.body(names.HUMAN_HAND).id]
    data.mocap_pos[mocap], data.mocap_quat[mocap] = fetch.carry[0][-1], fetch.carry[1][-1]
    return data


def _check_arrival(ex, data, obj: int, result) -> None:
    """The piece's way from the partner to the hand-over pose keeps clear of the scene (the
    robot's side is checked by the plan): else the request fails."""
    pose_pos, pose_rot, delay = result.handover
    s = np.linspace(0.0, 1.0, human.SAMPLES)
    path = handover_path(data.xpos[obj], data.xmat[obj].reshape(3, 3), pose_pos, pose_rot, s,
                         delay)
    skip = _partner_bodies(ex) | ex.robot_bodies
    # no nearer than CLEARANCE_M to anything, or than the piece already is (a piece the
    # partner holds from the start may be given that near something)
    start = human.path_clearance(ex.model, data, obj, path[0][:1], path[1][:1], skip,
                                 enough=-np.inf)
    enough = min(human.CLEARANCE_M, start - 1e-4)
    gap = human.path_clearance(ex.model, data, obj, *path, skip, enough=enough)
    if gap < enough:
        result.success = False
        result.message = (f"hand-over: '{ex.model.body(obj).name}' would come "
                          f"{gap * 1000:.1f} mm from the scene on its way to the hand")


def _partner_bodies(ex) -> set[int]:
    """The partner's bodies: a piece it carries may pass them (the robot holds still while
    the partner fetches; while it arrives at the hand, the plan keeps the arm clear of it)."""
    return {b for b in range(ex.model.nbody) if ex.model.body(b).name.startswith("human")}


def execute(ex, p: Planned, res):
    errs, settle = run_movement_steps(ex, p.side, p.steps, res)
    return ex.judge(p, res, errs, settle)
