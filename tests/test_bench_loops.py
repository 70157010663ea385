"""``aros bench``'s loops against bare ``mj_step``: the bare replay runs the same states."""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout

from aros_sim import bench
from aros_sim import model as aros_model
from aros_sim.control import ArmController, PDGains


def test_bare_replay_reaches_the_loops_states() -> None:
    # The bare time is only comparable if the open-loop replay of the loop's controls runs
    # through the same states: after 0.2 s of swinging, the same joint angles to 1e-9 rad
    # (the same arithmetic; a replay off by one step would be ~1e-3 rad away).
    model = aros_model.load_scene()
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    arms = [aros_model.ArmIndex.build(model, s) for s in ("right", "left")]
    ctrl = ArmController(model, arms, PDGains(damping_ff=True))
    steps = 100
    q, qd, qdd = bench.swing_reference(np.concatenate([data.qpos[a.qpos] for a in arms]),
                                       np.arange(steps) * model.opt.timestep)
    start = bench.full_state(model, data)
    controls = np.zeros((steps, model.nu))
    for i in range(steps):
        ctrl.apply(data, q[i], qd[i], qdd[i])
        mujoco.mj_step(model, data)
        controls[i] = data.ctrl
    state, _ = rollout.rollout(model, mujoco.MjData(model), start, controls[None])
    replay = mujoco.MjData(model)
    mujoco.mj_setState(model, replay, state[0, -1], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    moved = np.abs(data.qpos - start[1:1 + model.nq]).max()
    assert moved > 1e-3  # the arms did swing
    np.testing.assert_allclose(replay.qpos, data.qpos, atol=1e-9)


def test_physics_loop_reports_the_ratio_to_bare() -> None:
    out = bench.physics_loop(0.1, rounds=1)
    assert out["loop_cpu_s"] > 0 and out["bare_cpu_s"] > 0
    assert np.isclose(out["vs_bare"], out["bare_cpu_s"] / out["loop_cpu_s"])
