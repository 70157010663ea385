"""End-state comfort: which arm and which grasp, chosen with the placement that follows in
view, and the regrasp when no grasp serves both.

:func:`choose_grasp` scores every grasp candidate of an object by its reach's Pa and the next
transport's Pa1 + Pa2 with the object in that grip (see
:meth:`aros_sim.planning.MotionPlanner.choose_grasp`). :func:`resolve_arm` picks the arm of an
``arm = "auto"`` movement. :func:`regrasp` stands a lying wheel or nut up where some grasp
serves its insertion: two movements of their own (pick up, stand up), planned, verified and
run like any other, before the grasp that needed them. :func:`transfer`: a piece no arm
can both pick up and put in place is picked up by one and handed to the other.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from aros_sim import names
from aros_sim.objects import NUT_CIRCUMRADIUS, NUT_THICKNESS, WHEEL_RADIUS, WHEEL_THICKNESS
from aros_sim.planning import UP
from aros_sim.regrasp import SET_DOWN_GAP, rest_on_rim, stand_spots, tips_either_way
from aros_sim.scenario import AUTO, GRIPS, MovementSpec
from aros_sim.verdicts import rotation_angle

# Standing a piece up turns it a quarter turn in a pinch of its rim: slowly [s].
STAND_S = 4.0
# A spot is taken only if the stood-up piece's insertion has this much room to spare: it
# will stand a little off its spot, and is taken again from where it stands [m].
STAND_SLACK = 0.003
# A piece stood on its rim: its centre this high over the table (its corners' radius) [m],
# and the sides of its ring (its flats' normals at its x axis and every 1 / sides turn).
STAND_RADIUS = {"wheel": WHEEL_RADIUS / math.cos(math.pi / 12), "nut": NUT_CIRCUMRADIUS}
STAND_SIDES = {"wheel": 12, "nut": 6}
# A stood-up piece this close to the rest its plan predicted (position [m], turn [rad]) is
# taken again from the same grasp candidates, less those whose postures failed there.
REST_SAME = (0.02, math.radians(10.0))
#: Where the chosen grasp's reach does not plan (no bounce posture, a check failed), up to
#: this many more grasps are tried, each the choice made again without the ones whose
#: reach failed: a person reaches for the piece another way. (Seen in aros sweep --n 20
#: --seed 4, scene 3, on a planner since reverted, 8d06d90: the chosen grasp's bounce
#: posture locally infeasible at N_T = 20, the scene counted unreachable; the next
#: candidate's reach planned and the scene succeeded.)
#: A piece stood up is taken again the same way from where the stand-up left the hand,
#: before the arm goes home to take it from there.
MORE_GRASPS = 2


def next_transport(ex, mv: MovementSpec, side: str) -> MovementSpec | None:
    """The transport of ``mv``'s object by ``side`` that comes next, if the next movement of
    that object is one (or the one :meth:`aros_sim.execute.Executor.expect` named)."""
    if mv.name in ex.then:
        return ex.then[mv.name]
    movements = ex.scenario.movements
    if ex.index is not None and movements[ex.index].name == mv.name:
        later = movements[ex.index + 1:]  # the scenario's movement being run
    else:
        later = movements[movements.index(mv) + 1:] if mv in movements else ()
    nxt = next((m for m in later if m.object == mv.object), None)
    if nxt is not None and nxt.type == "transport" and nxt.arm in (side, AUTO):
        return nxt
    return None


def choose_grasp(ex, mv: MovementSpec, side: str, data=None, then: MovementSpec | None = None,
                 slack: float = 0.0, placement: bool = True, grips=None, skip=None) -> tuple:
    """The grasp of ``mv`` chosen with the placement that follows in view: ``then`` or the
    scenario's next transport of the object, if any; only the scenario's grip, if it names
    one. ``data``: the scene as it will be (default: now); ``skip``: candidates not to try
    (name -> the reason reported). Returns (grasp or None, report); the report says whether
    a placement was in view."""
    data = ex.data if data is None else data
    obj = ex.model.body(mv.object).id
    spec = ex.scenario.object(mv.object)
    if not ex.scenario.settings.grasp_choice:  # the first feasible candidate, later
        return None, {"chosen": None, "tried": 0, "candidates": [], "cpu_s": 0.0,
                      "placement": None, "off": True}
    nxt = (then or next_transport(ex, mv, side)) if placement else None
    seat = None if nxt is None else (*ex._seat_pose(nxt, obj), nxt.slot is None)
    q0, _, _ = ex.measured_state(side)
    obstacles = ex.planner.obstacles(data, side, ex._exclude(side, obj, ex.held.get(side)))
    grips = grips or (GRIPS if mv.grip is None else (mv.grip,))
    grasp, doc = ex.planner.choose_grasp(side, data, q0, ex.hand_state(side), obj, spec.kind,
                                         grips, obstacles, spec.size, seat, slack, skip)
    doc["placement"] = None if nxt is None else (nxt.slot or "free")
    return grasp, doc


def resolve_arm(ex, mv: MovementSpec) -> tuple[MovementSpec, tuple | None]:
    """``mv`` with a concrete arm: for ``arm = "auto"`` a grasp takes the arm whose best grasp
    and placement are cheapest (returned with its choice), a transport the arm that holds
    the object, anything else the arm that moved last."""
    if mv.arm != AUTO:
        return mv, None
    if mv.type in ("transport", "handover"):
        obj = ex.model.body(mv.object).id
        side = next((s for s, b in ex.held.items() if b == obj), names.SIDES[0])
        return replace(mv, arm=side), None
    if mv.type != "reach_to_grasp":
        return replace(mv, arm=ex.last_arm), None
    options = {side: choose_grasp(ex, mv, side) for side in names.SIDES}
    costs = {side: min((c["cost"] for c in doc["candidates"] if c["feasible"]),
                       default=np.inf) for side, (_, doc) in options.items()}
    obj = ex.model.body(mv.object).id
    # the cheaper arm; if neither has a grasp, the nearer one (to stand the piece up)
    side = min(costs, key=lambda s: (costs[s], float(np.linalg.norm(
        ex.data.xpos[obj] - ex.data.site_xpos[ex.model.site(names.arm_sites(s)[0]).id]))))
    if not np.isfinite(costs[side]) and not _can_pick(options[side][1]):
        # neither arm serves both: the arm that can pick the piece up (for a hand-over)
        side = next((s for s in names.SIDES if _can_pick(options[s][1])), side)
    grasp, doc = options[side]
    doc["arm_costs"] = {s: c if np.isfinite(c) else None for s, c in costs.items()}
    return replace(mv, arm=side), (grasp, doc)


def grasp_for(ex, mv: MovementSpec, chosen: tuple | None) -> tuple:
    """The grasp ``mv`` (a reach-to-grasp) will take: ``chosen`` (from :func:`resolve_arm`)
    or a fresh choice; where none serves the placement but the piece can be picked up, it is
    stood up first (:func:`regrasp`) and the choice is the one made then. The report's
    ``cpu_s`` counts the search."""
    side = mv.arm
    grasp, doc = chosen or choose_grasp(ex, mv, side)
    if grasp is not None or not doc.get("placement") or not _can_pick(doc) or not ex.alone:
        return grasp, doc  # (a movement planned to run with another: no regrasp, no transfer)
    search_cpu = doc["cpu_s"]
    stood, cpu = regrasp(ex, mv, side)
    if stood is None and "arm_costs" in doc:  # arm = "auto": the other hand may place it
        stood = transfer(ex, mv, side)
    grasp, doc = stood or (grasp, doc)
    doc["cpu_s"] += search_cpu + cpu
    return grasp, doc


def transfer(ex, mv: MovementSpec, side: str) -> tuple | None:
    """A piece no single arm can both pick up and put in place (``arm = "auto"``): the
    ``side`` arm picks it up for a hand-over to the other hand, which the plan adds after
    the grasp (:meth:`aros_sim.execute.Executor.plan_movement`); the other hand's grasp is
    chosen with the placement in view. The pick-up prefers a full grip (the piece must stay
    put through the carry, the turn and the hand-over: a column held by a pinch at one end
    slips), else any. Returns the grasp choice, or None if the arm cannot pick it up."""
    for grips in (("full",), GRIPS) if mv.grip is None else ((mv.grip,),):
        grasp, doc = choose_grasp(ex, mv, side, placement=False, grips=grips)
        if grasp is not None:
            other = names.SIDES[1 - names.SIDES.index(side)]
            doc["transfer_to"] = other
            ex.transfers[mv.name] = other
            return grasp, doc
    return None


def _can_pick(doc: dict) -> bool:
    """Whether some candidate of a grasp choice has a grasp posture (its placement aside): a
    regrasp needs one to pick the piece up, and its spots' search (tens of seconds) is
    pointless without."""
    return any(not c.get("why", "").startswith(("grasp posture", "no finger closure"))
               for c in doc["candidates"])


def regrasp(ex, mv: MovementSpec, side: str) -> tuple[tuple | None, float]:
    """What a person does when no grasp of a piece serves both its pick-up and its
    insertion: stand it up and take it again. For a wheel or nut lying flat, a spot
    (:func:`aros_sim.regrasp.stand_spots`, at the edge of the table or the base plate) where
    some grasp of the lying piece serves standing it there and, where it then rests (tipped
    from the turn the hand sets it down at onto a flat of its rim, :func:`stand_rest`), some
    grasp serves the insertion; the piece is picked up for that and stood up there (two
    movements, planned, verified and judged like any other, kept in the executor's
    ``inserted``), and ``mv`` then takes it again. Returns (the grasp choice for ``mv`` then,
    CPU of the search [s]): from where the stand-up left the hand, else (no grasp from there
    serves, or neither its reach nor those of the next :data:`MORE_GRASPS` choices plans)
    from the park posture after a third movement home
    (a wheel stood up at
    (-0.38, 0.46): from beside it every grasp posture seats it with a finger 0.3-2.4 mm from
    the base plate; from home one serves). The choice is None if no spot will do, or a
    movement failed."""
    obj = ex.model.body(mv.object).id
    kind = ex.object_kinds[obj]
    nxt = next_transport(ex, mv, side)
    if kind not in ("wheel", "nut") or nxt is None or nxt.slot is None:
        return None, 0.0
    if abs(ex.data.xmat[obj].reshape(3, 3)[:, 2] @ UP) < 0.9:
        return None, 0.0  # it is not lying flat
    skip = {*ex.robot_bodies, *(b for b in range(ex.model.nbody)
                                if ex.model.body(b).name.startswith("human"))}
    thickness = WHEEL_THICKNESS if kind == "wheel" else NUT_THICKNESS
    shoulder = ex.data.site_xpos[ex.model.site(names.arm_sites(side)[0]).id]
    spots = stand_spots(ex.model, ex.data, obj, STAND_RADIUS[kind], 0.5 * thickness, skip,
                        shoulder)
    found, cpu = _stand_spot(ex, mv, side, kind, nxt, spots)
    if found is None:
        return None, cpu
    pick, stand, planned = found
    for step in (pick, stand):
        if not _run_added(ex, step):
            return None, cpu
    # where the plan had it rest: the candidates the solver failed there are not tried
    known = _failed_at_rest(ex, obj, ex.rests[stand.name][0], planned)
    chosen = choose_grasp(ex, mv, side, skip=known)
    if chosen[0] is None and known:  # none of the others serves: every one is tried
        cpu += chosen[1]["cpu_s"]
        known = {}
        chosen = choose_grasp(ex, mv, side)
    reaches, used = _reaches(ex, mv, side, chosen[0])
    cpu += used
    for _ in range(MORE_GRASPS if chosen[0] is not None else 0):
        if reaches:
            break
        cpu += chosen[1]["cpu_s"]
        known = {**known, chosen[1]["chosen"]: "not taken from beside it: its reach does "
                                               "not plan from there"}
        chosen = choose_grasp(ex, mv, side, skip=known)
        reaches, used = _reaches(ex, mv, side, chosen[0])
        cpu += used
    if not reaches:
        cpu += chosen[1]["cpu_s"]
        home = MovementSpec("return_home", side, name=f"{mv.name} (regrasp: home)")
        ex.added.add(home.name)
        if not _run_added(ex, home):
            return None, cpu
        chosen = choose_grasp(ex, mv, side)
    return chosen, cpu


def _stand_spot(ex, mv: MovementSpec, side: str, kind: str, nxt: MovementSpec,
                spots) -> tuple[tuple | None, float]:
    """The first of ``spots`` that serves :func:`regrasp`: its two movements (pick up,
    stand up), registered with the executor, and the grasp choice's report at the rest
    predicted there; or None; and the CPU of the search [s]."""
    obj, cpu = ex.model.body(mv.object).id, 0.0
    for spot in spots:
        pick = replace(mv, name=f"{mv.name} (regrasp: pick up)", panels=())
        stand = MovementSpec("transport", side, mv.object, pos=tuple(spot[0]),
                             name=f"{mv.name} (regrasp: stand up)",
                             duration_s=max(STAND_S, ex.scenario.settings.duration_s))
        ex.spots[stand.name] = spot
        grasp, doc = choose_grasp(ex, pick, side, then=stand)
        cpu += doc["cpu_s"]
        if grasp is None:
            continue
        # The hand sets it down turned as its free turn holds it, likely on a corner: where
        # it rests once it has tipped onto a flat, some grasp must serve the insertion. (Set
        # down all but on the corner it may tip onto the other flat: the stand-up is judged
        # against both, and the grasp is chosen from where it is. Asking a grasp to serve
        # at both ruled out the one spot that serves a wheel lying at (-0.62, 0.50),
        # tests/test_execution.py.)
        rests = stand_rests(kind, spot, spot[0], np.asarray(doc["seated_rotation"]))
        grasp, doc = choose_grasp(ex, mv, side, ex.planner.moved(ex.data, {obj: rests[0]}),
                                  nxt, slack=STAND_SLACK)
        cpu += doc["cpu_s"]
        if grasp is None:
            continue
        ex.rests[stand.name] = rests
        ex.then[pick.name] = stand
        ex.added.update((pick.name, stand.name))
        return (pick, stand, doc), cpu
    return None, cpu


def _failed_at_rest(ex, obj: int, rest: tuple, planned: dict) -> dict[str, str]:
    """The candidates whose grasp or insertion posture the solver found no answer for (or
    whose fingers cannot close) where the plan had the stood-up piece rest (``rest``: centre
    [m], rotation; ``planned``: the grasp choice's report there), as a ``skip`` for the
    choice from where it is: none if it is not lying there (it tipped onto the other flat,
    or it is more than ``REST_SAME`` off), so that every candidate is tried then. (The
    nut of ``aros demo``: 7 of its 10 candidates, 6.8 s of the choice's CPU; those that
    failed only the clearance the prediction asks to spare are tried again.)"""
    centre, rot = rest
    turned = rotation_angle(rot.T @ ex.data.xmat[obj].reshape(3, 3))
    if np.linalg.norm(ex.data.xpos[obj] - centre) > REST_SAME[0] or turned > REST_SAME[1]:
        return {}
    return {c["name"]: f"not tried: failed where the stand-up was planned to leave it "
                       f"({c['why']})"
            for c in planned["candidates"] if c.get("unsolved")}


def stand_rest(kind: str, spot: tuple, centre: np.ndarray, rot: np.ndarray,
               other: bool = False) -> tuple:
    """Where a wheel or nut set down at ``centre`` [m], turned as ``rot``, over the surface
    of the stand-up ``spot`` (its centre, frame) comes to rest: tipped onto a flat of its
    rim (:func:`aros_sim.regrasp.rest_on_rim`; ``other``: the flat on the far side of its
    lowest corner). Returns (centre [m], rotation)."""
    surface = float(spot[0] @ UP) - STAND_RADIUS[kind] - SET_DOWN_GAP
    return rest_on_rim(centre, rot, STAND_RADIUS[kind], STAND_SIDES[kind], surface, other)


def stand_rests(kind: str, spot: tuple, centre: np.ndarray, rot: np.ndarray) -> list[tuple]:
    """Where it may come to rest (:func:`stand_rest`): on the nearer flat, and on the other
    one too where it is set down all but balancing on a corner."""
    out = [stand_rest(kind, spot, centre, rot)]
    if tips_either_way(rot, STAND_SIDES[kind]):
        out.append(stand_rest(kind, spot, centre, rot, other=True))
    return out


def _reaches(ex, mv: MovementSpec, side: str, grasp) -> tuple[bool, float]:
    """Whether the reach to ``grasp`` (None: none) plans and verifies from where the arm is
    now (the hand just withdrawn from the piece it stood up can clip it on the way back: a
    wheel in aros sweep --n 20 --seed 4, scene 6, 12 mm), and the CPU of its plan [s]."""
    if grasp is None:
        return False, 0.0
    obj = ex.model.body(mv.object).id
    q0, _, _ = ex.measured_state(side)
    spec = ex.scenario.object(mv.object)
    obstacles = ex.planner.obstacles(ex.data, side, ex._exclude(side, obj))
    plan = ex.planner.reach_to_grasp(side, ex.data, q0, ex.hand_state(side), obj, spec.kind,
                                     grasp.grip, obstacles, spec.size, T=mv.duration_s,
                                     grasps=[grasp])
    return plan.success, plan.cpu_s


def _run_added(ex, mv: MovementSpec) -> bool:
    """Run a movement a plan added (kept in the executor's ``inserted``); its success."""
    r = ex.run_movement(mv)
    ex.inserted.append(r)
    return r.success
