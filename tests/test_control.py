"""The arm controller and the executor's recording: the control law, both arms in one call,
the damping feed-forward's effect on tracking, and rows kept through buffer growth."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.control import ArmController, PDGains
from aros_sim.execute import Recording


def _home():
    model = aros_model.load_scene()
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    arms = [aros_model.ArmIndex.build(model, s) for s in names.SIDES]
    return model, data, arms


def test_one_call_for_both_arms_equals_one_call_per_arm() -> None:
    model, data, arms = _home()
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.normal(0.0, s, 14) for s in (0.1, 0.5, 2.0))
    q += np.concatenate([data.qpos[a.qpos] for a in arms])
    data.qvel[np.concatenate([a.dof for a in arms])] = rng.normal(0.0, 0.3, 14)
    mujoco.mj_forward(model, data)
    both = ArmController(model, arms)
    err = both.apply(data, q, qd, qdd).copy()
    act = np.concatenate([a.arm_act for a in arms])
    tau_both = data.ctrl[act].copy()
    data.ctrl[act] = 0.0
    for k, a in enumerate(arms):
        e = ArmController(model, a).apply(data, q[7 * k:7 * k + 7], qd[7 * k:7 * k + 7],
                                          qdd[7 * k:7 * k + 7])
        np.testing.assert_array_equal(e, err[7 * k:7 * k + 7])
    np.testing.assert_allclose(data.ctrl[act], tau_both, rtol=0, atol=1e-12)
    assert np.all(np.abs(tau_both) <= np.concatenate([a.torque_limit for a in arms]))


def _track_max_error_deg(gains: PDGains) -> float:
    """A 1 s minimum-jerk swing of the right arm up and away from everything."""
    model, data, arms = _home()
    right = arms[0]
    c = ArmController(model, right, gains)
    hold = ArmController(model, arms[1], gains)
    q_left = data.qpos[arms[1].qpos].copy()
    q0 = data.qpos[right.qpos].copy()
    dq = np.radians([30.0, 0.0, 0.0, -40.0, 30.0, 30.0, -20.0])
    T, dt = 1.0, model.opt.timestep
    worst = 0.0
    for i in range(int(round(T / dt))):
        s = (i + 1) * dt / T
        pos = s**3 * (10 - 15 * s + 6 * s * s)
        vel = 30 * s**2 * (1 - s) ** 2 / T
        acc = 60 * s * (1 - s) * (1 - 2 * s) / T**2
        e = c.apply(data, q0 + pos * dq, vel * dq, acc * dq)
        hold.hold(data, q_left)
        worst = max(worst, float(np.abs(e).max()))
        mujoco.mj_step(model, data)
    assert data.ncon == 0 or min(data.contact.dist) >= 0  # free space indeed
    return math.degrees(worst)


def test_damping_feedforward_removes_most_of_the_tracking_lag() -> None:
    # Without the feed-forward the joints' viscous damping (0.3-2 N m s/rad) lags every
    # movement in proportion to its speed: measured 0.13 deg here against 0.01 deg with it
    # (the rest is the one-step delay of the bias and inertia terms).
    with_ff = _track_max_error_deg(PDGains(damping_ff=True))
    without = _track_max_error_deg(PDGains())
    assert with_ff < 0.03
    assert without > 4.0 * with_ff


def test_recording_keeps_every_row_through_growth() -> None:
    model, data, arms = _home()
    rec = Recording(palm_sites=(arms[0].palm_site, arms[1].palm_site), capacity=3)
    qvel = []
    for k in range(8):
        data.ctrl[arms[0].arm_act] = data.qfrc_bias[arms[0].dof] + 5.0 * k
        mujoco.mj_step(model, data)
        rec.add(data, 0.01 * k)
        qvel.append(data.qvel.copy())
    out = rec.arrays()
    assert len(rec.qvel) == 8 and out["qpos"].shape == (8, model.nq)
    np.testing.assert_array_equal(out["qvel"], np.array(qvel))
    np.testing.assert_allclose(out["tracking_error"], 0.01 * np.arange(8))
    np.testing.assert_allclose(out["time"], model.opt.timestep * np.arange(1, 9))
    np.testing.assert_array_equal(out["palm"][-1], data.site_xpos[[arms[0].palm_site,
                                                                  arms[1].palm_site]])
    with pytest.raises(IndexError):
        _ = rec.qvel[8]


def _servo_scene():
    from aros_sim.control import arm_servos

    spec = aros_model.load_scene_spec()
    arm_servos(spec, [j for s in names.SIDES for j in names.arm_joints(s)],
               PDGains(damping_ff=True))
    model = spec.compile()
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    return model, data, [aros_model.ArmIndex.build(model, s) for s in names.SIDES]


def test_servo_targets_track_like_the_python_controller() -> None:
    # The same swing under Python's torque PD and under MuJoCo's servos fed by a phase's
    # precomputed targets: tracking within 0.005 deg of each other (the feed-forward is
    # sampled every 25 steps and takes gravity at the reference), and the two runs' arms
    # within 0.05 deg after 1 s (two controllers with 0.01 deg of tracking error each).
    from aros_sim.bench import swing_reference
    from aros_sim.control import ServoTargets

    gains = PDGains(damping_ff=True)
    steps = 500
    runs = []
    for servo in (False, True):
        model, data, arms = _servo_scene() if servo else _home()
        qadr = np.concatenate([a.qpos for a in arms])
        q, qd, qdd = swing_reference(data.qpos[qadr].copy(),
                                     np.arange(1, steps + 1) * model.opt.timestep)
        err = []
        if servo:
            act = np.concatenate([a.arm_act for a in arms])
            targets = ServoTargets(model, arms, gains).targets(data, q, qd, qdd)
            assert targets.shape == q.shape
        else:
            ctrl = ArmController(model, arms, gains)
        for i in range(steps):
            err.append(np.abs(q[i] - data.qpos[qadr]).max())
            if servo:
                data.ctrl[act] = targets[i]
            else:
                ctrl.apply(data, q[i], qd[i], qdd[i])
            mujoco.mj_step(model, data)
        runs.append((math.degrees(max(err)), data.qpos[qadr].copy()))
    (err_py, q_py), (err_servo, q_servo) = runs
    assert err_py < 0.05 and abs(err_servo - err_py) < 0.005, (err_py, err_servo)
    assert np.degrees(np.abs(q_py - q_servo).max()) < 0.05


def test_servo_targets_of_a_hold_keep_the_arms_still() -> None:
    from aros_sim.control import ServoTargets

    model, data, arms = _servo_scene()
    qadr = np.concatenate([a.qpos for a in arms])
    act = np.concatenate([a.arm_act for a in arms])
    q0 = data.qpos[qadr].copy()
    targets = ServoTargets(model, arms).targets(data, np.tile(q0, (250, 1)))
    assert np.ptp(targets, axis=0).max() == 0.0  # one feed-forward for a hold
    for row in targets:
        data.ctrl[act] = row
        mujoco.mj_step(model, data)
    # gravity held by the feed-forward alone: no drift beyond 0.001 deg in 0.5 s
    assert np.degrees(np.abs(data.qpos[qadr] - q0).max()) < 1e-3


def test_servo_targets_need_servos() -> None:
    from aros_sim.control import ServoTargets
    from aros_sim.errors import ModelError

    model, _, arms = _home()
    with pytest.raises(ModelError, match="arm_servos"):
        ServoTargets(model, arms)
