"""Moving obstacles (planners.moving): MovingSpheres interpolates and validates; an arm's
spheres and sweep agree with MuJoCo; a sphere that crosses the direct path as the hand
passes is avoided (checked densely, independently of Pb's samples) in both solver modes,
a fast one by more samples, and the same sphere passing earlier changes nothing; a
reach-to-grasp keeps its target rows and a transport keeps the held object clear too; Pa
sees a moving sphere only where it is when the movement ends; moving spheres elsewhere
reuse the built structures."""

import mujoco
import numpy as np
import pytest
from test_planner_models import SCENE, aros_like_xml

from aros_sim import bench
from aros_sim.robot import arm_description
from planners import MovingSpheres
from planners import obstacles as ob
from planners.errors import InvalidInputError
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings, SolverSettings
from planners.targets import HeldObject, PalmTarget, Placement, disc_spheres

Q0 = np.radians([-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97, 0, 70])  # park
QF = np.radians([-60.0, -40.0, 40.0, -70.0, 0.0, -30.0, 0.0, 0, 20])
RADIUS = 0.06  # the planted moving sphere [m]
# A held object: two spheres in the palm frame (x, y, z, r) [m], the body only names it.
HELD = HeldObject("world", np.array([0.0, 0.0, 0.08]), np.eye(3),
                  np.array([[0.0, 0.0, 0.0, 0.03], [0.0, 0.0, 0.05, 0.02]]), 0.5)


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(aros_like_xml(with_objects=False))


def _planner(model, mode="fast"):
    return ArmPlanner(model, arm_description(model, "right"),
                      PlannerSettings(solver=SolverSettings(mode=mode)), verify=False)


@pytest.fixture(scope="module")
def fast(model):
    return _planner(model)


def _data_at(model, planner, x):
    d = mujoco.MjData(model)
    d.qpos[[model.joint(j).qposadr[0] for j in planner.description.driven_joints]] = \
        planner.arm.model_q_numeric(x)[0]
    mujoco.mj_kinematics(model, d)
    return d


def _target(model, planner):
    site = _data_at(model, planner, QF).site(planner.description.palm_site)
    return PalmTarget(site.xpos.copy(), site.xmat.reshape(3, 3)[:, 2].copy())


def _crossing(p, t_pass, velocity, radius=RADIUS):
    """A sphere moving at ``velocity`` [m/s] that is at ``p`` at time ``t_pass`` [s]."""
    times = np.array([-5.0, 5.0])
    centres = (p + (times - t_pass)[:, None] * np.asarray(velocity))[:, None, :]
    return MovingSpheres("ball", times, centres, np.array([radius]))


def _gaps(planner, phases, moving, held=None, n=500):
    """Gaps [m] between the spheres of ``phases`` (sampled ``n`` times, far denser than
    Pb's N_T) and the moving spheres where they are at the same times, shape (n + 1,
    spheres, moving spheres)."""
    sw = planner.sweep(phases, dt=sum(p.T for p in phases) / n, held=held)
    c = moving.at(sw.times)
    return (np.linalg.norm(sw.centres[:, :, None] - c[:, None], axis=-1)
            - sw.radii[None, :, None] - moving.radii[None, None, :])


def _dense_clearance(planner, plan, moving, n=500):
    """The smallest of :func:`_gaps` over the whole plan [m]."""
    return float(_gaps(planner, plan.phases, moving, n=n).min())


# ---------------------------------------------------------------- MovingSpheres


def test_moving_spheres_interpolate_linearly_and_clamp_outside_their_times():
    times = np.array([0.0, 1.0, 3.0])
    centres = np.array([[[0, 0, 0], [1, 1, 1]], [[1, 0, 0], [1, 1, 2]], [[3, 2, 0], [1, 1, 0]]],
                       dtype=float)
    m = MovingSpheres("m", times, centres, np.array([0.1, 0.2]))
    np.testing.assert_array_equal(m.at(1.0), centres[1])
    np.testing.assert_allclose(m.at(0.25), [[0.25, 0, 0], [1, 1, 1.25]], atol=1e-15)
    np.testing.assert_allclose(m.at(2.0), [[2, 1, 0], [1, 1, 1]], atol=1e-15)
    np.testing.assert_array_equal(m.at(-4.0), centres[0])  # clamped before ...
    np.testing.assert_array_equal(m.at(7.0), centres[-1])  # ... and after
    many = m.at(np.array([-1.0, 0.25, 2.0, 9.0]))
    assert many.shape == (4, 2, 3)
    np.testing.assert_allclose(many[1:3], [m.at(0.25), m.at(2.0)], atol=1e-15)
    still = MovingSpheres("still", [0.5], centres[:1], [0.1, 0.2])  # one row: it stays
    np.testing.assert_array_equal(still.at(np.array([0.0, 3.0])), np.repeat(centres[:1], 2, 0))
    obs = m.obstacles(2.0)
    assert [o.kind for o in obs] == ["sphere", "sphere"] and obs[1].name == "m[1]"
    np.testing.assert_allclose(obs[1].half_sizes, 0.2)


