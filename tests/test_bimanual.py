"""Both arms at once (issue 17): the scenario's ``with``, the two-arm check, the pair's loop.

The planted crossing: the right hand reaches to the left of the torso's midline, low and far,
the left hand to the right of it, high and near; planned apart, their fingers meet on the
way. Planned together, the left arm's movement avoids where the right arm ends up and the
two-arm check over the pair's time clears, and physics agrees: both run at once with no
contact, and an independent replay of the recorded states measures the arms apart.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from aros_sim.concurrent import PAIR_MARGIN, Timeline
from aros_sim.errors import ScenarioError
from aros_sim.execute import Executor
from aros_sim.scenario import load_scenario, parse_scenario
from aros_sim.verdicts import hand_contacts

# The planted crossing (scripts/crossing.toml, also scripts/bench_pairs.py's first pair).
CROSSING = Path(__file__).resolve().parents[1] / "scripts" / "crossing.toml"


def _scenario(text: str, name: str = "t"):
    return parse_scenario(tomllib.loads(text), name)


def _crossing(coordination: bool):
    return load_scenario(CROSSING).with_settings(coordination=coordination)


def _arm_gap(ex: Executor, qpos: np.ndarray) -> float:
    """The smallest distance between the two arms' collision geoms at ``qpos`` [m]."""
    m, d = ex.model, mujoco.MjData(ex.model)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    geoms = {}
    for side in ("right", "left"):
        bodies = ex.planner.arm(side).verifier.arm_bodies
        geoms[side] = [g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies
                       and (m.geom_contype[g] or m.geom_conaffinity[g])]
    fromto = np.zeros(6)
    return min(mujoco.mj_geomDistance(m, d, a, b, 0.2, fromto)
               for a in geoms["right"] for b in geoms["left"])


def test_crossing_planned_together_runs_at_once_without_contact() -> None:
    ex = Executor(_crossing(True))
    run = ex.run()
    right, left = run.movements
    assert run.success, [(m.name, m.message) for m in run.movements]
    assert left.with_movement == "reach_r" and left.delay_s is not None
    assert left.pair_clearance_m >= PAIR_MARGIN
    assert not run.collisions
    # Both arms move in the same stretch of simulated time (not one after the other).
    assert right.t_start == pytest.approx(0.0) and left.t_start == pytest.approx(0.0)
    rec = ex.recording
    speeds = {s: np.abs(rec.qvel[:, ex.arms[s].dof]).max(axis=1) for s in ("right", "left")}
    both = (speeds["right"] > 0.05) & (speeds["left"] > 0.05)
    assert both.sum() * ex.model.opt.timestep > 1.0, "the arms did not move at the same time"
    # An independent replay of the recorded states: the arms never come within the margin
    # that verification asks of any plan (3 mm).
    gaps = [_arm_gap(ex, q) for q in rec.qpos[::25]]
    assert min(gaps) > 0.003, min(gaps)
    # Each arm's tracking stays within the usual bound while the other moves.
    assert right.max_tracking_error_deg <= 1.0 and left.max_tracking_error_deg <= 1.0


def test_crossing_planned_apart_is_caught_by_the_two_arm_check() -> None:
    ex = Executor(_crossing(False))
    run = ex.run()
    right, left = run.movements
    assert not run.success
    assert "two-arm check" in left.message and not left.plan_success
    assert left.pair_clearance_m < 0.0  # the fingers would pass through each other
    assert right.skipped and "reach_l" in right.message
    assert ex.data.time == 0.0  # nothing moved


