"""Transport-and-place (panels C-E, H-I, K-L): the held object to its slot, or put down.

Steps, all planned and verified before the arm moves: a lift off the object's support (a
short direct movement up, when it rests on something), the carry to the approach
pose behind the slot (Pb onto Pa2), the insertion along the line onto Pa1 (one movement, one
palm-speed peak), the release (each finger opens as far as its surroundings allow), the
withdraw of the open hand along its approach axis (or back along the insertion line) and a
settle. All of it is planned for the state the previous steps leave behind: the object
carried rigidly in the hand as it sits there now.

At run time two steps may need planning again, for the state then, through the same
planner calls and verification (and reported ``replanned``): the insertion, at the approach
pose, for where the object really sits in the hand, and the withdraw, if the arm or the
released fingers ended away from the planned ones.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from aros_sim import names
from aros_sim.movements import reach_to_grasp as grasping
from aros_sim.movements.choice import stand_rests
from aros_sim.movements.steps import (
    HAND_TOLERANCE,
    Planned,
    Step,
    add_cost,
    carried,
    frozen_hand,
    run,
    starts_here,
)
from aros_sim.verdicts import axis_angle_between, hand_contacts, relative_pose
from planners.planner import BRANCH_JUMP

LOG = logging.getLogger(__name__)

RELEASE_S = 0.4  # finger opening time at a slot [s]
PLACE_SETTLE_S = 0.5  # settling before a placement is measured [s]
RETRACT_S = 1.0  # backing off from a placed object [s]
CORRECT_S = 0.5  # re-aligning a held object with its insertion line at the approach [s]
ALIGN = "align"  # the plan's hold at the approach, where the re-aligning runs
RELEASED_GAP = 0.01  # a placed object this close to the hand stays out of the next plan [m]
WITHDRAW_M = 0.10  # how far the open hand backs off a placed object [m]
LIFT_M, LIFT_S = 0.05, 0.8  # lifting a grasped object off its support [m], [s]
# The lifts tried, in order (up, toward the shoulder, in LIFT_M): straight up, less high, up
# and back. (A wheel stood up and taken again from home, its rim pinch with the shoulder's
# j2 at its limit: 5 cm straight up only by a 161 deg swing of j1 and j3 through the torso;
# 3 cm up within 4.3 deg.)
LIFTS = ((1.0, 0.0), (0.6, 0.0), (0.8, 0.6))
MAX_PLACE_M, MAX_PLACE_RAD = 0.01, math.radians(10.0)


def plan(ex, mv, res, chosen=None) -> Planned | None:
    side = mv.arm
    obj = ex.model.body(mv.object).id
    if ex.held.get(side) != obj:
        res.message = f"the {side} hand does not hold '{mv.object}' (grasp it first)"
        return None
    q0, _, _ = ex.measured_state(side)
    hand0 = ex.hand_state(side)
    exclude = ex._exclude(side, obj)
    data, steps = ex.data, []
    support = ex._resting_geoms(obj)
    if support:
        lift = _lift(ex, res, side, obj, q0, hand0, exclude)
        if lift is None:
            return None
        steps.append(Step("lift", lift))
        data = carried(ex, data, side, obj, lift.thetaf)
        q0 = lift.thetaf[:len(q0)]
    seat_pos, seat_rot = ex._seat_pose(mv, obj)
    result = ex.planner.transport(side, data, q0, hand0, obj, ex.object_kinds[obj], seat_pos,
                                  seat_rot, ex.planner.obstacles(data, side, exclude),
                                  T=mv.duration_s, free=mv.slot is None)
    add_cost(res, result)
    res.plan_success = result.success
    res.min_clearance_m = result.min_clearance_m
    if not result.success and steps and result.message.startswith("verification"):
        # The postures exist, but one passes something closer than the margin, for the
        # object as it sits in the hand before the lift: the verified lift runs, and the
        # rest is planned and verified again for where the object sits once it is lifted.
        res.plan_success = True
        return Planned(mv, side, obj, result, steps, support=support, deferred=True)
    if not result.success:
        res.message = result.message or "planning failed"
        return None
    steps += [Step(p.name, p) for p in result.phases]
    if len(result.phases) > 1:
        # At the approach the insertion is planned again for where the object really sits
        # in the hand (its "correct" phase takes CORRECT_S; see _replan_insertion): the plan
        # keeps that time, holding still there, so that what moves beside it (the other
        # arm, the partner) is checked against the arm as it will run.
        steps.insert(len(steps) - len(result.phases) + 1, Step(ALIGN, seconds=CORRECT_S))
    seated = carried(ex, data, side, obj, result.phases[-1].thetaf)
    if mv.name in ex.spots:  # a piece stood up: where it rests, turned as this plan sets it
        ex.rests[mv.name] = stand_rests(ex.object_kinds[obj], ex.spots[mv.name],
                                        seated.xpos[obj].copy(),
                                        seated.xmat[obj].reshape(3, 3).copy())
    opened = ex.hand_cmd[side].copy()
    opened[1:] = ex.release_angles(side, obj, seated)
    approach = result.phases[0].thetaf.copy()
    back = _withdraw(ex, res, side, obj, seated, opened, approach)
    if back is None:
        res.plan_success = False
        return None
    steps += [Step("release", seconds=RELEASE_S, hand_to=opened), back,
              Step("settle", seconds=PLACE_SETTLE_S)]
    return Planned(mv, side, obj, result, steps, support=support, approach=approach,
                   opened=opened)


def _lift(ex, res, side, obj, q0, hand0, exclude):
    """The lift off the support, verified for the arm (the object goes up off what it rests
    on, its contacts there intended), or None (``res.message`` says why). Straight up by
    ``LIFT_M`` first; where that posture is on another branch of the arm (a joint turns more
    than BRANCH_JUMP: the whole arm swings for a few centimetres, e.g. with a joint at its
    limit in the grasp), the other ``LIFTS`` are tried, and the swing is taken only if none
    of them keeps the branch."""
    obstacles = ex.planner.obstacles(ex.data, side, exclude)
    check = ex.planner.without(ex.data, {obj})
    palm = ex.data.site_xpos[ex.arms[side].palm_site]
    back = ex.data.site_xpos[ex.model.site(names.arm_sites(side)[0]).id] - palm
    back[2] = 0.0
    back /= max(float(np.linalg.norm(back)), 1e-9)
    swing, why = None, ""
    for up, toward in LIFTS:
        lift = ex.planner.lift(side, ex.data, q0, hand0, obstacles, up * LIFT_M, LIFT_S,
                               toward * LIFT_M * back)
        add_cost(res, lift)
        clearance = None
        if lift.success:
            lift.success, clearance, msg = ex.planner.verify_phases(side, check, lift.phases)
            lift.message = msg and f"lift: {msg}"
        if not lift.success:
            why = why or lift.message or "no posture to lift the object"
            continue
        if np.max(np.abs(lift.phases[0].thetaf[:len(q0)] - q0)) <= BRANCH_JUMP:
            ex.planned_clearance(res, clearance)
            return lift.phases[0]
        swing = swing or (lift, clearance)
    if swing is None:
        res.message = why
        return None
    ex.planned_clearance(res, swing[1])
    return swing[0].phases[0]


def _withdraw(ex, res, side: str, obj: int, data, opened: np.ndarray,
              approach: np.ndarray, replanned: bool = False) -> Step | None:
    """Back the open hand off the placed object in ``data`` along the palm's approach axis
    (a Pa posture, a direct movement); if no such posture exists, back along the insertion
    line to the transport's ``approach`` posture. The fingers stay where the release
    (``opened``) leaves each of them, and the movement is verified so, against the scene
    without the placed object (the hand starts at it). None if neither will do."""
    q0 = data.qpos[ex.arms[side].qpos].copy()
    hand = (float(opened[0]), float(np.mean(opened[1:])))
    obstacles = ex.planner.obstacles(data, side, ex._exclude(side, obj))
    released = ex.planner.without(ex.released_state(side, data, opened), {obj})
    axis = data.site_xmat[ex.arms[side].palm_site].reshape(3, 3)[:, 2]
    why = []  # each way tried and why it will not do
    for distance in (WITHDRAW_M, 0.5 * WITHDRAW_M):
        back = ex.planner.shift(side, data, q0, hand, obstacles, -distance * axis, RETRACT_S,
                                "withdraw", "Pr")
        add_cost(res, back)
        if back.success:
            step, failed = _verified(ex, res, side, released, back.phases[0], replanned)
            if step is not None:
                return step
            why.append(failed)
        else:
            why.append(back.message)
    planner = ex.planner.arm(side)
    target = approach.copy()
    now = np.concatenate([q0, target[len(q0):]])
    finger = planner.variables.index("finger")
    target[finger] = now[finger] = hand[1]
    retract = planner.phase("retract", now, target, None, RETRACT_S)
    step, failed = _verified(ex, res, side, released, retract, replanned)
    if step is None:
        res.message = f"no verified way back from the placed object ({'; '.join([*why, failed])})"
    return step


def _verified(ex, res, side: str, released, phase, replanned: bool
              ) -> tuple[Step | None, str]:
    """``phase`` as a withdraw step if it is collision-free with the fingers as released
    (``released``: the state with them there), else None and where it is not."""
    ok, clearance, msg = ex.planner.verify_phases(side, released,
                                                  [frozen_hand(ex, phase, released)])
    if not ok:
        return None, f"{phase.name}: {msg}"
    ex.planned_clearance(res, clearance)
    # The fingers stay where the release left each of them: a finger that had no room to
    # open (next to the base plate, say) must not swing to the plan's mean.
    return Step("withdraw", phase, keep_hand=True, replanned=replanned), ""


def _replan_insertion(ex, mv, res, side: str, obj: int, planned: list[Step]
                      ) -> list[Step] | None:
    """At the approach pose, the insertion planned again for where the object sits in the
    hand now (see :meth:`aros_sim.planning.MotionPlanner.insertion`) and verified like the
    plan (the held object carried, its seating contacts intended); None (keep the planned,
    verified insertion) if that fails."""
    q0, _, _ = ex.measured_state(side)
    exclude = ex._exclude(side, obj)
    seat_pos, seat_rot = ex._seat_pose(mv, obj)
    again = ex.planner.insertion(side, ex.data, q0, ex.hand_state(side), obj,
                                 ex.object_kinds[obj], seat_pos, seat_rot,
                                 ex.planner.obstacles(ex.data, side, exclude), CORRECT_S,
                                 sum(s.phase.T for s in planned), free=mv.slot is None)
    add_cost(res, again)
    if not again.success:
        LOG.info("%s: keeping the planned insertion (%s)", mv.name, again.message)
        return None
    ok, clearance, msg = ex.planner.verify_phases(
        side, ex.planner.without(ex.data, exclude - {obj}), again.phases, held=obj)
    if not ok:
        LOG.info("%s: keeping the planned insertion (re-planned one: %s)", mv.name, msg)
        return None
    ex.planned_clearance(res, clearance)
    return [Step(p.name, p, replanned=True) for p in again.phases]


def execute(ex, p: Planned, res):
    if not p.deferred:
        return _execute(ex, p, res, [])
    ex.monitor.carry(p.obj, ex._seat_geoms(p.mv) | p.support)
    _, v0, a0 = ex.measured_state(p.side)
    lifted = run(ex, p.side, p.steps, v0, a0)
    again = plan(ex, p.mv, res)
    if again is None:  # the arm holds the object where the lift left it: safe
        res.plan_success = False
        res.t_motion_end = ex.data.time
        return ex.judge(p, res, lifted, [])
    for step in again.steps:
        step.replanned = True
    again.support = p.support
    return _execute(ex, again, res, lifted)


def _execute(ex, p: Planned, res, before: list[float]):
    """Run a transport planned whole (``before``: the errors of a lift run already)."""
    mv, side, obj = p.mv, p.side, p.obj
    palm = ex.arms[side].palm_site
    ex.monitor.carry(obj, ex._seat_geoms(mv) | p.support)
    moving = [s for s in p.steps if s.phase is not None and s.name != "withdraw"]
    align = next((s for s in p.steps if s.name == ALIGN), None)
    release, withdraw, settle = p.steps[-3:]
    carry = next(k for k, s in enumerate(moving) if s.name != "lift")
    _, v0, a0 = ex.measured_state(side)
    errs = before + run(ex, side, moving[:carry], v0, a0)  # the lift
    if carry:
        v0 = a0 = None
    start_rel = relative_pose(ex.data, palm, obj)
    errs += run(ex, side, [moving[carry]], v0, a0)
    rest = moving[carry + 1:]
    drift_m = drift_rad = 0.0
    if rest:  # carried (the insertion seats the object: its contacts there are intended)
        p_now, r_now = relative_pose(ex.data, palm, obj)
        drift_m = float(np.linalg.norm(p_now - start_rel[0]))
        drift_rad = ex.turn(obj, start_rel[1], r_now)
        again = _replan_insertion(ex, mv, res, side, obj, rest)
        # the re-aligning phase, or (the planned insertion kept) the plan's hold there
        rest = again or ([align] if align is not None else []) + rest
    errs += run(ex, side, rest, after=[release, withdraw, settle])
    res.t_motion_end = ex.data.time
    res.grasp_drift_m, res.grasp_drift_deg = drift_m, math.degrees(drift_rad)
    res.grasp_contacts = hand_contacts(ex.model, ex.data, ex.hand_geoms[side], obj)
    res.grasp_success = bool(
        (mv.name in ex.spots or drift_m <= grasping.MAX_DRIFT_M
         and drift_rad <= grasping.MAX_DRIFT_RAD)
        and res.grasp_contacts >= grasping.GRASP_MIN_CONTACTS)
    # Open each finger as far as its surroundings allow (a wide opening can swing a
    # fingertip into the base or the table), then withdraw the way the plan says.
    opened = ex.hand_cmd[side].copy()
    opened[1:] = ex.release_angles(side, obj, ex.data)
    if np.abs(opened - p.opened).max() > HAND_TOLERANCE:
        release = Step("release", seconds=release.seconds, hand_to=opened, replanned=True)
    ex.monitor.release(obj)
    ex.monitor.allow(obj, ex.hand_index(side))
    errs_settle = run(ex, side, [release], after=[withdraw, settle])
    ex.held.pop(side, None)
    if release.replanned or not starts_here(ex, side, withdraw.phase):
        again = _withdraw(ex, res, side, obj, ex.planner.moved(ex.data, {}), release.hand_to,
                          p.approach, replanned=True)
        if again is None:  # the hand stays where it is, open, at the placed object: safe
            withdraw = None
        else:
            withdraw = again
    if withdraw is not None:
        errs_settle += run(ex, side, [withdraw, settle])  # the rest of the movement, whole
    if ex.hand_gap(side, obj) < RELEASED_GAP:
        # still around it: the next movement may touch it, and plans without it
        ex.released[side] = obj
    else:  # clear of it: from now on an obstacle like any other
        ex.released.pop(side, None)
    # judged against where it will rest (a piece stood up on its rim: once it has tipped
    # onto a flat; the nearer of two where it may tip either way), else its seat
    pos, rot = ex.body_pose(obj)
    seat_pos, seat_rot = min(ex.rests.get(mv.name) or [ex._seat_pose(mv, obj)],
                             key=lambda rest: float(np.linalg.norm(pos - rest[0])))
    res.placement_error_m = float(np.linalg.norm(pos - seat_pos))
    res.placement_error_deg = math.degrees(axis_angle_between(rot[:, 2], seat_rot[:, 2]))
    return ex.judge(p, res, errs, errs_settle)
