"""The planner on arms other than ARoS: a Franka-Panda-like arm with a parallel-jaw gripper
and a KUKA-iiwa-14-like arm without a hand (tests/assets/, written by
scripts/build_test_arms.py), planned with `ArmPlanner.reach`, verified, and run in MuJoCo
physics with their own position actuators."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import mujoco
import numpy as np
import pytest

from aros_sim.arm_run import ArmRun
from aros_sim.control import ArmController, JointDrive
from planners import (
    ArmDescription,
    ArmPlanner,
    BodyModelSettings,
    Grasp,
    HeldObject,
    InvalidInputError,
    NoHand,
    PalmTarget,
    ParallelJawGripper,
    Placement,
    PlannerSettings,
)
from planners.nlp import SubproblemStats
from planners.obstacles import Obstacle, from_geom, from_names, grown
from planners.plan import Detour, MovementPlan, Verification
from planners.planner import DETOUR_MIN, DETOUR_RATIO, GROW_EXTRA, GROW_MAX

ASSETS = Path(__file__).resolve().parent / "assets"
JOINTS = tuple(f"joint{k}" for k in range(1, 8))
ARMS = {"panda_like": ("tcp", ("finger_joint1", "finger_joint2")), "iiwa_like": ("palm", ())}
DOWN = np.array([0.0, 0.0, -1.0])
#: Palm targets around the obstacle (a 0.3 m pillar at (0.5, 0.15)): beside it and behind
#: it (the direct movement from home sweeps the hand or forearm through it), and across.
TARGETS = ([0.45, 0.3, 0.1], [0.35, 0.35, 0.1], [0.6, -0.15, 0.1])


def arm_scene(name: str) -> tuple[mujoco.MjModel, ArmDescription]:
    """The arm of ``tests/assets/<name>.xml`` on a table with a pillar in front of it."""
    spec = mujoco.MjSpec.from_file(str(ASSETS / f"{name}.xml"))
    wb = spec.worldbody
    pillar = wb.add_body(name="pillar", pos=[0.5, 0.15, 0.15])
    pillar.add_geom(name="pillar", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.04, 0.04, 0.15])
    table = wb.add_body(name="table", pos=[0.5, 0.0, -0.02])
    table.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.6, 0.02])
    model = spec.compile()
    palm, fingers = ARMS[name]
    hand = ParallelJawGripper.from_model(model, fingers) if fingers else None
    return model, ArmDescription.from_joints(model, JOINTS, palm, hand, name=name)


def _home(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.parametrize("name", sorted(ARMS))
def test_fitted_spheres_cover_the_collision_geoms(name):
    """Every point inside an arm capsule or box lies inside some body sphere (sampled in
    each geom's frame at the reference pose; the spheres ride on the same bodies)."""
    model, desc = arm_scene(name)
    planner = ArmPlanner(model, desc, verify=False)
    arm = planner.arm
    x, h = ca.SX.sym("x", arm.n_arm), ca.SX.sym("h", arm.n_hand)
    centres = np.array(ca.Function("c", [x, h], [arm.geometry(x, h).centres])(
        model.qpos0[[model.joint(j).qposadr[0] for j in desc.arm_joints]],
        desc.hand.variables_from_joints(
            model.qpos0[[model.joint(j).qposadr[0] for j in desc.hand_joints]]))).T
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    rng = np.random.default_rng(0)
    checked = 0
    for g in range(model.ngeom):
        if int(model.geom_bodyid[g]) not in arm.kin.bodies:
            continue
        size, kind = model.geom_size[g], int(model.geom_type[g])
        if kind == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
            u = rng.normal(size=(300, 3))
            u *= (size[0] * rng.uniform(0, 1, (300, 1)) ** (1 / 3)) / np.linalg.norm(
                u, axis=1, keepdims=True)
            u[:, 2] += rng.uniform(-size[1], size[1], 300)
        elif kind == int(mujoco.mjtGeom.mjGEOM_BOX):
            u = rng.uniform(-1, 1, (300, 3)) * size
        else:
            continue
        pts = data.geom_xpos[g] + u @ data.geom_xmat[g].reshape(3, 3).T
        inside = np.linalg.norm(pts[:, None] - centres[None], axis=2) <= arm.radii + 1e-9
        assert inside.any(axis=1).all(), f"geom {g} of {name} sticks out of the spheres"
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("name", sorted(ARMS))
def test_slot_entries_place_the_fitted_spheres_from_at_most_four_points_a_body(name):
    """The screened problems place a sphere from a few points per body (planners.slots):
    at most 4 a body, fewer than the distinct sphere ends where a body carries more ends
    than it needs (the Panda-like arm's capsule and box spheres), and every sphere where
    the body model puts it, at random postures."""
    from planners.slots import SphereFrames

    model, desc = arm_scene(name)
    arm = ArmPlanner(model, desc, verify=False).arm
    frames = SphereFrames(arm)
    per_body = np.bincount([f.body for f in frames.frames])
    assert per_body.max() <= 4
    ends = {(f.body, tuple(np.round(f.offset, 12))) for sp in arm.spheres for f in (sp.a, sp.b)}
    if name == "panda_like":
        assert frames.n < len(ends | {(arm.palm.body, tuple(np.round(arm.palm.offset, 12)))})
    q, hand = ca.SX.sym("q", arm.n_arm), ca.SX.sym("hand", arm.n_hand)
    pf, _, rot = frames.positions(q, hand)
    ent = frames.entries(arm.radii, np.zeros(0))
    diff = ca.Function("d", [q, hand], [arm.geometry(q, hand).centres
                                        - frames.centres(pf, rot, ca.DM(ent.T))])
    rng = np.random.default_rng(2)
    for _ in range(5):
        err = diff(rng.uniform(-1.5, 1.5, arm.n_arm), rng.uniform(0, 0.04, arm.n_hand))
        assert float(ca.mmax(ca.fabs(err))) < 1e-12


def test_jaw_closure_is_the_object_width():
    model, desc = arm_scene("panda_like")
    closure = desc.hand.closure_solver(model, desc)
    for width in (0.02, 0.05, 0.07):
        res = closure.solve(width / 2)
        assert res.converged
        # Set the jaw there and measure the pads' gap with MuJoCo (1e-6 m: mj_geomDistance).
        data = mujoco.MjData(model)
        a, b = desc.hand_map()
        for j, q in zip(desc.hand_joints, a @ res.angles + b, strict=True):
            data.qpos[model.joint(j).qposadr[0]] = q
        mujoco.mj_kinematics(model, data)
        left = [g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name
                == "left_finger"]
        right = [g for g in range(model.ngeom) if model.body(model.geom_bodyid[g]).name
                 == "right_finger"]
        gap = min(mujoco.mj_geomDistance(model, data, g1, g2, 1.0, None)
                  for g1 in left for g2 in right)
        assert gap == pytest.approx(width, abs=1e-6)
    assert not closure.solve(0.1).converged  # wider than the jaw opens (0.08 m)


def test_no_hand_cannot_grasp_but_reaches():
    model, desc = arm_scene("iiwa_like")
    assert desc.hand == NoHand()
    planner = ArmPlanner(model, desc, verify=False)
    assert planner.variables == JOINTS and planner.closure is None
    with pytest.raises(InvalidInputError, match="no hand"):
        planner.reach_to_grasp(np.zeros(7), [], None)


def test_from_joints_needs_six_hinges():
    model, _ = arm_scene("iiwa_like")
    with pytest.raises(InvalidInputError, match="at least 6"):
        ArmDescription.from_joints(model, JOINTS[:5], "palm")


def test_controller_picks_position_actuators():
    model, desc = arm_scene("iiwa_like")
    assert ArmController(model, JointDrive.from_joints(model, JOINTS)).mode == "position"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ARMS))
