"""ARoS's side of planning: obstacles from the scene, grasp frames from objects, and calls
into the robot-agnostic planner (:mod:`planners`).

What lives here is task knowledge that the planner must not have: how to grasp a wheel, a
nut or a column, which bodies of the scene are obstacles and which primitive stands for each,
the request posture. The movement plans themselves (Pa, Pb, Eq. 1) come from :mod:`planners`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.objects import (
    COLUMN_LENGTH,
    COLUMN_RADIUS,
    NUT_CIRCUMRADIUS,
    NUT_THICKNESS,
    WHEEL_RADIUS,
    WHEEL_THICKNESS,
)
from aros_sim.parallel import fork_map
from aros_sim.robot import REQUEST_POSTURE_DEG, arm_description
from aros_sim.verdicts import geom_gap
from planners.line_motion import line_phase
from planners.nlp import SubproblemResult
from planners.obstacles import Obstacle, from_geom, grown
from planners.plan import MovementPlan, Phase, Verification
from planners.planner import GROW_EXTRA, GROW_MAX, GROW_ROUNDS, ArmPlanner
from planners.settings import PlannerSettings, SolverSettings
from planners.targets import Grasp, HeldObject, PalmTarget, Placement, disc_spheres
from planners.trajectory import minjerk

OPEN_FINGER = math.radians(20.0)  # finger angle of an open hand [rad]
# A plan must keep this far from everything (true geoms) to count as collision-free: the
# executed movement is within a few tenths of a degree of the plan, a few millimetres at the
# hand, and a hand passing something at speed needs that room [m].
VERIFY_MARGIN = 0.003
UP = np.array([0.0, 0.0, 1.0])
LOG = logging.getLogger(__name__)
HOME_FINGER = math.radians(70.0)  # the park posture's fingers [rad]
# A hand-over's open hand waits this far back along its approach from the grasp it will take:
# the partner brings the object into it, and the reach-to-grasp is a short move onto it [m].
HANDOVER_OFFSET = 0.10
# The partner starts towards the hand-over place after these fractions of the request gesture,
# the first whose path keeps clear of the arm: it waits for an arm that crosses its path.
HANDOVER_DELAYS = (0.0, 0.3, 0.5)


@dataclass
class PlanResult:
    """A movement plan as the executor uses it."""

    success: bool
    phases: list[Phase] = field(default_factory=list)
    subproblems: list[dict] = field(default_factory=list)
    cpu_s: float = 0.0
    min_clearance_m: float | None = None
    grip_angle: float = OPEN_FINGER
    finger_angles: tuple[float, float, float] | None = None  # per-finger contact angles [rad]
    message: str = ""
    plan: MovementPlan | None = None
    # A hand-over request: the pose (position [m], rotation) the partner brings the object to,
    # and the fraction of the request the partner waits before it starts.
    handover: tuple[np.ndarray, np.ndarray, float] | None = None


def handover_path(p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray,
                  s: np.ndarray, delay: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Poses of an object the partner brings from (``p0``, ``r0``) to (``p1``, ``r1``) on a
    minimum-jerk path, at normalised times ``s`` in [0, 1] of the request gesture, starting
    after ``delay`` (a fraction of it): positions (n, 3) [m] and unit quaternions (n, 4),
    interpolated linearly (and normalised) in the minimum-jerk phase."""
    q0, q1 = np.zeros(4), np.zeros(4)
    mujoco.mju_mat2Quat(q0, np.asarray(r0, float).ravel())
    mujoco.mju_mat2Quat(q1, np.asarray(r1, float).ravel())
    if q0 @ q1 < 0:
        q1 = -q1
    a = minjerk((np.asarray(s, float) - delay) / (1.0 - delay))[:, None]
    quats = q0 + a * (q1 - q0)
    return p0 + a * (p1 - p0), quats / np.linalg.norm(quats, axis=1, keepdims=True)


# ---------------------------------------------------------------------------- obstacles


def _cylinder(name: str, pos, rot, radius: float, half_len: float, geoms=()) -> Obstacle:
    return Obstacle(
        name,
        "cylinder",
        np.asarray(pos, float),
        np.asarray(rot, float),
        np.array([radius, radius, half_len]),
        tuple(geoms),
    )


def body_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    start, n = model.body_geomadr[body], model.body_geomnum[body]
    return [
        g for g in range(start, start + n) if model.geom_contype[g] or model.geom_conaffinity[g]
    ]


def object_obstacle(model: mujoco.MjModel, data: mujoco.MjData, body: int, kind: str) -> Obstacle:
    """One primitive bounding a task object (a wheel's ring of boxes is one cylinder)."""
    pos, rot = data.xpos[body].copy(), data.xmat[body].reshape(3, 3).copy()
    name = model.body(body).name
    geoms = body_geoms(model, body)
    if kind == "wheel":
        return _cylinder(name, pos, rot, WHEEL_RADIUS, 0.5 * WHEEL_THICKNESS, geoms)
    if kind == "nut":
        return _cylinder(name, pos, rot, NUT_CIRCUMRADIUS, 0.5 * NUT_THICKNESS, geoms)
    if kind == "column":
        return _cylinder(name, pos, rot, COLUMN_RADIUS, 0.5 * COLUMN_LENGTH, geoms)
    return from_geom(model, data, geoms[0])


def scene_obstacles(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    side: str,
    object_kinds: dict[int, str],
    exclude: set[int],
    hand_box: bool = True,
    whole_arm: bool = False,
) -> list[Obstacle]:
    """Obstacles for the ``side`` arm: table, base, human, objects, torso, the other arm.

    Sockets (rings of boxes) and objects are one primitive each; the other arm is its upper
    arm and forearm (``whole_arm``: every link's collision geom, for an arm that is not
    parked at its side: it moves too, or hands something over) and one box around its hand,
    or (``hand_box`` false: the hands work together, a handover) its hand's own geoms.
    """
    mujoco.mj_kinematics(model, data)
    out: list[Obstacle] = []
    robot = set(aros_model.robot_body_ids(model).tolist())
    other = names.SIDES[1 - names.SIDES.index(side)]
    other_idx = aros_model.ArmIndex.build(model, other)
    other_hand = set(other_idx.hand_bodies.tolist())
    sockets: dict[str, list[int]] = {}
    for b in range(model.nbody):
        if b in exclude:
            continue
        if b in object_kinds:
            out.append(object_obstacle(model, data, b, object_kinds[b]))
            continue
        if b in robot:
            continue
        for g in body_geoms(model, b):
            gname = model.geom(g).name
            if "_socket" in gname:
                sockets.setdefault(gname.split("_socket")[0], []).append(g)
            elif "table_leg" in gname or gname in ("floor", "human_legs", "human_head"):
                continue
            else:
                out.append(from_geom(model, data, g))
    for slot, geoms in sockets.items():
        centre = data.geom_xpos[geoms].mean(axis=0)
        reach = max(np.linalg.norm(data.geom_xpos[g][:2] - centre[:2]) + 0.012 for g in geoms)
        out.append(
            _cylinder(
                f"{slot}_socket", centre, np.eye(3), reach, model.geom_size[geoms[0]][2], geoms
            )
        )
    torso = model.body("torso").id
    for g in body_geoms(model, torso):
        if model.geom(g).name in ("torso", "pedestal", "head"):
            out.append(from_geom(model, data, g))
    # The other arm: its links' collision geoms as they are (parked at its side: the upper
    # arm and forearm, the rest is out of the way), its hand as one box.
    parked = [model.body(n).id for n in names.parked_links(other)]
    for b in other_idx.arm_bodies if whole_arm else parked:
        for g in body_geoms(model, int(b)):
            out.append(from_geom(model, data, g))
    hand_geoms = [g for b in other_hand for g in body_geoms(model, b)]
    if not hand_box:
        return out + [from_geom(model, data, g) for g in hand_geoms]
    pts = np.array([data.geom_xpos[g] for g in hand_geoms])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    half = 0.5 * (pts.max(axis=0) - pts.min(axis=0)) + 0.03
    out.append(Obstacle(f"{other}_hand", "box", centre, np.eye(3), half, tuple(hand_geoms)))
    return out


