"""Pa refused without a solve where the hand itself cannot be at the target
(planners.hand_blocked): the hand's spheres are found from the kinematics; a palm target
that puts the hand inside a slab is refused at every turn, and one clear of it is solved;
a Pa that IPOPT solves is never refused (the refusal's bound checked against the
solutions)."""

import mujoco
import numpy as np
import pytest
from test_planner_models import aros_like_xml

from aros_sim.robot import arm_description
from planners.hand_blocked import BLOCKED_TOL
from planners.obstacles import Obstacle
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings
from planners.targets import PalmTarget

Q0 = np.radians([-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97, 0, 70])  # park
HAND = np.array([0.0, 0.35])
DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def planner() -> ArmPlanner:
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    return ArmPlanner(model, arm_description(model, "right"), PlannerSettings(), verify=False)


def _slab(top: float) -> Obstacle:
    """A 1 m x 1 m slab in front of the robot, 4 cm thick, its top at ``top`` [m]."""
    return Obstacle("slab", "box", np.array([-0.45, 0.30, top - 0.02]), np.eye(3),
                    np.array([0.5, 0.5, 0.02]))


def test_the_hand_spheres_are_those_fixed_in_the_palm_frame(planner):
    """The palm's and fingers' spheres, and the arm's that ride with the hand (those between
    the wrist centre and the palm): at random postures each keeps its palm-frame place, and
    no other sphere does."""
    spheres = planner.arm.spheres
    block = planner._screened_final.hand_block
    rigid = set(block.rigid.tolist())
    assert {i for i, s in enumerate(spheres) if s.part in ("palm", "finger")} <= rigid
    arm, n = planner.arm, planner.arm.n_arm
    rng = np.random.default_rng(0)
    places = [block._local(rng.uniform(arm.var_lower[:n], arm.var_upper[:n]), HAND)
              for _ in range(5)]
    moved = np.max([np.abs(p - places[0]).max(axis=1) for p in places[1:]], axis=0)
    assert set(np.flatnonzero(moved < 1e-9).tolist()) == rigid


@pytest.mark.parametrize("x_axis", [None, np.array([1.0, 0.0, 0.0])])
def test_a_palm_inside_a_slab_is_refused_and_one_above_it_is_solved(planner, x_axis):
    point = np.array([-0.45, 0.30, 1.00])
    slab = _slab(point[2] + 0.01)  # the palm point 1 cm under the slab's top
    inside = PalmTarget(point, DOWN, x_axis)
    res = planner.final_posture(Q0, inside, [slab], hand=HAND)
    assert res.stats.status == "Hand_Blocked" and res.stats.iterations == 0
    assert res.stats.max_violation > BLOCKED_TOL
    above = PalmTarget(point, DOWN, x_axis)
    res = planner.final_posture(Q0, above, [_slab(point[2] - 0.25)], hand=HAND)
    assert res.success, res.stats.status


def test_a_pa_that_ipopt_solves_is_never_refused(planner):
    """Palm targets over a slab at heights from touching to clear: the check's slack at
    every target IPOPT solves with the slab (checked without it) is above the refusal."""
    solver = planner._screened_final
    arm, n = planner.arm, planner.arm.n_arm
    rng = np.random.default_rng(3)
    solved = 0
    for _ in range(12):
        point = np.array([-0.45, 0.30, 1.00]) + rng.uniform(-0.05, 0.05, 3)
        approach = DOWN + rng.uniform(-0.3, 0.3, 3)
        target = PalmTarget(point, approach / np.linalg.norm(approach))
        slab = _slab(point[2] - rng.uniform(0.05, 0.2))
        res = planner.final_posture(Q0, target, [slab], hand=HAND)
        allowed = [np.arange(len(arm.spheres))]
        slack = solver.hand_block.slack(Q0[:n], HAND, target, np.zeros(0), [slab], allowed,
                                        arm.radii, planner.settings.delta,
                                        planner.settings.body.exponent)
        if res.success:
            solved += 1
            assert slack >= -BLOCKED_TOL
        else:
            assert res.stats.status != "Hand_Blocked" or slack < -BLOCKED_TOL
    assert solved >= 6
