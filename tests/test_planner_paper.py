"""The paper's problems P1-P4 in the ARoS scene, re-checked in MuJoCo; failures as answers.

The scenario (aros_sim/bench.py) is planned once per module: request gesture (P1),
reach-to-grasp of the wheel handed over by the human (P2), transport onto the wheel 1 axle
(P3) and return home (P4).
"""


import mujoco
import numpy as np
import pytest
from test_planner_models import SCENE

from aros_sim import bench
from planners.errors import InvalidInputError
from planners.targets import Grasp, PalmTarget

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not SCENE.exists(), reason="assets/scene.xml not built")]


@pytest.fixture(scope="module")
def scenario():
    sc = bench.scenario()
    return sc, bench.run_all(sc)


def _final_state(sc, phase):
    d = mujoco.MjData(sc.model)
    d.qpos[:] = sc.data.qpos
    d.qpos[[sc.model.joint(j).qposadr[0] for j in phase.joints]] = phase.sample(phase.T).q[0]
    mujoco.mj_kinematics(sc.model, d)
    return d


@pytest.mark.parametrize("name", ["P1", "P2", "P3", "P4"])
def test_paper_problem_succeeds_and_is_collision_free(scenario, name):
    _, plans = scenario
    plan = plans[name]
    assert plan.success, plan.message
    assert all(s.success for s in plan.stats)
    # Independent MuJoCo check: no penetration anywhere (intended contacts excepted).
    assert plan.verification is not None and plan.verification.min_clearance >= 0.0
    assert plan.verification.samples >= 10 * plan.stats[-1].N_T * len(plan.phases)


@pytest.mark.parametrize("name", ["P2", "P3"])
def test_final_postures_reach_their_targets_in_mujoco(scenario, name):
    sc, plans = scenario
    plan = plans[name]
    site = sc.model.site("right_palm").id
    # Pa's target is the end of the reach; Pa1's the end of the insert, Pa2's the approach.
    phases = [plan.phases[0]] if name == "P2" else [plan.phases[1], plan.phases[0]]
    for phase, target in zip(phases, plan.palm_targets, strict=True):
        d = _final_state(sc, phase)
        rot = d.site_xmat[site].reshape(3, 3)
        point = d.site_xpos[site] + rot @ target.point
        # Issue 3: hand position error <= 1 mm, orientation within delta.
        assert np.linalg.norm(point - target.position) <= 1e-3
        err = np.sum((rot @ target.approach_palm - target.approach) ** 2)
        settings = sc.planner.settings
        delta = settings.grasp_delta if name == "P2" else settings.place_delta
        assert err <= delta + 1e-6  # IPOPT's constraint tolerance (tol 1e-8) on top


def test_statistics_are_reported(scenario):
    _, plans = scenario
    pa, pb = plans["P2"].stats
    assert (pa.N, pa.M_eq, pb.N, pb.M_eq) == (7, 3, 9, 0)
    assert pa.n_eq > 0 and pa.n_ineq > 0 and pb.n_ineq > pb.M_ineq
    assert pb.N_T in (10, 20, 40)  # 20, 40 when the dense check asked for a denser Pb
    # Pa's IPOPT starts at the Newton answer (planners/pa_newton.py): 0 iterations when its
    # optimality test passes there, as it does on P2; the CPU time counts seed and Newton.
    assert pa.cpu_s > 0 and pa.iterations >= 0 and pa.status == "Solve_Succeeded"
    assert plans["P3"].stats[-1].N == 7  # transport: arm only, hand locked


def test_unreachable_target_is_a_failure_not_an_exception(scenario):
    sc, _ = scenario
    far = PalmTarget([-2.0, 0.3, 1.1], [0, 0, -1.0])
    res = sc.planner.final_posture(sc.q_home, far, bench.obstacles(sc))
    assert not res.success and res.stats.status != "Solve_Succeeded"
    assert res.x.shape == (7,) and np.all(np.isfinite(res.x))  # best iterate kept
    wheel = bench.cylinder(sc.model, sc.data, "wheel1")
    plan = sc.planner.reach_to_grasp(sc.q_home, Grasp([-2.0, 0.3, 1.1], [0, 0, -1.0], 0.03),
                                     wheel, bench.obstacles(sc), sc.data)
    assert not plan.success and plan.message and plan.stats


def test_target_inside_an_obstacle_is_a_failure(scenario):
    sc, _ = scenario
    inside = PalmTarget([-0.55, 0.025, 1.0], [0, 0, -1.0])  # the base's pedestal
    assert not sc.planner.final_posture(sc.q_home, inside, bench.obstacles(sc)).success


def test_invalid_inputs_raise(scenario):
    sc, _ = scenario
    wheel = bench.cylinder(sc.model, sc.data, "wheel1")
    with pytest.raises(InvalidInputError, match="nan"):
        Grasp([np.nan, 0, 1], [0, 0, -1.0], 0.03)
    with pytest.raises(InvalidInputError, match="q0"):
        sc.planner.reach_to_grasp(np.zeros(3), bench.wheel_grasps(sc), wheel)


def test_warm_bounce_without_row_curvature_finds_the_exact_hessian_answer(scenario):
    """Fast mode's warm Pb (P1b, P4b: nearly direct movements) takes Newton steps on the
    objective's Hessian alone; with the rows' curvature (``pb_curvature``) IPOPT must find
    the same bounce posture, so leaving it out changes the cost, not the answer."""
    from planners.settings import PlannerSettings, SolverSettings

    _, plans = scenario
    exact_sc = bench.scenario(PlannerSettings(solver=SolverSettings(pb_curvature=True)))
    exact = bench.run_all(exact_sc)
    for name in ("P1", "P4"):
        a, b = plans[name].stats[-1], exact[name].stats[-1]
        assert a.success and b.success and a.iterations > 0 and b.iterations > 0, name
        np.testing.assert_allclose(a.obj, b.obj, rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(plans[name].phases[-1].trajectory.thetab,
                                   exact[name].phases[-1].trajectory.thetab, atol=1e-6)
