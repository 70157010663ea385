"""ARoS's side of planning: obstacles from the scene, grasp frames from objects, and calls
into the robot-agnostic planner (:mod:`planners`).

What lives here is task knowledge that the planner must not have: how to grasp a wheel, a
nut or a column, which bodies of the scene are obstacles and which primitive stands for each,
the request posture. The movement plans themselves (Pa, Pb, Eq. 1) come from :mod:`planners`.
"""

from __future__ import annotations

import math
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
from aros_sim.robot import arm_description
from planners.obstacles import Obstacle, from_geom
from planners.plan import MovementPlan, Phase
from planners.planner import ArmPlanner
from planners.settings import PlannerSettings, SolverSettings
from planners.targets import Grasp, HeldObject, PalmTarget, Placement, disc_spheres

OPEN_FINGER = math.radians(20.0)  # finger angle of an open hand [rad]
# A plan must keep this far from everything (true geoms) to count as collision-free: the
# executed movement is within a few tenths of a degree of the plan, a few millimetres at the
# hand, and a hand passing something at speed needs that room [m].
VERIFY_MARGIN = 0.003
UP = np.array([0.0, 0.0, 1.0])
HOME_FINGER = math.radians(70.0)  # the park posture's fingers [rad]
# Request gesture (panel A), the given final posture: the open hand held out toward the
# partner, palm centre at (-0.40, +-0.42, 1.10) m, approach (-1, 0, 0.4). Found with the
# planner's Pa by scripts/request_posture.py [deg].
REQUEST_POSTURE_DEG = {
    "right": (-118.49, -95.0, 103.98, -93.54, -23.97, -51.0, 47.97),
    "left": (118.49, -95.0, -103.98, -93.54, 23.97, -51.0, 132.03),
}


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
) -> list[Obstacle]:
    """Obstacles for the ``side`` arm: table, base, human, objects, torso, the other arm.

    Sockets (rings of boxes) and objects are one primitive each; the other arm is its
    link geoms and one box around its hand.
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
    # The other arm: its upper arm and forearm as they are, its hand as one box.
    for b in other_idx.arm_bodies[[2, 4]]:
        for g in body_geoms(model, int(b)):
            out.append(from_geom(model, data, g))
    hand_geoms = [g for b in other_hand for g in body_geoms(model, b)]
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
    """

    centre: np.ndarray
    approach: np.ndarray
    closing: np.ndarray | None
    radius: float


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


# How far below the rim's top a standing wheel is pinched [m]: its fingertips 40 mm above the
# hub, so the fingers on its outer face stay clear of the axle end that comes through it.
WHEEL_PINCH_DEPTH = 0.030


def grasp_frames(kind: str, pos: np.ndarray, rot: np.ndarray, size=None) -> list[GraspFrame]:
    """Candidate top grasps of an object (best first), palm approaching downward."""
    axis = rot[:, 2]
    down = -UP
    vertical = abs(axis @ UP) > 0.9
    if kind in ("wheel", "nut"):
        r_out = WHEEL_RADIUS if kind == "wheel" else NUT_CIRCUMRADIUS * math.cos(math.pi / 6)
        half_t = 0.5 * (WHEEL_THICKNESS if kind == "wheel" else NUT_THICKNESS)
        if vertical:  # lying flat: close on the rim across a diameter
            if kind == "wheel":
                return [GraspFrame(pos.copy(), down, None, r_out)]
            # a nut across two flats (their normals are the ring's boxes at k * 60 deg)
            flats = [rot @ np.array([math.cos(a), math.sin(a), 0.0])
                     for a in np.radians([0.0, 60.0, 120.0])]
            return [GraspFrame(pos.copy(), down, s * _unit(n - (n @ UP) * UP), r_out)
                    for n in flats for s in (1.0, -1.0)]
        # standing (held upright): pinch the two faces near the top of the rim
        centre = pos + (r_out - WHEEL_PINCH_DEPTH) * UP
        return [GraspFrame(centre, down, s * _unit(axis), half_t) for s in (1.0, -1.0)]
    if kind == "column":
        if vertical:
            return [GraspFrame(pos + 0.1 * axis, down, None, COLUMN_RADIUS)]
        across = _unit(np.cross(axis, UP))
        return [GraspFrame(pos.copy(), down, s * across, COLUMN_RADIUS) for s in (1.0, -1.0)]
    half = 0.5 * np.asarray(size if size is not None else (0.05, 0.05, 0.05), float)
    if kind == "box":
        frames = []
        for k in (0, 1):
            frames.append(GraspFrame(pos.copy(), down, _unit(rot[:, k]), float(half[k])))
        return sorted(frames, key=lambda f: f.radius)
    return [GraspFrame(pos.copy(), down, None, float(half[0]))]


