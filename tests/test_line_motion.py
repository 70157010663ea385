"""The straight insertion movement (planners.line_motion): postures solved along the palm's
line, a natural cubic spline through them, a minimum-jerk time law."""

from __future__ import annotations

import numpy as np
import pytest

from planners.line_motion import LineTrajectory, _natural_spline


def _trajectory() -> LineTrajectory:
    u = np.linspace(0.0, 1.0, 9)[:, None]
    knots = np.hstack([np.sin(2.0 * u), u**2, np.cos(u)])
    return LineTrajectory(knots, 2.0)


def test_the_spline_passes_through_the_knots_and_is_natural() -> None:
    tr = _trajectory()
    u = np.linspace(0.0, 1.0, 9)
    q, _, acc = tr._spline(u)
    np.testing.assert_allclose(q, tr.knots, atol=1e-12)  # interpolates, exactly
    np.testing.assert_allclose(acc[[0, -1]], 0.0, atol=1e-9)  # natural ends
    m = _natural_spline(tr.knots)
    np.testing.assert_allclose(acc, m, atol=1e-9)


def test_rates_match_finite_differences_and_start_and_end_at_rest() -> None:
    tr = _trajectory()
    t = np.linspace(0.05, 1.95, 40)
    h = 1e-5
    s, sp, sm = tr.sample(t), tr.sample(t + h), tr.sample(t - h)
    # Central differences of the samples, to the O(h^2) truncation of a smooth function.
    np.testing.assert_allclose(s.qd, (sp.q - sm.q) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(s.qdd, (sp.qd - sm.qd) / (2 * h), atol=1e-4)
    ends = tr.sample(np.array([0.0, 2.0]))
    np.testing.assert_allclose(ends.qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(ends.q, tr.knots[[0, -1]], atol=1e-12)
    assert tr.thetab is None and tr.with_duration(3.0).T == 3.0


@pytest.mark.slow
def test_an_insertion_keeps_the_palm_on_its_line_with_one_speed_peak() -> None:
    """On ARoS's right arm: the palm 15 cm along a horizontal line, planned kinematically;
    measured with MuJoCo's own forward kinematics at 500 Hz."""
    import mujoco

    from aros_sim import model as aros_model
    from aros_sim.planning import MotionPlanner
    from aros_sim.scenario import Settings
    from planners.line_motion import line_phase
    from planners.targets import PalmTarget

    model = aros_model.load_scene()
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    planner = MotionPlanner(model, Settings(), {}).arm("right")
    down = np.array([0.0, 0.0, -1.0])
    a, b = np.array([-0.45, 0.30, 1.30]), np.array([-0.55, 0.19, 1.30])
    q0 = planner.variables_from_qpos(data.qpos)
    first = planner.final_posture(q0, PalmTarget(a, down), delta=1e-4)
    assert first.success
    qa = np.concatenate([first.x, q0[len(first.x):]])
    phase, stats = line_phase(planner, "insert", qa, PalmTarget(a, down), PalmTarget(b, down),
                              T=2.0, delta=1e-4)
    assert phase is not None and all(st.success for st in stats)
    ts = np.arange(0.0, 2.0 + 1e-9, 0.002)
    q = phase.sample(ts).q
    adr = [model.joint(j).qposadr[0] for j in phase.joints]
    site = model.site("right_palm").id
    palm = []
    for row in q:
        data.qpos[adr] = row
        mujoco.mj_kinematics(model, data)
        palm.append(data.site_xpos[site].copy())
    palm = np.array(palm)
    u = (b - a) / np.linalg.norm(b - a)
    d = palm - a
    off_line = np.linalg.norm(d - np.outer(d @ u, u), axis=1)
    assert off_line.max() < 0.002, off_line.max()  # the 2 mm
    speed = np.linalg.norm(np.diff(palm, axis=0), axis=1) / 0.002
    peaks = [i for i in range(1, len(speed) - 1)
             if speed[i] >= speed[i - 1] and speed[i] > speed[i + 1]
             and speed[i] > 0.2 * speed.max()]
    assert len(peaks) == 1, peaks
    assert abs(ts[peaks[0]] - 1.0) < 0.1  # the minimum-jerk bell peaks half way
