"""Write assets/aros.xml, assets/scene.xml and assets/objects/*.xml from the reference numbers.

The MJCF files are checked in; this one-off tool is how they were made, so that the
modified Denavit-Hartenberg table maps onto bodies exactly (one body per DH frame, the body
frame *being* the DH frame) and both arms and hands are mirrored without copy-paste slips.

    python scripts/build_assets.py        # rewrites the files in assets/

Reference: ../shared/aros_reference.md. Units: metres, radians, kilograms.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from aros_sim import objects as obj

ASSETS = Path(__file__).resolve().parent.parent / "assets"
DEG = math.pi / 180.0

# Modified DH (Craig): T(i-1,i) = RotX(alpha[i-1]) TransX(a[i-1]) RotZ(theta[i]) TransZ(d[i]).
DH_ALPHA = [90, 90, -90, 90, -90, 90, -90]  # alpha(i-1) [deg], i = 1..7
DH_D = [0.340, 0.0, 0.390, 0.0, 0.374, 0.0, 0.280]  # d(i) [m]

ARM_BASE = {
    "right": ((0.0, 0.05, 1.5), (0.0, 0.0, 0.0, 1.0)),  # R = diag(-1, -1, 1)
    "left": ((0.0, -0.05, 1.5), (0.0, 0.0, 1.0, 0.0)),  # R = diag(-1, 1, -1)
}
LIMITS_DEG = {
    "right": [(-150, 90), (-95, 45), (-90, 140), (-165, 10), (-165, 165), (-120, 120), (-90, 165)],
    "left": [(-90, 150), (-95, 45), (-140, 90), (-165, 10), (-165, 165), (-120, 120), (90, 330)],
}
PARK_DEG = {
    "right": [-137.5, -77.94, 106.59, -95.42, -43.28, -64, 47.97],
    "left": [137.5, -77.94, -106.59, -95.42, 43.28, -64, 132.03],
}
FINGERS_PARK_DEG = 70.0

# Plausible Amtec/Schunk module values (not published): mass [kg], torque limit [N m],
# damping [N m s/rad], armature (reflected rotor inertia) [kg m^2].
LINK_MASS = [3.6, 3.2, 2.4, 2.0, 1.6, 1.2, 1.0]
TORQUE_LIMIT = [150.0, 150.0, 100.0, 75.0, 30.0, 20.0, 15.0]
JOINT_DAMPING = [2.0, 2.0, 1.5, 1.5, 0.5, 0.5, 0.3]
JOINT_ARMATURE = [0.5, 0.5, 0.3, 0.3, 0.1, 0.1, 0.05]

# BarrettHand-like geometry (reference).
AW, A1, A2, A3, D3 = 0.025, 0.050, 0.070, 0.050, 0.0095
PHI2, PHI3 = 0.04, 0.87
FINGER_HALF_THICK = D3  # the inner pad surface lies D3 from the link's centre line
FINGER_HALF_WIDTH = 0.012
PALM_RADIUS, PALM_DEPTH = 0.045, 0.08
HAND_MASS = 0.8  # palm; each finger adds base 0.05 + proximal 0.06 + distal 0.04

# Contact bitmasks (MuJoCo: a pair collides if contype1 & conaffinity2 or contype2 &
# conaffinity1). Everything else keeps the default contype = conaffinity = 1.
ROBOT_COLLISION = 'contype="2" conaffinity="3"'  # robot vs world, objects, human, robot
FLOOR_COLLISION = 'contype="4" conaffinity="1"'  # floor vs objects only


def rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(deg * DEG), math.sin(deg * DEG)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def quat_x(deg: float) -> tuple[float, ...]:
    return (math.cos(0.5 * deg * DEG), math.sin(0.5 * deg * DEG), 0.0, 0.0)


def quat_axis(axis, rad: float) -> tuple[float, ...]:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    s = math.sin(0.5 * rad)
    return (math.cos(0.5 * rad), *(s * axis))


def f(values) -> str:
    out = []
    for v in values:
        v = 0.0 if abs(v) < 1e-15 else v
        out.append(repr(float(v)) if v != int(v) else str(int(v)))
    return " ".join(out)


def inertia_cylinder(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    """Diagonal inertia of a solid cylinder along z [kg m^2]."""
    ixx = mass * (3 * radius**2 + length**2) / 12.0
    return (ixx, ixx, 0.5 * mass * radius**2)


def inertia_box(mass: float, hx: float, hy: float, hz: float) -> tuple[float, float, float]:
    return (
        mass * (hy**2 + hz**2) / 3.0,
        mass * (hx**2 + hz**2) / 3.0,
        mass * (hx**2 + hy**2) / 3.0,
    )


def geom_pair(indent: str, name: str, gtype: str, material: str, **attrs) -> list[str]:
    """A collision geom and its visual twin (same shape, drawn, never colliding)."""
    extra = " ".join(f'{k}="{v}"' for k, v in attrs.items())
    return [
        f'{indent}<geom name="{name}" class="collision" type="{gtype}" {extra}/>',
        f'{indent}<geom class="visual" type="{gtype}" material="{material}" {extra}/>',
    ]


def finger_xml(side: str, k: int, indent: str) -> list[str]:
    """Finger k (1, 2: spreading; 3: fixed, opposing) of one hand."""
    p = f"{side}_f{k}"
    x0 = {1: -AW, 2: AW, 3: 0.0}[k]
    yaw = {1: -90.0, 2: -90.0, 3: 90.0}[k] * DEG  # finger direction in the palm plane
    lines = [f'{indent}<body name="{p}_base" pos="{f((x0, 0, 0))}" '
             f'quat="{f(quat_axis((0, 0, 1), yaw))}">']
    i2 = indent + "  "
    lines.append(f'{i2}<inertial pos="{f((0.5 * A1, 0, 0.01))}" mass="0.05" '
                 f'diaginertia="{f(inertia_box(0.05, 0.5 * A1, 0.012, 0.012))}"/>')
    if k in (1, 2):
        axis = (0, 0, -1) if k == 1 else (0, 0, 1)
        lines.append(f'{i2}<joint name="{p}_spread" class="spread" axis="{f(axis)}"/>')
    lines += geom_pair(i2, f"{p}_knuckle", "box", "hand_dark",
                       pos=f((0.5 * A1, 0, 0.012)), size=f((0.5 * A1, 0.013, 0.012)))
    # Proximal link: the authored frame is rotated by phi2 about -y, so joint angle 0 puts
    # the link at phi2 from the palm plane (BarrettHand convention).
    lines.append(f'{i2}<body name="{p}_prox" pos="{f((A1, 0, 0))}" '
                 f'quat="{f(quat_axis((0, -1, 0), PHI2))}">')
    i3 = i2 + "  "
    prox_inertia = inertia_box(0.06, 0.5 * A2, FINGER_HALF_WIDTH, FINGER_HALF_THICK)
    lines.append(f'{i3}<inertial pos="{f((0.5 * A2, 0, 0))}" mass="0.06" '
                 f'diaginertia="{f(prox_inertia)}"/>')
    lines.append(f'{i3}<joint name="{p}_prox" class="flex"/>')
    lines += geom_pair(i3, f"{p}_prox_link", "box", "hand_light",
                       pos=f((0.5 * A2, 0, 0)),
                       size=f((0.5 * A2, FINGER_HALF_WIDTH, FINGER_HALF_THICK)))
    # Distal link: authored rotated by phi3, with ref=phi3, so the joint value is the true
    # proximal-distal angle (range 45..135 deg) and qpos0 lies inside the range.
    lines.append(f'{i3}<body name="{p}_dist" pos="{f((A2, 0, 0))}" '
                 f'quat="{f(quat_axis((0, -1, 0), PHI3))}">')
    i4 = i3 + "  "
    dist_inertia = inertia_box(0.04, 0.5 * A3, FINGER_HALF_WIDTH, FINGER_HALF_THICK)
    lines.append(f'{i4}<inertial pos="{f((0.5 * A3, 0, 0))}" mass="0.04" '
                 f'diaginertia="{f(dist_inertia)}"/>')
    lines.append(f'{i4}<joint name="{p}_dist" class="distal" ref="{PHI3}"/>')
    lines += geom_pair(i4, f"{p}_dist_link", "box", "hand_light",
                       pos=f((0.5 * A3 - 0.004, 0, 0)),
                       size=f((0.5 * A3 - 0.004, FINGER_HALF_WIDTH, FINGER_HALF_THICK - 0.002)))
    lines.append(f'{i4}<geom name="{p}_pad" class="pad" type="box" '
                 f'pos="{f((0.5 * A3, 0, D3 - 0.002))}" '
                 f'size="{f((0.5 * A3, FINGER_HALF_WIDTH, 0.002))}"/>')
    lines.append(f'{i4}<geom class="visual" type="box" material="pad" '
                 f'pos="{f((0.5 * A3, 0, D3 - 0.002))}" '
                 f'size="{f((0.5 * A3, FINGER_HALF_WIDTH, 0.002))}"/>')
    lines.append(f'{i4}<site name="{p}_tip" pos="{f((A3, 0, D3))}" size="0.004"/>')
    lines.append(f"{i3}</body>")
    lines.append(f"{i2}</body>")
    lines.append(f"{indent}</body>")
    return lines


def hand_xml(side: str, indent: str) -> list[str]:
    """The hand's root body sits at DH frame 7 (the palm centre; z = approach direction)."""
    lines = [f'{indent}<body name="{side}_hand">']
    i2 = indent + "  "
    lines.append(f'{i2}<inertial pos="0 0 {-0.5 * PALM_DEPTH}" mass="{HAND_MASS}" '
                 f'diaginertia="{f(inertia_cylinder(HAND_MASS, PALM_RADIUS, PALM_DEPTH))}"/>')
    lines += geom_pair(i2, f"{side}_palm", "cylinder", "hand_dark",
                       pos=f((0, 0, -0.5 * PALM_DEPTH)), size=f((PALM_RADIUS, 0.5 * PALM_DEPTH)))
    lines.append(f'{i2}<geom name="{side}_palm_pad" class="pad" type="cylinder" pos="0 0 -0.002" '
                 f'size="{PALM_RADIUS - 0.005} 0.002"/>')
    for k in (1, 2, 3):
        lines += finger_xml(side, k, i2)
    lines.append(f"{indent}</body>")
    return lines


