"""The hand holds objects by friction alone (the model issue), and a weak grip does not."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aros_sim import model as aros_model
from aros_sim.control import ArmController
from aros_sim.objects import add_object, shape_for
from aros_sim.scenario import Settings

GRASP_AT = np.array([-0.38, 0.55, 1.0])  # object centre, in free space right of the base
SQUEEZE = np.radians(Settings().squeeze_deg)  # the scenarios' default grip squeeze [rad]


def _world(kind: str, mass: float):
    spec = aros_model.load_scene_spec()
    for name in ("wheel1", "wheel2", "nut1", "nut2", "blue_column", "red_column",
                 "green_column", "magenta_column"):
        spec.delete(spec.body(name))
    for geom in list(spec.geoms):
        if "_chock" in geom.name:
            spec.delete(geom)
    size = (0.06, 0.06, 0.08) if kind == "box" else None
    add_object(spec, shape_for(kind, size=size, mass=mass), "obj", GRASP_AT)
    top = GRASP_AT[2] - 0.04
    pillar = spec.worldbody.add_body(name="pillar", pos=[*GRASP_AT[:2], 0.5 * (0.9 + top)])
    pillar.add_geom(name="pillar", type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=[0.02, 0.02, 0.5 * (top - 0.9) - 5e-4])
    model = spec.compile()
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    return model, data


def _palm_down_ik(model, data, arm, target) -> np.ndarray:
    """Damped least squares: palm at ``target``, z down, y along world x."""
    q = data.qpos.copy()
    z_t, y_t = np.array([0, 0, -1.0]), np.array([1.0, 0, 0])
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(2000):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rot = data.site_xmat[arm.palm_site].reshape(3, 3)
        err = np.concatenate([target - data.site_xpos[arm.palm_site],
                              0.5 * (np.cross(rot[:, 2], z_t) + np.cross(rot[:, 1], y_t))])
        if np.linalg.norm(err) < 1e-10:
            break
        mujoco.mj_jacSite(model, data, jp, jr, arm.palm_site)
        jac = np.vstack([jp, jr])[:, arm.dof]
        step = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(6), err)
        q[arm.qpos] = np.clip(q[arm.qpos] + 0.3 * step, arm.lower, arm.upper)
    assert np.linalg.norm(err) < 1e-8
    return q[arm.qpos].copy()


def _grasp_and_swing(kind: str, mass: float, squeeze: float = SQUEEZE,
                     standoff: float = 0.09) -> tuple[float, int]:
    """Close on the object, take its support away, swing the arm: drift [m], contacts."""
    model, data = _world(kind, mass)
    right = aros_model.ArmIndex.build(model, "right")
    left = aros_model.ArmIndex.build(model, "left")
    q_arm = _palm_down_ik(model, data, right, GRASP_AT + [0, 0, standoff])
    data.qpos[:] = model.key("home").qpos
    data.qpos[right.qpos] = q_arm
    data.qpos[right.hand_qpos[[2, 4, 6]]] = 0.3
    data.qpos[right.hand_qpos[[3, 5, 7]]] = 0.3 / 3 + 0.87
    data.ctrl[right.hand_act] = (0, 0.3, 0.3, 0.3)
    mujoco.mj_forward(model, data)
    arms = [(ArmController(model, right), q_arm), (ArmController(model, left),
                                                    data.qpos[left.qpos].copy())]
    obj = model.body("obj").id
    hand_geoms = {g for g in range(model.ngeom)
                  if model.geom_bodyid[g] in set(right.hand_bodies.tolist())}

    def step(n: int, fingers=None, bend: float = 0.0) -> None:
        for _ in range(n):
            for c, q in arms:
                ref = q.copy()
                if c.arm is right:
                    ref[3] += bend
                c.hold(data, ref)
            if fingers is not None:
                data.ctrl[right.hand_act[1:]] = fingers
                data.ctrl[right.hand_act[0]] = 0.0
            mujoco.mj_step(model, data)

    step(200)
    close = 1.5  # [rad], past the contact angle of both objects
    for k in range(250):
        step(1, 0.3 + (close - 0.3) * min(1.0, (k + 1) / 200))
    # Where the object stopped the fingers, plus the executor's squeeze law: finger 3,
    # which opposes fingers 1 and 2 together, twice theirs. A negative squeeze opens the
    # grip short of the contact angles.
    stopped = data.qpos[right.hand_qpos[[2, 4, 6]]].copy()
    step(150, stopped + squeeze * (np.array([1.0, 1.0, 2.0]) if squeeze > 0 else 1.0))
    pillar = model.geom("pillar").id
    model.geom_contype[pillar] = model.geom_conaffinity[pillar] = 0
    data.xfrc_applied[obj, 2] = 1e-9  # wake the resting object

    def rel() -> np.ndarray:
        rot = data.site_xmat[right.palm_site].reshape(3, 3)
        return rot.T @ (data.xpos[obj] - data.site_xpos[right.palm_site])

    start = rel()
    for k in range(750):  # raise the forearm by 0.3 rad in 1.5 s, then hold 1 s
        step(1, bend=0.3 * min(1.0, k / 700))
    step(500, bend=0.3)
    touching = {int(g) for c in data.contact[: data.ncon] for g, o in
                ((c.geom1, c.geom2), (c.geom2, c.geom1))
                if g in hand_geoms and model.geom_bodyid[o] == obj}
    return float(np.linalg.norm(rel() - start)), len(touching)


@pytest.mark.parametrize(("kind", "mass"), [("box", 0.3), ("wheel", 0.2)])
def test_closed_hand_holds_an_object_by_friction(kind: str, mass: float) -> None:
    drift, contacts = _grasp_and_swing(kind, mass)
    assert contacts >= 3
    assert drift < 0.005


def test_a_slack_grip_lets_the_object_slip() -> None:
    """The hold test can fail: fingers commanded short of the contact angle let the object
    slip out of a fingertip grip (the firm grip at the same palm height holds)."""
    firm, _ = _grasp_and_swing("box", 0.3, standoff=0.12)
    slack, contacts = _grasp_and_swing("box", 0.3, squeeze=-0.3, standoff=0.12)
    assert firm < 0.005
    assert slack > 0.02 and contacts < 3
