"""Handover: one hand passes the object it holds to the other hand.

The meeting is chosen with both arms in view: for each candidate meeting (where the object's
centre goes, and the object turned as it is held now or about the vertical by a fraction of a
turn), the giving arm's carry there is planned (Pb to a pose behind the meeting, then one
direct movement that offers the object towards the receiving hand) and, in the world that
leaves (the giver at its final posture, the object in its hand), the receiving hand's grasp
is chosen among the object's grasp candidates that the giving hand leaves free (each scored
by its Pa, and by the placement's Pa1 / Pa2 when the receiver's next movement puts the
object somewhere, and that placement's whole transport then planned and verified from the
take); the meeting with the smallest sum of the giver's and the receiver's Pa
objectives is taken. Each hand plans around the other hand's own geoms, not the box the
planner otherwise puts around it (the object sits inside that box).

Steps, all planned and verified before anything moves: the giver's carry and offer, the
receiver's reach (started while the giver still carries, so that it arrives just after the
object has stopped, where the two arms then keep clear of each other by the two-arm check of
:mod:`aros_sim.concurrent`; else after the offer), close and squeeze; then, only once the
receiving grip has closed with at least
:data:`~aros_sim.movements.reach_to_grasp.GRASP_MIN_CONTACTS` contacts, the giver's release
(each finger opens as far as the object and the other hand leave room), the giver's
withdraw of the open hand along its approach axis, and a settle. If the receiving grip does
not close on the object, the giver keeps holding it: both hands stay where they are (safe),
and the movement fails.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from aros_sim import concurrent, names
from aros_sim.movements import choice
from aros_sim.movements.reach_to_grasp import CLOSE_S, GRASP_MIN_CONTACTS, GRIP_SETTLE_S
from aros_sim.movements.steps import Planned, Step, add_cost, carried, run, starts_here
from aros_sim.movements.transport import RELEASE_S, _lift, _withdraw
from aros_sim.scenario import GRIPS
from aros_sim.verdicts import BOTH_HANDS, hand_contacts, relative_pose

#: Where the object's centre meets the other hand by default: in front of the torso, on its
#: midline, at two heights [m] ...
MEETING_X, MEETING_Z = (-0.45,), (1.22, 1.32)
#: ... and moved this far towards the receiving arm's side [m] (nearer its shoulder, the
#: receiver has more ways to put the piece where it goes next).
MEETING_SHIFTS = (0.0, 0.15)
#: The object at the meeting: as held now, turned about the vertical, and tipped a quarter
#: turn about the horizontal towards the receiver and across it (a wheel lying in the hand
#: stands up, so that the other hand finds its rim free) [rad].
MEETING_TURNS = ((0.0, 0.0, 0.0), (math.radians(45.0), 0.0, 0.0), (-math.radians(45.0), 0.0, 0.0),
                 (0.0, math.pi / 2, 0.0), (0.0, -math.pi / 2, 0.0), (0.0, 0.0, math.pi / 2),
                 (0.0, 0.0, -math.pi / 2))
#: The giving arm's meetings the receiver's grasp is scored for (the cheapest carries).
RECEIVER_TRIES = 3
OFFER_S = 1.0  # the giver's last, direct movement towards the receiving hand [s]
OFFER_M = 0.10  # its length [m]
ARRIVE_AFTER_S = 0.3  # the receiving hand arrives this long after the object stops [s]


def receiver(mv) -> str:
    """The arm that takes the object."""
    return mv.to or names.SIDES[1 - names.SIDES.index(mv.arm)]


def _turn(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by ``angle`` [rad] about the unit ``axis``."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * k @ k


def _meetings(ex, mv, obj: int, toward: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Candidate (object centre, object rotation) of the meeting."""
    rot = ex.data.xmat[obj].reshape(3, 3).copy()
    mid = 0.5 * sum(ex.data.site_xpos[ex.model.site(names.arm_sites(s)[0]).id]
                    for s in names.SIDES)
    places = [np.asarray(mv.pos, float)] if mv.pos is not None else [
        np.array([x, mid[1], z]) + shift * toward for x in MEETING_X for z in MEETING_Z
        for shift in MEETING_SHIFTS]
    up = np.array([0.0, 0.0, 1.0])
    across = np.cross(up, toward)
    out = []
    for p in places:
        for yaw, tip, roll in MEETING_TURNS:
            turn = _turn(up, yaw) @ _turn(across, tip) @ _turn(toward, roll)
            out.append((p, turn @ rot))
    return out