def arm_xml(side: str, indent: str) -> list[str]:
    pos, quat = ARM_BASE[side]
    lines = [f'{indent}<body name="{side}_arm_base" pos="{f(pos)}" quat="{f(quat)}">']
    depth = indent + "  "
    radii = {"upper": 0.06, "fore": 0.055, "wrist": 0.05}
    for i in range(7):
        alpha, d = DH_ALPHA[i], DH_D[i]
        # Body frame i = DH frame i at theta_i = 0: RotX(alpha) TransZ(d).
        bpos = rot_x(alpha) @ np.array([0.0, 0.0, d])
        n = i + 1
        body = f"{side}_link{n}"
        lines.append(f'{depth}<body name="{body}" pos="{f(bpos)}" quat="{f(quat_x(alpha))}">')
        ind = depth + "  "
        lo, hi = LIMITS_DEG[side][i]
        m = LINK_MASS[i]
        if n == 1:  # shoulder bar from the arm base to the shoulder (inside the torso)
            com, inertia = (0, 0, -0.17), inertia_cylinder(m, 0.05, 0.34)
        elif n in (3, 5, 7):  # a long link ending at this frame's origin
            com, inertia = (0, 0, -0.5 * d), inertia_cylinder(m, 0.05, d)
        else:
            com, inertia = (0, 0, 0), inertia_cylinder(m, 0.07, 0.12)
        lines.append(f'{ind}<inertial pos="{f(com)}" mass="{m}" diaginertia="{f(inertia)}"/>')
        lines.append(f'{ind}<joint name="{side}_j{n}" class="arm_j{n}" '
                     f'range="{f((lo * DEG, hi * DEG))}"/>')
        if n == 1:
            lines.append(f'{ind}<geom class="visual" type="cylinder" material="arm_dark" '
                         f'fromto="0 0 -0.30 0 0 -0.06" size="0.045"/>')
            lines.append(f'{ind}<site name="{side}_shoulder"/>')
        elif n == 2:
            lines += geom_pair(ind, f"{side}_shoulder_module", "sphere", "arm_light", size="0.08")
        elif n == 3:
            lines += geom_pair(ind, f"{side}_upper_arm", "capsule", "arm_light",
                               fromto=f((0, 0, -d + 0.09, 0, 0, -0.08)), size=f((radii["upper"],)))
            lines.append(f'{ind}<site name="{side}_elbow"/>')
        elif n == 4:
            lines += geom_pair(ind, f"{side}_elbow_module", "sphere", "arm_dark", size="0.07")
        elif n == 5:
            lines += geom_pair(ind, f"{side}_forearm", "capsule", "arm_light",
                               fromto=f((0, 0, -d + 0.08, 0, 0, -0.07)), size=f((radii["fore"],)))
            lines.append(f'{ind}<site name="{side}_wrist"/>')
        elif n == 6:
            lines += geom_pair(ind, f"{side}_wrist_module", "sphere", "arm_dark", size="0.06")
        elif n == 7:
            lines += geom_pair(ind, f"{side}_wrist_link", "cylinder", "arm_light",
                               fromto=f((0, 0, -d + 0.065, 0, 0, -PALM_DEPTH - 0.005)),
                               size=f((radii["wrist"],)))
            lines.append(f'{ind}<site name="{side}_palm" size="0.01" rgba="1 0.5 0 1"/>')
            lines += hand_xml(side, ind)
        depth = ind
    for _ in range(7):
        depth = depth[:-2]
        lines.append(f"{depth}</body>")
    lines.append(f"{indent}</body>")
    return lines