# ---------------------------------------------------------------------------- grasp frames


@dataclass(frozen=True)
class GraspFrame:
    """A palm pose that grasps an object.

    Attributes:
        centre: The point between the fingers the grip closes on [m].
        approach: Palm z axis (unit).
        closing: Palm y axis, the direction fingers 1/2 and 3 close along (unit), or None
            when any direction perpendicular to ``approach`` will do.
        radius: Half the object's width along ``closing`` [m].
        name: The grasp's family and variant, for the report (``top pinch``, ``rim pinch
            +35 deg``, ``side grip +0.10 m``, ...).
        grips: The grip types the planner tries with it when the scenario names none (a
            thin wheel or nut is pinched, never wrapped).
    """

    centre: np.ndarray
    approach: np.ndarray
    closing: np.ndarray | None
    radius: float
    name: str = "top pinch"
    grips: tuple[str, ...] = ("precision", "full")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


# How far below the rim's top a standing wheel is pinched [m]: its fingertips 40 mm above the
# hub, so the fingers on its outer face stay clear of the axle end that comes through it.
WHEEL_PINCH_DEPTH = 0.030
# A standing nut's (its rim is 43 mm from its axis): fingertips 28 mm above its axis, clear
# of the 12 mm axle through it [m].
NUT_PINCH_DEPTH = 0.015
PINCH = ("precision",)  # the grip of a thin piece (a wheel, a nut)
# Turns of a standing piece's rim pinch about the piece's axis [rad].
GRASP_TILTS = (math.radians(35.0),)
# Grips of a column away from its middle, along its axis [m].
COLUMN_GRIP_OFFSETS = (-0.10, 0.10)