def plan(ex, mv, res, chosen=None) -> Planned | None:
    giver, taker = mv.arm, receiver(mv)
    obj = ex.model.body(mv.object).id
    if ex.held.get(giver) != obj:
        res.message = f"the {giver} hand does not hold '{mv.object}' (grasp it first)"
        return None
    if taker in ex.held:
        res.message = f"the {taker} hand already holds '{ex.model.body(ex.held[taker]).name}'"
        return None
    kind = ex.object_kinds[obj]
    spec = ex.scenario.object(mv.object)
    toward = ex.data.site_xpos[ex.model.site(names.arm_sites(taker)[0]).id] - \
        ex.data.site_xpos[ex.model.site(names.arm_sites(giver)[0]).id]
    toward[2] = 0.0
    toward /= np.linalg.norm(toward)
    with ex.planner.hands_together():
        best = _choose(ex, mv, res, obj, kind, spec, giver, taker, toward)
    if best is None:
        return None
    offer, grasp_plan, grasp_mv, world, taken = best
    res.grip = grasp_mv.grip
    closed = ex.hand_cmd[taker].copy()
    closed[1:] = ex.grip_command(grasp_plan, grasp_mv)
    steps = [Step(p.name, p, keep_hand=True) for p in offer.phases]  # the grip as it is
    steps += [Step(f"take {p.name}", p) for p in grasp_plan.phases]
    steps += [Step("close", seconds=CLOSE_S, hand_to=closed),
              Step("squeeze", seconds=GRIP_SETTLE_S)]
    # the giver's release and withdraw, planned for the world the take leaves
    opened = ex.hand_cmd[giver].copy()
    opened[1:] = ex.release_angles(giver, obj, taken, other_hand=True)
    with ex.planner.hands_together():
        back = _withdraw(ex, res, giver, obj, taken, opened, offer.phases[-2].thetaf.copy())
    if back is None:
        res.plan_success = False
        return None
    steps += [Step("release", seconds=RELEASE_S, hand_to=opened), back,
              Step("settle", seconds=ex.scenario.settings.settle_s)]
    res.grasp_choice["receiver_start_s"] = _receiver_start(
        ex, giver, taker, obj, [s for s in steps if s.name in ("lift", "carry", "present")],
        [s for s in steps if s.name.startswith("take ")])
    return Planned(mv, giver, obj, offer, steps, approach=offer.phases[-2].thetaf.copy(),
                   opened=opened)


def _duration(steps) -> float:
    return sum(s.phase.T if s.phase is not None else s.seconds for s in steps)


def _receiver_start(ex, giver: str, taker: str, obj: int, offer, take) -> float:
    """When the receiver's reach starts, from the start of the giver's carry [s]: so that it
    arrives :data:`ARRIVE_AFTER_S` after the object has come to rest at the meeting, if the
    two arms (and the object) keep :data:`~aros_sim.concurrent.PAIR_MARGIN` apart while both
    move (after that the giver stands still where the reach was planned around it); else
    once the giver has arrived (one after the other)."""
    offered = _duration(offer)
    start = max(0.0, offered + ARRIVE_AFTER_S - _duration(take))
    if start >= offered:
        return offered
    tl_giver = concurrent.Timeline(ex, giver, offer, obj)
    tl_taker = concurrent.Timeline(ex, taker, take, None, start)
    clearance, _ = concurrent.pair_clearance(ex, tl_giver, tl_taker, end=offered)
    return start if clearance >= concurrent.PAIR_MARGIN else offered