def test_reach_around_an_obstacle_in_physics(name):
    """reach() to targets around the pillar: planned and verified collision-free, and the
    arm's own position actuators run it in physics without touching anything."""
    model, desc = arm_scene(name)
    planner = ArmPlanner(model, desc, PlannerSettings(T=2.0))
    bounced = 0
    for target in TARGETS:
        data = _home(model)
        obstacles = from_names(model, data, ["pillar", "table"])
        q0 = planner.variables_from_qpos(data.qpos)
        plan = planner.reach(q0, PalmTarget(np.array(target), DOWN), obstacles, data)
        assert plan.success, plan.message
        assert plan.verification.collision_free
        reach = plan.phases[0]
        direct = planner.phase("direct", reach.theta0, reach.thetaf, None, reach.T)
        hit = planner.verifier.verify(data, [direct], planner.settings.n_t)
        bounced += not hit.collision_free  # the bounce is what cleared the pillar
        run = ArmRun(model, data, desc)
        worst = run.run(plan.phases, settle_s=0.5)
        assert run.record.contacts == []
        # Tracking: the servos with their feed-forward stay within 0.5 deg (seen: 0.01);
        # the palm ends within 2 mm of the target.
        assert np.degrees(worst) < 0.5
        assert np.linalg.norm(data.site(desc.palm_site).xpos - target) < 2e-3
        assert not any(w.number for w in data.warning)
    assert bounced >= 1, "no target needed the bounce: the test does not test avoidance"


