"""PlanVerifier against brute force: at every sample, every (robot geom, scene geom) pair
MuJoCo would let collide measured with mj_geomDistance, no screening. The verifier's
screens (bounding spheres, a large geom's box, a chunk of samples' swept sphere) may only
leave out pairs that are further than RANGE apart, so its clearance, the pair it names and
its sample count equal the brute force's."""

import mujoco
import numpy as np
import pytest
from test_planner_bounce import Q0, QF, _planted_model

from aros_sim.robot import arm_description
from planners import verification as ver
from planners.obstacles import geoms_of
from planners.planner import ArmPlanner


def _brute_force(planner, model, data, phase, n_t, density=10):
    v = planner.verifier
    robot = v.robot
    scene = np.array(geoms_of(model, set(range(model.nbody)) - set(v.arm_bodies)), dtype=int)
    g1, g2 = (a.ravel() for a in np.meshgrid(robot, scene, indexing="ij"))
    keep = v._allowed(g1, g2)
    g1, g2 = g1[keep], g2[keep]
    d = mujoco.MjData(model)
    d.qpos[:] = data.qpos
    qadr = [model.joint(j).qposadr[0] for j in phase.joints]
    best = (np.inf, None)

    def nearest(ts):
        nonlocal best
        out = []
        for t, q in zip(ts, phase.sample(ts).q, strict=True):
            d.qpos[qadr] = q
            mujoco.mj_kinematics(model, d)
            dist = [mujoco.mj_geomDistance(model, d, a, b, ver.RANGE, None)
                    for a, b in zip(g1.tolist(), g2.tolist(), strict=True)]
            j = int(np.argmin(dist))
            if dist[j] < best[0]:
                a, b = int(g1[j]), int(g2[j])
                best = (dist[j], (phase.name, float(t), model.geom(a).name or f"geom{a}",
                                  model.geom(b).name or f"geom{b}"))
            out.append(min(dist[j], ver.RANGE))
        return np.array(out)

    ts = np.linspace(0.0, phase.T, density * n_t + 1)
    near = nearest(ts)
    close = np.flatnonzero(near < ver.REFINE)
    count = len(ts)
    if len(close):
        dt = ts[1] - ts[0]
        fine = np.unique(np.concatenate([ts[i] + dt * np.arange(-ver.REFINE_STEPS + 1,
                                                                ver.REFINE_STEPS)
                                         / ver.REFINE_STEPS for i in close]))
        fine = np.setdiff1d(fine[(fine > 0.0) & (fine < phase.T)], ts)
        nearest(fine)
        count += len(fine)
    return min(best[0], ver.RANGE), best[1], count


@pytest.mark.parametrize("chunk", [16, 3])
def test_verifier_equals_brute_force(monkeypatch, chunk):
    monkeypatch.setattr(ver, "CHUNK", chunk)
    model = _planted_model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    planner = ArmPlanner(model, arm_description(model, "right"))
    n_t = 4  # 41 samples: the brute force measures every pair at each
    for qf in (QF, Q0 + 0.3 * (QF - Q0)):  # through the planted box; a short, clear one
        phase = planner.phase("direct", Q0, qf, None, None)
        check = planner.verifier.verify(data, [phase], n_t)
        clearance, where, count = _brute_force(planner, model, data, phase, n_t)
        assert check.min_clearance == clearance and check.samples == count
        if clearance < ver.RANGE:
            assert check.where == where
    assert not check.collision_free or check.min_clearance > 0