def test_timeline_follows_what_ran() -> None:
    """The two-arm check's timeline of a planned movement is where the arm then was."""
    ex = Executor(_crossing(True))
    mv = ex.scenario.movements[0]
    mv, res, module, planned = ex.plan_movement(mv)
    tl = Timeline(ex, "right", planned.steps, None)
    qpos = ex.data.qpos.copy()
    ex.execute_planned(module, planned, res)
    adr = ex.arms["right"].qpos
    for t in (0.5, 1.0, 1.5, 2.0):
        row = int(round(t / ex.model.opt.timestep)) - 1
        planned_q = qpos.copy()
        tl.write(planned_q, t)
        err = np.abs(planned_q[adr] - ex.recording.qpos[row][adr]).max()
        assert np.degrees(err) < 1.0, (t, np.degrees(err))
    # The phases that have ended are kept once sampled: at any time, in any order, the
    # same joints as sampled afresh.
    times = np.random.default_rng(0).permutation(np.linspace(-0.1, tl.duration + 0.1, 23))
    kept = {}
    for t in times:
        kept[t] = qpos.copy()
        tl.write(kept[t], t)
    assert tl._ended  # the reach ended while the hand closed
    for t in times:
        tl._ended.clear()
        fresh = qpos.copy()
        tl.write(fresh, t)
        assert np.array_equal(kept[t], fresh), t


VALID = """
[[objects]]
name = "box1"
kind = "box"
pos = [-0.58, 0.50, 0.93]
size = [0.05, 0.05, 0.06]

[[objects]]
name = "box2"
kind = "box"
pos = [-0.58, -0.50, 0.93]
size = [0.05, 0.05, 0.06]

[[movements]]
name = "a"
type = "reach_to_grasp"
arm = "right"
object = "box1"

[[movements]]
name = "b"
type = "reach_to_grasp"
arm = "{arm}"
object = "{obj}"
with = "{with_}"
"""


def test_with_pairs_a_movement_with_the_one_before() -> None:
    scn = _scenario(VALID.format(arm="auto", obj="box2", with_="a"))
    assert scn.movements[1].with_ == "a" and scn.movements[1].arm == "left"


@pytest.mark.parametrize(("arm", "obj", "with_", "says"), [
    ("left", "box2", "nobody", "is not the name of a movement"),
    ("right", "box2", "a", "both movements use the right arm"),
    ("left", "box1", "a", "both movements handle 'box1'"),
    ("left", "box2", "b", "just before"),
])
def test_bad_with_is_rejected_naming_the_field(arm, obj, with_, says) -> None:
    with pytest.raises(ScenarioError, match="movements\\[1\\].with") as e:
        _scenario(VALID.format(arm=arm, obj=obj, with_=with_))
    assert says in str(e.value)


def test_two_requests_at_once_are_rejected() -> None:
    text = """
[[movements]]
name = "ask"
type = "request"
arm = "right"

[[movements]]
type = "{kind}"
arm = "left"
with = "ask"
"""
    assert _scenario(text.format(kind="return_home")).movements[1].with_ == "ask"
    with pytest.raises(ScenarioError, match="two requests cannot run at once"):
        _scenario(text.format(kind="request"))


def test_a_reach_needs_a_place() -> None:
    with pytest.raises(ScenarioError, match="movements\\[0\\]: a reach needs pos"):
        _scenario('[[movements]]\ntype = "reach"\narm = "left"\n')


# Wheel 1 in the partner's hand, as in the demo, and the right arm's request of it.
WHEEL_FROM_PARTNER = """
[[objects]]
name = "wheel1"
kind = "wheel"
pos = [-0.80, 0.25, 1.20]
euler_deg = [90, 0, -133.9]
held_by_human = true
"""
REQUEST_IT = """
[[movements]]
type = "request"
arm = "right"
"""

WHEEL_HANDOVER = """
name = "wheel_handover"
""" + WHEEL_FROM_PARTNER + REQUEST_IT + """

[[movements]]
type = "reach_to_grasp"
arm = "right"
object = "wheel1"

[[movements]]
name = "pass"
type = "handover"
arm = "right"
object = "wheel1"
duration_s = 3.0

[[movements]]
type = "return_home"
arm = "right"
"""