def _tilted(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


# A standing nut's flats are pinched from above when the palm comes in within this of
# straight down [rad]: on a nut standing on a flat, the two flat pairs at 60 deg from its
# support (approach 30 deg from vertical); on one standing on a corner, the side flats.
FLAT_PINCH_MAX_TILT = math.radians(65.0)
# ... and this far up its flats from their middles, towards the palm [m]: on a nut standing
# on a flat, the lower finger then clears the table (at the middles, 2 mm; the flats are
# 50 mm long, the fingertips stay on them).
FLAT_PINCH_RISE = 0.012


def _flat_pinches(pos: np.ndarray, rot: np.ndarray) -> list[GraspFrame]:
    """A standing nut pinched across two flats from above: the fingers on flats of its rim,
    beside it, the palm over its rim, both faces free (so it goes onto an axle behind a
    seated wheel with nothing between them). The approach lies in the nut's plane, across
    the flats' normal, from above."""
    axis, frames = rot[:, 2], []
    apothem = NUT_CIRCUMRADIUS * math.cos(math.pi / 6)
    for a in (0.0, 60.0, 120.0):
        normal = rot @ np.array([math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0])
        approach = _unit(np.cross(axis, normal))
        approach = approach if approach @ UP < 0 else -approach
        tilt = math.acos(min(1.0, -float(approach @ UP)))
        if tilt > FLAT_PINCH_MAX_TILT:
            continue
        sign = math.copysign(1.0, float(np.cross(-UP, approach) @ axis) or 1.0)
        name = f"flat pinch {math.degrees(sign * tilt):+.0f} deg"
        centre = pos - FLAT_PINCH_RISE * approach
        frames += [GraspFrame(centre, approach, s * normal, apothem, name, PINCH)
                   for s in (1.0, -1.0)]
    return frames


def grasp_frames(kind: str, pos: np.ndarray, rot: np.ndarray, size=None) -> list[GraspFrame]:
    """Candidate grasps of an object, the plain top grasps first (palm approaching
    downward), then the other families over the object's symmetry:

    - a wheel or nut lying flat: the top pinch across a diameter (a nut across two flats;
      a tilted hand meets the table first);
    - standing (held upright): the rim pinch, fingertips on both faces near the top of the
      rim and the palm above the rim, outside the object's footprint along its axis; also
      with the approach turned by ``GRASP_TILTS`` about the object's axis; a nut also across
      two flats from above (:func:`_flat_pinches`), its faces free;
    - a column lying: across it, at the middle and ``COLUMN_GRIP_OFFSETS`` along it;
      standing: from above, and from the side at those offsets along it;
    - a box across either horizontal axis; a cylinder or sphere from above.
    """
    axis = rot[:, 2]
    down = -UP
    vertical = abs(axis @ UP) > 0.9
    if kind in ("wheel", "nut"):
        r_out = WHEEL_RADIUS if kind == "wheel" else NUT_CIRCUMRADIUS * math.cos(math.pi / 6)
        half_t = 0.5 * (WHEEL_THICKNESS if kind == "wheel" else NUT_THICKNESS)
        if vertical:  # lying flat: close on the rim across a diameter
            if kind == "wheel":
                return [GraspFrame(pos.copy(), down, None, r_out, grips=PINCH)]
            # a nut across two flats (their normals are the ring's boxes at k * 60 deg)
            flats = [rot @ np.array([math.cos(a), math.sin(a), 0.0])
                     for a in np.radians([0.0, 60.0, 120.0])]
            return [GraspFrame(pos.copy(), down, s * _unit(n - (n @ UP) * UP), r_out,
                               grips=PINCH) for n in flats for s in (1.0, -1.0)]
        # standing (held upright): pinch the two faces near the top of the rim
        frames = _flat_pinches(pos, rot) if kind == "nut" else []
        for tilt in (0.0, *GRASP_TILTS, *(-t for t in GRASP_TILTS)):
            turn = _tilted(axis, tilt)
            up = turn @ _unit(UP - (UP @ axis) * axis)
            depth = WHEEL_PINCH_DEPTH if kind == "wheel" else NUT_PINCH_DEPTH
            centre = pos + (r_out - depth) * up
            name = "rim pinch" if tilt == 0.0 else f"rim pinch {math.degrees(tilt):+.0f} deg"
            frames += [GraspFrame(centre, -up, s * _unit(axis), half_t, name, PINCH)
                       for s in (1.0, -1.0)]
        return frames
    if kind == "column":
        if vertical:
            frames = [GraspFrame(pos + 0.1 * axis, down, None, COLUMN_RADIUS)]
            for off in (0.0, *COLUMN_GRIP_OFFSETS):
                for a in np.radians([0.0, 90.0, 180.0, 270.0]):
                    side = np.array([math.cos(a), math.sin(a), 0.0])
                    frames.append(GraspFrame(pos + off * axis, -side, UP.copy(), COLUMN_RADIUS,
                                             f"side grip {off:+.2f} m"))
            return frames
        across = _unit(np.cross(axis, UP))
        frames = [GraspFrame(pos.copy(), down, s * across, COLUMN_RADIUS) for s in (1.0, -1.0)]
        frames += [GraspFrame(pos + off * axis, down, s * across, COLUMN_RADIUS,
                              f"top pinch {off:+.2f} m along")
                   for off in COLUMN_GRIP_OFFSETS for s in (1.0, -1.0)]
        return frames
    half = 0.5 * np.asarray(size if size is not None else (0.05, 0.05, 0.05), float)
    if kind == "box":
        frames = []
        for k in (0, 1):
            frames.append(GraspFrame(pos.copy(), down, _unit(rot[:, k]), float(half[k])))
        return sorted(frames, key=lambda f: f.radius)
    return [GraspFrame(pos.copy(), down, None, float(half[0]))]


def _palm_frame(palm: PalmTarget) -> tuple[np.ndarray, np.ndarray]:
    """The palm frame (origin [m], axes as columns) that meets ``palm`` exactly (an x axis
    across the approach is chosen when the target leaves it free)."""
    z = palm.approach
    if palm.x_axis is not None:
        x = palm.x_axis
    else:  # any axis across the approach
        x = _unit(np.cross(UP if abs(z @ UP) < 0.9 else np.array([1.0, 0.0, 0.0]), z))
    ideal = np.column_stack([x, np.cross(z, x), z])
    return palm.position - ideal @ palm.point, ideal


def palm_axes(frame: GraspFrame) -> tuple[np.ndarray, np.ndarray | None]:
    """Palm (z, x) axes for a grasp frame (x = y cross z, with y the closing direction)."""
    if frame.closing is None:
        return frame.approach, None
    return frame.approach, _unit(np.cross(frame.closing, frame.approach))


# ---------------------------------------------------------------------------- planning

APPROACH_DISTANCE = {"wheel": 0.15, "nut": 0.15}  # approach pose behind the seat [m]


def held_spheres(model: mujoco.MjModel, body: int, kind: str) -> np.ndarray:
    """Spheres (x, y, z, r in the object frame) that stand for a held object [m]."""
    if kind == "wheel":
        return disc_spheres(WHEEL_RADIUS, WHEEL_THICKNESS)
    if kind == "nut":
        return disc_spheres(NUT_CIRCUMRADIUS, NUT_THICKNESS, 6)
    if kind == "column":
        zs = np.linspace(-0.5 * COLUMN_LENGTH + COLUMN_RADIUS,
                         0.5 * COLUMN_LENGTH - COLUMN_RADIUS, 5)
        return np.array([(0.0, 0.0, z, COLUMN_RADIUS + 0.01) for z in zs])
    geoms = body_geoms(model, body)
    return np.array([(0.0, 0.0, 0.0, float(max(model.geom_rbound[g] for g in geoms)))])


def _stats(plan: MovementPlan) -> list[dict]:
    return _stats_of(plan.stats)


def _stats_of(stats) -> list[dict]:
    return [
        {"name": st.name, "N": st.N, "N_T": st.N_T, "M_eq": st.M_eq, "M_ineq": st.M_ineq,
         "n_eq": st.n_eq, "n_ineq": st.n_ineq, "obj": st.obj, "cpu_s": st.cpu_s,
         "wall_s": st.wall_s, "iterations": st.iterations, "status": st.status,
         "success": st.success}
        for st in stats
    ]


def _verification_message(v: Verification) -> str:
    """What a failed check says (empty where it passed)."""
    return "" if v.collision_free else (
        f"verification: clearance {v.min_clearance:.4f} m at {v.where}")


def _counted_elsewhere(res: SubproblemResult) -> SubproblemResult:
    """``res`` with its CPU and wall time at 0: a remembered answer, counted where it was
    solved."""
    return replace(res, stats=replace(res.stats, cpu_s=0.0, wall_s=0.0))


def _result(plan: MovementPlan) -> PlanResult:
    v = plan.verification
    return PlanResult(
        success=plan.success, phases=list(plan.phases), subproblems=_stats(plan),
        cpu_s=plan.cpu_s,
        min_clearance_m=None if v is None else v.min_clearance,
        grip_angle=OPEN_FINGER if plan.grip_angle is None else plan.grip_angle,
        finger_angles=None if plan.closure is None else tuple(plan.closure.angles),
        message=plan.message, plan=plan)


class MotionPlanner:
    """One :class:`planners.planner.ArmPlanner` per arm, fed with ARoS's task knowledge."""

    def __init__(self, model: mujoco.MjModel, settings, object_kinds: dict[int, str]) -> None:
        self.model = model
        mode = "paper" if settings.solver == "paper" else "fast"
        self.settings = PlannerSettings(T=settings.duration_s, tb=settings.tb,
                                        n_t=settings.n_t, solver=SolverSettings(mode=mode),
                                        verify_margin=VERIFY_MARGIN)
        self.bounce = settings.bounce
        self.object_kinds = object_kinds
        self._arms: dict[str, ArmPlanner] = {}
        self._request: dict[str, np.ndarray] = {}
        # Grasp postures (Pa) solved so far, by their exact inputs (see :meth:`_grasp_pa`).
        self._grasp_pas: dict[bytes, SubproblemResult] = {}
        # Processes a grasp choice scores its candidates in (aros_sim.parallel): its NLPs
        # do not depend on each other; 1 scores them here, one after another.
        self.workers = 1
        self.hands_close = False  # see hands_together
        # Per arm: another arm's plan as moving spheres (times from the start of the movement
        # being planned), kept clear by that arm's Pa and Pb (see aros_sim.concurrent).
        self.moving: dict[str, tuple] = {}

    def arm(self, side: str) -> ArmPlanner:
        if side not in self._arms:
            desc = arm_description(self.model, side)
            self._arms[side] = ArmPlanner(self.model, desc, self.settings)
        return self._arms[side]

    def finger_offset(self, side: str) -> float:
        """Distance of finger 1's base from the palm's approach axis [m] (from the model)."""
        return float(np.linalg.norm(self.model.body(f"{side}_f1_base").pos[:2]))

    def obstacles(self, data: mujoco.MjData, side: str, exclude: set[int]) -> list[Obstacle]:
        return scene_obstacles(self.model, data, side, self.object_kinds, exclude,
                               hand_box=not self.hands_close,
                               whole_arm=self.hands_close or bool(self.moving))

    @contextmanager
    def hands_together(self):
        """While the two hands work on one object (a handover), each plans around the other
        hand's own geoms, not the box around it (the object sits inside that box)."""
        before, self.hands_close = self.hands_close, True
        try:
            yield
        finally:
            self.hands_close = before

    def present(self, side, data, q0, hand0, obj: int, kind: str, pos, rot, direction,
                obstacles, T=None, T_present: float = 1.0, distance: float = 0.10
                ) -> PlanResult:
        """Carry the held ``obj`` to the pose (``pos``, ``rot``) where the other hand takes
        it: Pb to a pose ``distance`` [m] behind it against ``direction``, then one direct
        movement along ``direction`` onto it (the hand offers the object), as a transport's
        approach and insertion; phases ``carry`` and ``present``."""
        planner = self.arm(side)
        held = HeldObject.from_data(self.model, data, self.model.body(obj).name,
                                    f"{side}_palm", held_spheres(self.model, obj, kind),
                                    finger=hand0[1], spread=hand0[0])
        placement = Placement(np.asarray(pos, float), np.asarray(rot, float),
                              np.asarray(direction, float),
                              symmetric=kind in ("wheel", "nut", "column", "cylinder", "sphere"))
        plan = planner.transport(np.concatenate([q0, hand0]), placement, held, obstacles, data,
                                 T=T, T_insert=T_present, approach_distance=distance,
                                 moving=self.moving.get(side, ()))
        result = _result(self._direct(plan))
        if result.success:
            names_ = ("carry", "present")
            result.phases = [replace(p, name=names_[min(k, 1)])
                             for k, p in enumerate(result.phases)]
        return result

    def without(self, data: mujoco.MjData, bodies: set[int]) -> mujoco.MjData:
        """A copy of the state with ``bodies`` (free objects) moved far away: the plan's
        verification then ignores an object the hand is leaving or carrying."""
        if not bodies:
            return data
        copy = mujoco.MjData(self.model)
        copy.qpos[:] = data.qpos
        copy.mocap_pos[:] = data.mocap_pos
        copy.mocap_quat[:] = data.mocap_quat
        for k, b in enumerate(sorted(bodies)):
            jnt = self.model.body_jntadr[b]
            if jnt >= 0 and self.model.jnt_type[jnt] == mujoco.mjtJoint.mjJNT_FREE:
                adr = self.model.jnt_qposadr[jnt]
                copy.qpos[adr:adr + 3] = (100.0 + 10.0 * k, 100.0, 100.0)
        mujoco.mj_kinematics(self.model, copy)
        return copy

    def _direct(self, plan: MovementPlan) -> MovementPlan:
        """Fault injection (``bounce = false``): the same plan without its bounce."""
        if self.bounce or not plan.success:
            return plan
        phases = tuple(
            p if p.thetab is None else replace(p, trajectory=replace(p.trajectory, thetab=None))
            for p in plan.phases)
        return replace(plan, phases=phases)

    def request_posture(self, side: str) -> np.ndarray:
        """The request gesture's final posture: arm and an open hand [rad]."""
        return np.concatenate([np.radians(REQUEST_POSTURE_DEG[side]), [0.0, OPEN_FINGER]])

    def request(self, side, data, q0, hand0, obstacles, T=None) -> PlanResult:
        planner = self.arm(side)
        qf = self.request_posture(side)
        plan = planner.request(np.concatenate([q0, hand0]), qf, obstacles, data, T=T,
                               moving=self.moving.get(side, ()))
        return _result(self._direct(plan))

    def reach(self, side, data, q0, hand0, target: PalmTarget, obstacles, T=None
              ) -> PlanResult:
        """Pa + Pb: the palm to ``target``, the hand as it is."""
        plan = self.arm(side).reach(np.concatenate([q0, hand0]), target, obstacles, data, T=T,
                                    moving=self.moving.get(side, ()))
        return _result(self._direct(plan))

    def return_home(self, side, data, q0, hand0, q_home, obstacles, T=None,
                    keep_hand: bool = False) -> PlanResult:
        """Pa + Pb back to the park posture ``q_home``; the hand opens to the park posture's
        fingers, or (``keep_hand``: it still holds an object) stays as it is."""
        planner = self.arm(side)
        hand = np.asarray(hand0, float) if keep_hand else np.array([0.0, HOME_FINGER])
        home = np.concatenate([q_home, hand])
        plan = planner.return_home(np.concatenate([q0, hand0]), home, obstacles, data, T=T,
                                   moving=self.moving.get(side, ()))
        return _result(self._direct(plan))

    def _grasps(self, side: str, kind: str, pos: np.ndarray, rot: np.ndarray, grip: str,
                size=None) -> list[Grasp]:
        """The planner's grasp candidates for an object at (``pos``, ``rot``), best first."""
        return [g for _, g in self._named_grasps(side, kind, pos, rot, (grip,), size)]

    def _named_grasps(self, side: str, kind: str, pos: np.ndarray, rot: np.ndarray,
                      grips: tuple[str, ...], size=None) -> list[tuple[str, Grasp]]:
        """(name, grasp) for every grasp frame of the object and every grip in ``grips``."""
        grasps = []
        offset = self.finger_offset(side)
        for k, fr in enumerate(grasp_frames(kind, pos, rot, size), 1):
            # the frame's own grips when the scenario names none, else the named one
            use = grips if len(grips) == 1 else tuple(g for g in grips if g in fr.grips)
            _, x_axis = palm_axes(fr)
            radius = fr.radius
            if fr.closing is not None and radius < offset:
                # Fingers 1 and 2 sit ``offset`` off the approach axis (across the closing
                # direction): on a slab thinner than that, their tips touch its face at
                # this distance from the axis.
                radius = math.hypot(offset, radius)
            grasps += [(f"{fr.name} #{k} ({grip})",
                        Grasp(fr.centre, fr.approach, radius, grip, x_axis)) for grip in use]
        return grasps

    def _grasp_target(self, side: str, g: Grasp):  # noqa: ANN202
        """The finger closure of grasp ``g`` (None if the fingers cannot close on it), the
        palm target that puts its centre between the fingers, and the open hand [rad]."""
        planner = self.arm(side)
        closure = planner.closure.solve(g.radius, g.grip)
        if not closure.converged:
            return None
        palm = PalmTarget(g.centre, g.approach, g.x_axis,
                          point=np.array([0.0, 0.0, closure.standoff]))
        return closure, palm, planner.open_hand(closure)

    def _grasp_pa(self, side: str, x0: np.ndarray, palm: PalmTarget, hand: np.ndarray,
                  target: Obstacle, others: list[Obstacle]) -> SubproblemResult | None:
        """The grasp's final posture (Pa, the grasp's tolerance, the open fingers clear of
        ``target``) as a grasp choice solved it (:meth:`_grasp_pas_of`), remembered by its
        inputs, for the reach that then takes it; None if none was solved. Its CPU time
        comes at 0 (counted where it was solved)."""
        res = self._grasp_pas.get(self._grasp_pa_key(side, x0, palm, hand, target, others))
        return None if res is None else _counted_elsewhere(res)

    @staticmethod
    def _grasp_pa_key(side: str, x0: np.ndarray, palm: PalmTarget, hand: np.ndarray,
                      target: Obstacle, others: list[Obstacle]) -> bytes:
        parts = [np.asarray(x0, float), palm.position, palm.approach, palm.point,
                 palm.x_axis if palm.x_axis is not None else [np.nan], np.asarray(hand, float),
                 *(o.params() for o in (target, *others))]
        return side.encode() + "|".join(o.name for o in (target, *others)).encode() + \
            np.concatenate([np.ravel(v) for v in parts]).tobytes()

    def _solve_grasp_pa(self, side: str, x0: np.ndarray, palm: PalmTarget, hand: np.ndarray,
                        target: Obstacle, others: list[Obstacle]) -> SubproblemResult:
        planner = self.arm(side)
        return planner.final_posture(x0, palm, others, hand=hand, name="Pa",
                                     delta=planner.settings.grasp_delta, target_obstacle=target)

    def _grasp_pas_of(self, side: str, x0: np.ndarray, aims: list, target: Obstacle,
                      others: list[Obstacle]) -> list[SubproblemResult]:
        """The grasp's final posture (Pa, exactly as :meth:`ArmPlanner.reach_to_grasp` solves
        it) of each ``(closure, palm, hand)`` of ``aims``, remembered by its inputs (a
        regrasp's search scores the same pick-up for several spots): those not remembered
        solved in :attr:`workers` processes (the same answers as one after another: each is
        a function of its inputs). A remembered or repeated one comes with its CPU at 0."""
        keys = [self._grasp_pa_key(side, x0, palm, hand, target, others)
                for _, palm, hand in aims]
        new = list(dict.fromkeys(k for k in keys if k not in self._grasp_pas))
        first = {k: aims[keys.index(k)] for k in new}
        answers = fork_map(lambda k: self._solve_grasp_pa(side, x0, first[k][1], first[k][2],
                                                          target, others),
                           new, self.workers)
        self._grasp_pas.update(zip(new, answers, strict=True))
        fresh = set(new)
        out = []
        for k in keys:
            res = self._grasp_pas[k]
            if k in fresh:  # its CPU counts once, where it was solved
                fresh.discard(k)
                out.append(res)
            else:
                out.append(_counted_elsewhere(res))
        return out

    def choose_grasp(self, side, data, q0, hand0, obj: int, kind: str, grips: tuple[str, ...],
                     obstacles, size=None, seat=None, slack: float = 0.0,
                     skip: Mapping[str, str] | None = None) -> tuple[Grasp | None, dict]:
        """End-state comfort (Rosenbaum): the grasp chosen with the placement in view.

        Every candidate (every grasp frame of the object, every grip in ``grips``) is scored
        by its reach's final posture (Pa) and, when the object goes to ``seat`` (position
        [m], rotation) next, by the transport's Pa1 (insertion) and Pa2 (approach) with the
        object held in that grip, all feasible (the seated posture ``slack`` [m] clearer
        than the verification asks, for an object that will not be exactly where it is
        assumed); the score is the sum of their objectives,
        and the cheapest candidate is taken. The candidates are scored in :attr:`workers`
        processes (:mod:`aros_sim.parallel`), with the same answers as one after another.
        Returns it (None if none is feasible) and the
        report: ``chosen``, ``tried`` and ``candidates`` (name, grip, objectives, cost,
        ``why`` not, and ``unsolved`` where the solver found no posture or the fingers no
        closure, not where a check failed); with
        a seat, also ``seated_rotation``: the object's frame (3x3, nested lists) where the
        chosen grasp's insertion posture seats it (turned as it will be where the seat
        leaves it free to turn). ``skip``: candidates (by name) not to try, each with the
        reason the report gives. ``cpu_s``: the CPU seconds of every solve of the choice,
        in whichever process; of them ``cpu_s_scored_ahead`` (where there are any): the
        placements scored alongside another that then ruled them out.
        """
        x0 = np.concatenate([q0, hand0])
        pos, rot = data.xpos[obj].copy(), data.xmat[obj].reshape(3, 3).copy()
        target = object_obstacle(self.model, data, obj, kind)
        others = [o for o in obstacles if o.name != target.name]
        cpu, report, aims, skipped = 0.0, [], [], 0
        for name, g in self._named_grasps(side, kind, pos, rot, grips, size):
            row = {"name": name, "grip": g.grip, "feasible": False, "cost": None}
            report.append(row)
            if skip and name in skip:
                row["why"] = skip[name]
                skipped += 1
                continue
            aim = self._grasp_target(side, g)
            if aim is None:
                row.update(why="no finger closure", unsolved=True)
                continue
            aims.append((len(report) - 1, g, aim))
        ready = []
        answers = self._grasp_pas_of(side, x0, [aim for _, _, aim in aims], target, others)
        for (k, g, (closure, palm, _)), ra in zip(aims, answers, strict=True):
            row = report[k]
            cpu += ra.stats.cpu_s
            row.update(obj_grasp=ra.stats.obj, cpu_s=ra.stats.cpu_s)
            if not ra.success:
                row.update(why=f"grasp posture: {ra.stats.status}", unsolved=True)
                continue
            ready.append((ra.stats.obj, k, g, palm, closure, ra))
        best = None
        placed: dict[int, tuple] = {}  # placements scored ahead, by place in ``order``

        def placement(n: int) -> tuple:
            """The placement of ``order[n]`` (:meth:`_placement_cost`), scored together
            with the next candidates the best so far does not rule out, one per worker
            (those that then turn out to be ruled out cost CPU, not time)."""
            if n not in placed:
                batch = [m for m in range(n, len(order))
                         if best is None or order[m][0] < best[0]][:self.workers]
                placed.update(zip(batch, fork_map(
                    lambda m: self._placement_cost(side, data, obj, kind, order[m][3],
                                                   order[m][4], order[m][5], others, seat,
                                                   slack),
                    batch, self.workers), strict=True))
            return placed.pop(n)

        # Cheapest grasps first: once a grasp alone costs more than the best grasp and
        # placement together, no later one can win (the placement's objectives are >= 0).
        order = sorted(ready, key=lambda r: (r[0], r[1]))
        for n, (cost, k, g, *_) in enumerate(order):
            row = report[k]
            if best is not None and cost >= best[0]:
                row["why"] = "not scored: its grasp alone costs more than the best"
                continue
            if seat is not None:
                extra, why, used, seated = placement(n)
                cpu += used
                row["cpu_s"] += used
                row.update(extra)
                if why:
                    row["why"] = why
                    continue
                cost += sum(extra.values())
            row.update(feasible=True, cost=float(cost))
            if best is None or cost < best[0]:
                best = (cost, row["name"], g, None if seat is None else seated)
        unused = sum(p[2] for p in placed.values())  # scored ahead, then ruled out
        cpu += unused
        doc = {"chosen": None if best is None else best[1], "tried": len(report) - skipped,
               "candidates": report, "cpu_s": cpu}
        if unused:
            doc["cpu_s_scored_ahead"] = unused
        if skipped:
            doc["skipped"] = skipped
        if best is not None and seat is not None:
            doc["seated_rotation"] = best[3].tolist()
        return (None if best is None else best[2]), doc

    def _placement_cost(self, side: str, data, obj: int, kind: str, palm: PalmTarget,
                        closure, ra, obstacles, seat, slack: float = 0.0
                        ) -> tuple[dict, str, float, np.ndarray | None]:
        """The transport's final postures with ``obj`` held as the grasp ``palm`` (answered
        by ``ra``) holds it: their objectives (``obj_insert``, ``obj_approach``; where the
        solver found no posture, ``unsolved``), why they are infeasible (empty if they are
        not), their CPU time [s] and the object's frame where the insertion posture seats it
        (None if infeasible)."""
        planner = self.arm(side)
        grip_hand = np.array([0.0, planner.description.hand.grip_value(closure)])
        qg = np.concatenate([ra.x, grip_hand])
        held = self._held_in(data, obj, kind, palm, grip_hand)
        placement = self._placement(data, obj, kind, *seat)  # seat: (pos, rot, free)
        distance = APPROACH_DISTANCE.get(kind, planner.settings.approach_distance)
        insert_t, approach_t = placement.palm_targets(held, distance)
        obstacles, used, refused = list(obstacles), 0.0, ""
        need = self.settings.verify_margin + slack
        for grow in range(GROW_ROUNDS + 1):
            r1 = planner.final_posture(qg, insert_t, obstacles, hand=grip_hand, name="Pa1",
                                       delta=planner.settings.place_delta)
            used += r1.stats.cpu_s
            if not r1.success and refused:  # no posture keeps that far: the check stands
                return {}, refused, used, None
            if not r1.success:
                return {"unsolved": True}, f"insertion posture: {r1.stats.status}", used, None
            # The seated posture in MuJoCo, the object carried in this grip (its seating
            # contacts intended): the spheres of Pa1 can pass where a finger meets the base.
            qi = np.concatenate([r1.x, grip_hand])
            v = self._verification(side, self.posed(data, side, qg),
                                   [planner.phase("seated", qi, qi, None, 1.0)], held=obj,
                                   n_t=1)
            short = need - v.min_clearance
            if v.collision_free and short <= 0.0:
                break
            refused = "insertion posture: " + (
                _verification_message(v) if not v.collision_free
                else f"clearance {v.min_clearance:.4f} m")
            # What the spheres miss of a finger (at most GROW_MAX): Pa1 again with the
            # obstacle grown by the shortfall, as the transport's plan will be made
            # (ArmPlanner's kept-clear rounds).
            k = planner.obstacle_at(obstacles, v.where[3])
            if grow == GROW_ROUNDS or not 0.0 < short <= GROW_MAX or k is None:
                return {}, refused, used, None
            obstacles[k] = grown(obstacles[k], short + GROW_EXTRA)
        r2 = planner.final_posture(np.concatenate([r1.x, grip_hand]), approach_t, obstacles,
                                   hand=grip_hand, name="Pa2", start=r1,
                                   delta=planner.settings.place_delta,
                                   held=held.palm_spheres())
        used += r2.stats.cpu_s
        if not r2.success:
            return {"unsolved": True}, f"approach posture: {r2.stats.status}", used, None
        # where the insertion posture seats the object (its turn, where it is free to turn)
        palm_rot = self.posed(data, side, qi).site_xmat[self.model.site(f"{side}_palm").id]
        seated = palm_rot.reshape(3, 3) @ held.rotation
        return {"obj_insert": r1.stats.obj, "obj_approach": r2.stats.obj}, "", used, seated

    def _held_in(self, data, obj: int, kind: str, palm: PalmTarget,
                 hand: np.ndarray) -> HeldObject:
        """The object as the hand would hold it with the grasp ``palm``: its pose relative
        to the grasp's ideal palm frame, with the fingers at ``hand`` (spread, finger)."""
        origin, ideal = _palm_frame(palm)
        pos, rot = data.xpos[obj], data.xmat[obj].reshape(3, 3)
        return HeldObject(self.model.body(obj).name, ideal.T @ (pos - origin), ideal.T @ rot,
                          held_spheres(self.model, obj, kind), finger=float(hand[1]),
                          spread=float(hand[0]))

    def reach_to_grasp(self, side, data, q0, hand0, obj: int, kind: str, grip: str,
                       obstacles, size=None, T=None, grasps=None) -> PlanResult:
        """Pa + Pb to grasp ``obj``: with ``grasps`` (e.g. the one :meth:`choose_grasp`
        chose), else the object's candidates in order, the first feasible one."""
        planner = self.arm(side)
        pos = data.xpos[obj].copy()
        rot = data.xmat[obj].reshape(3, 3).copy()
        if grasps is None:
            grasps = self._grasps(side, kind, pos, rot, grip, size)
        target = object_obstacle(self.model, data, obj, kind)
        x0 = np.concatenate([q0, hand0])
        aim = self._grasp_target(side, grasps[0]) if grasps else None
        # the grasp choice's answer for the first candidate, if it has one
        final = None if aim is None else self._grasp_pa(
            side, x0, aim[1], aim[2], target, [o for o in obstacles if o.name != target.name])
        moving = self.moving.get(side, ())
        plan = planner.reach_to_grasp(x0, grasps, target, obstacles, data,
                                      target_body=self.model.body(obj).name, T=T,
                                      final=None if moving else final, moving=moving)
        return _result(self._direct(plan))

    def handover_request(self, side, data, q0, hand0, obj: int, kind: str, grip: str,
                         place: np.ndarray, obstacles, size=None, T=None,
                         grasps=None) -> PlanResult:
        """The request gesture of a hand-over (panel A): the open hand held out at the
        hand-over place, grasp-ready for the grip the next reach-to-grasp will use, and the
        pose the partner brings the object to, which follows from that posture.

        The final posture is a Pa (the grasp's tolerance) for the grasp of ``obj`` centred
        at ``place`` [m] (its orientation as the partner holds it now; ``grasps``: the
        candidates, e.g. the one chosen with the placement in view), with the palm held
        ``HANDOVER_OFFSET`` back along the approach; the first candidate grasp with a
        posture whose open hand clears the object at its hand-over pose is taken. The
        object's hand-over pose (``PlanResult.handover``) is that grasp's object pose
        relative to the palm, moved the offset along the approach, carried by the
        posture's actual palm frame: the partner puts the object into the open hand, and
        the reach-to-grasp is a short movement onto it.
        """
        planner = self.arm(side)
        x0 = np.concatenate([q0, hand0])
        place = np.asarray(place, float)
        rot = data.xmat[obj].reshape(3, 3).copy()
        target = object_obstacle(self.model, data, obj, kind)
        others = [o for o in obstacles if o.name != target.name]
        out = PlanResult(success=False, message="hand-over: no grasp-ready posture")
        for g in grasps or self._grasps(side, kind, place, rot, grip, size):
            closure = planner.closure.solve(g.radius, g.grip)
            if not closure.converged:
                continue
            hand = planner.open_hand(closure)
            palm = PalmTarget(g.centre - HANDOVER_OFFSET * g.approach, g.approach, g.x_axis,
                              point=np.array([0.0, 0.0, closure.standoff]))
            res = planner.final_posture(x0, palm, others, hand=hand, name="Pa",
                                        delta=planner.settings.grasp_delta)
            out.subproblems += _stats_of([res.stats])
            out.cpu_s += res.stats.cpu_s
            if not res.success:
                continue
            qf = np.concatenate([res.x, hand])
            pose = self._handover_pose(side, data, place, rot, palm,
                                       planner.phase("grasp-ready", qf, qf, None, 1.0))
            # The object comes in while the arm moves: the arm's path keeps clear of it at
            # the hand-over pose as well as where it is now.
            at_place = self.moved(data, {obj: pose})
            arriving = replace(object_obstacle(self.model, at_place, obj, kind),
                               name=f"{target.name}@handover")
            plan = self._direct(planner.request(x0, qf, [*obstacles, arriving], data, T=T))
            result = _result(plan)
            result.subproblems = out.subproblems + result.subproblems
            result.cpu_s += out.cpu_s
            if not result.success:
                out = result
                continue
            for delay in HANDOVER_DELAYS:  # the partner waits for the arm, if it must
                clearance, when = self.arriving_clearance(data, result.phases[-1], obj, pose,
                                                          delay)
                if clearance >= self.settings.verify_margin:
                    break
            else:
                out = result  # its subproblems and CPU count with the next candidate's
                out.message = (f"hand-over: the arriving {target.name} comes "
                               f"{clearance:.4f} m from the arm at t = {when:.2f} s")
                out.success, out.phases = False, []
                continue
            planned = result.min_clearance_m
            result.min_clearance_m = clearance if planned is None else min(planned, clearance)
            result.handover = (*pose, delay)
            return result
        return out

    def arriving_clearance(self, data, phase: Phase, obj: int,
                           pose: tuple[np.ndarray, np.ndarray], delay: float = 0.0,
                           density: int = 200) -> tuple[float, float]:
        """The dense MuJoCo check of the robot moving through ``phase`` while the partner
        brings ``obj`` from where it is in ``data`` to ``pose`` on :func:`handover_path`
        (starting after ``delay``, a fraction of the phase):
        the smallest signed distance between the robot's and the object's geoms [m], and
        when [s] (the object's intended contact, the grasp, comes in the next movement)."""
        m = self.model
        scratch = mujoco.MjData(m)
        scratch.qpos[:] = data.qpos
        adr = m.jnt_qposadr[m.body_jntadr[obj]]
        r0 = data.xmat[obj].reshape(3, 3)
        robot = [g for b in aros_model.robot_body_ids(m) for g in body_geoms(m, int(b))]
        own = body_geoms(m, obj)
        ts = np.linspace(0.0, phase.T, density + 1)
        positions, quats = handover_path(data.xpos[obj], r0, *pose, ts / phase.T, delay)
        q = phase.sample(ts).q
        qadr = [m.joint(j).qposadr[0] for j in phase.joints]
        best, when = np.inf, 0.0
        for k, t in enumerate(ts):
            scratch.qpos[qadr] = q[k]
            scratch.qpos[adr:adr + 3], scratch.qpos[adr + 3:adr + 7] = positions[k], quats[k]
            mujoco.mj_kinematics(m, scratch)
            gap = geom_gap(m, scratch, robot, own)
            if gap < best:
                best, when = gap, float(t)
        return float(best), when

    def _handover_pose(self, side: str, data, place, rot, palm: PalmTarget,
                       phase: Phase) -> tuple[np.ndarray, np.ndarray]:
        """The object's world pose (position [m], rotation) in the open hand at the end of
        ``phase``: its pose relative to the ideal palm frame of ``palm`` (a grasp centred at
        ``place``, held ``HANDOVER_OFFSET`` back), carried by the posture's actual palm."""
        origin, ideal = _palm_frame(palm)
        rel_pos, rel_rot = ideal.T @ (place - origin), ideal.T @ rot
        scratch = self.posed(data, side, phase.thetaf)
        sid = self.model.site(f"{side}_palm").id
        p, r = scratch.site_xpos[sid].copy(), scratch.site_xmat[sid].reshape(3, 3).copy()
        return p + r @ rel_pos, r @ rel_rot

    def moved(self, data: mujoco.MjData, poses: dict[int, tuple[np.ndarray, np.ndarray]]
              ) -> mujoco.MjData:
        """A copy of the state with free bodies moved to ``poses`` (position, rotation)."""
        copy = mujoco.MjData(self.model)
        copy.qpos[:] = data.qpos
        copy.mocap_pos[:] = data.mocap_pos
        copy.mocap_quat[:] = data.mocap_quat
        for b, (pos, rot) in poses.items():
            adr = self.model.jnt_qposadr[self.model.body_jntadr[b]]
            copy.qpos[adr:adr + 3] = pos
            mujoco.mju_mat2Quat(copy.qpos[adr + 3:adr + 7], np.asarray(rot, float).ravel())
        mujoco.mj_kinematics(self.model, copy)
        return copy

    def _held_and_placement(self, data, side, obj: int, kind: str, hand0, seat_pos,
                            seat_rot, free: bool = False) -> tuple[HeldObject, Placement]:
        """The object as the hand holds it now, and where it goes (see :meth:`_placement`)."""
        held = HeldObject.from_data(self.model, data, self.model.body(obj).name,
                                    f"{side}_palm", held_spheres(self.model, obj, kind),
                                    finger=hand0[1], spread=hand0[0])
        return held, self._placement(data, obj, kind, seat_pos, seat_rot, free)

    def _placement(self, data, obj: int, kind: str, seat_pos, seat_rot,
                   free: bool = False) -> Placement:
        """Where the object goes: into a slot along -seat z, or (``free``) put down from
        above onto a surface, whatever the seat's orientation (a piece stood on its rim)."""
        if kind == "box":
            seat_rot = self._nearest_box_yaw(data, obj, seat_rot)
        return Placement(seat_pos, seat_rot, -UP if free else -seat_rot[:, 2],
                         symmetric=kind in ("wheel", "nut", "column", "cylinder", "sphere"))

    def _nearest_box_yaw(self, data, obj: int, seat_rot: np.ndarray) -> np.ndarray:
        """The seat frame turned about its z axis by the box's symmetry (a half turn; a
        quarter turn too when its base is square) to the turn nearest the box's own frame
        now: the same footprint for the placement, the least wrist rotation to get there.
        A box seated by the given frame as such can need a half turn of the wrist, which
        swings the held box at 3 rad/s and slides it out of a pinch."""
        size = self.model.geom_size[body_geoms(self.model, obj)[0]]
        square = abs(size[0] - size[1]) < 1e-6
        now = data.xmat[obj].reshape(3, 3)
        best, best_cos = seat_rot, -np.inf
        for a in np.arange(4 if square else 2) * (np.pi / 2 if square else np.pi):
            turn = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0],
                             [0.0, 0.0, 1.0]])
            rot = seat_rot @ turn
            cos = float(np.trace(now.T @ rot))  # 1 + 2 cos(angle between the frames)
            if cos > best_cos:
                best, best_cos = rot, cos
        return best

    def transport(self, side, data, q0, hand0, obj: int, kind: str, seat_pos, seat_rot,
                  obstacles, T=None, free: bool = False) -> PlanResult:
        """Carry the held ``obj`` to its seat (``free``: put it down there, see
        :meth:`_placement`) and insert it in one movement along the line."""
        planner = self.arm(side)
        held, placement = self._held_and_placement(data, side, obj, kind, hand0, seat_pos,
                                                   seat_rot, free)
        # Wheels and nuts start their insertion clear of the axle's end.
        approach = APPROACH_DISTANCE.get(kind)
        plan = planner.transport(np.concatenate([q0, hand0]), placement, held, obstacles, data,
                                 T=T, T_insert=T, approach_distance=approach,
                                 moving=self.moving.get(side, ()))
        result = _result(self._direct(plan))
        if plan.success and len(plan.palm_targets) == 2:
            self._straight_insertion(side, planner, result, plan.palm_targets, obstacles, data,
                                    obj)
        return result

    def lift(self, side, data, q0, hand0, obstacles, height: float, T: float,
             across=(0.0, 0.0, 0.0)) -> PlanResult:
        """A direct movement that raises the palm by ``height`` [m] (and moves it by the
        horizontal ``across`` [m]), orientation kept (Pa)."""
        return self.shift(side, data, q0, hand0, obstacles, height * UP + np.asarray(across),
                          T, "lift", "Pl")

    def withdraw(self, side, data, q0, hand0, obstacles, distance: float,
                 T: float, placed: int | None = None) -> PlanResult:
        """A direct movement that backs the palm off along its approach axis by ``distance``
        [m], orientation kept: the open hand leaves a placed object the way it came.
        Verified like any plan against the scene without ``placed`` (the hand starts at it):
        a hand beside the base plate can meet its edge on the way up."""
        sid = self.model.site(f"{side}_palm").id
        approach = data.site_xmat[sid].reshape(3, 3)[:, 2]
        check = self.without(data, {placed} if placed is not None else set())
        return self.shift(side, data, q0, hand0, obstacles, -distance * approach, T,
                          "withdraw", "Pr", verify_in=check)

    def posed(self, data: mujoco.MjData, side: str, x: np.ndarray) -> mujoco.MjData:
        """A copy of the state with the ``side`` arm and hand at the planner posture ``x``."""
        planner = self.arm(side)
        phase = planner.phase("posture", x, x, None, 1.0)
        copy = self.moved(data, {})
        q = phase.sample(np.array([0.0])).q[0]
        for j, value in zip(phase.joints, q, strict=True):
            copy.qpos[self.model.joint(j).qposadr[0]] = value
        mujoco.mj_kinematics(self.model, copy)
        return copy

    def verify_phases(self, side, data, phases, held: int | None = None,
                      n_t: int | None = None, seats: bool = True) -> tuple[bool, float, str]:
        """The dense MuJoCo check of ``phases`` in ``data``: (collision-free, clearance [m],
        a message when not). ``held``: an object the hand carries; the last phase seats it
        (its contacts there are intended) unless ``seats`` is false (it is only carried)."""
        v = self._verification(side, data, phases, held, n_t, seats)
        return v.collision_free, v.min_clearance, _verification_message(v)

    def _verification(self, side, data, phases, held: int | None = None,
                      n_t: int | None = None, seats: bool = True) -> Verification:
        """:meth:`verify_phases`' check itself (where the clearance is least, too)."""
        planner = self.arm(side)
        window = 0.1 if held is None else (1.0 if seats else 0.0)
        return planner.verifier.verify(data, phases, n_t or planner.settings.n_t,
                                       held_body=held, contact_window=window,
                                       margin=planner.settings.verify_margin)

    def shift(self, side, data, q0, hand0, obstacles, offset, T: float, name: str,
              label: str, verify_in: mujoco.MjData | None = None) -> PlanResult:
        """A direct movement (phase ``name``) that moves the palm by ``offset`` [m],
        orientation kept: a Pa (statistics ``label``) and no bounce; checked in
        ``verify_in`` (a scene state) when given."""
        planner = self.arm(side)
        sid = self.model.site(f"{side}_palm").id
        rot = data.site_xmat[sid].reshape(3, 3)
        target = PalmTarget(data.site_xpos[sid] + np.asarray(offset, float), rot[:, 2],
                            rot[:, 0])
        x0 = np.concatenate([q0, hand0])
        res = planner.final_posture(x0, target, obstacles, hand=np.asarray(hand0), name=label)
        out = PlanResult(success=res.success, subproblems=_stats_of([res.stats]),
                         cpu_s=res.stats.cpu_s, message="" if res.success else
                         f"{name}: {res.stats.status}")
        if res.success:
            out.phases = [planner.phase(name, x0, np.concatenate([res.x, hand0]), None, T)]
            if verify_in is not None:
                out.success, out.min_clearance_m, out.message = self.verify_phases(
                    side, verify_in, out.phases)
                if not out.success:
                    out.message = f"{name}: {out.message}"
        return out

    def insertion(self, side, data, q0, hand0, obj: int, kind: str, seat_pos, seat_rot,
                  obstacles, T_correct: float, T_insert: float,
                  free: bool = False) -> PlanResult:
        """Re-plan an insertion from where the hand is now (near the approach pose), for the
        held object's *measured* pose in the hand: a grip that shifted by a few millimetres
        on the way no longer pushes the hole past the axle or the column past its socket.

        Phases: a direct correction to the approach pose for the object as it is held
        (Pa2), then the insertion through postures on the line (Pw..., Pa1).
        """
        planner = self.arm(side)
        held, placement = self._held_and_placement(data, side, obj, kind, hand0, seat_pos,
                                                   seat_rot, free)
        distance = APPROACH_DISTANCE.get(kind, planner.settings.approach_distance)
        insert_t, approach_t = placement.palm_targets(held, distance)
        hand = np.asarray(hand0, dtype=float)
        x0 = np.concatenate([q0, hand])
        out = PlanResult(success=False)

        def pa(q, target, name, what, start=None):  # noqa: ANN001, ANN202
            r = planner.final_posture(q, target, obstacles, hand=hand, name=name,
                                      delta=planner.settings.place_delta, start=start)
            out.subproblems += _stats_of([r.stats])
            out.cpu_s += r.stats.cpu_s
            if not r.success:
                out.message = f"re-planned {what}: {r.stats.status}"
            return r

        ra = pa(x0, approach_t, "Pa2", "approach")
        if not ra.success:
            return out
        qa = np.concatenate([ra.x, hand])
        ri = pa(qa, insert_t, "Pa1", "insertion", start=ra)
        if not ri.success:
            return out
        qi = np.concatenate([ri.x, hand])
        out.phases = [planner.phase("correct", x0, qa, None, T_correct),
                      *self._line_phases(planner, out, qa, qi, insert_t, approach_t,
                                         obstacles, T_insert)]
        out.success = True
        return out

    def _straight_insertion(self, side: str, planner: ArmPlanner, result: PlanResult,
                            targets, obstacles, data, obj: int) -> None:
        """Make the insertion (a direct movement in joint space, whose hand path bows away
        from the insertion line) one movement of the palm along the line, and verify the
        plan again with it; the planned insertion stays if either fails."""
        insert_t, approach_t = targets
        ph = result.phases[-1]
        line = self._line_phases(planner, result, ph.theta0, ph.thetaf, insert_t, approach_t,
                                 obstacles, ph.T)
        if line[0].trajectory is ph.trajectory or line[0].trajectory.thetab is not None:
            return
        phases = [*result.phases[:-1], *line]
        ok, clearance, msg = self.verify_phases(side, data, phases, held=obj)
        if not ok:
            LOG.info("keeping the joint-space insertion (the line: %s)", msg)
            return
        result.phases = phases
        result.min_clearance_m = clearance

    def _line_phases(self, planner: ArmPlanner, result: PlanResult, qa, qi, insert_t,
                     approach_t, obstacles, T: float) -> list[Phase]:
        """The insertion qa -> qi as one movement of the palm along the insertion line
        (:func:`planners.line_motion.line_phase`: postures solved along it with the placing
        tolerance, a minimum-jerk time law); the statistics of its postures go into
        ``result``. If a posture on the line has none, the direct movement qa -> qi."""
        phase, stats = line_phase(planner, "insert", qa, approach_t, insert_t, obstacles, T,
                                  delta=planner.settings.place_delta)
        result.subproblems += _stats_of(stats)
        result.cpu_s += float(sum(st.cpu_s for st in stats))
        if phase is None:
            return [planner.phase("insert", qa, qi, None, T)]
        return [phase]