def excludes(side: str) -> list[tuple[str, str]]:
    """Body pairs that touch by construction (coincident joint axes, shared module surfaces)."""
    link = [f"{side}_link{n}" for n in range(1, 8)]
    pairs = [("torso", link[0]), ("torso", link[1]), (link[0], link[2]), (link[1], link[3]),
             (link[2], link[4]), (link[3], link[5]), (link[4], link[6]), (link[5], f"{side}_hand"),
             (link[6], f"{side}_hand")]
    hand = [f"{side}_hand"] + [f"{side}_f{k}_{s}" for k in (1, 2, 3)
                               for s in ("base", "prox", "dist")]
    for k in (1, 2, 3):
        pairs.append((f"{side}_link7", f"{side}_f{k}_base"))
    for i, a in enumerate(hand):
        for b in hand[i + 1:]:
            pairs.append((a, b))
    return pairs


def aros_xml() -> str:
    L = []
    L.append('<mujoco model="aros">')
    L.append("  <!-- ARoS, the anthropomorphic robot of the University of Minho: torso, a pan-tilt")
    L.append("       stereo head (fixed in simulation), two 7-DOF Amtec/Schunk-like arms in "
             "modified")
    L.append("       DH form (one body per DH frame), two BarrettHand-like 4-DOF hands.")
    L.append("       Generated by scripts/build_assets.py from ../shared/aros_reference.md.")
    L.append(f"       Link masses [kg] j1..j7: {LINK_MASS}; torque limits [N m]: {TORQUE_LIMIT}.")
    L.append("       Arm actuators are torque motors (the PD controller lives in Python); the")
    L.append("       finger actuators are position servos. -->")
    L.append('  <compiler angle="radian" autolimits="true"/>')
    L.append('  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10" '
             'noslip_iterations="3"/>')
    L.append("  <default>")
    L.append('    <default class="aros">')
    L.append('      <joint type="hinge" axis="0 0 1" limited="true"/>')
    L.append('      <site group="4" size="0.008" rgba="1 0.3 0.1 1"/>')
    L.append('      <default class="visual">')
    L.append('        <geom contype="0" conaffinity="0" group="2" density="0"/>')
    L.append("      </default>")
    # Collision bits: the robot's geoms are type 2 and collide with types 1 and 2 (the world,
    # the objects, the human, the robot itself); scene.xml's floor is type 4, which the robot
    # does not collide with: it cannot reach it (tests/test_model.py checks the bound), and
    # this keeps MuJoCo from pairing every awake robot body with the world body every step.
    L.append('      <default class="collision">')
    L.append(f'        <geom group="3" density="0" {ROBOT_COLLISION} rgba="0.4 0.6 0.9 0.4" '
             'friction="0.8 0.01 0.001"/>')
    L.append("      </default>")
    # The pads' contact parameters are the contact's: priority 1 wins over the object's
    # geom. Mixed with an object's default solref (0.02 s, the mix 0.012 s), the friction's
    # damping is a third of the pads' and a held column creeps 4.4 mm along its axis while
    # the hand turns it upright in 1.4 s; with the pads' own 0.004 s, 0.8 mm (measured
    # 2026-12-22, replaying a sweep's transfer). solimp as MuJoCo's default: with 0.95-0.99
    # at this time constant a wheel swung in a fingertip grip loses a finger's contact.
    L.append('      <default class="pad">')
    L.append(f'        <geom group="3" density="0" {ROBOT_COLLISION} condim="6" '
             'friction="1.5 0.02 0.008" solref="0.004 1" solimp="0.9 0.95 0.001" '
             'priority="1" rgba="0.1 0.1 0.1 0.5"/>')
    L.append("      </default>")
    for n in range(1, 8):
        L.append(f'      <default class="arm_j{n}">')
        L.append(f'        <joint damping="{JOINT_DAMPING[n - 1]}" '
                 f'armature="{JOINT_ARMATURE[n - 1]}"/>')
        L.append(f'        <motor ctrlrange="{-TORQUE_LIMIT[n - 1]} {TORQUE_LIMIT[n - 1]}"/>')
        L.append("      </default>")
    L.append('      <default class="spread">')
    L.append(f'        <joint range="0 {math.pi}" damping="0.05" armature="0.002"/>')
    L.append(f'        <position kp="4" kv="0.05" ctrlrange="0 {math.pi}" forcerange="-1.5 1.5"/>')
    L.append("      </default>")
    L.append('      <default class="flex">')
    L.append(f'        <joint axis="0 -1 0" range="0 {140 * DEG:.10g}" damping="0.02" '
             'armature="0.002"/>')
    L.append(f'        <position kp="12" kv="0.06" ctrlrange="0 {140 * DEG:.10g}" '
             'forcerange="-4 4"/>')
    L.append("      </default>")
    L.append('      <default class="distal">')
    L.append(f'        <joint axis="0 -1 0" range="{45 * DEG:.10g} {135 * DEG:.10g}" '
             'damping="0.01" armature="0.001"/>')
    L.append("      </default>")
    L.append("    </default>")
    L.append("  </default>")
    L.append("  <asset>")
    L.append('    <material name="torso" rgba="0.82 0.82 0.85 1" specular="0.3" shininess="0.4"/>')
    L.append('    <material name="arm_light" rgba="0.78 0.8 0.84 1" specular="0.5" '
             'shininess="0.6"/>')
    L.append('    <material name="arm_dark" rgba="0.2 0.3 0.55 1" specular="0.5" shininess="0.6"/>')
    L.append('    <material name="hand_dark" rgba="0.25 0.25 0.28 1" specular="0.4"/>')
    L.append('    <material name="hand_light" rgba="0.7 0.7 0.72 1" specular="0.4"/>')
    L.append('    <material name="pad" rgba="0.08 0.08 0.08 1"/>')
    L.append('    <material name="head" rgba="0.3 0.3 0.32 1" specular="0.3"/>')
    L.append('    <material name="lens" rgba="0.02 0.02 0.05 1" specular="1" shininess="1"/>')
    L.append("  </asset>")
    L.append("  <worldbody>")
    L.append('    <body name="aros" childclass="aros">')
    L.append('      <body name="torso">')
    L.append('        <inertial pos="0 0 1.203" mass="30" diaginertia="1.5 1.5 0.8"/>')
    L += geom_pair("        ", "torso", "box", "torso", pos="0 0 1.203", size="0.078 0.253 0.375")
    L += geom_pair("        ", "pedestal", "box", "arm_dark",
                   pos="0.06 0 0.414", size="0.2 0.24 0.414")
    L += geom_pair("        ", "neck", "cylinder", "head", pos="0 0 1.62", size="0.03 0.045")
    L.append("        <!-- Pan-tilt stereo head, modelled fixed (no published geometry). -->")
    L.append('        <body name="head" pos="0 0 1.76">')
    L.append('          <inertial pos="0 0 0" mass="2" diaginertia="0.01 0.01 0.01"/>')
    L += geom_pair("          ", "head", "box", "head", size="0.08 0.1 0.07")
    for cam, y in (("head_left", -0.06), ("head_right", 0.06)):
        L.append(f'          <geom class="visual" type="cylinder" material="lens" '
                 f'pos="-0.085 {y} 0.01" '
                 f'quat="{f(quat_axis((0, 1, 0), math.pi / 2))}" size="0.02 0.01"/>')
        # Looks along -x, tilted 35 deg down toward the table; image up ~ +z.
        tilt = 35 * DEG
        xax = (0.0, -1.0, 0.0)  # image right = robot's left (-y) when looking along -x
        yax = (-math.sin(tilt), 0.0, math.cos(tilt))
        L.append(f'          <camera name="{cam}" pos="-0.095 {y} 0.01" '
                 f'xyaxes="{f(xax + yax)}" fovy="60"/>')
    L.append("        </body>")
    L.append("      </body>")
    for side in ("right", "left"):
        L += arm_xml(side, "      ")
    L.append("    </body>")
    L.append("  </worldbody>")
    L.append("  <contact>")
    for side in ("right", "left"):
        for a, b in excludes(side):
            L.append(f'    <exclude body1="{a}" body2="{b}"/>')
    L.append("  </contact>")
    L.append("  <equality>")
    for side in ("right", "left"):
        L.append(f'    <joint name="{side}_spread_coupling" joint1="{side}_f2_spread" '
                 f'joint2="{side}_f1_spread" polycoef="0 1 0 0 0" solref="0.005 1"/>')
        for k in (1, 2, 3):
            L.append(f'    <joint name="{side}_f{k}_coupling" joint1="{side}_f{k}_dist" '
                     f'joint2="{side}_f{k}_prox" polycoef="0 {1 / 3:.10g} 0 0 0" '
                     'solref="0.005 1"/>')
    L.append("  </equality>")
    L.append("  <actuator>")
    for side in ("right", "left"):
        for n in range(1, 8):
            L.append(f'    <motor name="{side}_j{n}" class="arm_j{n}" joint="{side}_j{n}"/>')
        L.append(f'    <position name="{side}_spread" class="spread" joint="{side}_f1_spread"/>')
        for k in (1, 2, 3):
            L.append(f'    <position name="{side}_f{k}" class="flex" joint="{side}_f{k}_prox"/>')
    L.append("  </actuator>")
    L.append("  <keyframe>")
    L.append("    <!-- Park posture of both arms, fingers at 70 deg (scene objects keep their "
             "layout). -->")
    L.append(f'    <key name="home" qpos="{f(home_qpos_robot())}" ctrl="{f(home_ctrl())}"/>')
    L.append("  </keyframe>")
    L.append("</mujoco>")
    return "\n".join(L) + "\n"


