"""Test models for the planner: an ARoS-like scene built from the reference DH table, and a
generic, irregular arm. Also checks these models against the reference's check values.

The ARoS-like scene follows the model-name contract (issue 2) so that the planner tests run
before (and independently of) ``assets/scene.xml``.
"""

import math
from pathlib import Path

import mujoco
import numpy as np

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "assets" / "scene.xml"

DH_ALPHA = [90, 90, -90, 90, -90, 90, -90]
DH_D = [0.340, 0.0, 0.390, 0.0, 0.374, 0.0, 0.280]
LIMITS = {
    "right": [(-150, 90), (-95, 45), (-90, 140), (-165, 10), (-165, 165), (-120, 120),
              (-90, 165)],
    "left": [(-90, 150), (-95, 45), (-140, 90), (-165, 10), (-165, 165), (-120, 120),
             (90, 330)],
}
PARK = {
    "right": [-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97],
    "left": [137.5, -77.94, -106.59, -95.42, 43.28, -64, 132.03],
}
HAND = {"Aw": 0.025, "A1": 0.050, "A2": 0.070, "A3": 0.050, "D3": 0.0095, "phi2": 0.04,
        "phi3": 0.87}
LINK_RADIUS = [0.06, 0.06, 0.055, 0.05, 0.045, 0.045, 0.04]


def _v(x):
    return " ".join(f"{float(c):.10g}" for c in x)


def _finger(side, k, pos, yaw, spread_axis):
    h = HAND
    spread = ""
    if spread_axis is not None:
        spread = (f'<joint name="{side}_f{k}_spread" axis="0 0 {spread_axis}" '
                  f'range="0 3.1416"/>')
    q2 = [math.cos(-h["phi2"] / 2), 0, math.sin(-h["phi2"] / 2), 0]
    return f"""
      <body name="{side}_f{k}_base" pos="{_v(pos)}" euler="0 0 {yaw}">
        {spread}
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
        <body name="{side}_f{k}_proximal" pos="{h['A1']} 0 0" quat="{_v(q2)}">
          <joint name="{side}_f{k}_prox" axis="0 -1 0" range="0 2.4435"/>
          <geom class="collision" type="capsule" fromto="0.01 0 0 {h['A2'] - 0.01} 0 0"
                size="0.009"/>
          <body name="{side}_f{k}_distal" pos="{h['A2']} 0 0">
            <joint name="{side}_f{k}_dist" axis="0 -1 0" range="0.7854 2.3562"/>
            <geom class="collision" type="capsule" fromto="0.008 0 0 {h['A3'] - 0.004} 0 0"
                  size="0.008"/>
            <site name="{side}_f{k}_tip" pos="{h['A3']} 0 {h['D3']}" size="0.003"/>
          </body>
        </body>
      </body>"""


def _arm(side, ypos, quat):
    lim = LIMITS[side]
    xml = f'<body name="{side}_arm_base" pos="0 {ypos} 1.5" quat="{_v(quat)}">'
    closes = 1
    for i in range(7):
        a = math.radians(DH_ALPHA[i])
        pos = [0, -DH_D[i] * math.sin(a), DH_D[i] * math.cos(a)]
        q = [math.cos(a / 2), math.sin(a / 2), 0, 0]
        lo, hi = (math.radians(v) for v in lim[i])
        nxt = DH_D[i + 1] if i < 6 else 0.0
        geom = ""
        if i in (1, 3, 5):  # upper arm, forearm, wrist: towards the next frame (+y here)
            geom = (f'<geom class="collision" type="capsule" fromto="0 0 0 0 {nxt} 0" '
                    f'size="{LINK_RADIUS[i]}"/>')
        xml += f"""
    <body name="{side}_link{i + 1}" pos="{_v(pos)}" quat="{_v(q)}">
      <joint name="{side}_j{i + 1}" range="{lo} {hi}"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      {geom}"""
        closes += 1
        if i in (0, 2, 4, 6):
            site = {0: "shoulder", 2: "elbow", 4: "wrist", 6: "palm"}[i]
            xml += f'<site name="{side}_{site}" size="0.01"/>'
    aw = HAND["Aw"]
    xml += f"""
    <body name="{side}_hand">
      <geom class="collision" type="cylinder" pos="0 0 -0.03" size="0.045 0.03"/>
      {_finger(side, 1, [-aw, 0, 0], -1.5707963268, 1)}
      {_finger(side, 2, [aw, 0, 0], -1.5707963268, -1)}
      {_finger(side, 3, [0, 0, 0], 1.5707963268, None)}
    </body>"""
    return xml + "</body>" * closes


def _equalities(side):
    eq = f'<joint joint1="{side}_f2_spread" joint2="{side}_f1_spread" polycoef="0 1 0 0 0"/>'
    for k in (1, 2, 3):
        eq += (f'<joint joint1="{side}_f{k}_dist" joint2="{side}_f{k}_prox" '
               f'polycoef="{HAND["phi3"]} {1 / 3} 0 0 0"/>')
    return eq


def _obj(name, pos, geom, euler="0 0 0"):
    return (f'<body name="{name}" pos="{_v(pos)}" euler="{euler}"><freejoint/>'
            f'<geom class="collision" {geom} mass="0.1"/></body>')