def _choose(ex, mv, res, obj, kind, spec, giver, taker, toward):
    """The cheapest meeting: (the giver's plan, the receiver's reach plan, the receiver's
    grasp spec, the world the offer leaves, the world the take leaves), or None."""
    q0, _, _ = ex.measured_state(giver)
    hand0 = ex.hand_state(giver)
    exclude = ex._exclude(giver, obj)
    data, lift = ex.data, None
    if ex._resting_geoms(obj):  # off its support first, straight up (as a transport)
        lift = _lift(ex, res, giver, obj, q0, hand0, exclude)
        if lift is None:
            return None
        data = carried(ex, data, giver, obj, lift.thetaf)
        q0 = lift.thetaf[:len(q0)]
    obstacles = ex.planner.obstacles(data, giver, exclude)
    offers, report = [], []
    for k, (pos, rot) in enumerate(_meetings(ex, mv, obj, toward)):
        offer = ex.planner.present(giver, data, q0, hand0, obj, kind, pos, rot, toward,
                                   obstacles, T=mv.duration_s, T_present=OFFER_S,
                                   distance=OFFER_M)
        if lift is not None and offer.success:
            offer.phases = [lift, *offer.phases]
        add_cost(res, offer)
        row = {"meeting": k, "pos": [float(v) for v in pos], "giver_cost": None,
               "receiver_cost": None, "cost": None}
        report.append(row)
        if not offer.success:
            row["why"] = f"giver: {offer.message}"
            continue
        cost = sum(s["obj"] for s in offer.subproblems if str(s["name"]).startswith("Pa"))
        row["giver_cost"] = float(cost)
        offers.append((cost, k, offer))
    best = None
    grips = GRIPS if mv.grip is None else (mv.grip,)
    grasp_mv = replace(mv, type="reach_to_grasp", arm=taker, name=f"{mv.name} (take)")
    then = choice.next_transport(ex, replace(mv, name=mv.name), taker)
    seat = None if then is None else (*ex._seat_pose(then, obj), then.slot is None)
    qr, _, _ = ex.measured_state(taker)
    hand_r = ex.hand_state(taker)
    for cost, k, offer in sorted(offers, key=lambda o: o[0])[:RECEIVER_TRIES]:
        row = report[k]
        world = carried(ex, data, giver, obj, offer.phases[-1].thetaf)
        others = ex.planner.obstacles(world, taker, ex._exclude(taker, obj))
        grasp, doc = ex.planner.choose_grasp(taker, world, qr, ex.hand_state(taker), obj,
                                             kind, grips, others, spec.size, seat)
        res.plan_cpu_s += doc["cpu_s"]
        if grasp is None:
            row["why"] = "receiver: no grasp the giving hand leaves free (" + "; ".join(
                f"{c['name']}: {c.get('why', '')}" for c in doc["candidates"]) + ")"
            continue
        take = ex.planner.reach_to_grasp(taker, world, qr, hand_r, obj, kind, grasp.grip,
                                         others, spec.size, T=mv.duration_s, grasps=[grasp])
        add_cost(res, take)
        if not take.success:
            row["why"] = f"receiver: {take.message}"
            continue
        why = _placement_after(ex, res, world, taker, obj, kind, take, then)
        if why:
            row["why"] = f"receiver: {why}"
            continue
        chosen = next(c for c in doc["candidates"] if c["name"] == doc["chosen"])
        row.update(receiver_cost=float(chosen["cost"]), receiver_grasp=doc["chosen"])
        row["cost"] = total = float(cost + chosen["cost"])
        if best is None or total < best[0]:
            taken = ex.planner.posed(world, taker, take.phases[-1].thetaf)
            best = (total, offer, take, replace(grasp_mv, grip=grasp.grip), world, taken, k)
    res.grasp_choice = {"meetings": report, "chosen": None if best is None else best[6],
                        "tried": len(report)}
    if best is None:
        res.message = "no meeting where the giving arm offers the object and the other " \
                      "hand takes it (see grasp_choice.meetings)"
        res.plan_success = False
        return None
    res.plan_success = True
    res.min_clearance_m = min((v for v in (best[1].min_clearance_m, best[2].min_clearance_m)
                               if v is not None), default=None)
    return best[1:6]


def _placement_after(ex, res, world, taker: str, obj: int, kind: str, take, then) -> str:
    """Whether the receiver, holding the object as this take leaves it, can then carry it
    to the placement that follows (its whole transport planned and verified, not only its
    final postures: a grasp whose seated posture is fine can still drive the piece through
    the base plate on the way in); "" if it can or nothing follows, else why not."""
    if then is None:
        return ""
    x = take.phases[-1].thetaf
    q = x[:len(ex.arms[taker].qpos)]
    angles = take.finger_angles or (take.grip_angle,) * 3
    hand = np.array([x[len(q)], float(np.mean(angles))])
    # the giver out of the way (it will have withdrawn; where to is planned later): home
    giver = names.SIDES[1 - names.SIDES.index(taker)]
    away = ex.planner.moved(world, {})
    away.qpos[ex.arms[giver].qpos] = ex.home[giver]
    held = carried(ex, ex.planner.posed(away, taker, x), taker, obj, x)
    seat_pos, seat_rot = ex._seat_pose(then, obj)
    plan = ex.planner.transport(taker, held, q, hand, obj, kind, seat_pos, seat_rot,
                                ex.planner.obstacles(held, taker, ex._exclude(taker, obj)),
                                T=then.duration_s, free=then.slot is None)
    add_cost(res, plan)
    return "" if plan.success else f"then '{then.name}': {plan.message or 'no plan'}"


