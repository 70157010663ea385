"""Write the two non-ARoS test arms, ``tests/assets/panda_like.xml`` and ``iiwa_like.xml``.

Both are built from published kinematics (modified Denavit-Hartenberg tables) and joint
limits, in the style of MuJoCo Menagerie models: one body per DH frame with its quaternion,
capsule collision primitives, position actuators with force limits, ``gravcomp`` on the
links, a ``home`` keyframe.

- Franka-Panda-like (7 DOF, Franka's published MDH table and joint limits) with a
  parallel-jaw gripper: two slide fingers, 0-0.04 m each, each with a position actuator.
- KUKA-iiwa-14-like (7 DOF, link offsets 0.36 / 0.42 / 0.40 / 0.126 m, limits +-170 /
  +-120 / +-170 / +-120 / +-170 / +-120 / +-175 deg), no hand; a palm site on the flange.

Masses, gains and radii are plausible values chosen here, not vendor data. Self-collision
is off (robot geoms have ``conaffinity="0"``): the planner, like the paper's, avoids the
scene, not the arm itself.

Run: ``python scripts/build_test_arms.py`` (rewrites the two files).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "tests" / "assets"


@dataclass(frozen=True)
class Link:
    """One MDH row and the link's physical values."""

    alpha: float  # alpha(i-1) [deg]
    a: float  # a(i-1) [m]
    d: float  # d(i) [m]
    lower: float  # [deg]
    upper: float  # [deg]
    mass: float  # [kg]
    radius: float  # collision capsule radius [m]
    kp: float  # position gain [N m/rad]
    force: float  # actuator force limit [N m]


PANDA = [
    Link(0, 0, 0.333, -166.0, 166.0, 4.97, 0.075, 4500, 87),
    Link(-90, 0, 0, -101.0, 101.0, 0.65, 0.07, 4500, 87),
    Link(90, 0, 0.316, -166.0, 166.0, 3.23, 0.065, 3500, 87),
    Link(90, 0.0825, 0, -176.0, -4.0, 3.59, 0.065, 3500, 87),
    Link(-90, -0.0825, 0.384, -166.0, 166.0, 1.23, 0.06, 2000, 12),
    Link(90, 0, 0, -1.0, 215.0, 1.67, 0.055, 2000, 12),
    Link(90, 0.088, 0, -166.0, 166.0, 0.74, 0.05, 2000, 12),
]
PANDA_FLANGE = 0.107
PANDA_HOME = [0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]

IIWA = [
    Link(0, 0, 0.36, -170.0, 170.0, 4.0, 0.08, 5000, 320),
    Link(-90, 0, 0, -120.0, 120.0, 4.0, 0.08, 5000, 320),
    Link(90, 0, 0.42, -170.0, 170.0, 3.0, 0.07, 3000, 176),
    Link(90, 0, 0, -120.0, 120.0, 2.7, 0.07, 3000, 176),
    Link(-90, 0, 0.40, -170.0, 170.0, 1.7, 0.06, 1500, 110),
    Link(-90, 0, 0, -120.0, 120.0, 1.8, 0.06, 800, 40),
    Link(90, 0, 0, -175.0, 175.0, 0.3, 0.05, 800, 40),
]
IIWA_FLANGE = 0.126
IIWA_HOME = [0.0, 30.0, 0.0, -80.0, 0.0, 70.0, 0.0]


def _v(x) -> str:  # noqa: ANN001
    return " ".join(f"{float(c):.10g}" for c in x)


def _frame(alpha_deg: float, a: float, d: float) -> tuple[list[float], list[float]]:
    """Position and quaternion of DH frame i in frame i-1: RotX(alpha) TransX(a) TransZ(d)
    (the joint turns about the new z, which commutes with TransZ)."""
    al = math.radians(alpha_deg)
    return [a, -d * math.sin(al), d * math.cos(al)], [math.cos(al / 2), math.sin(al / 2), 0, 0]


def _geom(attrs: str, contact: str = "") -> str:
    """A collision primitive and its visual twin (group 2, no contacts)."""
    return (f'<geom class="collision" {attrs}{contact}/>'
            f'<geom class="visual" {attrs}/>')


def _chain(prefix: str, links: list[Link], flange: float, tool: str) -> str:
    """Nested link bodies; each carries a capsule to the next frame's origin (when apart)
    and one along its joint axis (the joint housing)."""
    xml, closes = "", 0
    for i, ln in enumerate(links):
        pos, quat = _frame(ln.alpha, ln.a, ln.d)
        nxt = links[i + 1] if i + 1 < len(links) else None
        tip, _ = _frame(nxt.alpha, nxt.a, nxt.d) if nxt else ([0, 0, flange], None)
        geoms = _geom(f'type="capsule" size="{ln.radius}" '
                      f'fromto="0 0 {-ln.radius} 0 0 {ln.radius}"')
        if math.dist(tip, (0, 0, 0)) > 1e-3:
            geoms += _geom(f'type="capsule" size="{ln.radius * 0.9:.4g}" '
                           f'fromto="0 0 0 {_v(tip)}"')
        xml += f"""
<body name="{prefix}link{i + 1}" pos="{_v(pos)}" quat="{_v(quat)}" gravcomp="1">
  <inertial pos="{_v([c / 2 for c in tip])}" mass="{ln.mass}"
            diaginertia="{ln.mass * 0.004:.4g} {ln.mass * 0.004:.4g} {ln.mass * 0.002:.4g}"/>
  <joint name="{prefix}joint{i + 1}" class="arm"
         range="{math.radians(ln.lower):.6f} {math.radians(ln.upper):.6f}"/>
  {geoms}"""
        closes += 1
    xml += f"""
<body name="{prefix}flange" pos="0 0 {flange}">{tool}</body>"""
    return xml + "</body>" * closes


