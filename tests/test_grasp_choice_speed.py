"""Grasp choice without wasted solves: a final posture out of the arm's reach is refused
without IPOPT (and only then), and a reach-to-grasp takes the final posture a grasp choice
solved for it instead of solving it again."""

import mujoco
import numpy as np
from test_planner_models import aros_like_xml

from aros_sim.robot import arm_description
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings
from planners.targets import PalmTarget

Q0 = np.radians([-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97, 0, 70])  # park
HAND = np.array([0.0, 0.35])


def _planner() -> ArmPlanner:
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    return ArmPlanner(model, arm_description(model, "right"), PlannerSettings(), verify=False)


def test_palm_reach_is_the_sum_of_arms_link_lengths():
    # ARoS: upper arm 0.390, forearm 0.374, wrist to palm 0.280 (the reference's DH d3, d5,
    # d7); the bound is exact (rounding only) because every segment is rigid.
    assert abs(_planner().arm.palm_reach - 1.044) < 1e-9


def test_a_target_beyond_reach_is_refused_without_a_solve_and_one_inside_is_solved():
    planner = _planner()
    anchor, reach = planner.arm.anchor, planner.arm.palm_reach
    out = np.array([-1.0, 0.0, -0.3])
    out = out / np.linalg.norm(out)
    point = np.array([0.0, 0.0, 0.05])  # a grasp's standoff: the palm 5 cm short of it
    far = PalmTarget(anchor + (reach + 0.05 + 0.01) * out, out, point=point)
    res = planner.final_posture(Q0, far, [], hand=HAND)
    assert not res.success and res.stats.status == "Out_Of_Reach"
    assert res.stats.iterations == 0 and res.stats.cpu_s == 0.0
    # 4 cm inside the bound (the palm 1 cm past full stretch is not refused by the screen:
    # the bound is on the palm, the target's point sits 5 cm beyond it): IPOPT decides.
    near = PalmTarget(anchor + (reach + 0.05 - 0.04) * out, out, point=point)
    res = planner.final_posture(Q0, near, [], hand=HAND)
    assert res.stats.status != "Out_Of_Reach"


def test_reach_to_grasp_takes_a_given_final_posture_as_it_is():
    from planners.obstacles import Obstacle
    from planners.targets import Grasp

    planner = _planner()
    centre = np.array([-0.45, 0.30, 1.00])
    grasp = Grasp(centre, np.array([0.0, 0.0, -1.0]), 0.03, "precision")
    target = Obstacle("target", "cylinder", centre, np.eye(3), np.array([0.03, 0.03, 0.03]))
    closure = planner.closure.solve(grasp.radius, grasp.grip)
    palm = PalmTarget(centre, grasp.approach, point=np.array([0.0, 0.0, closure.standoff]))
    hand = planner.open_hand(closure)
    pa = planner.final_posture(Q0, palm, [], hand=hand, delta=planner.settings.grasp_delta,
                               target_obstacle=target)
    assert pa.success
    fresh = planner.reach_to_grasp(Q0, [grasp], target, [])
    given = planner.reach_to_grasp(Q0, [grasp], target, [], final=pa)
    assert given.success and fresh.success
    # The same Pa as the reach's own (same inputs, deterministic solver), taken as given:
    # its CPU is counted where it was solved, not again.
    np.testing.assert_allclose(given.phases[0].thetaf, fresh.phases[0].thetaf, atol=1e-9)
    assert given.stats[0].cpu_s == 0.0 and fresh.stats[0].cpu_s > 0.0