@pytest.mark.parametrize("times, centres, radii, what", [
    ([0.0, 1.0, 1.0], np.zeros((3, 1, 3)), [0.1], "increase strictly"),
    ([1.0, 0.0], np.zeros((2, 1, 3)), [0.1], "increase strictly"),
    ([0.0, np.nan], np.zeros((2, 1, 3)), [0.1], "NaN"),
    ([0.0, 1.0], np.full((2, 1, 3), np.inf), [0.1], "NaN or inf"),
    ([0.0, 1.0], np.zeros((2, 2, 3)), [0.1], "shape (2, 2, 3), expected (2, 1, 3)"),
    ([0.0, 1.0], np.zeros((2, 1, 2)), [0.1], "expected (2, 1, 3)"),
    ([0.0, 1.0], np.zeros((2, 1, 3)), [-0.1], ">= 0"),
    ([[0.0, 1.0]], np.zeros((2, 1, 3)), [0.1], "times has shape"),
    ([], np.zeros((0, 1, 3)), [0.1], "no sample times"),
])
def test_moving_spheres_reject_bad_input(times, centres, radii, what):
    with pytest.raises(InvalidInputError, match="moving spheres 'bad'") as err:
        MovingSpheres("bad", times, centres, radii)
    assert what in str(err.value)


def test_movements_reject_moving_obstacles_of_another_type(fast):
    with pytest.raises(InvalidInputError, match="MovingSpheres"):
        fast.request(Q0, QF, moving=[np.zeros((2, 3))])


# ---------------------------------------------------------------- spheres and sweep


def test_spheres_sit_where_mujoco_puts_the_frames_they_model(model, fast):
    # Each body sphere is (1 - s) a + s b for two body-fixed frames (link sites, finger
    # joint anchors, fingertips): MuJoCo's body poses at the same qpos give the same
    # centres (1e-9 m: rounding). The link spheres lie on MuJoCo's segments between
    # consecutive link sites, held-object spheres where the palm site carries them.
    rng = np.random.default_rng(4)
    arm = fast.arm
    for x in (Q0, QF, np.concatenate([rng.uniform(-1, 1, 7), [0.3, 0.9]])):
        centres, radii = fast.spheres(x)
        d = _data_at(model, fast, x)
        np.testing.assert_array_equal(radii, arm.radii)

        def world(f, d=d):
            return d.xpos[f.body] + d.xmat[f.body].reshape(3, 3) @ f.offset

        expected = np.array([(1 - sp.s) * world(sp.a) + sp.s * world(sp.b)
                             for sp in arm.spheres])
        np.testing.assert_allclose(centres, expected, atol=1e-9)
        sites = [d.site(s).xpos for s in fast.description.link_sites]
        for c, sp in zip(centres, arm.spheres, strict=True):
            if sp.part != "finger":
                k = fast.description.link_sites.index(sp.label.split("+")[0])
                a, b = sites[k], sites[k + 1]
                s = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0, 1)
                assert np.linalg.norm(a + s * (b - a) - c) < 1e-9
        with_held, held_r = fast.spheres(x, HELD)
        palm = d.site(fast.description.palm_site)
        rot = palm.xmat.reshape(3, 3)
        np.testing.assert_array_equal(with_held[:len(arm.spheres)], centres)
        np.testing.assert_allclose(with_held[len(arm.spheres):],
                                   palm.xpos + (HELD.position + HELD.spheres[:, :3]) @ rot.T,
                                   atol=1e-9)
        np.testing.assert_array_equal(held_r, np.r_[arm.radii, HELD.spheres[:, 3]])