@pytest.mark.slow
def test_a_wheel_passes_from_hand_to_hand() -> None:
    """The partner hands the wheel to the right hand, which passes it to the left: the wheel
    never touches the table or falls, the right hand opens only once the left grip has
    closed, and the wheel ends in the left hand with at least 3 contacts."""
    ex = Executor(_scenario(WHEEL_HANDOVER))
    run = ex.run()
    assert run.success, [(m.name, m.message, m.collisions) for m in run.movements]
    handover = next(m for m in run.movements if m.name == "pass")
    wheel = ex.model.body("wheel1").id
    assert ex.held == {"left": wheel}
    assert hand_contacts(ex.model, ex.data, ex.hand_geoms["left"], wheel) >= 3
    assert hand_contacts(ex.model, ex.data, ex.hand_geoms["right"], wheel) == 0
    # never on the table (its top is at 0.9 m), never dropped: from the hand-over to the end
    # the wheel's centre stays well above it
    rec = ex.recording
    adr = ex.model.jnt_qposadr[ex.model.body_jntadr[wheel]]
    during = rec.time >= handover.t_start
    assert rec.qpos[during, adr + 2].min() > 1.0
    assert not run.collisions
    # the order of the phases: the right hand offers, the left takes and closes, and only
    # then the right hand opens
    names = [p["name"] for p in handover.phases]
    assert names.index("close") < names.index("release") < names.index("withdraw")
    assert names.index("present") < names.index("reach") < names.index("close")
    assert handover.grasp_choice["chosen"] is not None
    chosen = handover.grasp_choice["meetings"][handover.grasp_choice["chosen"]]
    assert chosen["cost"] == pytest.approx(chosen["giver_cost"] + chosen["receiver_cost"])
    assert chosen["cost"] == min(m["cost"] for m in handover.grasp_choice["meetings"]
                                 if m["cost"] is not None)


def test_handover_fields() -> None:
    scn = _scenario(WHEEL_HANDOVER)
    assert scn.movements[2].type == "handover" and scn.movements[2].to is None
    bad = WHEEL_HANDOVER.replace('name = "pass"', 'name = "pass"\nto = "right"')
    with pytest.raises(ScenarioError, match="movements\\[2\\].to = 'right'"):
        _scenario(bad)
    bad = WHEEL_HANDOVER.replace('name = "pass"', 'name = "pass"\nwith = "x"')
    with pytest.raises(ScenarioError, match="handover runs alone"):
        _scenario(bad)
    bad = WHEEL_HANDOVER.replace('type = "request"\narm = "right"',
                                 'type = "request"\narm = "right"\nto = "left"')
    with pytest.raises(ScenarioError, match="to is only for handover"):
        _scenario(bad)


def test_timeline_carries_an_object_already_in_hand_from_the_start() -> None:
    """A pair's transport starts with the object in the hand (no close step): the two-arm
    check's timeline carries it with the palm from t = 0."""
    ex = Executor(_scenario(VALID.format(arm="left", obj="box2", with_="a")))
    box = ex.model.body("box1").id
    ex.held["right"] = box  # as a grasp leaves it
    tl = Timeline(ex, "right", [], box)
    data = mujoco.MjData(ex.model)
    data.qpos[:] = ex.data.qpos
    mujoco.mj_kinematics(ex.model, data)
    tl.place(data, 0.5)
    adr = ex.model.jnt_qposadr[ex.model.body_jntadr[box]]
    assert np.allclose(data.qpos[adr:adr + 7], ex.data.qpos[adr:adr + 7], atol=1e-9)


def test_the_bimanual_sweep_family() -> None:
    """Its scenes: pick-and-place pairs (one task per arm, on its own half, paired with
    ``with``) and transfers (a column across the table, hand to hand, into a socket on the
    other side); deterministic for their seed; valid scenarios."""
    from aros_sim.cli import SWEEP_FAMILIES
    from aros_sim.sweep import FAMILIES, bimanual_scenario

    assert SWEEP_FAMILIES == FAMILIES
    scenes = [bimanual_scenario(5, i) for i in range(12)]
    assert scenes[3] == bimanual_scenario(5, 3)
    transfers = [s for s in scenes if any(m.type == "handover" for m in s.movements)]
    pairs = [s for s in scenes if s not in transfers]
    assert transfers and pairs
    for s in pairs:
        right, left = s.objects
        assert right.pos[1] > 0 > left.pos[1]
        assert [m.with_ for m in s.movements] == [None, "grasp_right", None, "place_right",
                                                  None, "home_right"]
        for m in s.movements:
            if m.type == "transport":
                assert (m.pos[1] > 0) == (m.arm == "right")
    for s in transfers:
        grasp, handover, insert = s.movements[:3]
        assert handover.arm == grasp.arm != insert.arm
        assert (s.objects[0].pos[1] > 0) == (grasp.arm == "right")
    # each is a scenario the parser accepts as written
    import dataclasses

    from aros_sim.scenario import parse_scenario
    for s in scenes:
        table = {"objects": [{k: v for k, v in dataclasses.asdict(o).items() if v is not None}
                             for o in s.objects],
                 "movements": [{("with" if k == "with_" else k): v
                                for k, v in dataclasses.asdict(m).items()
                                if v not in (None, (), "")} for m in s.movements]}
        table = json.loads(json.dumps(table))  # as a TOML file gives it: lists
        assert parse_scenario(table, "x").movements == s.movements


