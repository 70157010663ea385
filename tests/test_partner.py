"""The partner's fetch of a piece from the table: the weld that takes it where it is, and the
path check that refuses to sweep it through the scene (a planted obstacle)."""

from __future__ import annotations

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.partner import CLEARANCE_M, plan_fetch, ready_pose, weld_relpose
from aros_sim.scenario import parse_scenario
from aros_sim.world import compile_world, partner_weld

SCENE = {
    "objects": [{"name": "red_column", "kind": "column", "pos": [-0.855, 0.645, 0.950],
                 "euler_deg": [90, 0, 0]}],
    "movements": [{"type": "request", "arm": "left", "object": "red_column"}],
}
UPRIGHT = np.eye(3)


def _world(extra: dict | None = None):
    scenario = parse_scenario({**SCENE, **(extra or {})}, "fetch")
    _, model = compile_world(scenario)
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    mujoco.mj_forward(model, data)
    return scenario, model, data


def _skip(model: mujoco.MjModel) -> set[int]:
    return {*aros_model.robot_body_ids(model).tolist(),
            *(b for b in range(model.nbody) if model.body(b).name.startswith("human"))}


def test_a_requested_piece_gets_a_weld_that_takes_it_where_it_is() -> None:
    """The request names the column: the world has its weld, off; switched on with the pose
    the piece has in the hand then, it holds the piece there (no jump)."""
    scenario, model, data = _world()
    weld = model.equality(partner_weld(scenario.object("red_column"))).id
    assert data.eq_active[weld] == 0
    hand, obj = model.body(names.HUMAN_HAND).id, model.body("red_column").id
    mocap = model.body_mocapid[hand]
    data.mocap_pos[mocap] = data.xpos[obj] + [-0.09, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    model.eq_data[weld, :11] = weld_relpose(data, hand, obj)
    data.eq_active[weld] = 1
    start = data.xpos[obj].copy()
    for _ in range(100):
        data.mocap_pos[mocap] += [0.0, 0.0, 0.001]  # the hand lifts it by 10 cm
        mujoco.mj_step(model, data)
    for _ in range(100):  # the weld's compliance (solref 0.01 s) catches up
        mujoco.mj_step(model, data)
    lifted = data.xpos[obj] - start
    # within 3 mm of the hand's 10 cm: the weld held the pose it took (a weld left at the
    # compile-time pose would have pulled the piece 0.4 m to the hand's start)
    assert abs(lifted[2] - 0.10) < 0.003 and np.linalg.norm(lifted[:2]) < 0.003, lifted


def test_the_fetch_refuses_a_path_through_an_obstacle() -> None:
    """Planted: a crate above the column, where the partner would lift it. Without the crate
    the fetch is planned (its path clear); with it, refused with the clearance named."""
    _, model, data = _world()
    hand, obj = model.body(names.HUMAN_HAND).id, model.body("red_column").id
    ready = ready_pose(-0.25, UPRIGHT)
    fetch = plan_fetch(model, data, hand, obj, ready, _skip(model))
    assert not isinstance(fetch, str), fetch
    np.testing.assert_allclose(fetch.ready[0], ready[0])
    assert len(fetch.reach[0]) == round(1.2 / model.opt.timestep)
    crate = {"obstacles": [{"name": "crate", "kind": "box", "pos": [-0.87, 0.50, 1.12],
                            "size": [0.2, 0.3, 0.04]}]}
    _, model, data = _world(crate)
    why = plan_fetch(model, data, hand, obj, ready, _skip(model))
    assert isinstance(why, str) and "red_column" in why, why
    gap = float(why.split(" mm from")[0].split()[-1]) / 1000
    assert gap < CLEARANCE_M + 5e-5  # (the message rounds to 0.1 mm)


def test_the_partner_can_put_a_fetched_piece_back() -> None:
    """A piece the partner holds at its ready pose goes back where it was fetched from: the
    route ends with the piece there (the hand keeps its hold offset), clear of the scene."""
    from aros_sim.partner import plan_put_back

    _, model, data = _world()
    hand, obj = model.body(names.HUMAN_HAND).id, model.body("red_column").id
    origin = (data.xpos[obj].copy(), data.xmat[obj].reshape(3, 3).copy())
    ready = ready_pose(-0.25, UPRIGHT)
    adr = model.jnt_qposadr[model.body_jntadr[obj]]
    data.qpos[adr:adr + 3] = ready[0]
    data.qpos[adr + 3:adr + 7] = (1.0, 0.0, 0.0, 0.0)
    mocap = model.body_mocapid[hand]
    data.mocap_pos[mocap] = ready[0] + [-0.09, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    path = plan_put_back(model, data, hand, obj, origin, ready[0], _skip(model))
    assert not isinstance(path, str), path
    np.testing.assert_allclose(path[0][-1] - [-0.09, 0.0, 0.0], origin[0], atol=1e-9)
    np.testing.assert_allclose(path[0][0], data.mocap_pos[mocap], atol=0.01)


def _carry_deviation(model, data, fetch, lead_steps: int) -> tuple[float, np.ndarray]:
    """Run the fetch's carry in physics (the partner's hand commanded ``lead_steps`` ahead):
    the largest distance between the piece and where the hand's planned pose puts it [m],
    and the piece's rotation at the end."""
    from aros_sim.partner import lead

    scenario = parse_scenario(SCENE, "fetch")
    weld = model.equality(partner_weld(scenario.object("red_column"))).id
    hand, obj = model.body(names.HUMAN_HAND).id, model.body("red_column").id
    mocap = model.body_mocapid[hand]
    data.mocap_pos[mocap], data.mocap_quat[mocap] = fetch.reach[0][-1], fetch.reach[1][-1]
    mujoco.mj_forward(model, data)
    model.eq_data[weld, :11] = weld_relpose(data, hand, obj)
    data.eq_active[weld] = 1
    rel_pos = model.eq_data[weld, 3:6].copy()
    rel_rot = np.zeros(9)
    mujoco.mju_quat2Mat(rel_rot, model.eq_data[weld, 6:10])
    positions, quats = lead(fetch.carry, lead_steps)
    worst, r_hand = 0.0, np.zeros(9)
    for k in range(len(positions)):
        data.mocap_pos[mocap], data.mocap_quat[mocap] = positions[k], quats[k]
        mujoco.mj_step(model, data)
        # the step moved the piece toward the hand's pose of this step; the plan wants it at
        # the pose of the carry's row k
        mujoco.mju_quat2Mat(r_hand, fetch.carry[1][k])
        planned = fetch.carry[0][k] + r_hand.reshape(3, 3) @ rel_pos
        mujoco.mj_kinematics(model, data)
        worst = max(worst, float(np.linalg.norm(data.xpos[obj] - planned)))
    return worst, data.xmat[obj].reshape(3, 3) @ np.eye(3)


def test_the_partner_turns_the_piece_and_leads_the_weld_lag() -> None:
    """The fetch presents the lying column upright: the hand turns with it (a weld holds the
    piece rigidly), and commanded ahead by the weld's lag it keeps the piece on its planned
    path; commanded on the path itself, the piece trails it (the lag the lead removes)."""
    from aros_sim.partner import weld_lag_steps

    _, model, data = _world()
    hand, obj = model.body(names.HUMAN_HAND).id, model.body("red_column").id
    fetch = plan_fetch(model, data, hand, obj, ready_pose(-0.25, UPRIGHT), _skip(model))
    assert not isinstance(fetch, str), fetch
    scenario = parse_scenario(SCENE, "fetch")
    steps = weld_lag_steps(model, model.equality(partner_weld(
        scenario.object("red_column"))).id)
    assert steps == round(2 * 0.01 / model.opt.timestep)  # solref (0.01 s, 1): 0.02 s
    start = mujoco.MjData(model)
    mujoco.mj_copyData(start, model, data)
    led, rot = _carry_deviation(model, data, fetch, steps)
    angle = np.degrees(np.arccos(np.clip((np.trace(rot.T @ UPRIGHT) - 1) / 2, -1, 1)))
    assert angle < 1.0, angle  # upright at the ready pose, as planned
    assert led < 0.002, led
    mujoco.mj_copyData(data, model, start)
    trailed, _ = _carry_deviation(model, data, fetch, 0)
    assert trailed > 2 * led and trailed > 0.004, (trailed, led)


def test_pieces_given_above_the_table_are_at_rest_before_anything_is_planned() -> None:
    """The reference layout gives the columns' centres a few millimetres above where they
    rest: the executor lets them drop before the first plan (a fetch planned for the piece
    in mid-air would carry it that much off its path); the clock then starts at 0."""
    from aros_sim.execute import Executor

    raised = {**SCENE, "objects": [{**SCENE["objects"][0], "pos": [-0.855, 0.645, 0.962]}]}
    ex = Executor(parse_scenario(raised, "raised"))
    obj = ex.model.body("red_column").id
    assert 0.0 < ex.settle_s < 1.0
    assert ex.data.time == 0.0
    assert abs(ex.data.xpos[obj][2] - 0.9448) < 0.001, ex.data.xpos[obj]
    assert np.abs(ex.data.qvel).max() < 0.01
    for side in ("right", "left"):  # the arms held home meanwhile
        np.testing.assert_allclose(ex.data.qpos[ex.arms[side].qpos], ex.home[side], atol=1e-4)