def aros_like_xml(with_objects: bool = True) -> str:
    """An ARoS-like scene: torso, two DH arms with hands, table, base, the task objects."""
    objects = ""
    if with_objects:
        cyl = 'type="cylinder" size="0.07 0.02"'
        nut = 'type="cylinder" size="0.05 0.02"'
        col = 'type="cylinder" size="0.045 0.17"'
        objects = "".join([
            _obj("wheel1", [-0.505, -0.495, 0.920], cyl),
            _obj("wheel2", [-0.905, 0.105, 0.920], cyl),
            _obj("nut1", [-0.650, 0.555, 0.920], nut),
            _obj("nut2", [-0.775, -0.170, 0.920], nut),
            _obj("red_column", [-0.855, 0.645, 0.950], col, "1.5708 0 0"),
            _obj("blue_column", [-0.430, 0.670, 0.976], col, "1.5708 0 0"),
        ])
    slots = "".join(
        f'<site name="{n}" pos="{x - (-0.55)} {y - 0.025} 0.015" euler="0 0 0.8046"/>'
        for n, x, y in [("wheel1_slot", -0.726, 0.195), ("nut1_slot", -0.777, 0.244),
                        ("wheel2_slot", -0.370, -0.149), ("nut2_slot", -0.329, -0.188)])
    return f"""
<mujoco model="aros_like">
  <compiler angle="radian"/>
  <default>
    <joint axis="0 0 1" damping="1" armature="0.1"/>
    <default class="collision"><geom group="3" contype="1" conaffinity="1"/></default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="3 3 0.1"/>
    <body name="torso" pos="0 0 1.203">
      <geom name="torso_geom" class="collision" type="box" size="0.078 0.253 0.375"/>
    </body>
    {_arm("right", 0.05, [0, 0, 0, 1])}
    {_arm("left", -0.05, [0, 0, 1, 0])}
    <body name="table" pos="-0.700 -0.025 0.850">
      <geom name="table_top" class="collision" type="box" size="0.35 1.0 0.05"/>
    </body>
    <body name="base" pos="-0.55 0.025 1.0">
      <geom name="base_pedestal" class="collision" type="box" size="0.1 0.05 0.1"/>
      <body name="base_plate" pos="0 0 0.113">
        <geom name="base_plate_geom" class="collision" type="box" size="0.25 0.25 0.015"/>
        {slots}
      </body>
    </body>
    {objects}
  </worldbody>
  <equality>{_equalities("right")}{_equalities("left")}</equality>
</mujoco>"""


def aros_like_model(with_objects: bool = True) -> mujoco.MjModel:
    """The compiled :func:`aros_like_xml`, with its DH base rotations."""
    return mujoco.MjModel.from_xml_string(aros_like_xml(with_objects))


def irregular_arm_model() -> mujoco.MjModel:
    """A 6-joint arm with odd body quaternions, joint offsets, refs, a slide and a branch."""
    return mujoco.MjModel.from_xml_string("""
<mujoco>
  <worldbody>
    <body name="mount" pos="0.1 -0.2 0.3" quat="0.9 0.1 -0.3 0.2"><geom size="0.01"/>
      <body name="l1" pos="0.05 0.02 0.1" quat="0.7 0.7 0.1 0"><geom size="0.01"/>
        <joint name="a1" axis="0.3 0.4 0.8" pos="0.01 0 0.02" ref="0.3"/>
        <body name="l2" pos="0 0.2 0.05" quat="0.5 0.1 0.8 -0.2"><geom size="0.01"/>
          <joint name="a2" axis="1 0 0" pos="0 0.03 0"/>
          <joint name="a3" axis="0 1 1"/>
          <body name="l3" pos="0.25 0 0"><geom size="0.01"/>
            <joint name="s4" type="slide" axis="1 1 0" ref="0.05"/>
            <body name="l4" pos="0.1 0.02 -0.03" quat="0.2 0.9 0.3 0.1"><geom size="0.01"/>
              <joint name="a5" axis="0 0 1" pos="0.02 0.01 0"/>
              <site name="tool" pos="0.05 0.01 0.12" quat="0.3 0.1 0.9 0.2"/>
              <body name="branch" pos="0 0.04 0.05"><geom size="0.01"/>
                <joint name="a6" axis="0 1 0"/>
                <joint name="undriven" axis="1 0 0"/>
                <site name="branch_tip" pos="0.03 0 0.04"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>""")


def test_aros_like_model_matches_reference_check_values():
    model = aros_like_model()
    data = mujoco.MjData(model)
    for k, v in enumerate(PARK["right"]):
        data.qpos[model.joint(f"right_j{k + 1}").qposadr[0]] = math.radians(v)
    mujoco.mj_kinematics(model, data)
    want = {"shoulder": (0, 0.39, 1.5), "elbow": (0.2812, 0.4715, 1.2423),
            "wrist": (-0.0017, 0.5681, 1.0176), "palm": (-0.2219, 0.3951, 1.0162)}
    for site, pos in want.items():
        # The reference prints 4 decimals: 1e-4 plus rounding of the park angles.
        np.testing.assert_allclose(data.site(f"right_{site}").xpos, pos, atol=3e-4)


def test_models_compile():
    assert irregular_arm_model().njnt == 7
    assert aros_like_model().nbody > 30