REQUEST_PAIR = """
name = "request_pair"
""" + WHEEL_FROM_PARTNER + """
[[objects]]
name = "wheel2"
kind = "wheel"
pos = [-0.905, 0.105, 0.920]
""" + REQUEST_IT + """

[[movements]]
name = "grasp_wheel_1"
type = "reach_to_grasp"
arm = "right"
object = "wheel1"


[[movements]]
name = "insert_wheel_1"
type = "transport"
arm = "right"
object = "wheel1"
slot = "wheel1_slot"
duration_s = 3.0

[[movements]]
name = "request_wheel_2"
type = "request"
arm = "left"
object = "wheel2"
with = "insert_wheel_1"

[[movements]]
type = "reach_to_grasp"
arm = "left"
object = "wheel2"
"""


@pytest.mark.slow
def test_the_partner_fetches_for_one_arm_while_the_other_inserts() -> None:
    """A request in a pair: the partner fetches wheel 2 and hands it to the left hand while
    the right arm puts wheel 1 on its axle; the two-arm check covers the partner's hand and
    the piece it carries; no contact."""
    ex = Executor(_scenario(REQUEST_PAIR))
    run = ex.run()
    assert run.success, [(m.name, m.message, m.collisions) for m in run.movements]
    insert, request = (next(m for m in run.movements if m.name == n)
                       for n in ("insert_wheel_1", "request_wheel_2"))
    assert request.delay_s is not None and request.t_start == pytest.approx(insert.t_start)
    assert request.t_end < insert.t_end  # the fetch ran during the insertion
    assert not run.collisions


# The left arm's request of wheel 2 paired with the right arm's grasp of wheel 1, which the
# partner holds until that grip has closed.
GRASP_WITH_REQUEST = REQUEST_PAIR[:REQUEST_PAIR.index("[[movements]]")] + """
[[movements]]
name = "grasp_wheel_1"
type = "reach_to_grasp"
arm = "right"
object = "wheel1"

[[movements]]
name = "request_wheel_2"
type = "request"
arm = "left"
object = "wheel2"
with = "grasp_wheel_1"
"""


def test_a_request_waits_while_the_partner_holds_the_piece_being_taken() -> None:
    """The partner holds wheel 1 until the right grip has closed on it: a request of wheel 2
    paired with that grasp cannot run with it (the pair runs one after the other)."""
    from aros_sim.concurrent import _partner_busy

    scn = _scenario(GRASP_WITH_REQUEST)
    ex = Executor(scn)
    grasp, request = scn.movements
    assert "until 'grasp_wheel_1' has closed" in _partner_busy(ex, grasp, request)
    ex.human_holds = None  # once the grip has taken it, the partner is free
    assert _partner_busy(ex, grasp, request) is None


