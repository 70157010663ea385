"""A lean physics scene for learning: ARoS with one working arm, the table, the base and one
target object (plus optional obstacles), built from the shipped scene through ``MjSpec``.

Why lean: the full toy-vehicle scene (eight free objects, the human, both arms articulated)
steps at about 5,000 physics steps/s on one core, while a 50 Hz learning environment with a
2 ms timestep needs about 20,000 for 2,000 environment steps/s. The lean scene keeps what a
reach-and-grasp episode touches and removes the rest:

- the other arm is welded at its park posture (its joints, motors and couplings deleted, the
  park rotation folded into the link frames), so it is still drawn and still collides but
  costs no degrees of freedom;
- the scene's task objects, chocks, the human and the hand-over weld are deleted;
- one free target object is added with :func:`aros_sim.objects.add_object`;
- obstacles are mocap boxes, moved at every reset without recompiling;
- geoms that the working arm cannot reach stop colliding (they are still drawn): the floor,
  the table legs and the column sockets' rings of small boxes (thirty geoms at the far side of
  the base plate). With the arm moving, the broad phase was the largest single cost of a step
  (about a third); this removes most of it. An object that falls off the table ends the
  episode before it would reach the floor.

``model.opt`` is left as shipped (2 ms, implicitfast, elliptic cones, impratio 10): those are
the friction-grasp settings of ``../shared/mujoco_notes.md`` and the grasp depends on them.
The one exception: no noslip iterations. The executor uses them to stop a long carried
object creeping through the grip (about 0.8 mm/s for a column); an episode here holds the
object for half a second, and they cost 5-18 % of a step.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.control import PDGains, pd_servo
from aros_sim.objects import ObjectShape, add_object

TARGET = "target"
OBSTACLE_PREFIX = "obstacle"
OBSTACLE_RGBA = (0.55, 0.35, 0.75, 1.0)


@dataclass(frozen=True)
class LeanSceneConfig:
    """What goes into the lean scene.

    Attributes:
        side: the working arm, ``right`` or ``left``; the other one is welded at park.
        n_obstacles: number of mocap box obstacles.
        obstacle_size: full extents of each obstacle box [m].
        native_pd: if given, the working arm's PD with these gains is built into MuJoCo
            actuators (see :func:`add_native_pd`); if None, its torque motors stay as shipped
            for :class:`aros_sim.control.ArmController`.
    """

    side: str = "right"
    n_obstacles: int = 0
    obstacle_size: tuple[float, float, float] = (0.05, 0.05, 0.20)
    native_pd: PDGains | None = None


@functools.cache
def home_qpos() -> dict[str, float]:
    """Joint angles of the shipped ``home`` keyframe, by joint name [rad]."""
    model = aros_model.load_scene()
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    out = {}
    for side in names.SIDES:
        for joint in names.arm_joints(side) + names.hand_joints(side):
            jid = aros_model.name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, joint, "joint")
            out[joint] = float(data.qpos[model.jnt_qposadr[jid]])
    return out


def build_lean_spec(
    shape: ObjectShape, config: LeanSceneConfig = LeanSceneConfig()
) -> mujoco.MjSpec:
    """The lean scene as an ``MjSpec`` (compile it once per environment)."""
    aros_model.check_side(config.side)
    spec = aros_model.load_scene_spec()
    for key in list(spec.keys):
        spec.delete(key)
    for eq in list(spec.equalities):
        if eq.name == names.HUMAN_HOLD:
            spec.delete(eq)
    for body_name in (*names.OBJECT_BODIES, "human", names.HUMAN_HAND):
        body = spec.body(body_name)
        if body is not None:
            spec.delete(body)
    for geom in list(spec.worldbody.geoms):
        if "_chock" in geom.name:
            spec.delete(geom)
    for geom in spec.geoms:
        if geom.name == "floor" or geom.name.startswith("table_leg") or "_socket" in geom.name:
            geom.contype = 0
            geom.conaffinity = 0
    spec.option.noslip_iterations = 0
    other = next(s for s in names.SIDES if s != config.side)
    _weld_arm(spec, other, home_qpos())

    if config.native_pd is not None:
        add_native_pd(spec, config.side, config.native_pd)

    # The object starts at the origin; reset() places it. Obstacles are parked below the floor.
    add_object(spec, shape, TARGET, (0.0, 0.0, 0.0))
    half = [0.5 * s for s in config.obstacle_size]
    for k in range(config.n_obstacles):
        body = spec.worldbody.add_body(name=f"{OBSTACLE_PREFIX}{k}", mocap=True, pos=[0, 0, -1])
        body.add_geom(
            name=f"{OBSTACLE_PREFIX}{k}_g0",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half,
            rgba=list(OBSTACLE_RGBA),
            group=1,
        )
    return spec


def feedforward_actuator(joint: str) -> str:
    """Name of the velocity feed-forward motor that :func:`add_native_pd` adds to a joint."""
    return f"{joint}_ff"


def add_native_pd(spec: mujoco.MjSpec, side: str, gains: PDGains) -> None:
    """Turn one arm's torque motors into the PD law of :class:`aros_sim.control.ArmController`,
    evaluated by MuJoCo inside ``mj_step``:

        tau_j = clip(g_j(q) + kp (r - q) + kd (v - qd), -tau_max, tau_max)

    Each motor becomes an integrator actuator whose activation is the reference ``r`` (its
    control is the reference velocity ``v``, so ``r`` ramps through a control period; with
    ``actearly`` the force uses the end-of-step reference, as the Python controller does). A
    second motor per joint, ``<joint>_ff``, applies ``kd v`` (control: ``kd * v``). Gravity
    compensation ``g(q)`` comes from ``gravcomp`` on the arm's and hand's bodies, routed through
    the actuators (``actgravcomp``) so that the joint's ``actfrcrange`` clips the total like
    the Python controller's ``tau_max``. Unlike ``qfrc_bias`` in the Python controller, this
    leaves Coriolis and centrifugal terms uncompensated (they are small at reaching speeds)
    and also compensates the hand's joints for gravity.
    """
    kp, kd = np.asarray(gains.kp, dtype=float), np.asarray(gains.kd, dtype=float)
    arm_joints = names.arm_joints(side)
    for k, joint_name in enumerate(arm_joints):
        joint = spec.joint(joint_name)
        motor = spec.actuator(joint_name)
        tau_max = float(motor.ctrlrange[1])
        motor.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
        pd_servo(motor, kp[k], kd[k])
        motor.actearly = True
        motor.actlimited = True
        motor.actrange = joint.range
        motor.ctrllimited = False
        motor.forcelimited = False
        joint.actfrclimited = True
        joint.actfrcrange = (-tau_max, tau_max)
        joint.actgravcomp = True
        ff = spec.add_actuator(name=feedforward_actuator(joint_name), target=joint_name)
        ff.trntype = mujoco.mjtTrn.mjTRN_JOINT
        ff.ctrllimited = False
    root = spec.body(f"{side}_link1")
    for body in [root, *root.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
        body.gravcomp = 1.0


def _weld_arm(spec: mujoco.MjSpec, side: str, qpos: dict[str, float]) -> None:
    """Fold the park angles of one arm and hand into its link frames and delete its joints,
    motors and couplings."""
    joint_names = set(names.arm_joints(side) + names.hand_joints(side))
    for eq in list(spec.equalities):
        if eq.name.startswith(f"{side}_"):
            spec.delete(eq)
    for act in list(spec.actuators):
        if act.name in names.actuators(side):
            spec.delete(act)
    for joint in list(spec.joints):
        if joint.name not in joint_names:
            continue
        body = joint.parent
        angle = qpos[joint.name] - float(joint.ref)
        axis = np.asarray(joint.axis, dtype=float)
        axis /= np.linalg.norm(axis)
        rot = np.zeros(4)
        mujoco.mju_axisAngle2Quat(rot, axis, angle)
        # A rotation about an axis through the joint's anchor p: x -> p + R (x - p).
        anchor = np.asarray(joint.pos, dtype=float)
        rotated = np.zeros(3)
        mujoco.mju_rotVecQuat(rotated, anchor, rot)
        body_quat = np.asarray(body.quat, dtype=float)
        shift = np.zeros(3)
        mujoco.mju_rotVecQuat(shift, anchor - rotated, body_quat)
        new_quat = np.zeros(4)
        mujoco.mju_mulQuat(new_quat, body_quat, rot)
        body.pos = np.asarray(body.pos, dtype=float) + shift
        body.quat = new_quat
        spec.delete(joint)
