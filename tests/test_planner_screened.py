"""The screened (fast-mode) Pa and the slots it shares with the screened Pb: the numeric
constraint values equal the symbolic ones, slot entries equal the body spheres, screened Pa
equals full Pa (with an active obstacle and on the paper's problems), and a structure serves
new poses without a rebuild."""

from dataclasses import replace

import casadi as ca
import mujoco
import numpy as np
import pytest
from test_planner_models import SCENE, aros_like_xml

from aros_sim.robot import arm_description
from planners import final_screened as fs
from planners import obstacles as ob
from planners.pa_newton import NewtonStart
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings, SolverSettings
from planners.slots import SphereFrames
from planners.targets import PalmTarget

Q0 = np.radians([-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97, 0, 70])  # park
QF = np.radians([-60.0, -40.0, 40.0, -70.0, 0.0, -30.0, 0.0, 0, 20])
HAND = np.array([0.0, 0.35])


@pytest.mark.parametrize("kind", ob.KINDS)
def test_numeric_constraint_values_equal_the_symbolic_ones(kind):
    rng = np.random.default_rng(3)
    for _ in range(5):
        rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        par = np.concatenate([0.2 * rng.normal(size=3), rot.ravel(), rng.uniform(0.02, 0.3, 3)])
        pts, r = 0.3 * rng.normal(size=(7, 3)), rng.uniform(0.005, 0.08, 7)
        sym = np.array(ob.implicit(kind, ca.DM(par), ca.DM(pts.T), list(r), 300.0)).ravel()
        num = ob.implicit_values(kind, par, pts, r, 300.0)[0]
        np.testing.assert_allclose(num, sym, atol=1e-12)  # same formula, rounding only
        assert abs(ob.softmin_values(sym, 300.0) - float(ob.softmin(ca.DM(sym), 300.0))) < 1e-12


def _planner(model, **solver):
    return ArmPlanner(model, arm_description(model, "right"),
                      PlannerSettings(solver=SolverSettings(**solver)), verify=False)


def test_slot_entries_are_the_body_spheres_and_held_spheres():
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    arm = _planner(model).arm
    frames = SphereFrames(arm)
    held = np.array([0.01, 0.02, 0.1, 0.03, -0.02, 0.0, 0.05, 0.02])
    q, hand = ca.SX.sym("q", arm.n_arm), ca.SX.sym("hand", 2)
    pf, _, rot = frames.positions(q, hand)
    ent = frames.entries(np.concatenate([arm.radii, held[3::4]]), held)
    diff = ca.Function("d", [q, hand], [arm.geometry(q, hand, ca.DM(held)).centres
                                        - frames.centres(pf, rot, ca.DM(ent.T))])
    rng = np.random.default_rng(0)
    for _ in range(5):
        assert float(ca.mmax(ca.fabs(diff(rng.uniform(-1, 1, 7), rng.uniform(0, 1, 2))))) < 1e-12


def _palm_target(model, planner, q):
    d = mujoco.MjData(model)
    d.qpos[[model.joint(j).qposadr[0] for j in planner.description.driven_joints]] = \
        planner.arm.model_q_numeric(q)[0]
    mujoco.mj_kinematics(model, d)
    site = d.site(planner.description.palm_site)
    return PalmTarget(site.xpos.copy(), site.xmat.reshape(3, 3)[:, 2].copy())


def _forearm_box(model, planner, x):
    """A 5 cm box on the forearm of posture ``x`` (arm joints), as an obstacle."""
    d = mujoco.MjData(model)
    d.qpos[[model.joint(j).qposadr[0] for j in planner.description.arm_joints]] = x
    mujoco.mj_kinematics(model, d)
    mid = 0.5 * (d.site("right_elbow").xpos + d.site("right_wrist").xpos)
    return ob.Obstacle("planted", "box", mid, np.eye(3), np.full(3, 0.05))