BOX_HALF = np.array([0.015, 0.015, 0.03])  # a 3 x 3 x 6 cm box of 0.1 kg
PICK, PLACE = np.array([0.5, -0.2, 0.03]), np.array([0.45, 0.25, 0.03])
X = np.array([1.0, 0.0, 0.0])


def box_scene() -> tuple[mujoco.MjModel, mujoco.MjData, ArmDescription]:
    """The Panda-like arm, a table, a 0.2 m pillar between the pick and place spots, and a
    box on the table (friction pads: elliptic cones, impratio 10, condim 4)."""
    spec = mujoco.MjSpec.from_file(str(ASSETS / "panda_like.xml"))
    wb = spec.worldbody
    table = wb.add_body(name="table", pos=[0.5, 0.0, -0.02])
    table.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.6, 0.02])
    pillar = wb.add_body(name="pillar", pos=[0.5, 0.03, 0.1])
    pillar.add_geom(name="pillar", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.04, 0.04, 0.1])
    box = wb.add_body(name="box", pos=PICK)
    box.add_freejoint(name="box_free")
    box.add_geom(name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=BOX_HALF, mass=0.1,
                 friction=[1.0, 0.02, 0.002], condim=4)
    model = spec.compile()
    data = _home(model)
    hand = ParallelJawGripper.from_model(model, ["finger_joint1", "finger_joint2"])
    return model, data, ArmDescription.from_joints(model, JOINTS, "tcp", hand)