def test_sweep_samples_every_dt_and_its_boundary_rows_are_the_phase_end_spheres(fast):
    reach = fast.phase("reach", Q0, QF, Q0 + 0.2, T=1.3)
    back = fast.phase("back", QF, Q0, None, T=0.7)
    sw = fast.sweep([reach, back], t0=0.4, dt=0.05, held=HELD, name="right")
    assert sw.name == "right" and sw.centres.shape == (len(sw.times), len(sw.radii), 3)
    assert np.all(np.diff(sw.times) > 0) and np.diff(sw.times).max() <= 0.05 + 1e-12
    np.testing.assert_array_equal(sw.radii, fast.spheres(Q0, HELD)[1])
    for t, x in ((0.4, Q0), (1.7, QF), (2.4, Q0)):  # start, boundary, end
        k = int(np.argmin(np.abs(sw.times - t)))
        assert abs(sw.times[k] - t) < 1e-12
        np.testing.assert_allclose(sw.centres[k], fast.spheres(x, HELD)[0], atol=1e-12)
    mid = reach.trajectory.sample(0.65).q[0]  # an interior time of the first phase
    np.testing.assert_allclose(sw.at(0.4 + 0.65), fast.spheres(mid, HELD)[0], atol=2e-3)
    assert set(fast.verifier.robot) <= set(sw.geoms)


def test_sweep_rejects_another_arm_s_phases(model, fast):
    left = ArmPlanner(model, arm_description(model, "left"), verify=False)
    with pytest.raises(InvalidInputError, match="variables"):
        fast.sweep([left.phase("reach", np.zeros(9), np.zeros(9))])


# ---------------------------------------------------------------- Pb


@pytest.mark.parametrize("mode", ["fast", "paper"])
def test_a_sphere_crossing_the_path_as_the_hand_passes_is_avoided(model, fast, mode):
    planner = fast if mode == "fast" else _planner(model, mode)
    target = _target(model, planner)
    free = planner.reach(Q0, target)
    assert free.success and free.stats[-1].obj < 1e-8  # nothing in the way: direct
    # The sphere rises through the palm's path at 0.2 m/s, at the palm when it is there.
    palm_mid = planner.sweep(free.phases).at(0.5 * free.duration)[12]
    ball = _crossing(palm_mid, 0.5 * free.duration, [0, 0, 0.2])
    assert _dense_clearance(planner, free, ball) < -0.1  # the direct movement hits it
    plan = planner.reach(Q0, target, moving=[ball])
    assert plan.success, plan.message
    assert plan.stats[-1].obj > 1e-3  # a bounce
    # Pa as before (the sphere is far from the end posture then; paper mode's IPOPT sees one
    # more row, so the same optimum to its tolerance, not to the bit).
    np.testing.assert_allclose(plan.phases[0].thetaf, free.phases[0].thetaf, atol=1e-6)
    # Pb's constraints hold at its samples; densely, the sample clearance (1.5 cm sin) keeps
    # the gap positive in between too (measured 9-13 mm at its smallest).
    assert _dense_clearance(planner, plan, ball) > 0.0


def test_an_overlap_between_the_samples_asks_for_more_samples(model, fast):
    # Rising at 2 m/s the sphere moves 0.2 m between Pb's samples (N_T = 10): a plan that
    # clears it at the samples overlaps it in between, so Pb is solved again at N_T = 20.
    target = _target(model, fast)
    free = fast.reach(Q0, target)
    palm_mid = fast.sweep(free.phases).at(0.5 * free.duration)[12]
    fastball = _crossing(palm_mid, 0.5 * free.duration, [0, 0, 2.0])
    plan = fast.reach(Q0, target, moving=[fastball])
    assert plan.success, plan.message
    assert plan.stats[-1].N_T == 2 * fast.settings.n_t
    assert fast.moving_gap(plan.phases, [fastball], samples=400) > 0
    assert _dense_clearance(fast, plan, fastball) > 0