def test_screened_pa_equals_full_pa_with_an_active_planted_obstacle(monkeypatch):
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    fast = _planner(model)
    target = _palm_target(model, fast, QF)
    free = fast.final_posture(Q0, target, [], hand=HAND)
    assert free.success
    # The free optimum's forearm is inside the box (its posture rounded: the solves through
    # the box are long, and which local optimum they reach moves with nanometres of box).
    box = _forearm_box(model, fast, np.round(free.x, 6))
    # Nothing screened at the seed: the check must find the violated row and add it.
    monkeypatch.setattr(fs, "SCREEN", -1.0)
    screened = fast.final_posture(Q0, target, [box], hand=HAND)
    problem = fast._final_problem([box], None, 0, "Pa")
    full = problem.solve(Q0, target, HAND, [box])
    assert screened.success and full.success
    assert screened.stats.obj > free.stats.obj + 1e-3  # the obstacle is active
    assert screened.stats.M_ineq < full.stats.M_ineq or screened.stats.M_ineq == 2
    # The screened answer is a local optimum of the full problem: started there, the full
    # transcription stays (from the IK seed it may find another one).
    again = problem.solve(Q0, target, HAND, [box], x0=screened.x)
    assert again.success
    np.testing.assert_allclose(again.stats.obj, screened.stats.obj, rtol=1e-6)
    np.testing.assert_allclose(again.x, screened.x, atol=1e-5)  # [rad]
    # The full problem's rows hold at the screened answer (numeric check, [m]).
    arm = fast.arm
    centres = fast._screened_final._geometry(screened.x, HAND)[0]
    pts = np.array(centres).T
    idx = list(arm.pairs([box])[0])
    row = ob.softmin_values(ob.implicit_values("box", box.params(), pts[idx], arm.radii[idx],
                                               fast.settings.body.exponent)[0],
                            fast.settings.body.sharpness)
    assert row >= -fs.CHECK_TOL


def test_a_structure_serves_a_new_pose_without_rebuilding():
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model)
    target = _palm_target(model, planner, QF)
    free = planner.final_posture(Q0, target, [], hand=HAND)
    box = _forearm_box(model, planner, free.x)
    first = planner.final_posture(Q0, target, [box], hand=HAND)
    cache = dict(planner._final_cache)
    solvers = {k: v.nlp.solver for k, v in cache.items()}
    moved_box = ob.Obstacle("planted", "box", box.position + [0.01, -0.01, 0.0], box.rotation,
                            box.half_sizes)
    moved_target = PalmTarget(target.position + [0.01, 0.0, -0.01], target.approach)
    second = planner.final_posture(Q0, moved_target, [moved_box], hand=HAND)
    assert first.success and second.success
    assert not np.allclose(first.x, second.x)
    assert planner._final_cache.keys() == cache.keys()  # nothing built for the new pose
    assert all(planner._final_cache[k].nlp.solver is s for k, s in solvers.items())


def test_the_final_postures_jacobian_by_reverse_mode_is_casadis():
    """Pa's transcriptions hand IPOPT a Jacobian built by reverse mode (a sweep per row):
    the same sparsity as CasADi's own choice and the same values to rounding, at random
    postures and slot contents; and fewer operations (the rows are few, each a smooth
    minimum over many spheres)."""
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model)
    frames = SphereFrames(planner.arm)
    prob = fs.SlotFinalProblem(planner.arm, frames, (("box", 2, 4), ("cylinder", 1, 8)),
                               planner.settings)
    nlp = prob.nlp._nlp
    x, p, g = nlp["x"], nlp["p"], nlp["g"]
    own = ca.Function("own", [x, p], [ca.jacobian(g, x)])
    reverse = prob.nlp._jac_g
    assert reverse.sparsity_out(1) == own.sparsity_out(0)
    assert reverse.n_instructions() < own.n_instructions()
    rng = np.random.default_rng(4)
    entries = frames.entries(planner.arm.radii, np.zeros(0))
    for _ in range(5):
        chosen = {}
        for kind, slots, n_e in prob.layout:
            chosen[kind] = []
            for _ in range(slots):
                rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
                par = np.concatenate([[0.3, -0.2, 0.2] + 0.1 * rng.normal(size=3),
                                      rot.ravel(), rng.uniform(0.03, 0.1, 3)])
                chosen[kind].append((par, entries[rng.integers(0, len(entries), n_e)]))
        pv = prob.params.pack(**fs.pa_values(planner.settings, 7, Q0[:7], _palm_target(
            model, planner, QF), None, HAND), slots=prob.pack_slots(chosen))
        xv = rng.uniform(-1.5, 1.5, 7)
        g_rev, j_rev = reverse(xv, pv)
        assert np.allclose(np.array(g_rev), np.array(prob.nlp.g_fun(xv, pv)[0]), atol=1e-14)
        assert np.allclose(np.array(j_rev), np.array(own(xv, pv)), rtol=1e-12, atol=1e-12)