def home_qpos_robot() -> list[float]:
    """Robot joint values of the park posture in the model's joint order."""
    out = []
    prox = FINGERS_PARK_DEG * DEG
    for side in ("right", "left"):
        out += [v * DEG for v in PARK_DEG[side]]
        # f1: spread, prox, dist; f2: spread, prox, dist; f3: prox, dist
        dist = prox / 3.0 + PHI3
        out += [0.0, prox, dist, 0.0, prox, dist, prox, dist]
    return out


def home_ctrl() -> list[float]:
    out = []
    for _side in ("right", "left"):
        out += [0.0] * 7 + [0.0] + [FINGERS_PARK_DEG * DEG] * 3
    return out


# ----------------------------------------------------------------------------------------
# Scene
# ----------------------------------------------------------------------------------------

SLOT_YAW = 46.1 * DEG
PLATE_CENTRE = (-0.550, 0.025, 1.113)
PLATE_HALF = (0.25, 0.20, 0.015)  # along the slot frame's x and y (axles run along y)
AXLE_RADIUS = 0.012
SOCKET_INNER = 0.051
SOCKET_HEIGHT = 0.03

OBJECTS = [  # name, kind, position, quaternion
    ("wheel1", "wheel", (-0.505, -0.495, 0.920), (1, 0, 0, 0)),
    ("wheel2", "wheel", (-0.905, 0.105, 0.920), (1, 0, 0, 0)),
    ("nut1", "nut", (-0.650, 0.555, 0.920), (1, 0, 0, 0)),
    ("nut2", "nut", (-0.775, -0.170, 0.920), (1, 0, 0, 0)),
    ("blue_column", "column", (-0.430, 0.670, 0.976), quat_x(90)),
    ("red_column", "column", (-0.855, 0.645, 0.950), quat_x(90)),
    ("green_column", "column", (-0.880, -0.355, 0.950), quat_x(90)),
    ("magenta_column", "column", (-0.725, -0.700, 0.957), quat_x(90)),
]
SLOTS_XY = {
    "wheel1": (-0.726, 0.195), "nut1": (-0.777, 0.244), "wheel2": (-0.370, -0.149),
    "nut2": (-0.329, -0.188), "red_column": (-0.547, -0.152), "green_column": (-0.373, 0.028),
    "magenta_column": (-0.727, 0.022),
}