def test_the_same_sphere_passing_earlier_leaves_the_direct_movement(model, fast):
    target = _target(model, fast)
    free = fast.reach(Q0, target)
    palm_mid = fast.sweep(free.phases).at(0.5 * free.duration)[12]
    early = _crossing(palm_mid, -3.0, [0, 0, 0.2])  # gone up 0.7 m when the movement starts
    assert _dense_clearance(fast, free, early) > 0.3
    plan = fast.reach(Q0, target, moving=[early])
    assert plan.success and plan.stats[-1].obj < 1e-8
    np.testing.assert_array_equal(plan.phases[0].thetab, free.phases[0].thetab)
    np.testing.assert_array_equal(plan.phases[0].thetaf, free.phases[0].thetaf)


def test_moving_spheres_elsewhere_reuse_the_built_structures(model):
    planner = _planner(model)
    target = _target(model, planner)
    free = planner.reach(Q0, target)
    palm_mid = planner.sweep(free.phases).at(0.5)[12]
    planner.reach(Q0, target, moving=[_crossing(palm_mid, 0.5, [0, 0, 0.2])])
    built = (len(planner._bounce_cache), len(planner._final_cache))
    for shift in ([0.01, 0, 0], [0, -0.01, 0.01]):
        plan = planner.reach(Q0, target, moving=[_crossing(palm_mid + shift, 0.55, [0, 0, 0.2])])
        assert plan.success, plan.message
    assert (len(planner._bounce_cache), len(planner._final_cache)) == built


@pytest.fixture(scope="module")
def aros():
    """The ARoS scene and the paper's P2 (reach-to-grasp of the wheel) planned in it."""
    if not SCENE.exists():
        pytest.skip("assets/scene.xml not built")
    sc = bench.scenario()
    wheel = bench.cylinder(sc.model, sc.data, "wheel1")
    grasp = sc.planner.reach_to_grasp(sc.q_home, bench.wheel_grasps(sc), wheel,
                                      bench.obstacles(sc), sc.data, target_body="wheel1")
    assert grasp.success, grasp.message
    return sc, wheel, grasp


def test_a_reach_to_grasp_keeps_clear_of_a_moving_sphere_and_of_its_target(aros):
    # P2 with a 5 cm sphere rising through the palm's path as the palm passes: Pb keeps
    # both the target's eps(t) (its own rows) and the moving sphere's.
    sc, wheel, free = aros
    p = sc.planner
    c = p.sweep(free.phases).at(0.5 * free.duration)
    ball = _crossing(c[12], 0.5 * free.duration, [0, 0, 0.2], radius=0.05)
    assert p.moving_gap(free.phases, [ball], samples=500) < -0.05
    plan = p.reach_to_grasp(sc.q_home, bench.wheel_grasps(sc), wheel, bench.obstacles(sc),
                            sc.data, target_body="wheel1", moving=[ball])
    assert plan.success, plan.message
    assert plan.verification.collision_free and plan.verification.target_clearance > 0
    assert _gaps(p, plan.phases, ball).min() > 0
    # At Pb's samples the hand's target rows hold with eps(t_i) and the clearance margin,
    # as without the moving sphere (each sphere's value >= the rows' smooth minimum >= 0;
    # 1e-6: IPOPT's tolerance).
    s, n_t, ph = p.settings, plan.stats[-1].N_T, plan.phases[0]
    tau = np.arange(1, n_t) / n_t
    need = s.target_clearance * (1 - tau) + s.body.clearance * np.sin(np.pi * tau)
    hand = p._screened.hand_idx
    for x, extra in zip(ph.trajectory.sample(tau * ph.T).q, need, strict=True):
        c, r = p.spheres(x)
        g = ob.implicit_values(wheel.kind, wheel.params(), c[hand], r[hand] + extra,
                               s.body.exponent)
        assert g.min() >= -1e-6