def execute(ex, p: Planned, res):
    giver, taker, obj = p.side, receiver(p.mv), p.obj
    steps = {s.name: s for s in p.steps}
    offer = [s for s in p.steps if s.name in ("lift", "carry", "present")]
    take = [s for s in p.steps if s.name.startswith("take ")]
    # it touches nothing but the hands (and, until lifted, its support) until the receiver
    # has it
    ex.monitor.carry(obj, ex._resting_geoms(obj))
    ex.monitor.allow(obj, BOTH_HANDS)
    _, v0, a0 = ex.measured_state(giver)
    _, v0_t, a0_t = ex.measured_state(taker)
    start = (res.grasp_choice or {}).get("receiver_start_s")
    if start is None or start >= _duration(offer):  # one after the other
        errs = run(ex, giver, offer, v0, a0)
        errs += run(ex, taker, take, v0_t, a0_t)
    else:  # both hands move to meet: the receiver starts while the giver still carries
        log = ex.phase_log  # both arms' phases are this movement's

        def give() -> list[float]:
            ex.phase_log = log
            return run(ex, giver, offer, v0, a0)

        def receive() -> list[float]:
            ex.phase_log = log
            waited = ex._hold(taker, "wait", start) if start > 0.0 else []
            return waited + run(ex, taker, take, v0_t, a0_t)

        done = ex.lockstep.run({giver: give, taker: receive})
        errs = done[giver] + done[taker]
        log.sort(key=lambda e: (e["t_end"], e["t_start"]))
    res.t_motion_end = ex.data.time
    errs_settle = run(ex, taker, [steps["close"], steps["squeeze"]])
    res.grasp_contacts = hand_contacts(ex.model, ex.data, ex.hand_geoms[taker], obj)
    if res.grasp_contacts < GRASP_MIN_CONTACTS:  # the giver keeps it: nothing else moves
        res.grasp_success = False
        res.message = (f"the {taker} hand closed on '{p.mv.object}' with {res.grasp_contacts} "
                       f"contacts (needs {GRASP_MIN_CONTACTS}); the {giver} hand keeps it")
        ex.released[taker] = obj
        return ex.judge(p, res, errs, errs_settle)
    palm = ex.arms[taker].palm_site
    rel0 = relative_pose(ex.data, palm, obj)
    ex.held[taker] = obj
    ex.released.pop(taker, None)
    release = steps["release"]
    opened = ex.hand_cmd[giver].copy()
    opened[1:] = ex.release_angles(giver, obj, ex.data, other_hand=True)
    if np.abs(opened - p.opened).max() > np.radians(1.0):
        release = Step("release", seconds=release.seconds, hand_to=opened, replanned=True)
    errs_settle += run(ex, giver, [release])
    ex.held.pop(giver, None)
    withdraw = steps["withdraw"]
    if release.replanned or not starts_here(ex, giver, withdraw.phase):
        with ex.planner.hands_together():
            withdraw = _withdraw(ex, res, giver, obj, ex.planner.moved(ex.data, {}),
                                 release.hand_to, p.approach, replanned=True)
    if withdraw is not None:
        errs_settle += run(ex, giver, [withdraw, steps["settle"]])
        ex.released.pop(giver, None)
    else:  # the open hand stays at the object: the next plan of that arm leaves it out
        ex.released[giver] = obj
    ex.monitor.allow(obj, ex.hand_index(taker))
    ex.monitor.release(obj)
    rel1 = relative_pose(ex.data, palm, obj)
    res.grasp_drift_m = float(np.linalg.norm(rel1[0] - rel0[0]))
    res.grasp_drift_deg = math.degrees(ex.turn(obj, rel0[1], rel1[1]))
    contacts_now = hand_contacts(ex.model, ex.data, ex.hand_geoms[taker], obj)
    res.grasp_success = bool(contacts_now >= GRASP_MIN_CONTACTS
                             and res.grasp_drift_m <= 0.005
                             and res.grasp_drift_deg <= 3.0)
    res.grasp_contacts = min(res.grasp_contacts, contacts_now)
    if withdraw is None and not res.message:
        res.message = "the giving hand found no verified way back from the object"
    return ex.judge(p, res, errs, errs_settle)