@pytest.mark.slow
@pytest.mark.skipif(not SCENE.exists(), reason="assets/scene.xml not built")
def test_screened_pa_equals_full_pa_on_the_paper_problems():
    from aros_sim import bench

    sc = bench.scenario()
    solver = sc.planner._screened_final
    calls = []
    solve = solver.solve

    def record(name, theta0, target, hand, obstacles, pairs, target_obstacle=None, **kw):
        res = solve(name, theta0, target, hand, obstacles, pairs, target_obstacle, **kw)
        calls.append((name, theta0, target, hand, list(obstacles), target_obstacle, kw, res))
        return res

    solver.solve = record
    plans = bench.run_all(sc)
    assert all(p.success for p in plans.values())
    assert {c[0] for c in calls} >= {"Pa", "Pa1", "Pa2"}
    for name, theta0, target, hand, obstacles, target_obstacle, kw, res in calls:
        held = kw.get("held")
        nh = 0 if held is None else len(held) // 4
        full = sc.planner._final_problem(obstacles, target_obstacle, nh, name).solve(
            theta0, target, hand, obstacles, target_obstacle, held=held, delta=kw.get("delta"))
        assert res.success and full.success, name
        np.testing.assert_allclose(res.stats.obj, full.stats.obj, rtol=1e-5, atol=1e-8)
        np.testing.assert_allclose(res.x, full.x, atol=1e-4)  # [rad]


@pytest.mark.parametrize("nj", [9, 7])
def test_screened_pb_derivatives_equal_finite_differences(nj):
    # The screened Pb hands IPOPT its own Jacobian and Hessian (one sample's derivatives,
    # mapped over the samples): both must equal central differences of the rows it solves.
    # Step 1e-6 rad: truncation and rounding errors ~1e-9 on values of order 1. With
    # pb_curvature the Hessian is the Lagrangian's; without, the objective's alone.
    from planners import bounce_screened as bs
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model, pb_curvature=True)
    frames = SphereFrames(planner.arm)
    prob = bs.SlotBounceProblem(planner.arm, frames, nj, (("box", 2), ("cylinder", 2)),
                                planner.settings, 6)
    rng = np.random.default_rng(1)
    rows = []
    for _ in range(prob.n_t - 1):  # sphere entries of the body, boxes and cylinders nearby
        per = {}
        for kind in ("box", "cylinder"):
            ent = frames.entries(planner.arm.radii, np.zeros(0))[rng.integers(0, 20, 2)]
            rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            par = np.concatenate([[0.3, -0.2, 0.2] + 0.1 * rng.normal(size=3), rot.ravel(),
                                  rng.uniform(0.03, 0.1, 3)])
            per[kind] = [(e, par) for e in ent]
        rows.append(per)
    p = prob.params.pack(theta0=Q0[:nj], thetaf=QF[:nj], v0=np.zeros(nj), a0=np.zeros(nj),
                         T=1.0, lambdas=np.ones(nj), hand=HAND, slots=prob.pack_slots(rows))
    x = Q0[:nj] + 0.3 * rng.normal(size=nj)

    def g(x):
        return np.array(prob.nlp.g_fun(x, p)[0]).ravel()

    lam_g = rng.normal(size=prob.n_g)

    def grad_lag(x):
        jac = np.array(prob.nlp._jac_g(x, p)[1])
        return 0.5 * (-2.0) * (Q0[:nj] - x) + jac.T @ lam_g

    g0, jac = (np.array(v) for v in prob.nlp._jac_g(x, p))
    np.testing.assert_allclose(g0.ravel(), g(x), atol=1e-12)
    h = 1e-6
    fd = np.column_stack([(g(x + h * e) - g(x - h * e)) / (2 * h) for e in np.eye(nj)])
    np.testing.assert_allclose(jac, fd, atol=1e-7)
    hess = np.array(prob.hess_lag(x, p, 0.5, lam_g))
    fd = np.column_stack([(grad_lag(x + h * e) - grad_lag(x - h * e)) / (2 * h)
                          for e in np.eye(nj)])
    np.testing.assert_allclose(hess, np.triu(fd), atol=1e-6)
    assert np.abs(jac).max() > 1e-2  # the rows do depend on thetab here
    assert np.abs(np.triu(fd) - np.diag(np.full(nj, 1.0))).max() > 1e-3  # rows curve here
    plain = bs.SlotBounceProblem(planner.arm, frames, nj, (("box", 2), ("cylinder", 2)),
                                 _planner(model).settings, 6)
    np.testing.assert_allclose(np.array(plain.hess_lag(x, p, 0.5, lam_g)),
                               np.diag(np.full(nj, 1.0)), atol=1e-15)


