"""Collision verdicts from MuJoCo contacts: what counts, what is allowed, what is reported."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim.control import ArmController
from aros_sim.scenario import default_scenario
from aros_sim.verdicts import ContactMonitor
from aros_sim.world import compile_world


def _drive_right_arm(model, data, monitor, q_target, steps=1500) -> None:
    right = aros_model.ArmIndex.build(model, "right")
    left = aros_model.ArmIndex.build(model, "left")
    cr, cl = ArmController(model, right), ArmController(model, left)
    q0, ql = data.qpos[right.qpos].copy(), data.qpos[left.qpos].copy()
    for k in range(steps):
        s = min(1.0, k / (0.8 * steps))
        cr.hold(data, q0 + (q_target - q0) * s * s * (3 - 2 * s))
        cl.hold(data, ql)
        mujoco.mj_step(model, data)
        monitor.check(data)


def _world():
    """The toy-vehicle world without the partner's wheel (it hangs where the arm waves)."""
    s = default_scenario()
    s = replace(s, objects=tuple(o for o in s.objects if not o.held_by_human))
    _, model = compile_world(s)
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    return model, data


def test_arm_pushed_into_the_table_is_a_collision() -> None:
    model, data = _world()
    monitor = ContactMonitor(model)
    monitor.begin("dive")
    q = data.qpos[aros_model.ArmIndex.build(model, "right").qpos].copy()
    q[0] += 0.9  # forward and down: the palm ends 12 cm under the table top
    q[3] += 1.2
    _drive_right_arm(model, data, monitor, q)
    assert monitor.events, "driving the hand through the table must be reported"
    pairs = {frozenset((e.geom1, e.geom2)) for e in monitor.events}
    assert any("table_top" in p for p in pairs)
    e = monitor.events[0]
    assert e.movement == "dive" and e.depth_m > 0 and e.time > 0


def test_free_motion_and_allowed_hand_contacts_are_not_collisions() -> None:
    model, data = _world()
    monitor = ContactMonitor(model)
    monitor.begin("wave")
    q = data.qpos[aros_model.ArmIndex.build(model, "right").qpos].copy()
    q += np.radians([30, 0, 0, -40, 30, 30, -20])  # up and away from everything
    _drive_right_arm(model, data, monitor, q)
    assert monitor.events == []
    # Contacts between the hand and an object it is allowed to touch are not collisions.
    obj = model.body("wheel2").id  # any object on the table
    monitor.allow(obj, 0)
    hand_geom = model.geom("right_f1_pad").id
    assert monitor._robot_contact_ok(hand_geom, model.body_geomadr[obj])
    arm_geom = model.geom("right_forearm").id
    assert not monitor._robot_contact_ok(arm_geom, model.body_geomadr[obj])


def test_a_contact_set_found_clear_is_judged_again_when_the_rules_change() -> None:
    # The fingertips close on a wheel they may touch: clear, step after step (the same
    # contacts are taken as clear at once). Forbid the wheel and the very same contacts are
    # collisions; allow it again and they are clear again.
    model, data = _world()
    monitor = ContactMonitor(model)
    monitor.begin("grip")
    obj = model.body("wheel2").id
    monitor.allow(obj, 0)
    pad = model.geom("right_f1_pad").id
    # the wheel's first geom centred on a fingertip pad: contacts pressing on the hand
    hand_pos = data.geom_xpos[pad].copy()
    adr = model.jnt_qposadr[model.body_jntadr[obj]]
    mujoco.mj_forward(model, data)
    wheel_geom = model.body_geomadr[obj]
    data.qpos[adr:adr + 3] += hand_pos - data.geom_xpos[wheel_geom]
    mujoco.mj_forward(model, data)
    robot = set(aros_model.robot_body_ids(model).tolist())
    touching = [c for c in data.contact[: data.ncon] if c.dist < 0 and obj in
                {int(model.geom_bodyid[g]) for g in c.geom}
                and robot & {int(model.geom_bodyid[g]) for g in c.geom}]
    assert touching, "the wheel must press on the hand for this test"
    assert monitor.check(data) == 0 and monitor.check(data) == 0
    monitor.forbid(obj)
    assert monitor.check(data) > 0 and monitor.events
    monitor.allow(obj, 0)
    before = len(monitor.events)
    assert monitor.check(data) == 0 and monitor.check(data) == 0
    assert len(monitor.events) == before


def test_a_clear_contact_set_whose_near_contact_starts_to_penetrate_is_judged_again() -> None:
    # A carried nut held flat 4 mm over the table, whose top has a 10 mm contact margin:
    # contacts that do not penetrate, clear. Lowered 8 mm, the very same geom pairs
    # penetrate: the set of pairs is unchanged, and still it is a collision.
    model, data = _world()
    table = model.geom("table_top").id
    model.geom_margin[table] = model.body_margin[model.geom_bodyid[table]] = 0.01
    nut = model.body("nut2").id
    geoms = set(range(model.body_geomadr[nut], model.body_geomadr[nut] + model.body_geomnum[nut]))
    monitor = ContactMonitor(model)
    monitor.begin("carry")
    monitor.carry(nut, set())
    adr = model.jnt_qposadr[model.body_jntadr[nut]]
    mujoco.mj_forward(model, data)
    # lying flat on the table top (as the scene puts it), moved to a corner with nothing there
    rest = data.qpos[adr:adr + 7].copy()
    rest[:2] = data.geom_xpos[table, :2] - 0.7 * model.geom_size[table, :2]

    def place(gap: float) -> list[tuple[int, int, float]]:
        data.qpos[adr:adr + 7] = rest + [0, 0, gap, 0, 0, 0, 0]
        mujoco.mj_forward(model, data)
        return [(int(c.geom[0]), int(c.geom[1]), float(c.dist))
                for c in data.contact[: data.ncon] if geoms & {int(g) for g in c.geom}]

    near = place(0.004)
    assert near and all(table in (a, b) and d > 0 for a, b, d in near)
    assert monitor.check(data) == 0 and monitor.check(data) == 0
    pairs = data.contact.geom[: data.ncon].tobytes()
    pressed = place(-0.004)
    assert pressed and all(d < 0 for *_, d in pressed)
    assert data.contact.geom[: data.ncon].tobytes() == pairs, "the same geom pairs"
    assert monitor.check(data) > 0
    assert {e.geom1 for e in monitor.events} | {e.geom2 for e in monitor.events} >= {
        "table_top"}
