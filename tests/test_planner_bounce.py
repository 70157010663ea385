"""A planted obstacle on the direct path: the direct movement collides (so the check can
fail) and the bounce posture avoids it."""

import mujoco
import numpy as np
import pytest
from test_planner_models import aros_like_xml

from aros_sim.robot import arm_description
from planners import obstacles as ob
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings
from planners.trajectory import evaluate

Q0 = np.radians([-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97, 0, 70])  # park
QF = np.radians([-60.0, -40.0, 40.0, -70.0, 0.0, -30.0, 0.0, 0, 20])


def _planted_model():
    base = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    arm = arm_description(base, "right")
    planner = ArmPlanner(base, arm, verify=False)
    d = mujoco.MjData(base)
    mid = evaluate(0.5, Q0, QF).q[0]
    d.qpos[[base.joint(j).qposadr[0] for j in arm.driven_joints]] = planner.arm.model_q_numeric(
        mid)[0]
    mujoco.mj_kinematics(base, d)
    wrist = d.site("right_wrist").xpos.copy()
    spec = mujoco.MjSpec.from_string(aros_like_xml(with_objects=False))
    body = spec.worldbody.add_body(name="planted", pos=wrist)
    body.add_geom(name="planted_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.05])
    return spec.compile()


@pytest.mark.slow
def test_planted_obstacle_avoided_by_bounce_and_direct_collides():
    model = _planted_model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    planner = ArmPlanner(model, arm_description(model, "right"), PlannerSettings())
    obstacles = ob.from_names(model, data, ["planted_box", "torso_geom", "table_top",
                                            "base_plate_geom", "base_pedestal"])
    direct = planner.phase("direct", Q0, QF, None, None)
    check = planner.verifier.verify(data, [direct], planner.settings.n_t)
    assert not check.collision_free and check.min_clearance < -0.01  # the direct path hits it
    assert check.where[3] == "planted_box"
    plan = planner.request(Q0, QF, obstacles, data)
    assert plan.success, plan.message
    assert plan.stats[0].obj > 1e-3 and not np.allclose(plan.phases[0].thetab, Q0)
    assert plan.verification.collision_free and plan.verification.min_clearance >= 0


def test_direct_movement_without_obstacles_is_chosen():
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    planner = ArmPlanner(model, arm_description(model, "right"))
    plan = planner.request(Q0, QF, [], data)
    # No obstacle: thetab = theta0 is optimal, Obj ~ 0 as in the paper's P1b.
    assert plan.success and plan.stats[0].obj < 1e-8
    np.testing.assert_allclose(plan.phases[0].thetab, Q0, atol=1e-4)


@pytest.mark.slow
def test_screened_bounce_keeps_joint_limits_and_clears_every_box_at_the_samples():
    # Fast mode leaves far (sphere, obstacle, sample) triples out of the NLP and checks them
    # after the solve: every box (its bounding box is exact) must clear every sphere by the
    # sphere's radius plus the sample's clearance at every t_i, and the joint limits along
    # the trajectory (now bounds on thetab) must hold. Tolerance 1e-6 m / rad: IPOPT's
    # constraint tolerance on a feasible interior point.
    model = _planted_model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    planner = ArmPlanner(model, arm_description(model, "right"), verify=False)
    obstacles = ob.from_names(model, data, ["planted_box", "torso_geom", "table_top",
                                            "base_plate_geom", "base_pedestal"])
    plan = planner.request(Q0, QF, obstacles, data)
    assert plan.success, plan.message
    s = planner.settings
    tau = np.arange(1, s.n_t) / s.n_t
    q = evaluate(tau * s.T, Q0, QF, plan.phases[0].thetab, 0.0, 0.0, s.T, s.tb).q
    arm = planner.arm
    assert np.all(q >= arm.var_lower - 1e-6) and np.all(q <= arm.var_upper + 1e-6)
    centres = planner._screened._centre_function(0)
    margin = s.body.clearance * np.sin(np.pi * tau)
    boxes = [o for o in obstacles if o.kind == "box"]
    assert any(o.name == "planted_box" for o in boxes)
    for i, qi in enumerate(q):
        pts = np.array(centres(qi[:7], qi[7:9], np.zeros(0))).T
        for o in boxes:
            clear = ob.distance_lower_bounds(o, pts) - arm.radii - margin[i]
            assert clear.min() >= -1e-6, (o.name, i, clear.min())