def _actuators(prefix: str, links: list[Link]) -> str:
    rows = []
    for i, ln in enumerate(links):
        rows.append(f'<position name="{prefix}joint{i + 1}" joint="{prefix}joint{i + 1}" '
                    f'kp="{ln.kp}" kv="{ln.kp / 10}" '
                    f'ctrlrange="{math.radians(ln.lower):.6f} {math.radians(ln.upper):.6f}" '
                    f'forcerange="{-ln.force} {ln.force}"/>')
    return "\n    ".join(rows)


def _model(name: str, comment: str, prefix: str, links: list[Link], flange: float,
           tool: str, extra_actuators: str, home: list[float], extra_home: str) -> str:
    qpos = _v([math.radians(h) for h in home]) + extra_home
    ctrl = qpos  # the position actuators hold the home posture
    return f"""<!-- {comment} -->
<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" cone="elliptic" impratio="10"/>
  <default>
    <default class="arm">
      <joint axis="0 0 1" armature="0.1" damping="1"/>
    </default>
    <default class="collision">
      <geom group="3" contype="1" conaffinity="0"/>
    </default>
    <default class="visual">
      <geom group="2" contype="0" conaffinity="0" rgba="0.85 0.85 0.9 1"/>
    </default>
  </default>
  <worldbody>
    <body name="{prefix}base">
      {_geom('type="cylinder" size="0.09 0.05" pos="0 0 0.05"')}
      {_chain(prefix, links, flange, tool)}
    </body>
  </worldbody>
  <actuator>
    {_actuators(prefix, links)}
    {extra_actuators}
  </actuator>
  <keyframe>
    <key name="home" qpos="{qpos}" ctrl="{ctrl}"/>
  </keyframe>
</mujoco>
"""


def panda_like() -> str:
    # The hand turns -45 deg about the flange axis (as Franka's); its TCP is 0.1034 m out.
    finger = """
      <body name="{side}_finger" pos="0 0 0.0584">
        <joint name="finger_joint{k}" type="slide" axis="0 {s} 0" range="0 0.04"
               armature="0.01" damping="10"/>
        <inertial pos="0 0 0.03" mass="0.015" diaginertia="1e-5 1e-5 1e-5"/>
        {pad}
        {knuckle}
      </body>"""
    def pad(y: float) -> str:  # the finger pads: torsional friction for a pinch
        return _geom(f'type="box" size="0.011 0.006 0.022" pos="0 {y} 0.027"',
                     ' friction="1.5 0.02 0.002" condim="4"')

    def knuckle(y: float) -> str:
        return _geom(f'type="box" size="0.011 0.012 0.009" pos="0 {y} 0.006"')

    tool = f"""
    <body name="hand" quat="{_v([math.cos(-math.pi / 8), 0, 0, math.sin(-math.pi / 8)])}">
      <inertial pos="0 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
      {_geom('type="box" size="0.03 0.1 0.028" pos="0 0 0.03"')}
      <site name="tcp" pos="0 0 0.1034" size="0.005" group="4"/>
      {finger.format(side="left", k=1, s=1, pad=pad(0.006), knuckle=knuckle(0.018))}
      {finger.format(side="right", k=2, s=-1, pad=pad(-0.006), knuckle=knuckle(-0.018))}
    </body>"""
    grip = ('<position name="finger1" joint="finger_joint1" kp="1000" kv="30" '
            'ctrlrange="0 0.04" forcerange="-40 40"/>\n    '
            '<position name="finger2" joint="finger_joint2" kp="1000" kv="30" '
            'ctrlrange="0 0.04" forcerange="-40 40"/>')
    return _model("panda_like", "A Franka-Panda-like arm (written by build_test_arms.py)",
                  "", PANDA, PANDA_FLANGE, tool, grip, PANDA_HOME, " 0.04 0.04")


def iiwa_like() -> str:
    tool = '<site name="palm" pos="0 0 0.03" size="0.005" group="4"/>' + \
        _geom('type="cylinder" size="0.04 0.015" pos="0 0 0.015"')
    return _model("iiwa_like", "A KUKA-iiwa-14-like arm (written by build_test_arms.py)",
                  "", IIWA, IIWA_FLANGE, tool, "", IIWA_HOME, "")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, xml in (("panda_like.xml", panda_like()), ("iiwa_like.xml", iiwa_like())):
        (OUT / name).write_text(xml)


if __name__ == "__main__":
    main()