def slot_frames() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Seated pose of each slot's object: position and rotation matrix (z = object axis).

    Wheels and nuts hang on horizontal axles that stick out of the plate's edges (the axle
    direction is the slot frame's y axis, 46.1 deg + 90 deg from world x, pointing outward);
    columns stand upright in sockets on the plate.
    """
    c, s = math.cos(SLOT_YAW), math.sin(SLOT_YAW)
    plate_x, plate_y = np.array([c, s, 0.0]), np.array([-s, c, 0.0])
    out = {}
    for name, (x, y) in SLOTS_XY.items():
        if "column" in name:
            pos = np.array([x, y, PLATE_CENTRE[2] + PLATE_HALF[2] + 0.5 * obj.COLUMN_LENGTH])
            rot = np.column_stack([plate_x, plate_y, [0, 0, 1]])
        else:
            outward = np.sign(np.dot(np.array([x, y]) - PLATE_CENTRE[:2], plate_y[:2]))
            zax = outward * plate_y
            yax = np.array([0.0, 0.0, 1.0])
            rot = np.column_stack([np.cross(yax, zax), yax, zax])
            pos = np.array([x, y, PLATE_CENTRE[2]])
        out[name] = (pos, rot)
    return out


def mat_to_quat(rot: np.ndarray) -> tuple[float, ...]:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).reshape(-1))
    return tuple(q)


def lookat_xyaxes(eye, target) -> str:
    """MJCF ``xyaxes`` of a camera at ``eye`` looking at ``target`` with +z up in the image."""
    fwd = np.asarray(target, float) - np.asarray(eye, float)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return f(np.round(np.concatenate([right, up]), 4))


def scene_xml() -> str:
    L = ['<mujoco model="aros_toy_vehicle">']
    L.append("  <!-- The toy-vehicle construction task of Costa e Silva et al.: ARoS, the table, "
             "the")
    L.append("       base (pedestal + plate with axles and sockets), wheels, nuts, columns and a")
    L.append("       human partner whose hand (mocap body human_hand) can hold a wheel through the")
    L.append("       weld equality human_hold. Generated by scripts/build_assets.py. -->")
    L.append('  <include file="aros.xml"/>')
    L.append("  <!-- Resting objects sleep (no contacts computed between sleeping trees); anything")
    L.append("       that touches them, or is actuated, wakes them. A 3x faster scene at rest. -->")
    L.append('  <option>')
    L.append('    <flag sleep="enable"/>')
    L.append('  </option>')
    L.append('  <statistic center="-0.4 0 1.1" extent="1.6"/>')
    L.append("  <visual>")
    L.append('    <global offwidth="1920" offheight="1080" azimuth="-150" elevation="-25"/>')
    L.append('    <quality shadowsize="4096"/>')
    L.append('    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" '
             'specular="0.1 0.1 0.1"/>')
    L.append('    <rgba haze="0.15 0.25 0.35 1"/>')
    L.append("  </visual>")
    L.append("  <asset>")
    L.append('    <texture type="skybox" builtin="gradient" rgb1="0.75 0.82 0.9" '
             'rgb2="0.3 0.35 0.45" width="256" height="256"/>')
    L.append('    <texture name="floor" type="2d" builtin="checker" rgb1="0.55 0.55 0.57" '
             'rgb2="0.45 0.45 0.47" width="300" height="300" mark="edge" '
             'markrgb="0.6 0.6 0.62"/>')
    L.append('    <material name="floor" texture="floor" texrepeat="8 8" reflectance="0.15"/>')
    L.append('    <material name="table" rgba="0.72 0.58 0.42 1" specular="0.2"/>')
    L.append('    <material name="base" rgba="0.9 0.75 0.2 1" specular="0.3"/>')
    L.append('    <material name="metal" rgba="0.6 0.62 0.65 1" specular="0.8" shininess="0.8"/>')
    L.append('    <material name="skin" rgba="0.87 0.7 0.58 1"/>')
    L.append('    <material name="shirt" rgba="0.3 0.45 0.6 1"/>')
    L.append("  </asset>")
    L.append("  <worldbody>")
    L.append('    <light name="sun" pos="-0.5 1.5 3.5" dir="0.1 -0.4 -1" directional="true" '
             'castshadow="true" diffuse="0.6 0.6 0.6"/>')
    L.append('    <light name="fill" pos="-2 -1 3" dir="0.6 0.3 -1" castshadow="false" '
             'diffuse="0.3 0.3 0.3"/>')
    L.append(f'    <geom name="floor" type="plane" size="0 0 0.05" material="floor" '
             f'{FLOOR_COLLISION}/>')
    cams = {  # name: (eye, target)
        "front_left": ((-1.75, -1.55, 1.95), (-0.42, -0.05, 1.08)),
        "side": ((-0.55, 2.2, 1.45), (-0.5, 0.0, 1.1)),
    }
    for cam, (eye, target) in cams.items():
        L.append(f'    <camera name="{cam}" pos="{f(eye)}" '
                 f'xyaxes="{lookat_xyaxes(eye, target)}" fovy="45"/>')
    # Front three-quarter view like the paper's snapshots; frames robot, table and partner at
    # both 4:3 and 16:9.
    L.append('    <camera name="front" pos="-1.45 1.95 1.9" '
             'xyaxes="-0.9412 -0.3379 0 0.1282 -0.3572 0.9252" fovy="50"/>')
    L.append('    <camera name="top" pos="-0.6 0 3.1" xyaxes="0 -1 0 1 0 0" fovy="45"/>')
    L.append("    <!-- Table: top surface at z = 0.900. -->")
    L.append('    <body name="table" pos="-0.700 -0.025 0.850">')
    L.append('      <geom name="table_top" type="box" size="0.35 1.0 0.05" material="table" '
             'friction="0.8 0.01 0.001"/>')
    for i, (dx, dy) in enumerate([(-0.3, -0.92), (-0.3, 0.92), (0.3, -0.92), (0.3, 0.92)]):
        L.append(f'      <geom name="table_leg{i}" type="box" pos="{dx} {dy} -0.425" '
                 'size="0.03 0.03 0.375" material="table"/>')
    L.append("    </body>")
    L.append("    <!-- Base of the toy vehicle: pedestal and plate (rotated 46.1 deg about z). -->")
    L.append('    <body name="base" pos="0 0 0">')
    L.append('      <geom name="base_pedestal" type="box" pos="-0.550 0.025 1.0" '
             'size="0.1 0.05 0.1" material="base"/>')
    pq = f((math.cos(0.5 * SLOT_YAW), 0, 0, math.sin(0.5 * SLOT_YAW)))
    L.append(f'      <geom name="base_plate" type="box" pos="{f(PLATE_CENTRE)}" quat="{pq}" '
             f'size="{f(PLATE_HALF)}" material="base"/>')
    slots = slot_frames()
    for name, (pos, rot) in slots.items():
        quat = mat_to_quat(rot)
        if "column" in name:
            bottom = PLATE_CENTRE[2] + PLATE_HALF[2]
            sock_c = np.array([pos[0], pos[1], bottom + 0.5 * SOCKET_HEIGHT])
            ring = obj.ring(SOCKET_INNER, SOCKET_INNER + 0.012, 0.5 * SOCKET_HEIGHT, 10)
            for k, p in enumerate(ring):
                yaw = p.yaw
                cpos = sock_c + np.array([p.pos[0], p.pos[1], 0.0])
                L.append(f'      <geom name="{name}_socket{k}" type="box" pos="{f(cpos)}" '
                         f'quat="{f(quat_axis((0, 0, 1), yaw))}" size="{f(p.size)}" '
                         'material="metal"/>')
        else:
            # The axle runs from the plate edge outward along the slot's z axis.
            zax = rot[:, 2]
            start = np.array(PLATE_CENTRE) + (PLATE_HALF[1] - 0.005) * zax
            if name.startswith("wheel"):  # long enough to carry the wheel and its nut
                nut = slots[name.replace("wheel", "nut")][0]
                nut_dist = np.dot(nut[:2] - np.array(PLATE_CENTRE[:2]), zax[:2])
                end = np.array(PLATE_CENTRE) + (nut_dist + 0.03) * zax
                L.append(f'      <geom name="{name}_axle" type="cylinder" '
                         f'fromto="{f(start)} {f(end)}" '
                         f'size="{AXLE_RADIUS}" material="metal"/>')
        L.append(f'      <site name="{name}_slot" pos="{f(pos)}" quat="{f(quat)}" size="0.01" '
                 'group="4" rgba="0 1 0 1"/>')
    L.append("    </body>")
    L.append("    <!-- Human partner across the table, facing +x (visual body, colliding). -->")
    L.append('    <body name="human" pos="-1.40 0.0 0">')
    L.append('      <geom name="human_torso" type="box" pos="0 0 1.25" size="0.12 0.22 0.3" '
             'material="shirt"/>')
    L.append('      <geom name="human_legs" type="box" pos="0 0 0.48" size="0.1 0.16 0.48" '
             'material="shirt" rgba="0.2 0.2 0.3 1"/>')
    L.append('      <geom name="human_head" type="sphere" pos="0 0 1.7" size="0.11" '
             'material="skin"/>')
    L.append('      <geom name="human_left_arm" type="capsule" fromto="0 -0.25 1.5 0.05 -0.3 1.0" '
             'size="0.045" material="shirt"/>')
    L.append('      <geom name="human_right_upper_arm" type="capsule" '
             'fromto="0 0.25 1.5 0.22 0.3 1.2" size="0.045" material="shirt"/>')
    L.append("    </body>")
    L.append('    <body name="human_hand" mocap="true" pos="-0.99 0.3 1.15">')
    L.append('      <geom name="human_hand_palm" type="box" size="0.05 0.04 0.015" material="skin" '
             'contype="0" conaffinity="0"/>')
    L.append('      <site name="human_hand_site" size="0.01" group="4"/>')
    L.append("    </body>")
    for name, kind, pos, quat in OBJECTS:
        color = name.split("_")[0] if kind == "column" else None
        shape = obj.shape_for(kind, color=color)
        L.append(obj.object_xml(shape, name, pos, quat))
        if kind == "column":
            gap = pos[2] - obj.COLUMN_RADIUS - 0.9
            if gap > 1e-3:  # chocks under both ends keep the column where the layout has it
                for end in (-1, 1):
                    L.append(f'    <geom name="{name}_chock{end + 1}" type="box" '
                             f'pos="{pos[0]} {pos[1] + end * 0.13} {0.9 + 0.5 * gap}" '
                             f'size="0.03 0.0075 {0.5 * gap}" rgba="0.5 0.5 0.5 1"/>')
    L.append("  </worldbody>")
    L.append("  <equality>")
    L.append('    <weld name="human_hold" body1="human_hand" body2="wheel1" active="false" '
             'solref="0.01 1"/>')
    L.append("  </equality>")
    L.append("</mujoco>")
    return "\n".join(L) + "\n"


def object_file(kind: str) -> str:
    shape = obj.shape_for(kind)
    return "\n".join([
        f'<mujoco model="{kind}">',
        f"  <!-- One {kind} (free body, z = symmetry axis) for viewing or MjSpec attachment. -->",
        "  <worldbody>",
        '    <geom name="floor" type="plane" size="1 1 0.05" rgba="0.8 0.8 0.8 1"/>',
        obj.object_xml(shape, kind, (0, 0, obj.half_height(shape) + 0.001)),
        "  </worldbody>",
        "</mujoco>",
    ]) + "\n"


def main() -> None:
    (ASSETS / "aros.xml").write_text(aros_xml())
    (ASSETS / "scene.xml").write_text(scene_xml())
    for kind in ("wheel", "nut", "column"):
        (ASSETS / "objects" / f"{kind}.xml").write_text(object_file(kind))
    print("wrote", ASSETS)


if __name__ == "__main__":
    main()
