"""Reach-to-grasp (panels B, G, J): Pa + Pb onto the grasp chosen with the placement in view,
then the fingers close on the object by friction.

Steps, all planned before the arm moves: the reach, the close (each finger to its contact
angle plus the squeeze), the squeeze settling, and the hold while the partner lets go (a
hand-over) and the object's weight comes onto the fingers. The grasp is judged on contacts
and on how far the object moved in the hand while it took its weight.
"""

from __future__ import annotations

import math

import numpy as np

from aros_sim.movements import choice
from aros_sim.movements.choice import MORE_GRASPS
from aros_sim.movements.steps import Planned, Step, add_cost, run
from aros_sim.verdicts import hand_contacts, relative_pose

CLOSE_S = 0.5  # finger closing time [s]
GRIP_SETTLE_S = 0.15  # after closing, before the grip is measured [s]
HANDOVER_S = 0.4  # the human lets go, then the object's weight goes to the hand [s]
GRASP_MIN_CONTACTS = 3
MAX_DRIFT_M, MAX_DRIFT_RAD = 0.005, math.radians(3.0)


def plan(ex, mv, res, chosen=None) -> Planned | None:
    side = mv.arm
    obj = ex.model.body(mv.object).id
    held = ex.held.get(side)
    if held is not None:
        res.message = f"the {side} hand already holds '{ex.model.body(held).name}'"
        return None
    q0, _, _ = ex.measured_state(side)
    hand0 = ex.hand_state(side)
    obstacles = ex.planner.obstacles(ex.data, side, ex._exclude(side, obj))
    spec = ex.scenario.object(mv.object)
    grasp, doc = chosen
    res.plan_cpu_s += doc["cpu_s"]
    if doc.get("off"):  # grasp choice off: the first feasible candidate
        res.grip = mv.grip or "precision"
        grasps = None
    else:
        res.grasp_choice = doc
        if grasp is None:
            res.message = "no grasp candidate serves both the grasp and the placement"
            return None
        res.grip, grasps = grasp.grip, [grasp]
    result = ex.planner.reach_to_grasp(side, ex.data, q0, hand0, obj, spec.kind, res.grip,
                                       obstacles, spec.size, T=mv.duration_s, grasps=grasps)
    add_cost(res, result)
    if not result.success and grasps is not None and "transfer_to" not in doc:
        result = _another_grasp(ex, mv, res, result, q0, hand0, obstacles)
    res.plan_success = result.success
    res.min_clearance_m = result.min_clearance_m
    if not result.success:
        res.message = result.message or "planning failed"
        return None
    closed = ex.hand_cmd[side].copy()
    closed[1:] = ex.grip_command(result, mv)
    steps = [Step(p.name, p) for p in result.phases]
    steps += [Step("close", seconds=CLOSE_S, hand_to=closed),
              Step("squeeze", seconds=GRIP_SETTLE_S),  # the squeeze settles
              Step("hold grip", seconds=HANDOVER_S),
              Step("settle", seconds=ex.scenario.settings.settle_s)]
    return Planned(mv, side, obj, result, steps)


def _another_grasp(ex, mv, res, result, q0, hand0, obstacles):
    """The reach to the next grasps (:data:`MORE_GRASPS`) where the chosen one's failed:
    the first that plans, with its choice in ``res`` (its report's ``replaced``: the grasps
    whose reach failed, by name, and why), else the last failure."""
    obj, spec, side = ex.model.body(mv.object).id, ex.scenario.object(mv.object), mv.arm
    failed: dict[str, str] = {}
    doc = res.grasp_choice
    for _ in range(MORE_GRASPS):
        failed[doc["chosen"]] = f"its reach did not plan: {result.message or 'planning failed'}"
        grasp, doc = choice.choose_grasp(ex, mv, side, skip=failed)
        res.plan_cpu_s += doc["cpu_s"]
        if grasp is None:
            break
        again = ex.planner.reach_to_grasp(side, ex.data, q0, hand0, obj, spec.kind,
                                          grasp.grip, obstacles, spec.size, T=mv.duration_s,
                                          grasps=[grasp])
        add_cost(res, again)
        result = again
        if again.success:
            doc["replaced"] = dict(failed)
            res.grasp_choice, res.grip = doc, grasp.grip
            break
    return result


def execute(ex, p: Planned, res):
    side, obj = p.side, p.obj
    palm = ex.arms[side].palm_site
    ex.monitor.allow(obj, ex.hand_index(side))
    _, v0, a0 = ex.measured_state(side)
    moving = [s for s in p.steps if s.phase is not None]
    close, squeeze, hold, settle = p.steps[len(moving):]
    errs = run(ex, side, moving, v0, a0)
    res.t_motion_end = ex.data.time
    errs_settle = run(ex, side, [close, squeeze])
    res.grasp_contacts = hand_contacts(ex.model, ex.data, ex.hand_geoms[side], obj)
    rel0 = relative_pose(ex.data, palm, obj)
    ex.partner_lets_go(obj)
    errs_settle += run(ex, side, [hold])
    rel1 = relative_pose(ex.data, palm, obj)
    drift_m = float(np.linalg.norm(rel1[0] - rel0[0]))
    drift_rad = ex.turn(obj, rel0[1], rel1[1])
    res.grasp_drift_m, res.grasp_drift_deg = drift_m, math.degrees(drift_rad)
    contacts_now = hand_contacts(ex.model, ex.data, ex.hand_geoms[side], obj)
    res.grasp_success = bool(res.grasp_contacts >= GRASP_MIN_CONTACTS
                             and contacts_now >= GRASP_MIN_CONTACTS
                             and drift_m <= MAX_DRIFT_M and drift_rad <= MAX_DRIFT_RAD)
    if res.grasp_success:
        ex.held[side] = obj
        ex.released.pop(side, None)
    else:  # the hand is still around the object: leaving may touch it
        ex.released[side] = obj
    errs_settle += run(ex, side, [settle])
    return ex.judge(p, res, errs, errs_settle)
