"""Newton's method on Pa's target rows (planners.pa_newton): its answer is the KKT point
IPOPT finds for the obstacle-free Pa from the same IK seed (approach axis only, full
orientation, a joint limit active), with the multipliers IPOPT reports; where it cannot
find it, it says so."""

import mujoco
import numpy as np
import pytest
from test_planner_models import aros_like_xml

from aros_sim.robot import arm_description
from planners.final_posture import pa_values
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings
from planners.targets import PalmTarget

Q0 = np.radians([-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97, 0, 70])  # park
QF = np.radians([-60.0, -40.0, 40.0, -70.0, 0.0, -30.0, 0.0, 0, 20])
HAND = np.array([0.0, 0.35])


def _aros_like():
    """The ARoS-like test model, its planner (no verification) and its screened Pa."""
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = ArmPlanner(model, arm_description(model, "right"), PlannerSettings(),
                         verify=False)
    return model, planner, planner._screened_final


def _target(model, planner, q, full: bool) -> PalmTarget:
    d = mujoco.MjData(model)
    d.qpos[[model.joint(j).qposadr[0] for j in planner.description.driven_joints]] = \
        planner.arm.model_q_numeric(q)[0]
    mujoco.mj_kinematics(model, d)
    site = d.site(planner.description.palm_site)
    rot = site.xmat.reshape(3, 3)
    return PalmTarget(site.xpos.copy(), rot[:, 2].copy(), rot[:, 0].copy() if full else None)


@pytest.mark.parametrize(("full", "delta", "upper"), [(False, 1e-2, None), (True, 1e-2, None),
                                                       (False, 1e-4, None), (False, 1e-2, 1)])
def test_newton_finds_the_kkt_point_ipopt_finds(full, delta, upper):
    model, planner, solver = _aros_like()
    target = _target(model, planner, QF, full)
    lo, hi = planner.arm.var_lower[:7].copy(), planner.arm.var_upper[:7].copy()
    seed = solver.seed.solve(Q0[:7], HAND, target)[0]
    if upper is not None:  # a limit through the free optimum: Newton must fix the joint
        free = planner._final_problem([], None, 0, "Pa").solve(Q0, target, HAND, [],
                                                                x0=seed, delta=delta)
        hi[upper] = free.x[upper] - 0.1
    p = solver.newton.params.pack(**pa_values(planner.settings, 7, Q0, target, delta, HAND))
    start = solver.newton.solve(seed, p, lo, hi)
    assert start.converged
    # IPOPT (fast mode, exact Hessian, tol 1e-8) on the full obstacle-free Pa, cold from the
    # same seed: the same posture [rad] and multipliers.
    problem = planner._final_problem([], None, 0, "Pa")
    pf = problem.params.pack(**pa_values(planner.settings, 7, Q0, target, delta, HAND))
    lbg, ubg = np.array([0, 0, 0, -np.inf]), np.zeros(4)
    ipopt = problem.nlp.solve(np.clip(seed, lo, hi), pf, lo, hi, lbg, ubg)
    assert ipopt.success
    np.testing.assert_allclose(start.x, ipopt.x, atol=1e-5)
    np.testing.assert_allclose(start.lam_g, ipopt.lam_g[:4], rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(start.lam_x, ipopt.lam_x, rtol=1e-3, atol=1e-3)
    assert start.lam_g[3] > 0  # the orientation row is active: the objective pulls away
    if upper is not None:
        assert start.x[upper] == pytest.approx(hi[upper]) and start.lam_x[upper] > 0


def test_newton_finds_ipopt_s_answer_or_says_it_failed():
    # A limit cut through the free optimum, joint by joint: with the elbow (or shoulder)
    # fixed, the axes cannot stay on target (stage 1 is infeasible) and Newton fails;
    # elsewhere it finds IPOPT's answer. It never reports a wrong point as converged.
    model, planner, solver = _aros_like()
    target = _target(model, planner, QF, False)
    seed = solver.seed.solve(Q0[:7], HAND, target)[0]
    problem = planner._final_problem([], None, 0, "Pa")
    values = pa_values(planner.settings, 7, Q0, target, None, HAND)
    p, pf = solver.newton.params.pack(**values), problem.params.pack(**values)
    free = problem.solve(Q0, target, HAND, [], x0=seed)
    found = 0
    for j in range(6):
        for cut in (0.02, 0.1):
            lo, hi = planner.arm.var_lower[:7].copy(), planner.arm.var_upper[:7].copy()
            hi[j] = free.x[j] - cut
            start = solver.newton.solve(seed, p, lo, hi)
            ipopt = problem.nlp.solve(np.clip(seed, lo, hi), pf, lo, hi,
                                      np.array([0, 0, 0, -np.inf]), np.zeros(4))
            if start.converged and ipopt.success:
                np.testing.assert_allclose(start.x, ipopt.x, atol=1e-5)
                found += 1
    assert found >= 8  # 8 of 12 when written (joints 0 and 3 fail)


def test_where_the_walk_from_theta0_ends_far_the_bank_s_reaching_walks_start_first(
        monkeypatch):
    """Planted: the IK walk from theta0 ends 0.3 off the target (over FAR). The bank's walks
    that reach the target start IPOPT (here Newton, its first step) before the far one, and
    Pa is solved from there."""
    model, planner, solver = _aros_like()
    target = _target(model, planner, QF, False)
    walk, starts = solver.seed.solve, []
    far = Q0[:7] + 0.05

    def planted(q, hand, tgt, tol=1e-6):
        if np.array_equal(q, Q0[:7]):
            return far.copy(), 0.3
        return walk(q, hand, tgt, tol=tol)

    newton = solver.newton.solve

    def recorded(x, *args, **kwargs):
        starts.append(np.array(x, dtype=float))
        return newton(x, *args, **kwargs)

    monkeypatch.setattr(solver.seed, "solve", planted)
    monkeypatch.setattr(solver.newton, "solve", recorded)
    res = planner.final_posture(Q0, target)
    assert res.success, res.stats.status
    assert starts and not np.allclose(starts[0], far)
    lo, hi = planner.arm.var_lower[:7], planner.arm.var_upper[:7]
    reached = solver.seed.bank_seeds(Q0[:7], HAND, target,
                                     stop=planner.settings.solver.ik_seed_tol)[0]
    assert any(np.allclose(starts[0], np.clip(q, lo, hi)) for q in reached)
