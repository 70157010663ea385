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
from aros_sim.movements.steps import Planned, Step, add_cost, run
from aros_sim.planning import HANDOVER_PLACE, handover_path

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
    if ex.human_holds != obj:
        fetch = _fetch(ex, mv, res, obj, place, grasp_mv)
        if fetch is None:
            return None, None
        steps = [Step("partner reach", partner=fetch.reach, takes=obj),
                 Step("partner carry", partner=fetch.carry)]
        data = _after(ex, obj, fetch)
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


def _fetch(ex, mv, res, obj: int, place: np.ndarray, grasp_mv) -> human.Fetch | None:
    """The partner's fetch of ``obj`` from the table, presented turned as the slot of its
    next transport (as it lies if it has none); None (``res.message`` says why) if the
    partner holds something else, a robot hand holds it, or its path is not clear."""
    name = ex.model.body(obj).name
    if ex.human_holds is not None:
        res.message = (f"the partner already holds '{ex.model.body(ex.human_holds).name}'; "
                       f"it cannot fetch '{name}'")
        return None
    if obj in ex.held.values():
        res.message = f"'{name}' is in a robot hand: the partner cannot hand it over"
        return None
    rot = ex.data.xmat[obj].reshape(3, 3).copy()
    nxt = None if grasp_mv is None else choice.next_transport(ex, grasp_mv, mv.arm)
    if nxt is not None and nxt.slot is not None:
        rot = ex._seat_pose(nxt, obj)[1]
    fetch = human.plan_fetch(ex.model, ex.data, ex.model.body(names.HUMAN_HAND).id, obj,
                             human.ready_pose(float(place[1]), rot), _skip(ex))
    if isinstance(fetch, str):
        res.message = fetch
        return None
    return fetch


def _after(ex, obj: int, fetch: human.Fetch):
    """The state after the partner's fetch: the piece at the ready pose, the hand with it."""
    data = ex.planner.moved(ex.data, {obj: fetch.ready})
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
    gap = human.path_clearance(ex.model, data, obj, *path, _skip(ex))
    if gap < human.CLEARANCE_M:
        result.success = False
        result.message = (f"hand-over: '{ex.model.body(obj).name}' would come {gap:.3f} m "
                          f"from the scene on its way to the hand")


def _skip(ex) -> set[int]:
    """Bodies a piece the partner carries may pass: the robot (its plan keeps clear of the
    piece) and the partner."""
    return {*ex.robot_bodies, *(b for b in range(ex.model.nbody)
                                if ex.model.body(b).name.startswith("human"))}


def execute(ex, p: Planned, res):
    partner = [s for s in p.steps if s.partner is not None]
    errs = run(ex, p.side, partner)
    moving = [s for s in p.steps[len(partner):] if s.phase is not None]
    _, v0, a0 = ex.measured_state(p.side)
    errs += run(ex, p.side, moving, v0, a0)
    res.t_motion_end = ex.data.time
    settle = run(ex, p.side, p.steps[len(partner) + len(moving):])
    return ex.judge(p, res, errs, settle)