def palm_axes(frame: GraspFrame) -> tuple[np.ndarray, np.ndarray | None]:
    """Palm (z, x) axes for a grasp frame (x = y cross z, with y the closing direction)."""
    if frame.closing is None:
        return frame.approach, None
    return frame.approach, _unit(np.cross(frame.closing, frame.approach))


# ---------------------------------------------------------------------------- planning

APPROACH_DISTANCE = {"wheel": 0.15, "nut": 0.15}  # approach pose behind the seat [m]
INSERT_WAYPOINTS = 3  # direct sub-movements of an insertion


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


def _result(plan: MovementPlan) -> PlanResult:
    v = plan.verification
    return PlanResult(
        success=plan.success, phases=list(plan.phases), subproblems=_stats(plan),
        cpu_s=float(sum(st.cpu_s for st in plan.stats)),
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

    def arm(self, side: str) -> ArmPlanner:
        if side not in self._arms:
            desc = arm_description(self.model, side)
            self._arms[side] = ArmPlanner(self.model, desc, self.settings)
        return self._arms[side]

    def finger_offset(self, side: str) -> float:
        """Distance of finger 1's base from the palm's approach axis [m] (from the model)."""
        return float(np.linalg.norm(self.model.body(f"{side}_f1_base").pos[:2]))

    def obstacles(self, data: mujoco.MjData, side: str, exclude: set[int]) -> list[Obstacle]:
        return scene_obstacles(self.model, data, side, self.object_kinds, exclude)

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
            replace(p, trajectory=replace(p.trajectory, thetab=None)) for p in plan.phases)
        return replace(plan, phases=phases)

    def request_posture(self, side: str) -> np.ndarray:
        """The request gesture's final posture: arm and an open hand [rad]."""
        return np.concatenate([np.radians(REQUEST_POSTURE_DEG[side]), [0.0, OPEN_FINGER]])

    def request(self, side, data, q0, hand0, obstacles, T=None) -> PlanResult:
        planner = self.arm(side)
        qf = self.request_posture(side)
        plan = planner.request(np.concatenate([q0, hand0]), qf, obstacles, data, T=T)
        return _result(self._direct(plan))

    def return_home(self, side, data, q0, hand0, q_home, obstacles, T=None) -> PlanResult:
        planner = self.arm(side)
        home = np.concatenate([q_home, [0.0, HOME_FINGER]])
        plan = planner.return_home(np.concatenate([q0, hand0]), home, obstacles, data, T=T)
        return _result(self._direct(plan))

    def reach_to_grasp(self, side, data, q0, hand0, obj: int, kind: str, grip: str,
                       obstacles, size=None, T=None) -> PlanResult:
        planner = self.arm(side)
        pos = data.xpos[obj].copy()
        rot = data.xmat[obj].reshape(3, 3).copy()
        grasps = []
        offset = self.finger_offset(side)
        for fr in grasp_frames(kind, pos, rot, size):
            _, x_axis = palm_axes(fr)
            radius = fr.radius
            if fr.closing is not None and radius < offset:
                # Fingers 1 and 2 sit ``offset`` off the approach axis (across the closing
                # direction): on a slab thinner than that, their tips touch its face at
                # this distance from the axis.
                radius = math.hypot(offset, radius)
            grasps.append(Grasp(fr.centre, fr.approach, radius, grip, x_axis))
        target = object_obstacle(self.model, data, obj, kind)
        plan = planner.reach_to_grasp(np.concatenate([q0, hand0]), grasps, target, obstacles,
                                      data, target_body=self.model.body(obj).name, T=T)
        return _result(self._direct(plan))

    def _held_and_placement(self, data, side, obj: int, kind: str, hand0, seat_pos,
                            seat_rot) -> tuple[HeldObject, Placement]:
        """The object as the hand holds it now, and where it goes (along -seat z)."""
        held = HeldObject.from_data(self.model, data, self.model.body(obj).name,
                                    f"{side}_palm", held_spheres(self.model, obj, kind),
                                    finger=hand0[1], spread=hand0[0])
        if kind == "box":
            seat_rot = self._nearest_box_yaw(data, obj, seat_rot)
        placement = Placement(seat_pos, seat_rot, -seat_rot[:, 2],
                              symmetric=kind in ("wheel", "nut", "column", "cylinder", "sphere"))
        return held, placement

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
                  obstacles, T=None) -> PlanResult:
        planner = self.arm(side)
        held, placement = self._held_and_placement(data, side, obj, kind, hand0, seat_pos,
                                                   seat_rot)
        # Wheels and nuts start their insertion clear of the axle's end.
        approach = APPROACH_DISTANCE.get(kind)
        plan = planner.transport(np.concatenate([q0, hand0]), placement, held, obstacles, data,
                                 T=T, T_insert=T, approach_distance=approach)
        result = _result(self._direct(plan))
        if plan.success and len(plan.palm_targets) == 2:
            self._straight_insertion(planner, result, plan.palm_targets, obstacles)
        return result

    def lift(self, side, data, q0, hand0, obstacles, height: float, T: float) -> PlanResult:
        """A direct movement that raises the palm by ``height`` [m], orientation kept (Pa)."""
        return self.shift(side, data, q0, hand0, obstacles, height * UP, T, "lift", "Pl")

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

    def verify_phases(self, side, data, phases) -> tuple[bool, float, str]:
        """The dense MuJoCo check of ``phases`` in ``data``: (collision-free, clearance [m],
        a message when not)."""
        planner = self.arm(side)
        v = planner.verifier.verify(data, phases, planner.settings.n_t,
                                    margin=planner.settings.verify_margin)
        msg = "" if v.collision_free else (
            f"verification: clearance {v.min_clearance:.4f} m at {v.where}")
        return v.collision_free, v.min_clearance, msg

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
                  obstacles, T_correct: float, T_insert: float) -> PlanResult:
        """Re-plan an insertion from where the hand is now (near the approach pose), for the
        held object's *measured* pose in the hand: a grip that shifted by a few millimetres
        on the way no longer pushes the hole past the axle or the column past its socket.

        Phases: a direct correction to the approach pose for the object as it is held
        (Pa2), then the insertion through postures on the line (Pw..., Pa1).
        """
        planner = self.arm(side)
        held, placement = self._held_and_placement(data, side, obj, kind, hand0, seat_pos,
                                                   seat_rot)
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

    def _straight_insertion(self, planner: ArmPlanner, result: PlanResult, targets,
                            obstacles) -> None:
        """Split the insertion (a direct movement in joint space, whose hand path bows away
        from the insertion line) into direct movements through postures on the line."""
        insert_t, approach_t = targets
        ph = result.phases[-1]
        result.phases = [*result.phases[:-1], *self._line_phases(
            planner, result, ph.theta0, ph.thetaf, insert_t, approach_t, obstacles, ph.T)]

    def _line_phases(self, planner: ArmPlanner, result: PlanResult, qa, qi, insert_t,
                     approach_t, obstacles, T: float,
                     waypoints: int = INSERT_WAYPOINTS) -> list[Phase]:
        """Direct movements qa -> ... -> qi through postures on the insertion line.

        Each waypoint posture is a Pa (``planner.final_posture``, the placing tolerance) for
        the palm target moved along the line; the hole then stays on the axle's line within
        a few millimetres. Their statistics go into ``result``; if a waypoint has no
        posture, the insertion stays one direct movement.
        """
        n = len(planner.description.arm_joints)
        chain = [qa]
        res = None
        for k in range(1, waypoints):
            s = k / waypoints
            pos = approach_t.position + s * (insert_t.position - approach_t.position)
            target = PalmTarget(pos, insert_t.approach, insert_t.x_axis, insert_t.point,
                                insert_t.approach_palm, insert_t.x_axis_palm)
            res = planner.final_posture(chain[-1], target, obstacles, hand=qa[n:],
                                        name=f"Pw{k}", delta=planner.settings.place_delta,
                                        start=res)  # warm: the previous waypoint's answer
            result.subproblems += _stats_of([res.stats])
            result.cpu_s += res.stats.cpu_s
            if not res.success:
                return [planner.phase("insert", qa, qi, None, T)]
            chain.append(np.concatenate([res.x, qa[n:]]))
        chain.append(qi)
        return [planner.phase(f"insert{k + 1}", chain[k], chain[k + 1], None, T / waypoints)
                for k in range(waypoints)]
