"""Finger closure by Newton-Raphson against closed-form cases, and on the ARoS hand."""

import math

import mujoco
import numpy as np
import pytest
from test_planner_models import SCENE, aros_like_model

from aros_sim.robot import arm_description
from planners.closure import FingerClosure
from planners.description import ArmDescription
from planners.errors import InvalidInputError
from planners.hands import BarrettLikeHand, FingerDescription, HandCoupling
from planners.kinematics import TreeKinematics

A1, L, PHI2 = 0.05, 0.12, 0.04


def _straight_finger_hand():
    """One straight finger: proximal joint at A1 from the axis, link length L, no pad."""
    q2 = f"{math.cos(-PHI2 / 2)} 0 {math.sin(-PHI2 / 2)} 0"
    model = mujoco.MjModel.from_xml_string(f"""
<mujoco><compiler angle="radian"/><worldbody>
<body name="arm" pos="0.1 0.2 0.3" quat="0.8 0.2 0.5 0.1">
  <joint name="j1"/><geom size="0.01"/>
  <site name="base_site"/>
  <site name="palm" pos="0.01 0.02 0.03"/>
  <body name="prox" pos="{0.01 + A1} 0.02 0.03" quat="{q2}">
    <joint name="prox" axis="0 -1 0" range="0 2.4"/><geom size="0.01"/>
    <body name="dist" pos="0.07 0 0"><joint name="dist" axis="0 -1 0"/><geom size="0.01"/>
      <site name="tip" pos="{L - 0.07} 0 0"/></body>
  </body></body></worldbody></mujoco>""")
    arm = ArmDescription(
        "test", ("j1",), "palm", ("base_site", "palm"),
        BarrettLikeHand((FingerDescription("prox", "dist", "tip"),),
                        (HandCoupling("prox", "finger"), HandCoupling("dist", "finger", 0.0,
                                                                       0.0))))
    return model, arm


@pytest.mark.parametrize("r", [0.07, 0.1, 0.14])
def test_precision_closed_form(r):
    model, arm = _straight_finger_hand()
    res = FingerClosure(model, arm).solve(r, "precision")
    # rho_tip = A1 + L cos(theta + phi2) = r; Newton to 1e-10 m -> angle to ~1e-9 rad.
    assert res.converged
    assert res.angles[0] == pytest.approx(math.acos((r - A1) / L) - PHI2, abs=1e-8)
    assert res.standoff == pytest.approx(L * math.sin(res.angles[0] + PHI2), abs=1e-9)


def test_full_closed_form():
    model, arm = _straight_finger_hand()
    r, gap = 0.04, 0.005
    res = FingerClosure(model, arm).solve(r, "full", palm_clearance=gap)
    h = r + gap
    alpha = math.pi - math.asin(r / math.hypot(A1, h)) - math.atan2(h, A1)
    assert res.converged and res.standoff == pytest.approx(h)
    assert res.angles[0] == pytest.approx(alpha - PHI2, abs=1e-8)


def _models():
    out = [aros_like_model()]
    if SCENE.exists():
        out.append(mujoco.MjModel.from_xml_path(str(SCENE)))
    return out


@pytest.mark.parametrize("model", _models())
def test_aros_precision_tips_touch_object(model):
    arm = arm_description(model, "right")
    res = FingerClosure(model, arm).solve(0.07, "precision")
    assert res.converged
    kin = TreeKinematics(model, arm.driven_joints)
    a, b = arm.hand_map()
    fk = kin.function([kin.site_frame(s) for s in [arm.palm_site]
                       + [f.tip_site for f in arm.fingers]])
    for k, ang in enumerate(res.angles):
        q = np.concatenate([np.zeros(7), a @ [0.0, ang] + b])
        pos, rot = (np.array(v) for v in fk(q))
        local = rot[:, :3].T @ (pos[:, k + 1] - pos[:, 0])
        # Fingers close along the palm y axis on ARoS (fingers 1, 2 opposite finger 3).
        assert abs(local[1]) == pytest.approx(0.07, abs=1e-9)


def test_bad_inputs():
    model, arm = _straight_finger_hand()
    fc = FingerClosure(model, arm)
    with pytest.raises(InvalidInputError, match="grip 'tight'"):
        fc.solve(0.05, "tight")
    with pytest.raises(InvalidInputError):
        fc.solve(float("nan"))


def test_object_too_large_not_converged():
    model, arm = _straight_finger_hand()
    assert not FingerClosure(model, arm).solve(0.5).converged


@pytest.mark.skipif(not SCENE.exists(), reason="needs the ARoS scene")
def test_aros_full_grip_clears_the_palm_and_touches_with_the_fingers():
    """A wrapped cylinder at the closure's standoff clears the palm and the finger bases
    (which protrude past the palm site) and is touched by the closed fingers, checked with
    MuJoCo's own geom distances."""
    r = 0.045
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    arm = arm_description(model, "right")
    closure = FingerClosure(model, arm)
    assert closure.palm_protrusion > 0.01  # ARoS's knuckles stand proud of the palm pad
    res = closure.solve(r, "full")
    assert res.converged
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    a, b = arm.hand_map()
    hand = a @ [0.0, res.angles[0]] + b
    for name, value in zip(arm.hand_joints, hand, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    sid = model.site(arm.palm_site).id
    rot = data.site_xmat[sid].reshape(3, 3)
    centre = data.site_xpos[sid] + res.standoff * rot[:, 2]
    spec = mujoco.MjSpec.from_file(str(SCENE))
    quat = np.zeros(4)  # cylinder axis along the palm x axis: fingers close across it
    mujoco.mju_mat2Quat(quat, np.column_stack([rot[:, 1], rot[:, 2], rot[:, 0]]).ravel())
    spec.worldbody.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                            size=[r, 0.1, 0], pos=centre, quat=quat)
    model2 = spec.compile()
    data2 = mujoco.MjData(model2)
    data2.qpos[:] = data.qpos
    mujoco.mj_kinematics(model2, data2)
    probe = model2.geom("probe").id
    fromto = np.zeros(6)

    def gap(prefix: str) -> float:
        geoms = [g for g in range(model2.ngeom) if model2.geom(g).name.startswith(prefix)
                 and model2.geom_contype[g]]
        return min(mujoco.mj_geomDistance(model2, data2, g, probe, 0.1, fromto) for g in geoms)

    assert gap("right_palm") >= 0.004
    assert gap("right_f1_knuckle") >= -1e-6 and gap("right_f3_knuckle") >= -1e-6
    for k in (1, 2, 3):
        assert abs(gap(f"right_f{k}_")) < 0.006  # the closed finger is at the surface