def test_a_transport_keeps_the_held_wheel_clear_of_a_moving_sphere(aros):
    # The paper's P3 (carry the grasped wheel to the axle): a 3 cm sphere rises slowly past
    # the wheel's far rim half way through the approach. The direct approach runs the
    # wheel (not the arm) into it; Pb with the held object's spheres clears it, densely too.
    sc, _, grasp = aros
    p = sc.planner
    state = bench.end_state(sc, grasp, grasp.grip_angle)
    held = HeldObject.from_data(sc.model, state, "wheel1", p.description.palm_site,
                                disc_spheres(0.07, 0.04), grasp.grip_angle)
    q = grasp.phases[-1].thetaf.copy()
    q[-1] = grasp.grip_angle
    place = Placement.from_site(sc.model, state, "wheel1_slot")
    kw = dict(approach_distance=bench.APPROACH)
    free = p.transport(q, place, held, bench.obstacles(sc), state, **kw)
    assert free.success, free.message
    T, na = free.phases[0].T, len(p.arm.spheres)
    c = p.sweep(free.phases[:1], held=held).at(0.5 * T)
    rim = int(np.argmax(np.linalg.norm(c[na:] - c[12], axis=1)))  # furthest from the palm
    out = (c[na + rim] - c[12]) / np.linalg.norm(c[na + rim] - c[12])
    ball = _crossing(c[na + rim] + 0.03 * out, 0.5 * T, [0, 0, 0.1], radius=0.03)
    gap = _gaps(p, free.phases[:1], ball, held)
    assert gap[:, :na].min() > 0.01 and gap[:, na:].min() < -0.03  # the wheel hits it
    plan = p.transport(q, place, held, bench.obstacles(sc), state, **kw, moving=[ball])
    assert plan.success, plan.message
    assert plan.stats[-1].obj > free.stats[-1].obj + 1e-3  # a larger bounce
    assert _gaps(p, plan.phases[:1], ball, held).min() > 0


# ---------------------------------------------------------------- Pa


def test_pa_against_another_arm_in_many_postures_builds_few_structures(model):
    # The paper setting's full Pa is built per structure: with one pair set for all the
    # moving spheres (the nearest one's), it depends on their count and that set only, not
    # on which of the other arm's spheres are near (per-sphere pruning: one build per
    # posture: 179 of 200 random postures gave distinct ones).
    paper = _planner(model, "paper")
    left = ArmPlanner(model, arm_description(model, "left"), verify=False)
    target = _target(model, paper)
    rng = np.random.default_rng(0)
    lo, hi = np.maximum(left.arm.var_lower, -3), np.minimum(left.arm.var_upper, 3)
    for _ in range(12):
        c, r = left.spheres(rng.uniform(lo, hi))
        res = paper.final_posture(Q0, target, moving=[MovingSpheres("left", [0.0], c[None], r)])
        assert res.success, res.stats.status
    assert len(paper._final_cache) <= 4



def _elbow_ball(fast, x, times, end_time):
    """A sphere at rest 3 m above the shoulder that jumps onto the forearm of posture ``x``
    between ``times`` (it sits there from ``end_time`` on)."""
    forearm = fast.spheres(x)[0][6]
    far = fast.arm.anchor + [0.0, 0.0, 3.0]
    rows = np.array([far if t < end_time else forearm + [0.0, 0.03, 0.0] for t in times])
    return MovingSpheres("elbow", times, rows[:, None, :], np.array([RADIUS]))


def test_pa_sees_a_moving_sphere_where_it_is_when_the_movement_ends(model, fast):
    target = _target(model, fast)
    T = fast.settings.T
    free = fast.final_posture(Q0, target)
    assert free.success
    x_free = np.concatenate([free.x, Q0[7:]])
    later = _elbow_ball(fast, x_free, np.array([0.0, T + 0.2, T + 0.3]), T + 0.3)
    after = fast.final_posture(Q0, target, moving=[later], at=T)
    np.testing.assert_array_equal(after.x, free.x)  # there only after the end: no effect
    plan = fast.reach(Q0, target, moving=[later])  # the whole reach: identical too
    np.testing.assert_array_equal(plan.phases[0].thetaf[:7], free.x)

    there = _elbow_ball(fast, x_free, np.array([0.0, T - 0.3, T]), T)
    c, r = fast.spheres(x_free)
    gap_free = np.linalg.norm(c - there.at(T)[0], axis=1) - r - RADIUS
    assert gap_free.min() < -0.05  # the unconstrained final posture overlaps it
    pushed = fast.final_posture(Q0, target, moving=[there], at=T)
    assert pushed.success, pushed.stats.status
    assert np.abs(pushed.x - free.x).max() > 0.05 and pushed.stats.obj > free.stats.obj
    c, r = fast.spheres(np.concatenate([pushed.x, Q0[7:]]))
    gap = np.linalg.norm(c - there.at(T)[0], axis=1) - r - RADIUS
    assert gap.min() >= -1e-6  # Pa's rows are exact for spheres (IPOPT's tolerance)