def _box_in_palm(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    rot = data.site("tcp").xmat.reshape(3, 3)
    return rot.T @ (data.body("box").xpos - data.site("tcp").xpos)


def _lift(planner: ArmPlanner, data: mujoco.MjData, obstacles, box: int):
    """A direct movement raising the palm 6 cm, checked with the box carried (its table
    contact at the start is intended)."""
    q = planner.variables_from_qpos(data.qpos)
    up = PalmTarget(data.site("tcp").xpos + [0, 0, 0.06], DOWN, X)
    res = planner.final_posture(q, up, obstacles, delta=1e-4)
    assert res.success, res.stats.status
    lift = planner.phase("lift", q, np.concatenate([res.x, q[7:]]), None, 1.0)
    check = planner.verifier.verify(data, [lift], planner.settings.n_t, held_body=box,
                                    contact_window=1.0)
    assert check.collision_free
    return lift


@pytest.mark.slow
def test_panda_grasps_transports_and_places_a_box_by_friction():
    """Reach-to-grasp, close the jaw, lift, transport over the pillar and place: the box
    is held by friction alone (no weld), and the arm touches nothing but the box."""
    model, data, desc = box_scene()
    # The open jaw clears the box by ~2 cm a side; the smooth minimum over the finger
    # spheres (conservative by ln(n) / sharpness) must be sharper than ARoS's default for
    # that room to count.
    settings = PlannerSettings(T=2.0, body=BodyModelSettings(sharpness=1000.0,
                                                             exponent=1000.0))
    planner = ArmPlanner(model, desc, settings)
    run = ArmRun(model, data, desc)
    box = model.body("box").id
    run.hold(data.qpos[:7].copy(), 0.5, allowed={box})  # the box settles on the table
    mujoco.mj_forward(model, data)
    obstacles = from_names(model, data, ["table", "pillar"])
    start = data.body("box").xpos.copy()
    grasp = Grasp(PICK + [0, 0, 0.02], DOWN, radius=BOX_HALF[0], x_axis=X)
    reach = planner.reach_to_grasp(planner.variables_from_qpos(data.qpos), grasp,
                                   from_geom(model, data, "box"), obstacles, data, "box")
    assert reach.success, reach.message
    run.run(reach.phases, allowed={box})
    assert np.linalg.norm(data.body("box").xpos - start) < 1e-3  # the open jaw missed it
    run.hand_cmd = np.full(2, reach.grip_angle - 0.015)  # 15 mm past contact: ~15 N a pad
    run.hold(reach.phases[-1].thetaf[:7], 0.5, allowed={box})
    jaw = data.qpos[[model.joint(j).qposadr[0] for j in desc.hand_joints]]
    assert np.all(jaw > reach.grip_angle - 0.002)  # the box stops the jaw at its width
    mujoco.mj_forward(model, data)
    run.run([_lift(planner, data, obstacles, box)], allowed={box}, keep_hand=True)
    mujoco.mj_forward(model, data)
    in_palm = _box_in_palm(model, data)  # off the table, the grip carries it all
    held = HeldObject.from_data(model, data, "box", "tcp",
                                np.array([[0, 0, -0.015, 0.033], [0, 0, 0.015, 0.033]]),
                                finger=reach.grip_angle)
    placement = Placement(PLACE + [0, 0, 0.001], np.eye(3), -np.array([0, 0, 1.0]))
    transport = planner.transport(planner.variables_from_qpos(data.qpos), placement, held,
                                  obstacles, data)
    assert transport.success, transport.message
    run.run(transport.phases[:1], allowed={box}, keep_hand=True)
    # Carried by friction through the transport's bounce: the box creeps in the pinch as
    # the arm accelerates (seen: 3.1 mm along the pads, 1 mm along the approach, growing
    # smoothly with the movement; noslip iterations do not change it); less than 5 mm.
    assert np.linalg.norm(_box_in_palm(model, data) - in_palm) < 5e-3
    run.run(transport.phases[1:], allowed={box}, keep_hand=True)
    run.hand_cmd = np.full(2, 0.04)  # open: the box stands on the table
    run.hold(transport.phases[-1].thetaf[:7], 0.5, allowed={box})
    placed = data.body("box")
    assert np.linalg.norm(placed.xpos - placement.position) < 6e-3
    assert placed.xmat.reshape(3, 3)[2, 2] > np.cos(np.radians(3))  # upright
    assert run.record.contacts == []  # the arm touched nothing but the box
    assert not any(w.number for w in data.warning)


def test_six_joint_arm_with_a_slide_reaches():
    """Six joints, one of them a slide, odd body frames, a branch (test_planner_models'
    irregular arm), no hand: reach() puts the branch's tip site on a pose that a posture of
    its own reaches (1e-6 m: IPOPT's tolerance on the target rows)."""
    from test_planner_models import irregular_arm_model

    model = irregular_arm_model()
    joints = ("a1", "a2", "a3", "s4", "a5", "a6")
    desc = ArmDescription.from_joints(model, joints, "branch_tip")
    planner = ArmPlanner(model, desc, verify=False)
    data = mujoco.MjData(model)
    adr = [model.joint(j).qposadr[0] for j in joints]
    goal = np.array([0.4, -0.3, 0.5, 0.02, 0.3, -0.2])
    data.qpos[adr] = goal
    mujoco.mj_kinematics(model, data)
    site = data.site("branch_tip")
    rot = site.xmat.reshape(3, 3)
    target = PalmTarget(site.xpos.copy(), rot[:, 2], rot[:, 0])
    data.qpos[adr] = 0.0
    plan = planner.reach(np.zeros(6), target)
    assert plan.success, plan.message
    data.qpos[adr] = plan.phases[0].thetaf
    mujoco.mj_kinematics(model, data)
    assert np.linalg.norm(data.site("branch_tip").xpos - target.position) < 1e-6


def _gap_to(model: mujoco.MjModel, data: mujoco.MjData, desc: ArmDescription, q: np.ndarray,
            geom: str) -> float:
    """MuJoCo's distance between ``geom`` and the arm's geoms with the arm at planner
    variables ``q`` (the hand's joints included)."""
    d = mujoco.MjData(model)
    d.qpos[:] = data.qpos
    for j, value in zip(desc.arm_joints, q, strict=False):
        d.qpos[model.joint(j).qposadr[0]] = value
    a, b = desc.hand_map()
    if len(desc.hand_joints):
        for j, value in zip(desc.hand_joints, a @ q[len(desc.arm_joints):] + b, strict=True):
            d.qpos[model.joint(j).qposadr[0]] = value
    mujoco.mj_kinematics(model, d)
    g = model.geom(geom).id
    root = model.body(model.joint(desc.arm_joints[0]).bodyid[0]).id
    arm = [k for k in range(model.ngeom) if model.body_rootid[model.geom_bodyid[k]] ==
           model.body_rootid[root] and model.geom_bodyid[k] != 0 and model.geom_contype[k]]
    return min(mujoco.mj_geomDistance(model, d, k, g, 0.2, None) for k in arm)


def test_a_plan_closer_than_the_margin_is_planned_again_around_the_grown_obstacle(monkeypatch):
    """Planted: the Panda's final posture beside the pillar keeps its spheres off it, but
    its true geoms come 28 mm close, inside a 30 mm margin. The planner grows the pillar by
    the shortfall and plans again: the plan passes, and MuJoCo's own distance at the final
    posture is at least the margin. With no growing allowed the same plan fails its check."""
    model, desc = arm_scene("panda_like")
    settings = PlannerSettings(T=2.0, verify_margin=0.03)
    data = _home(model)
    target = PalmTarget(np.array(TARGETS[0]), DOWN)

    def plan():
        planner = ArmPlanner(model, desc, settings)
        q0 = planner.variables_from_qpos(data.qpos)
        return planner.reach(q0, target, from_names(model, data, ["pillar", "table"]), data)

    monkeypatch.setattr("planners.planner.GROW_ROUNDS", 0)
    once = plan()
    assert not once.success and once.message.startswith("verification")
    assert once.verification.where[3] == "pillar"
    assert _gap_to(model, data, desc, once.phases[0].thetaf, "pillar") < 0.03
    monkeypatch.undo()
    again = plan()
    assert again.success, again.message
    assert len(again.stats) > len(once.stats)  # both rounds' subproblems are reported
    assert _gap_to(model, data, desc, again.phases[0].thetaf, "pillar") >= 0.03


def test_a_geom_no_obstacle_stands_for_joins_them_grown_when_the_check_names_it():
    """The same plan, the pillar's obstacle not saying which geom it stands for (a caller's
    obstacles need not cover the scene): the check names the pillar geom, 2 mm short, and
    the planner plans again with an obstacle for that geom, grown by the shortfall, added;
    the robot's own geoms and the ``exempt`` ones never join."""
    model, desc = arm_scene("panda_like")
    data = _home(model)
    planner = ArmPlanner(model, desc, PlannerSettings(T=2.0, verify_margin=0.03))
    q0 = planner.variables_from_qpos(data.qpos)
    anonymous = [o if o.name != "pillar" else replace(o, name="post", geoms=())
                 for o in from_names(model, data, ["pillar", "table"])]
    plan = planner.reach(q0, PalmTarget(np.array(TARGETS[0]), DOWN), anonymous, data)
    assert plan.success, plan.message
    assert len(plan.stats) > 2  # a second round
    assert _gap_to(model, data, desc, plan.phases[0].thetaf, "pillar") >= 0.03
    obstacles = list(anonymous)
    k = planner._left_out(obstacles, "pillar", data, ())
    assert k == len(anonymous) and obstacles[k].geoms == (model.geom("pillar").id,)
    g = next(g for g in range(model.ngeom)
             if int(model.geom_bodyid[g]) in planner.verifier.arm_bodies)
    own = model.geom(g).name or f"geom{g}"
    assert planner._left_out(list(anonymous), own, data, ()) is None
    assert planner._left_out(list(anonymous), "pillar", data, (model.geom("pillar").id,)) \
        is None
    assert planner._left_out(list(anonymous), "pillar", None, ()) is None


def _iiwa_beside_the_pillar(margin: float):
    model, desc = arm_scene("iiwa_like")
    planner = ArmPlanner(model, desc, PlannerSettings(T=2.0, verify_margin=margin))
    data = _home(model)
    return planner.reach(planner.variables_from_qpos(data.qpos),
                         PalmTarget(np.array(TARGETS[0]), DOWN),
                         from_names(model, data, ["pillar", "table"]), data)


def test_where_the_grown_obstacle_leaves_no_posture_the_failed_check_stands():
    """The iiwa's final posture beside the pillar is 17 mm from it: grown to a 20 mm margin,
    the pillar leaves the target no posture, and the plan is refused with the check's own
    reason (not the grown problem's infeasibility)."""
    plan = _iiwa_beside_the_pillar(0.02)
    assert not plan.success and plan.message.startswith("verification"), plan.message
    assert plan.verification.min_clearance < 0.02
    assert len(plan.stats) == 3 and not plan.stats[-1].success  # the grown round's Pa


def test_a_shortfall_beyond_what_spheres_miss_is_not_grown_around():
    """13 mm short of a 30 mm margin is more than the spheres can miss of the geoms
    (GROW_MAX): the check's failure stands as it is, with no second round."""
    plan = _iiwa_beside_the_pillar(0.03)
    assert not plan.success and plan.message.startswith("verification"), plan.message
    assert 0.03 - plan.verification.min_clearance > GROW_MAX
    assert len(plan.stats) == 2  # Pa and Pb, once


def _pb(obj: float) -> SubproblemStats:
    return SubproblemStats("Pb", 7, 10, 0, 9, 0, 0, obj, 0.01, 0.01, 10, "Solve_Succeeded",
                           True, 0.0)


def _pillar_planner():
    model, desc = arm_scene("iiwa_like")
    data = _home(model)
    return ArmPlanner(model, desc, PlannerSettings(T=2.0)), from_names(model, data,
                                                                        ["pillar", "table"])


@pytest.mark.parametrize(("again_obj", "again_ok", "kept"), [(0.4, True, "again"),
                                                              (6.0, True, "first"),
                                                              (0.4, False, "first")])
def test_a_detour_is_planned_again_with_the_grazed_obstacle_grown(again_obj, again_ok, kept):
    """A plan whose bounce more samples made a detour is planned once more with the obstacle
    its sparser samples grazed grown by the shortfall; the smaller verified bounce stands,
    and the statistics hold both rounds."""
    planner, obstacles = _pillar_planner()
    detour = Detour("pillar", 0.002, 0.4, 5.0)
    first = MovementPlan("reach", True, stats=(_pb(5.0),), detour=detour)
    again = MovementPlan("reach", again_ok, stats=(_pb(again_obj),))
    calls = []

    def run(obs):
        calls.append(list(obs))
        return first if len(calls) == 1 else again

    plan = planner._kept_clear(run, obstacles)
    assert len(calls) == 2
    pillar = next(o for o in obstacles if o.name == "pillar")
    bigger = next(o for o in calls[1] if o.name == "pillar")
    assert np.allclose(bigger.half_sizes, pillar.half_sizes + 0.002 + GROW_EXTRA)
    assert [o.name for o in calls[1]] == [o.name for o in obstacles]
    assert plan.success and plan.detour is (None if kept == "again" else detour)
    assert [s.obj for s in plan.stats] == [5.0, again_obj]


def test_a_plan_without_a_detour_is_planned_once():
    planner, obstacles = _pillar_planner()
    calls = []

    def run(obs):
        calls.append(obs)
        return MovementPlan("reach", True, stats=(_pb(5.0),))

    assert planner._kept_clear(run, obstacles).success and len(calls) == 1


@pytest.mark.parametrize(("dense", "short", "flagged"), [(5.0, 0.0008, True),
                                                          (1.2, 0.0008, False),
                                                          (5.0, GROW_MAX + 0.001, False)])
def test_pb_with_more_samples_far_larger_is_a_detour(monkeypatch, dense, short, flagged):
    """The sparse bounce (Obj 0.39) grazes the pillar between its samples by ``short``; the
    one with twice the samples has Obj ``dense``: a detour when DETOUR_RATIO times larger
    (and at least DETOUR_MIN) and the graze within GROW_MAX."""
    planner, _ = _pillar_planner()
    assert (dense >= DETOUR_MIN and dense > DETOUR_RATIO * 0.39) == (dense == 5.0)
    objs = {10: 0.39, 20: dense}

    def build(n_t, x0):
        return SimpleNamespace(x=np.zeros(7), success=True, stats=_pb(objs[n_t])), ()

    def finish(kind, results, phases, data, n_t=None, **kw):
        ok = n_t == 20
        v = Verification(0.01 if ok else -short, ("reach", 0.7, "link7", "pillar"), None,
                         None, n_t, ok)
        return MovementPlan(kind, ok, stats=tuple(r.stats for r in results), verification=v)

    monkeypatch.setattr(planner, "_finish", finish)
    plan = planner._bounce("reach", build, None, [])
    assert plan.success and plan.stats[-1].obj == dense
    if flagged:
        assert plan.detour == Detour("pillar", pytest.approx(short), 0.39, dense)
    else:
        assert plan.detour is None


def test_grown_obstacles_contain_the_original_by_the_distance():
    model, _ = arm_scene("iiwa_like")
    data = _home(model)
    box = from_geom(model, data, "pillar")
    bigger = grown(box, 0.01)
    assert np.allclose(bigger.half_sizes, box.half_sizes + 0.01)
    assert np.allclose(bigger.position, box.position) and bigger.geoms == box.geoms
    plane = Obstacle("floor", "plane", np.zeros(3), np.eye(3), np.zeros(3))
    assert np.allclose(grown(plane, 0.01).position, [0.0, 0.0, 0.01])


def test_planners_of_the_same_arm_share_their_structures_and_answers(monkeypatch):
    """A second planner of the same arm and settings (the next scene of a sweep, the next
    episode of an environment) reuses the first one's built NLP structures and plans the
    same reach to the last digit as a planner that builds its own; another setting or
    another arm (a link 2 cm longer) builds apart."""
    monkeypatch.setattr("planners.planner._STRUCTURES", {})
    model, desc = arm_scene("iiwa_like")
    data = _home(model)
    target = PalmTarget(np.array(TARGETS[2]), DOWN)
    obstacles = from_names(model, data, ["pillar", "table"])

    def reach(planner):
        return planner.reach(planner.variables_from_qpos(data.qpos), target, obstacles, data)

    first = ArmPlanner(model, desc, PlannerSettings(T=2.0))
    assert reach(first).success and first._final_cache and first._bounce_cache
    second = ArmPlanner(model, desc, PlannerSettings(T=2.0))
    assert second._final_cache is first._final_cache
    assert second._bounce_cache is first._bounce_cache
    shared = reach(second)
    monkeypatch.setattr("planners.planner._STRUCTURES", {})
    alone = reach(ArmPlanner(model, desc, PlannerSettings(T=2.0)))
    assert shared.success and alone.success
    for a, b in zip(shared.phases, alone.phases, strict=True):
        np.testing.assert_array_equal(a.thetaf, b.thetaf)
        np.testing.assert_array_equal(a.trajectory.thetab, b.trajectory.thetab)
    other = ArmPlanner(model, desc, PlannerSettings(T=2.0, n_t=12))
    assert other._final_cache is not first._final_cache
    spec = mujoco.MjSpec.from_file(str(ASSETS / "iiwa_like.xml"))
    link = spec.body(model.body(model.joint(JOINTS[3]).bodyid[0]).name)
    link.pos = link.pos + np.array([0.0, 0.0, 0.02])
    longer = spec.compile()
    assert ArmPlanner(longer, ArmDescription.from_joints(longer, JOINTS, "palm", None),
                      PlannerSettings(T=2.0)).fingerprint() != first.fingerprint()