@pytest.mark.slow
def test_a_pair_that_cannot_run_at_once_runs_one_after_the_other() -> None:
    """The same pair run: the grasp runs alone, then the request, planned from the state
    then; each reports its own phases, and the request says why it waited."""
    first = GRASP_WITH_REQUEST.index("[[movements]]")
    run = Executor(_scenario(GRASP_WITH_REQUEST[:first] + REQUEST_IT
                             + GRASP_WITH_REQUEST[first:])).run()
    assert run.success, [(m.name, m.message) for m in run.movements]
    _, grasp, request = run.movements
    assert request.with_movement == "grasp_wheel_1" and request.delay_s is None
    assert "until 'grasp_wheel_1' has closed" in request.apart
    assert request.t_start == pytest.approx(grasp.t_end)
    assert [p["name"] for p in grasp.phases][0] == "reach" and grasp.phases
    assert request.phases and request.phases[0]["t_start"] >= grasp.t_end - 1e-9


AUTO_TRANSFER = """
name = "auto_transfer"

[[objects]]
name = "col"
kind = "column"
pos = [-0.46, 0.64, 0.947]
euler_deg = [90, 0, 5]

[[movements]]
name = "grasp"
type = "reach_to_grasp"
arm = "auto"
object = "col"

[[movements]]
name = "insert"
type = "transport"
arm = "auto"
object = "col"
pos = [-0.50, -0.50, 1.074]
euler_deg = [0, 0, 0]
duration_s = 3.0
"""


@pytest.mark.slow
def test_a_piece_no_arm_can_both_pick_and_place_is_passed_over() -> None:
    """``arm = "auto"``: a column on the right side of the table, to stand upright on the
    left side. The left arm cannot reach it, the right arm cannot reach the place: the plan
    has the right arm pick it up (a full grip), adds a hand-over to the left hand, and the
    transport (``auto``: the arm that holds it) is the left arm's."""
    ex = Executor(_scenario(AUTO_TRANSFER))
    run = ex.run()
    grasp, passed, insert = run.movements[:3]
    assert grasp.arm == "right" and grasp.success and grasp.grip == "full"
    assert grasp.grasp_choice["transfer_to"] == "left"
    assert passed.type == "handover" and passed.regrasp and passed.success, passed.message
    assert passed.t_start == pytest.approx(grasp.t_end)
    assert insert.arm == "left" and insert.plan_success
    assert not any(c for m in run.movements for c in m.collisions)


def test_panels_say_what_each_arm_does() -> None:
    from aros_sim.execute import MovementResult, _arms_at

    results = [MovementResult("insert_wheel_1", "transport", "right", "wheel1", 0.0, 8.0),
               MovementResult("grasp_wheel_2", "reach_to_grasp", "left", "wheel2", 0.0, 3.5),
               MovementResult("pass", "handover", "right", "col", 8.0, 18.0)]
    assert _arms_at(results, 2.0) == "right: insert_wheel_1, left: grasp_wheel_2"
    assert _arms_at(results, 5.0) == "right: insert_wheel_1, left: -"
    assert _arms_at(results, 12.0) == "right: pass, left: pass"


def test_with_takes_any_movement_name() -> None:
    text = VALID.format(arm="left", obj="box2", with_="grasp box 1").replace(
        'name = "a"', 'name = "grasp box 1"')
    assert _scenario(text).movements[1].with_ == "grasp box 1"
    with pytest.raises(ScenarioError, match="movements\\[1\\].with must be a movement's name"):
        _scenario(VALID.format(arm="left", obj="box2", with_=" "))


def test_an_arm_that_stops_in_a_pair_stops_the_other_at_once() -> None:
    """A lane that cannot go on (a phase planned again that neither runs nor waits clear of
    the other arm) halts the pair: the other arm's stretch ends there, its lane is told so
    (PairHalted), and nothing moves on into the arm that stopped."""
    from aros_sim.concurrent import PairHalted

    ex = Executor(_crossing(True))

    def stopping() -> str:
        ex._hold("right", "wait", 0.2)
        ex.lockstep.halt("planted")
        return "stopped"

    def moving() -> str:
        try:
            ex._hold("left", "wait", 2.0)
        except PairHalted as e:
            return str(e)
        return "ran to the end"

    done = ex.lockstep.run({"right": stopping, "left": moving})
    assert done["right"] == "stopped"
    assert done["left"] == "the other arm stopped: planted"
    assert ex.data.time == pytest.approx(0.2, abs=0.003)  # not the left's 2 s