@pytest.mark.parametrize("mode", ["fast", "paper"])
def test_a_warm_start_from_a_nearby_answer_finds_the_cold_answer(mode):
    # A chain of nearby Pa's (e.g. waypoints 1 cm apart): started from the previous answer,
    # fast mode must find the same posture as from the IK seed (IPOPT's tol 1e-8: postures
    # within 1e-5 rad) in fewer Newton steps (both then go to IPOPT, which confirms at
    # iteration 0); the paper setting ignores the start (cold, as in the paper), so its
    # answer is unchanged.
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model, mode=mode)
    newton = planner._screened_final.newton
    steps = []
    solve = newton.solve

    def record(*args):
        start = solve(*args)
        steps.append(start.iterations)
        return start

    newton.solve = record
    target = _palm_target(model, planner, QF)
    first = planner.final_posture(Q0, target, [], hand=HAND)
    q1 = np.concatenate([first.x, HAND])
    near = PalmTarget(target.position + [0.0, 0.01, -0.005], target.approach)
    steps.clear()
    cold = planner.final_posture(q1, near, [], hand=HAND)
    cold_steps = sum(steps)
    steps.clear()
    warm = planner.final_posture(q1, near, [], hand=HAND, start=first)
    assert first.success and cold.success and warm.success
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-5)
    np.testing.assert_allclose(warm.stats.obj, cold.stats.obj, rtol=1e-6, atol=1e-9)
    if mode == "paper":
        assert warm.stats.iterations == cold.stats.iterations
        assert not steps and not cold_steps  # no Newton start in the paper setting
    else:
        assert warm.stats.iterations <= cold.stats.iterations
        assert 0 < sum(steps) < cold_steps  # 3 vs 7 when written


def _chain_with_warm_ipopt(monkeypatch, warm_ipopt):
    """A chain of two nearby Pa's (fast mode) whose warm start skips Newton and goes to
    IPOPT's warm-start options, whose answer ``warm_ipopt(result)`` replaces: ``(chain,
    cold, calls)``, ``chain()`` solving the second Pa from the first answer, ``cold`` that
    Pa solved afresh, ``calls`` the Newton and warm IPOPT calls seen."""
    from dataclasses import replace

    from planners.nlp import NlpStructure

    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model)
    target = _palm_target(model, planner, QF)
    first = planner.final_posture(Q0, target, [], hand=HAND)
    q1 = np.concatenate([first.x, HAND])
    near = PalmTarget(target.position + [0.0, 0.01, -0.005], target.approach)
    cold = planner.final_posture(q1, near, [], hand=HAND)
    newton = planner._screened_final.newton
    solve_newton, solve_nlp = newton.solve, NlpStructure.solve
    calls = []

    def no_warm_newton(x0, p, lo, hi, lam0=None):
        calls.append(("newton", lam0 is not None))
        out = solve_newton(x0, p, lo, hi, lam0)
        return replace(out, converged=False) if lam0 is not None else out

    def patched(self, *args, **kw):
        res = solve_nlp(self, *args, **kw)
        if kw.get("warm") is True:
            calls.append(("ipopt warm", False))
            return warm_ipopt(res)
        return res

    monkeypatch.setattr(newton, "solve", no_warm_newton)
    monkeypatch.setattr(NlpStructure, "solve", patched)
    return (lambda: planner.final_posture(q1, near, [], hand=HAND, start=first)), cold, calls


def test_a_failed_warm_start_retries_cold_from_the_same_posture(monkeypatch):
    # A chain's warm start (the previous answer's multipliers, IPOPT's warm-start options)
    # that fails is retried cold from the same posture before any IK seed: the answer stays
    # on the previous answer's branch (a seed from theta0 may land on another one).
    from dataclasses import replace

    from planners.ik_seed import IkSeed

    def failed(res):
        return replace(res, stats=replace(res.stats, success=False, status="Forced"))

    def no_seed(*args, **kw):
        raise AssertionError("an IK seed was used")

    chain, cold, calls = _chain_with_warm_ipopt(monkeypatch, failed)
    monkeypatch.setattr(IkSeed, "solve", no_seed)
    again = chain()
    assert calls[:3] == [("newton", True), ("ipopt warm", False), ("newton", False)]
    assert again.success
    np.testing.assert_allclose(again.x, cold.x, atol=1e-5)


def test_a_warm_start_that_goes_far_is_solved_cold_too_and_the_nearer_answer_kept(
        monkeypatch):
    # A chain's warm start that lands more than CHAIN_JUMP from the nearby answer (IPOPT's
    # warm-start options can wander to another branch) is solved cold from the same posture
    # as well; the answer nearer theta0 (lower objective) is kept.
    from dataclasses import replace

    def far(res):  # a "successful" answer on another branch
        x = res.x.copy()
        x[5] += 1.0
        return replace(res, x=x, stats=replace(res.stats, obj=res.stats.obj + 1.0))

    chain, cold, calls = _chain_with_warm_ipopt(monkeypatch, far)
    again = chain()
    assert calls[:3] == [("newton", True), ("ipopt warm", False), ("newton", False)]
    assert again.success
    np.testing.assert_allclose(again.x, cold.x, atol=1e-5)  # the cold, near answer
    assert fs.CHAIN_JUMP < 1.0


def test_a_locally_infeasible_relaxed_pb_does_not_fall_back_to_the_full_one(monkeypatch):
    # A 5 cm box on the start posture's forearm: the samples next to the start cannot leave
    # it. The relaxed Pb is locally infeasible, and so is the full one (checked here);
    # the full transcription is not tried after the relaxed verdict. A relaxed solve that
    # fails otherwise (here: at its iteration limit) still falls back.
    from dataclasses import replace

    from planners import bounce_screened as bs
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model)
    box = _forearm_box(model, planner, Q0[:7])
    calls = []

    def fallback(x0):
        calls.append(x0)
        return planner._bounce_problem(9, [box], None, 0, 10).solve(Q0, QF, [box], None)

    def solve():
        return planner._screened.solve(9, 10, Q0, QF, [box], planner._pairs([box], 0),
                                       fallback=fallback)

    res = solve()
    assert res.stats.status == bs.INFEASIBLE and not res.success and not calls
    full = fallback(None)
    assert not full.success and full.stats.max_violation > 0.01  # [m] inside the box
    calls.clear()
    relaxed = bs.SlotBounceProblem.solve

    def at_limit(self, *args, **kwargs):
        out = relaxed(self, *args, **kwargs)
        return replace(out, stats=replace(out.stats, status="Maximum_Iterations_Exceeded"))

    monkeypatch.setattr(bs.SlotBounceProblem, "solve", at_limit)
    res = solve()
    assert len(calls) == 1 and res.stats.status == bs.INFEASIBLE  # the full one's verdict


def _colliding_pa(model, planner):
    """A target whose obstacle-free optimum has its forearm inside a box."""
    target = _palm_target(model, planner, QF)
    free = planner.final_posture(Q0, target, [], hand=HAND)
    return target, free, _forearm_box(model, planner, np.round(free.x, 6))


def test_where_the_free_optimum_collides_newton_with_the_rows_starts_pa(monkeypatch):
    # The obstacle-free optimum's forearm is inside a box: Newton with the box's row active
    # (planners.pa_rows) finds the KKT point of the screened Pa, which IPOPT then confirms
    # at iteration 0.
    from planners import pa_rows

    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model)
    target, free, box = _colliding_pa(model, planner)
    answers = []
    solve = pa_rows.RowsNewton.solve

    def logged(self, *args, **kwargs):
        answers.append(solve(self, *args, **kwargs))
        return answers[-1]

    monkeypatch.setattr(pa_rows.RowsNewton, "solve", logged)
    rows = planner.final_posture(Q0, target, [box], hand=HAND)
    assert rows.success and answers and answers[0].converged
    assert rows.stats.iterations == 0  # IPOPT confirmed Newton's answer as it stood
    assert rows.stats.obj > free.stats.obj + 1e-3  # the box's row is active
    assert np.any(answers[0].lam_g[4:] < 0)  # held at its lower bound (CasADi's sign)
    # A local optimum of the full Pa: started there, the full transcription stays.
    problem = planner._final_problem([box], None, 0, "Pa")
    again = problem.solve(Q0, target, HAND, [box], x0=rows.x)
    assert again.success
    np.testing.assert_allclose(again.x, rows.x, atol=1e-5)  # [rad]
    # Without that start (Newton with the rows failing), IPOPT from the seed finds another
    # one here, further from theta0 (the objective: 11.08 against 13.33).
    monkeypatch.setattr(pa_rows.RowsNewton, "solve", lambda self, x0, p, lo, hi, nu0:
                        NewtonStart(x0, np.zeros(len(nu0)), np.zeros(len(x0)), False, 0))
    planner._final_cache.clear()
    seed = planner.final_posture(Q0, target, [box], hand=HAND)
    assert seed.success and seed.stats.iterations > 0
    assert rows.stats.obj <= seed.stats.obj + 1e-9


def test_a_failed_polish_of_newtons_answer_with_the_rows_solves_from_the_seed(monkeypatch):
    # IPOPT refuses the start (planted): Pa is solved from the seed, as where Newton with
    # the rows fails.
    from planners import pa_rows
    from planners.nlp import NlpStructure

    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model)
    target, _, box = _colliding_pa(model, planner)
    with monkeypatch.context() as patch:
        patch.setattr(pa_rows.RowsNewton, "solve", lambda self, x0, p, lo, hi, nu0:
                      NewtonStart(x0, np.zeros(len(nu0)), np.zeros(len(x0)), False, 0))
        expected = planner.final_posture(Q0, target, [box], hand=HAND)
    solve, polished = NlpStructure.solve, []

    def failing_polish(self, x0, p, lbx, ubx, lbg, ubg, lam_g0=None, lam_x0=None, warm=None):
        res = solve(self, x0, p, lbx, ubx, lbg, ubg, lam_g0, lam_x0, warm)
        if warm == "polish" and len(lbg) > 4:  # a polish with obstacle rows: fail it
            polished.append(res)
            return replace(res, stats=replace(res.stats, success=False, status="Planted"))
        return res

    monkeypatch.setattr(NlpStructure, "solve", failing_polish)
    again = planner.final_posture(Q0, target, [box], hand=HAND)
    assert polished and again.success and again.stats.iterations > 0
    np.testing.assert_allclose(again.x, expected.x, atol=1e-5)


def test_newton_with_the_rows_is_the_kkt_point_ipopt_finds():
    # On the screened structure of the colliding target: from the obstacle-free optimum,
    # the posture and multipliers IPOPT reports cold from there (tolerances: IPOPT's tol
    # 1e-8 on a well-scaled problem).
    model = mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))
    planner = _planner(model)
    target, free, box = _colliding_pa(model, planner)
    solver = planner._screened_final
    prob = fs.SlotFinalProblem(planner.arm, solver.frames, (("box", 1, 16),),
                               planner.settings)
    entries = solver.frames.entries(planner.arm.radii, np.zeros(0))
    idx = np.array(planner.arm.pairs([box])[0])
    centres = np.array(solver._geometry(free.x, HAND)[0]).T
    near = idx[np.argsort(ob.implicit_values("box", box.params(), centres[idx],
                                             planner.arm.radii[idx], 2.0)[0])[:16]]
    p = prob.params.pack(**fs.pa_values(planner.settings, 7, Q0, target, None, HAND),
                         slots=prob.pack_slots({"box": [(box.params(), entries[near])]}))
    lo, hi = planner.arm.var_lower[:7], planner.arm.var_upper[:7]
    nu0 = np.concatenate([free.lam_g[:4], np.zeros(prob.n_g - 4)])
    start = prob.rows_newton.solve(free.x, p, lo, hi, nu0)
    assert start.converged
    ipopt = prob.nlp.solve(free.x, p, lo, hi, prob.lbg, prob.ubg)
    assert ipopt.success
    np.testing.assert_allclose(start.x, ipopt.x, atol=1e-5)  # [rad]
    np.testing.assert_allclose(start.lam_g, ipopt.lam_g, rtol=1e-3, atol=1e-3)
    assert abs(ipopt.g[4]) < 1e-7 and start.lam_g[4] < 0  # the box's row: active
