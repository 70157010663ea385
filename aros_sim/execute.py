"""Physics execution of a scenario: plan each movement with IPOPT, track it in MuJoCo, judge it.

One continuous simulation from ``home``. Each movement starts from the measured state
(theta0, v0 and a0 are read from the simulation), is planned by :mod:`aros_sim.planning`
(the human-like planner of :mod:`planners`), and is tracked at the physics rate (500 Hz) by
the gravity-compensated PD controller of :mod:`aros_sim.control`. Grasps are by friction
only: the fingers close to the Newton-Raphson contact angle plus a squeeze, nothing welds the
object to the hand. The only weld is the human partner's hold, switched off once the robot's
grip has closed. MuJoCo's contacts give the verdicts (:mod:`aros_sim.verdicts`).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, field, replace

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.control import ArmController, PDGains
from aros_sim.objects import (
    NUT_CIRCUMRADIUS,
    NUT_THICKNESS,
    WHEEL_RADIUS,
    WHEEL_THICKNESS,
    euler_deg_to_quat,
)
from aros_sim.planning import (
    HANDOVER_PLACE,
    OPEN_FINGER,
    UP,
    MotionPlanner,
    PlanResult,
    body_geoms,
    handover_path,
)
from aros_sim.regrasp import stand_spots
from aros_sim.scenario import AUTO, GRIPS, MovementSpec, ObjectSpec, Scenario
from aros_sim.verdicts import (
    ContactMonitor,
    axis_angle_between,
    geom_gap,
    hand_contacts,
    relative_pose,
    rotation_angle,
)
from aros_sim.world import check_placement, compile_world
from planners.plan import Phase
from planners.trajectory import Eq1Trajectory

LOG = logging.getLogger(__name__)

CLOSE_S = 0.5  # finger closing time [s]
GRIP_SETTLE_S = 0.15  # after closing, before the grip is measured [s]
RELEASE_S = 0.4  # finger opening time at a slot [s]
RELEASE_OPEN = 0.35  # the most a finger opens from where it stopped to release [rad]
RELEASE_CLEARANCE = 0.002  # a releasing finger keeps this far from the scene [m]
HANDOVER_S = 0.4  # the human lets go, then the wheel's weight goes to the hand [s]
PLACE_SETTLE_S = 0.5  # settling before a placement is measured [s]
RETRACT_S = 1.0  # backing off from a placed object [s]
CORRECT_S = 0.5  # re-aligning a held object with its insertion line at the approach [s]
RELEASED_GAP = 0.01  # a placed object this close to the hand stays out of the next plan [m]
WITHDRAW_M = 0.10  # how far the open hand backs off a placed object [m]
SUPPORT_GAP = 0.003  # a surface this close under a grasped object is its support [m]
LIFT_M, LIFT_S = 0.05, 0.8  # lifting a grasped object off its support [m], [s]
GRASP_MIN_CONTACTS = 3
MAX_DRIFT_M, MAX_DRIFT_RAD = 0.005, math.radians(3.0)
MAX_PLACE_M, MAX_PLACE_RAD = 0.01, math.radians(10.0)
# A piece stood up for a regrasp need only stand (its axis within MAX_PLACE_RAD of level),
# near its spot: it is taken again from where it is (the next grasp is planned from the
# state then), so its slip in the pinch while it turns (reported) and a settling roll onto
# a flat of its rim are allowed, within this of the spot [m].
STAND_PLACE_M = 0.03
# Standing a piece up turns it a quarter turn in a pinch of its rim: slowly [s].
STAND_S = 4.0
# A spot is taken only if the stood-up piece's insertion has this much room to spare: it
# will stand a little off its spot, and is taken again from where it stands [m].
STAND_SLACK = 0.003
# A piece stood on its rim: its centre this high over the table (its corners' radius) [m].
STAND_RADIUS = {"wheel": WHEEL_RADIUS / math.cos(math.pi / 12), "nut": NUT_CIRCUMRADIUS}


@dataclass
class MovementResult:
    """What ``result.json`` reports for one movement."""

    name: str
    type: str
    arm: str
    object: str | None
    t_start: float
    t_end: float
    t_motion_end: float | None = None  # end of the planned motion (before closing/settling)
    success: bool = False
    plan_success: bool = False
    subproblems: list[dict] = field(default_factory=list)
    min_clearance_m: float | None = None
    collisions: list[dict] = field(default_factory=list)
    grasp_success: bool | None = None
    grasp_contacts: int | None = None
    grasp_drift_m: float | None = None
    grasp_drift_deg: float | None = None
    placement_error_m: float | None = None
    placement_error_deg: float | None = None
    max_tracking_error_deg: float = 0.0
    rms_tracking_error_deg: float = 0.0
    settled_tracking_error_deg: float = 0.0
    plan_cpu_s: float = 0.0
    message: str = ""
    # Every phase that ran, in order: name, t_start, t_end [s], replanned (planned again
    # at run time for the state then, and verified like the rest), verified.
    phases: list[dict] = field(default_factory=list)
    skipped: bool = False  # not run: an earlier movement failed (see Executor.run)
    slot: str | None = None  # a transport's slot (None: a free placement)
    grip: str | None = None  # a grasp's grip type
    # A grasp's choice: the chosen candidate, how many were tried, each with its objectives.
    grasp_choice: dict | None = None
    regrasp: bool = False  # added by the plan: picking a piece up and standing it up

    def to_dict(self) -> dict:
        return asdict(self)


class Recording:
    """The run at the control rate, in the compiled scene's qpos layout.

    Rows are copied into preallocated arrays that double when full (a step costs a few row
    copies, no Python lists of arrays). ``time``, ``qpos``, ``qvel``, ``ctrl``, ``err`` (max
    |arm tracking error| [rad]) and ``palm`` ((2, 3) per row: right, left palm [m]) are views
    of the rows recorded so far.
    """

    def __init__(self, palm_sites: tuple[int, int] = (0, 0), capacity: int = 4096) -> None:
        self.palm_sites = tuple(palm_sites)
        self.n = 0
        self._capacity = capacity
        self._buf: dict[str, np.ndarray] | None = None

    def _grow(self, data: mujoco.MjData) -> None:
        if self._buf is None:
            rows = self._capacity
            shapes = {"time": (), "qpos": (data.qpos.size,), "qvel": (data.qvel.size,),
                      "ctrl": (data.ctrl.size,), "err": (), "palm": (2, 3),
                      "mocap_pos": data.mocap_pos.shape, "mocap_quat": data.mocap_quat.shape}
            self._buf = {k: np.zeros((rows, *s)) for k, s in shapes.items()}
            return
        self._buf = {k: np.concatenate([v, np.zeros_like(v)]) for k, v in self._buf.items()}

    def add(self, data: mujoco.MjData, err: float) -> None:
        if self._buf is None or self.n == len(self._buf["time"]):
            self._grow(data)
        b, i = self._buf, self.n
        b["time"][i] = data.time
        b["qpos"][i] = data.qpos
        b["qvel"][i] = data.qvel
        b["ctrl"][i] = data.ctrl
        b["err"][i] = err
        b["palm"][i, 0] = data.site_xpos[self.palm_sites[0]]
        b["palm"][i, 1] = data.site_xpos[self.palm_sites[1]]
        b["mocap_pos"][i] = data.mocap_pos
        b["mocap_quat"][i] = data.mocap_quat
        self.n = i + 1

    def _rows(self, key: str) -> np.ndarray:
        if self._buf is None:
            return np.zeros((0, 2, 3) if key == "palm" else 0)
        return self._buf[key][: self.n]

    time = property(lambda self: self._rows("time"))
    qpos = property(lambda self: self._rows("qpos"))
    qvel = property(lambda self: self._rows("qvel"))
    ctrl = property(lambda self: self._rows("ctrl"))
    err = property(lambda self: self._rows("err"))
    palm = property(lambda self: self._rows("palm"))
    mocap_pos = property(lambda self: self._rows("mocap_pos"))
    mocap_quat = property(lambda self: self._rows("mocap_quat"))

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "time": self.time.copy(),
            "qpos": self.qpos.copy(),
            "qvel": self.qvel.copy(),
            "ctrl": self.ctrl.copy(),
            "tracking_error": self.err.copy(),
            "palm": self.palm.copy(),
            "mocap_pos": self.mocap_pos.copy(),  # the partner's hand [m]
            "mocap_quat": self.mocap_quat.copy(),
        }


@dataclass
class RunResult:
    scenario: str
    success: bool
    movements: list[MovementResult]
    panels: list[tuple[float, str, str]]
    recording: Recording
    collisions: list[dict]
    plan_cpu_s: float
    sim_wall_s: float
    sim_time_s: float

    def to_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "success": self.success,
            "movements": [m.to_dict() for m in self.movements],
            "panels": [{"time": t, "letter": k, "caption": c} for t, k, c in self.panels],
            "collisions": self.collisions,
            "plan_cpu_s": self.plan_cpu_s,
            "sim_wall_s": self.sim_wall_s,
            "sim_time_s": self.sim_time_s,
            "realtime_factor": self.sim_time_s / self.sim_wall_s if self.sim_wall_s else None,
        }


class Executor:
    """Runs a scenario's movements one after another in one simulation."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.spec, self.model = compile_world(scenario)
        self.data = mujoco.MjData(self.model)
        self._ctrl = self.data.ctrl  # a view, bound once: the step loop writes through it
        self._woken = False  # a wake-up force is on (for one step)
        aros_model.reset_home(self.model, self.data)
        check_placement(self.model, self.data, scenario)
        self.arms = {s: aros_model.ArmIndex.build(self.model, s) for s in names.SIDES}
        # One controller drives both arms (in names.SIDES order) every step.
        self.control = ArmController(self.model, [self.arms[s] for s in names.SIDES],
                                     PDGains(damping_ff=True))
        n_arm = len(self.arms[names.SIDES[0]].qpos)
        self._slots = {s: slice(n_arm * k, n_arm * (k + 1)) for k, s in enumerate(names.SIDES)}
        self._ref, self._vel, self._acc = (np.zeros(self.control.size) for _ in range(3))
        self._hand_ctrl = {s: _as_slice(a.hand_act) for s, a in self.arms.items()}
        self.home = {s: self.data.qpos[a.qpos].copy() for s, a in self.arms.items()}
        self.hold_ref = dict(self.home)
        self.hand_cmd = {s: self.data.ctrl[a.hand_act].copy() for s, a in self.arms.items()}
        self.hand_geoms = {
            s: np.array(
                [
                    g
                    for g in range(self.model.ngeom)
                    if self.model.geom_bodyid[g] in set(a.hand_bodies.tolist())
                    and self.model.geom_contype[g]
                ]
            )
            for s, a in self.arms.items()
        }
        self.monitor = ContactMonitor(self.model)
        self.object_kinds = {self.model.body(o.name).id: o.kind for o in scenario.objects}
        self.planner = MotionPlanner(self.model, scenario.settings, self.object_kinds)
        self.recording = Recording(
            palm_sites=(self.arms["right"].palm_site, self.arms["left"].palm_site)
        )
        self.held: dict[str, int] = {}  # side -> object body held
        self.grip_angle: dict[str, float] = {}
        self.released: dict[str, int] = {}  # side -> object just placed (hand may touch it)
        self.human_weld = mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_EQUALITY, names.HUMAN_HOLD
        )
        self.human_holds: int | None = None
        for o in scenario.objects:
            if o.held_by_human:
                self.human_holds = self.model.body(o.name).id
        self.panels: list[tuple[float, str, str]] = []
        self.last_arm = names.SIDES[0]  # the arm of the last movement run
        self.phase_log: list[dict] = []
        self.inserted: list[MovementResult] = []  # movements a plan added (a regrasp)
        self._then: dict[str, MovementSpec] = {}  # added grasp -> the placement it serves
        self._seats: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # added placement -> pose
        self._added: set[str] = set()  # names of the movements a regrasp added
        self._search_cpu = 0.0  # CPU of the grasp choices a regrasp's search tried [s]
        self._index: int | None = None  # the scenario movement Executor.run is running
        self.sim_wall = 0.0
        self._scratch = mujoco.MjData(self.model)
        self._fingers = {s: self._finger_table(s) for s in names.SIDES}

    # ------------------------------------------------------------------ stepping

    def _step(self, side: str, q: np.ndarray | None = None, qd=None, qdd=None) -> float:
        """One physics step: track (q, qd, qdd) on ``side``, hold the other arm (and ``side``
        too when ``q`` is None) at ``hold_ref``; return ``side``'s largest arm joint error
        before the step [rad]."""
        d = self.data
        ref, vel, acc, ctrl = self._ref, self._vel, self._acc, self._ctrl
        for s, k in self._slots.items():
            ref[k] = self.hold_ref[s]
            ctrl[self._hand_ctrl[s]] = self.hand_cmd[s]
        vel[:] = 0.0
        acc[:] = 0.0
        k = self._slots[side]
        if q is not None:
            ref[k] = q
            if qd is not None:
                vel[k] = qd
            if qdd is not None:
                acc[k] = qdd
        err = float(np.abs(self.control.apply(d, ref, vel, acc)[k]).max())
        t0 = time.perf_counter()
        mujoco.mj_step(self.model, d)
        self.sim_wall += time.perf_counter() - t0
        if self._woken:  # a wake-up force (_wake) acts for one step: left on, it would
            d.xfrc_applied[:] = 0.0  # keep its body awake (and in collision) for good
            self._woken = False
        self.monitor.check(d)
        self.recording.add(d, err)
        return err

    def _track_phase(self, side: str, phase: Phase, v0: np.ndarray | None = None,
                     a0: np.ndarray | None = None, keep_hand: bool = False,
                     handover: tuple[np.ndarray, np.ndarray, float] | None = None,
                     replanned: bool = False) -> list[float]:
        """Track one phase; ``v0``/``a0`` (measured) replace the plan's initial arm rates.
        ``keep_hand``: the fingers keep their commands (the plan's hand is one mean finger).
        ``handover``: the pose the partner brings its object to during the phase, and the
        fraction of the phase it waits first.
        ``replanned``: the phase was planned again at run time (logged so)."""
        if v0 is not None:
            tr = phase.trajectory
            n = len(v0)
            v = np.zeros_like(tr.theta0)
            a = np.zeros_like(tr.theta0)
            v[:n], a[:n] = v0, a0
            phase = Phase(phase.name, phase.variables, phase.joints,
                          Eq1Trajectory(tr.theta0, tr.thetaf, tr.thetab, v, a, tr.T, tr.tb),
                          phase.hand_a, phase.hand_b)
        t_start = self.data.time
        cols = self._hand_columns(phase)
        dt = self.model.opt.timestep
        n_steps = max(1, int(round(phase.T / dt)))
        ts = (np.arange(n_steps) + 1) * dt
        s = phase.sample(ts)
        hand = s.q[:, cols]
        errs = []
        # A held object keeps the grip's per-finger command.
        holding = keep_hand or side in self.held
        partner = None
        if handover is not None:
            mocap = self.model.body_mocapid[self.model.body(names.HUMAN_HAND).id]
            partner = self._partner_path(handover, n_steps)
        n = len(self.arms[side].qpos)
        for i in range(n_steps):
            if not holding:
                self.hand_cmd[side] = hand[i]
            if partner is not None:
                self.data.mocap_pos[mocap] = partner[0][i]
                self.data.mocap_quat[mocap] = partner[1][i]
            errs.append(self._step(side, s.q[i, :n], s.qd[i, :n], s.qdd[i, :n]))
        self.hold_ref[side] = s.q[-1, :n].copy()
        self._log_phase(phase.name, t_start, replanned=replanned)
        return errs

    def _log_phase(self, name: str, t_start: float, replanned: bool = False,
                   verified: bool = True) -> None:
        """Record a phase that has just run (``result.json``'s ``phases``)."""
        self.phase_log.append({"name": name, "t_start": float(t_start),
                               "t_end": float(self.data.time), "replanned": replanned,
                               "verified": verified})

    def _hand_columns(self, phase: Phase) -> list[int]:
        """Columns of a phase's samples that feed the servos: spread, f1, f2, f3 proximal."""
        side = phase.joints[0].split("_")[0]
        wanted = [names.spread_joints(side)[0], *(f[0] for f in names.fingers(side))]
        return [phase.joints.index(j) for j in wanted]

    def _hold(self, side: str, name: str, seconds: float,
              hand_to: np.ndarray | None = None) -> list[float]:
        """Phase ``name``: hold the arm still for ``seconds``; optionally move the hand
        servos to ``hand_to``."""
        t_start = self.data.time
        dt = self.model.opt.timestep
        n = max(1, int(round(seconds / dt)))
        start = self.hand_cmd[side].copy()
        errs = []
        for i in range(n):
            if hand_to is not None:
                s = _minjerk((i + 1) / n)
                self.hand_cmd[side] = start + (hand_to - start) * s
            errs.append(self._step(side))
        self._log_phase(name, t_start)
        return errs

    # ------------------------------------------------------------------ state

    def measured_state(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arm joint positions [rad], velocities [rad/s] and accelerations [rad/s^2] now.

        The acceleration is the last step's finite difference of the velocities (``qacc``
        at the start would be the uncontrolled free fall), zero before the first step.
        """
        a = self.arms[side]
        d = self.data
        rec = self.recording
        acc = np.zeros(len(a.dof))
        if len(rec.qvel) >= 2:
            acc = (rec.qvel[-1][a.dof] - rec.qvel[-2][a.dof]) / self.model.opt.timestep
        return d.qpos[a.qpos].copy(), d.qvel[a.dof].copy(), acc

    def _finger_table(self, side: str) -> list[tuple[int, int, float, list[int]]]:
        """Per finger: qpos addresses of its proximal and distal joints, how far the distal
        follows the proximal (the linear term of their joint equality in the model), and
        the finger's collision geoms."""
        m = self.model
        out = []
        for k in (1, 2, 3):
            prox, dist = m.joint(f"{side}_f{k}_prox"), m.joint(f"{side}_f{k}_dist")
            coupling = next(e for e in range(m.neq)
                            if m.eq_type[e] == int(mujoco.mjtEq.mjEQ_JOINT)
                            and m.eq_obj1id[e] == dist.id and m.eq_obj2id[e] == prox.id)
            geoms = (body_geoms(m, int(prox.bodyid[0]))
                     + body_geoms(m, int(dist.bodyid[0])))
            out.append((int(prox.qposadr[0]), int(dist.qposadr[0]),
                        float(m.eq_data[coupling, 1]), geoms))
        return out

    def _release_angles(self, side: str, obj: int) -> np.ndarray:
        """Proximal commands that let go of ``obj``: each finger opens from where it stopped
        by the largest step (up to ``RELEASE_OPEN``) whose swing keeps the finger
        ``RELEASE_CLEARANCE`` from everything but the object (or no closer than it is now).
        A finger with no room is relaxed in place: no squeeze, no swing."""
        m = self.model
        scratch = self._scratch
        scratch.qpos[:] = self.data.qpos
        scratch.mocap_pos[:] = self.data.mocap_pos
        scratch.mocap_quat[:] = self.data.mocap_quat
        robot = self.monitor.is_robot
        scene = [g for g in range(m.ngeom) if not robot[g] and m.geom_bodyid[g] != obj
                 and (m.geom_contype[g] or m.geom_conaffinity[g])]
        now = self._finger_angles(side)
        steps = np.linspace(0.0, RELEASE_OPEN, 8)
        out = now.copy()
        for k, (prox, dist, ratio, geoms) in enumerate(self._fingers[side]):
            q_prox, q_dist = scratch.qpos[prox], scratch.qpos[dist]
            clearance = []
            for delta in steps:  # the finger opened by delta, the rest as it is
                scratch.qpos[prox] = q_prox - delta
                scratch.qpos[dist] = q_dist - delta * ratio
                mujoco.mj_kinematics(m, scratch)
                clearance.append(geom_gap(m, scratch, geoms, scene))
            scratch.qpos[prox], scratch.qpos[dist] = q_prox, q_dist
            need = min(clearance[0], RELEASE_CLEARANCE)
            room = 0
            while room + 1 < len(steps) and clearance[room + 1] >= need:
                room += 1
            out[k] = max(now[k] - steps[room], OPEN_FINGER)
        return out

    def _finger_angles(self, side: str) -> np.ndarray:
        """Measured proximal angles of the three fingers [rad] (where an object stopped them)."""
        joints = self.model.actuator_trnid[self.arms[side].hand_act[1:], 0]
        return self.data.qpos[self.model.jnt_qposadr[joints]].copy()

    def hand_state(self, side: str) -> tuple[float, float]:
        """The hand's (spread, finger) for planning [rad]: the servo commands, or while an
        object stops the fingers, their measured mean angle (the planner's hand model has
        equal fingers)."""
        cmd = self.hand_cmd[side]
        if side in self.held:
            return float(cmd[0]), float(np.mean(self._finger_angles(side)))
        return float(cmd[0]), float(np.mean(cmd[1:]))

    def body_pose(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        return self.data.xpos[body].copy(), self.data.xmat[body].reshape(3, 3).copy()

    # ------------------------------------------------------------------ movements

    def run_movement(self, mv: MovementSpec) -> MovementResult:
        """Plan ``mv`` from the state now, verify it, run it, judge it. Movements the plan
        needed first (a regrasp) are run too and kept in :attr:`inserted`."""
        outer, self.phase_log = self.phase_log, []
        res = self._run_movement(mv)
        res.phases, self.phase_log = self.phase_log, outer
        return res

    def _run_movement(self, mv: MovementSpec) -> MovementResult:
        mv, choice = self._resolve_arm(mv)
        side = mv.arm
        search_cpu = 0.0  # grasp choices tried on the way (a regrasp's spots)
        if mv.type == "reach_to_grasp":
            choice = choice or self._choose_grasp(mv, side)
            if choice[0] is None and choice[1].get("placement") and _can_pick(choice[1]):
                search_cpu = choice[1]["cpu_s"]
                stood = self._regrasp(mv, side)  # the choice for the piece standing now
                search_cpu += self._search_cpu
                choice = stood or choice
        self.monitor.begin(mv.name)
        res = MovementResult(mv.name, mv.type, side, mv.object, self.data.time, self.data.time,
                             slot=mv.slot if mv.type == "transport" else None,
                             regrasp=mv.name in self._added)
        self.last_arm = side
        obj = self.model.body(mv.object).id if mv.object else None
        q0, v0, a0 = self.measured_state(side)
        hand0 = self.hand_state(side)
        held = self.held.get(side)
        if mv.type in ("reach_to_grasp",) and held is not None:
            res.message = f"the {side} hand already holds '{self.model.body(held).name}'"
            return self._finish(res, [])
        if mv.type == "transport" and held != obj:
            res.message = f"the {side} hand does not hold '{mv.object}' (grasp it first)"
            return self._finish(res, [])
        exclude = self._exclude(side, obj, held)
        obstacles = self.planner.obstacles(self.data, side, exclude)
        data = self.data
        pre_errs: list[float] = []
        support: set[int] = set()
        if mv.type == "transport":
            support = self._resting_geoms(obj)
        if mv.type == "transport" and support:
            # Lift the object off its support first: a short direct movement straight up.
            lift = self.planner.lift(side, data, q0, hand0, obstacles, LIFT_M, LIFT_S)
            res.subproblems += lift.subproblems
            res.plan_cpu_s += lift.cpu_s
            if not lift.success:
                res.message = lift.message or "no posture to lift the object"
                return self._finish(res, [])
            self.monitor.carry(obj, support)
            pre_errs = self._track_phase(side, lift.phases[0])
            self.monitor.release(obj)
            q0, v0, a0 = self.measured_state(side)
            obstacles = self.planner.obstacles(self.data, side, exclude)
        if mv.type in ("request", "return_home"):
            data = self.planner.without(self.data, exclude)
        handover = self._handover_object(mv)
        if handover is not None:
            spec, grip, grasp_mv = handover
            place = np.asarray(mv.pos if mv.pos is not None else HANDOVER_PLACE[side], float)
            grasps = None
            if grasp_mv is not None and self.scenario.settings.grasp_choice:
                # grasp-ready for the grasp the reach will take, chosen with its placement
                # in view as if the object were at the hand-over place already
                rot = self.data.xmat[self.human_holds].reshape(3, 3).copy()
                there = self.planner.moved(self.data, {self.human_holds: (place, rot)})
                chosen, res.grasp_choice = self._choose_grasp(grasp_mv, side, there)
                res.plan_cpu_s += res.grasp_choice["cpu_s"]
                grasps = None if chosen is None else [chosen]
            plan = self.planner.handover_request(side, data, q0, hand0, self.human_holds,
                                                 spec.kind, grip, place, obstacles,
                                                 spec.size, T=mv.duration_s, grasps=grasps)
        elif mv.type == "request":
            plan = self.planner.request(side, data, q0, hand0, obstacles, T=mv.duration_s)
        elif mv.type == "return_home":
            plan = self.planner.return_home(side, data, q0, hand0, self.home[side], obstacles,
                                            T=mv.duration_s)
        elif mv.type == "reach_to_grasp":
            spec = self.scenario.object(mv.object)
            grasp, choice = choice or self._choose_grasp(mv, side)
            res.plan_cpu_s += choice["cpu_s"] + search_cpu
            if choice.get("off"):  # grasp choice off: the first feasible candidate
                res.grip = mv.grip or "precision"
                plan = self.planner.reach_to_grasp(side, data, q0, hand0, obj, spec.kind,
                                                   res.grip, obstacles, spec.size,
                                                   T=mv.duration_s)
            else:
                res.grasp_choice = choice
                if grasp is None:
                    res.message = "no grasp candidate serves both the grasp and the placement"
                    return self._finish(res, [])
                res.grip = grasp.grip
                plan = self.planner.reach_to_grasp(side, data, q0, hand0, obj, spec.kind,
                                                   grasp.grip, obstacles, spec.size,
                                                   T=mv.duration_s, grasps=[grasp])
        else:
            seat_pos, seat_rot = self._seat_pose(mv, obj)
            plan = self.planner.transport(side, data, q0, hand0, obj,
                                          self.object_kinds[obj], seat_pos, seat_rot,
                                          obstacles, T=mv.duration_s, free=mv.slot is None)
        res.subproblems += plan.subproblems
        res.plan_cpu_s += plan.cpu_s
        res.plan_success = plan.success
        res.min_clearance_m = plan.min_clearance_m
        if not plan.success:
            res.message = plan.message or "planning failed"
            return self._finish(res, [])
        return self._execute(mv, res, plan, side, obj, pre_errs, support)

    def _resolve_arm(self, mv: MovementSpec) -> tuple[MovementSpec, tuple | None]:
        """``mv`` with a concrete arm: for ``arm = "auto"`` a grasp takes the arm whose best
        grasp and placement are cheapest (returned with its choice), a transport the arm
        that holds the object, a return home the arm that moved last."""
        if mv.arm != AUTO:
            return mv, None
        if mv.type == "transport":
            obj = self.model.body(mv.object).id
            side = next((s for s, b in self.held.items() if b == obj), names.SIDES[0])
            return replace(mv, arm=side), None
        if mv.type == "return_home":
            return replace(mv, arm=self.last_arm), None
        options = {side: self._choose_grasp(mv, side) for side in names.SIDES}
        costs = {side: min((c["cost"] for c in choice["candidates"] if c["feasible"]),
                           default=np.inf) for side, (_, choice) in options.items()}
        obj = self.model.body(mv.object).id
        # the cheaper arm; if neither has a grasp, the nearer one (to stand the piece up)
        side = min(costs, key=lambda s: (costs[s], float(np.linalg.norm(
            self.data.xpos[obj] - self.data.site_xpos[self.model.site(
                names.arm_sites(s)[0]).id]))))
        grasp, choice = options[side]
        choice["arm_costs"] = {s: c if np.isfinite(c) else None for s, c in costs.items()}
        return replace(mv, arm=side), (grasp, choice)

    def expect(self, grasp: MovementSpec, then: MovementSpec) -> None:
        """Say that the transport ``then`` will follow the reach-to-grasp ``grasp`` (for
        movements run one by one, outside the scenario's order): the grasp is then chosen
        with that placement in view."""
        self._then[grasp.name] = then

    def _next_transport(self, mv: MovementSpec, side: str) -> MovementSpec | None:
        """The transport of ``mv``'s object by ``side`` that comes next, if the next movement
        of that object is one."""
        if mv.name in self._then:
            return self._then[mv.name]
        movements = self.scenario.movements
        if self._index is not None and movements[self._index].name == mv.name:
            later = movements[self._index + 1:]  # the scenario's movement being run
        else:
            later = movements[movements.index(mv) + 1:] if mv in movements else ()
        nxt = next((m for m in later if m.object == mv.object), None)
        if nxt is not None and nxt.type == "transport" and nxt.arm in (side, AUTO):
            return nxt
        return None

    def _choose_grasp(self, mv: MovementSpec, side: str, data: mujoco.MjData | None = None,
                      then: MovementSpec | None = None, slack: float = 0.0) -> tuple:
        """The grasp of ``mv`` chosen with the placement that follows in view (see
        :meth:`MotionPlanner.choose_grasp`): ``then`` or the scenario's next transport of
        the object, if any; only the scenario's grip, if it names one. ``data``: the scene
        as it will be (default: now). The report says whether a placement was in view."""
        data = self.data if data is None else data
        obj = self.model.body(mv.object).id
        spec = self.scenario.object(mv.object)
        if not self.scenario.settings.grasp_choice:  # the first feasible candidate, later
            return None, {"chosen": None, "tried": 0, "candidates": [], "cpu_s": 0.0,
                          "placement": None, "off": True}
        nxt = then or self._next_transport(mv, side)
        seat = None if nxt is None else (*self._seat_pose(nxt, obj), nxt.slot is None)
        q0, _, _ = self.measured_state(side)
        held = self.held.get(side)
        obstacles = self.planner.obstacles(data, side, self._exclude(side, obj, held))
        grips = GRIPS if mv.grip is None else (mv.grip,)
        grasp, doc = self.planner.choose_grasp(side, data, q0, self.hand_state(side), obj,
                                               spec.kind, grips, obstacles, spec.size, seat,
                                               slack)
        doc["placement"] = None if nxt is None else (nxt.slot or "free")
        return grasp, doc

    def _regrasp(self, mv: MovementSpec, side: str) -> tuple | None:
        """What a person does when no grasp of a piece serves both its pick-up and its
        insertion: stand it up and take it again. For a wheel or nut lying flat, a spot
        (:func:`aros_sim.regrasp.stand_spots`, at the edge of the table or the base plate)
        where, stood on its rim, some grasp serves the insertion and some grasp of the lying
        piece serves standing it there; the piece is picked up for that, stood up there
        (two movements, planned, verified and judged like any other, kept in
        :attr:`inserted`), and ``mv`` then takes it again: the returned grasp choice, from
        where the stand-up left the hand, else (no grasp from there serves) from the park
        posture after a third movement home (a wheel stood up at (-0.38, 0.46): from beside
        it every grasp posture seats it with a finger 0.3-2.4 mm from the base plate; from
        home one serves). None if no spot will do, or a movement failed."""
        obj = self.model.body(mv.object).id
        kind = self.object_kinds[obj]
        nxt = self._next_transport(mv, side)
        if kind not in ("wheel", "nut") or nxt is None or nxt.slot is None:
            return None
        if abs(self.data.xmat[obj].reshape(3, 3)[:, 2] @ UP) < 0.9:
            return None  # it is not lying flat
        skip = set(aros_model.robot_body_ids(self.model).tolist()) | {
            b for b in range(self.model.nbody) if self.model.body(b).name.startswith("human")}
        thickness = WHEEL_THICKNESS if kind == "wheel" else NUT_THICKNESS
        self._search_cpu = 0.0
        shoulder = self.data.site_xpos[self.model.site(names.arm_sites(side)[0]).id]
        for spot in stand_spots(self.model, self.data, obj, STAND_RADIUS[kind],
                                0.5 * thickness, skip, shoulder):
            standing = self.planner.moved(self.data, {obj: spot})
            grasp, doc = self._choose_grasp(mv, side, standing, nxt, slack=STAND_SLACK)
            self._search_cpu += doc["cpu_s"]
            if grasp is None:
                continue
            pick = replace(mv, name=f"{mv.name} (regrasp: pick up)", panels=())
            stand = MovementSpec("transport", side, mv.object, pos=tuple(spot[0]),
                                 name=f"{mv.name} (regrasp: stand up)",
                                 duration_s=max(STAND_S, self.scenario.settings.duration_s))
            self._seats[stand.name] = spot
            grasp, doc = self._choose_grasp(pick, side, then=stand)
            self._search_cpu += doc["cpu_s"]
            if grasp is None:
                continue
            self._then[pick.name] = stand
            self._added.update((pick.name, stand.name))
            for step in (pick, stand):
                if not self._run_added(step):
                    return None
            choice = self._choose_grasp(mv, side)
            if choice[0] is None:
                self._search_cpu += choice[1]["cpu_s"]
                home = MovementSpec("return_home", side, name=f"{mv.name} (regrasp: home)")
                self._added.add(home.name)
                if not self._run_added(home):
                    return None
                choice = self._choose_grasp(mv, side)
            return choice
        return None

    def _run_added(self, mv: MovementSpec) -> bool:
        """Run a movement a plan added (kept in :attr:`inserted`); whether it succeeded."""
        r = self.run_movement(mv)
        self.inserted.append(r)
        return r.success

    def _handover_object(self, mv: MovementSpec
                         ) -> tuple[ObjectSpec, str, MovementSpec | None] | None:
        """For a request while the partner holds an object: that object, the grip the arm's
        next grasp of it will use (the scenario's, else precision) and that grasp (None if
        the scenario has none); the request is then a hand-over's (see
        :meth:`MotionPlanner.handover_request`). Else None."""
        if mv.type != "request" or self.human_holds is None:
            return None
        held = self.model.body(self.human_holds).name
        movements = self.scenario.movements
        later = movements[movements.index(mv) + 1:] if mv in movements else ()
        grasp = next((m for m in later if m.arm == mv.arm and m.type == "reach_to_grasp"
                      and m.object == held), None)
        grip = None if grasp is None else grasp.grip
        return self.scenario.object(held), grip or "precision", grasp

    def _partner_path(self, handover: tuple[np.ndarray, np.ndarray, float], n_steps: int
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The partner's hand (mocap) positions and quaternions, one per step, that carry the
        held object from where it is now to the plan's hand-over pose on its
        :func:`handover_path`."""
        m, d = self.model, self.data
        mocap = m.body_mocapid[m.body(names.HUMAN_HAND).id]
        obj = self.human_holds
        r_obj = d.xmat[obj].reshape(3, 3)
        s = (np.arange(n_steps) + 1) / n_steps
        pose, rot, delay = handover
        positions, quats = handover_path(d.xpos[obj], r_obj, pose, rot, s, delay)
        # The hand keeps its pose relative to the object (the weld holds the object so).
        r_hand = np.zeros(9)
        mujoco.mju_quat2Mat(r_hand, d.mocap_quat[mocap])
        rel_rot = r_obj.T @ r_hand.reshape(3, 3)
        rel_pos = r_obj.T @ (d.mocap_pos[mocap] - d.xpos[obj])
        hand_pos, hand_quat = np.zeros((n_steps, 3)), np.zeros((n_steps, 4))
        rot = np.zeros(9)
        for i in range(n_steps):
            mujoco.mju_quat2Mat(rot, quats[i])
            r = rot.reshape(3, 3)
            hand_pos[i] = positions[i] + r @ rel_pos
            mujoco.mju_mat2Quat(hand_quat[i], (r @ rel_rot).ravel())
        return hand_pos, hand_quat

    def _execute(
        self, mv: MovementSpec, res: MovementResult, plan: PlanResult, side: str,
        obj: int | None, pre_errs: list[float] | None = None, support: set[int] | None = None,
    ) -> MovementResult:
        arm = self.arms[side]
        hand_idx = names.SIDES.index(side)
        errs_move: list[float] = list(pre_errs or [])
        errs_settle: list[float] = []
        phase_ends: list[float] = []
        if side in self.released and mv.type != "transport":
            self.monitor.allow(self.released[side], hand_idx)
        if mv.type == "reach_to_grasp":
            self.monitor.allow(obj, hand_idx)
        if mv.type == "transport":
            self.monitor.carry(obj, self._seat_geoms(mv) | (support or set()))
        start_rel = None
        if mv.type == "transport":
            start_rel = relative_pose(self.data, arm.palm_site, obj)
        drift_m = drift_rad = 0.0
        _, v0, a0 = self.measured_state(side)
        phases = list(plan.phases)
        replanned = 0  # phases from this index on were planned again at run time
        k = 0
        while k < len(phases):
            errs_move += self._track_phase(side, phases[k], v0 if k == 0 else None,
                                           a0 if k == 0 else None,
                                           handover=plan.handover if k == 0 else None,
                                           replanned=0 < replanned <= k)
            phase_ends.append(self.data.time)
            if start_rel is not None and k < len(phases) - 1:
                # carrying (the last phase seats the object: its contacts are intended)
                p, r = relative_pose(self.data, arm.palm_site, obj)
                drift_m = max(drift_m, float(np.linalg.norm(p - start_rel[0])))
                drift_rad = max(drift_rad, self._turn(obj, start_rel[1], r))
            if k == 0 and mv.type == "transport" and len(phases) > 1:
                again = self._replan_insertion(mv, res, side, obj, phases[1:])
                if again is not None:
                    phases[1:], replanned = again, 1
            k += 1
        res.t_motion_end = self.data.time
        if mv.type == "reach_to_grasp":
            closed = self.hand_cmd[side].copy()
            closed[1:] = self._grip_command(plan, mv)
            errs_settle += self._hold(side, "close", CLOSE_S, closed)
            errs_settle += self._hold(side, "squeeze", GRIP_SETTLE_S)  # the squeeze settles
            res.grasp_contacts = hand_contacts(self.model, self.data, self.hand_geoms[side], obj)
            rel0 = relative_pose(self.data, arm.palm_site, obj)
            if self.human_holds == obj and self.human_weld >= 0:
                self.data.eq_active[self.human_weld] = 0  # the human lets go
                self.human_holds = None
                self._wake(obj)
            errs_settle += self._hold(side, "hold grip", HANDOVER_S)
            rel1 = relative_pose(self.data, arm.palm_site, obj)
            drift_m = float(np.linalg.norm(rel1[0] - rel0[0]))
            drift_rad = self._turn(obj, rel0[1], rel1[1])
            res.grasp_drift_m, res.grasp_drift_deg = drift_m, math.degrees(drift_rad)
            contacts_now = hand_contacts(self.model, self.data, self.hand_geoms[side], obj)
            res.grasp_success = bool(
                res.grasp_contacts >= GRASP_MIN_CONTACTS
                and contacts_now >= GRASP_MIN_CONTACTS
                and drift_m <= MAX_DRIFT_M
                and drift_rad <= MAX_DRIFT_RAD
            )
            if res.grasp_success:
                self.held[side] = obj
                self.grip_angle[side] = plan.grip_angle
                self.released.pop(side, None)
            else:  # the hand is still around the object: leaving may touch it
                self.released[side] = obj
        elif mv.type == "transport":
            res.grasp_drift_m, res.grasp_drift_deg = drift_m, math.degrees(drift_rad)
            res.grasp_contacts = hand_contacts(self.model, self.data, self.hand_geoms[side], obj)
            res.grasp_success = bool(
                (mv.name in self._seats or drift_m <= MAX_DRIFT_M and drift_rad <= MAX_DRIFT_RAD)
                and res.grasp_contacts >= GRASP_MIN_CONTACTS
            )
            # Open each finger as far as its surroundings allow (a wide opening can swing a
            # fingertip into the base or the table), then withdraw the hand the way it came,
            # along its approach axis.
            opened = self.hand_cmd[side].copy()
            opened[1:] = self._release_angles(side, obj)
            self.monitor.release(obj)
            self.monitor.allow(obj, hand_idx)
            errs_settle += self._hold(side, "release", RELEASE_S, opened)
            self.held.pop(side, None)
            errs_settle += self._withdraw(res, side, obj, plan, opened)
            errs_settle += self._hold(side, "settle", PLACE_SETTLE_S)
            if self._hand_gap(side, obj) < RELEASED_GAP:
                # still around it: the next movement may touch it, and plans without it
                self.released[side] = obj
            else:  # clear of it: from now on an obstacle like any other
                self.released.pop(side, None)
            seat_pos, seat_rot = self._seat_pose(mv, obj)
            pos, rot = self.body_pose(obj)
            res.placement_error_m = float(np.linalg.norm(pos - seat_pos))
            res.placement_error_deg = math.degrees(axis_angle_between(rot[:, 2], seat_rot[:, 2]))
        if mv.type != "transport":
            errs_settle += self._hold(side, "settle", self.scenario.settings.settle_s)
        res.max_tracking_error_deg = math.degrees(max(errs_move, default=0.0))
        res.rms_tracking_error_deg = math.degrees(
            float(np.sqrt(np.mean(np.square(errs_move)))) if errs_move else 0.0
        )
        res.settled_tracking_error_deg = math.degrees(errs_settle[-1] if errs_settle else 0.0)
        self._panels(mv, res.t_start, phase_ends, self.data.time)
        return self._finish(res, errs_move)

    def _replan_insertion(self, mv: MovementSpec, res: MovementResult, side: str, obj: int,
                          planned: list[Phase]) -> list[Phase] | None:
        """At the approach pose, the insertion planned again for where the object sits in
        the hand now (see :meth:`MotionPlanner.insertion`) and verified like the plan
        (the held object carried, its seating contacts intended); None (keep the planned,
        verified insertion) if that fails."""
        q0, _, _ = self.measured_state(side)
        exclude = self._exclude(side, obj)
        seat_pos, seat_rot = self._seat_pose(mv, obj)
        again = self.planner.insertion(side, self.data, q0, self.hand_state(side), obj,
                                       self.object_kinds[obj], seat_pos, seat_rot,
                                       self.planner.obstacles(self.data, side, exclude),
                                       CORRECT_S, sum(p.T for p in planned),
                                       free=mv.slot is None)
        res.subproblems += again.subproblems
        res.plan_cpu_s += again.cpu_s
        if not again.success:
            LOG.info("%s: keeping the planned insertion (%s)", mv.name, again.message)
            return None
        ok, clearance, msg = self.planner.verify_phases(
            side, self.planner.without(self.data, exclude - {obj}), again.phases, held=obj)
        if not ok:
            LOG.info("%s: keeping the planned insertion (re-planned one: %s)", mv.name, msg)
            return None
        self._withdraw_clearance(res, clearance)
        return again.phases

    def _exclude(self, side: str, *bodies: int | None) -> set[int]:
        """Bodies the ``side`` arm's next plan leaves out: the given ones (the object to
        grasp or carry) and an object that hand has just let go of and is still around."""
        out = {b for b in bodies if b is not None}
        if side in self.released:
            out.add(self.released[side])
        return out

    def _hand_gap(self, side: str, obj: int) -> float:
        """Smallest distance between the ``side`` hand's collision geoms and ``obj`` [m]."""
        mujoco.mj_kinematics(self.model, self.data)
        return geom_gap(self.model, self.data, self.hand_geoms[side],
                        body_geoms(self.model, obj))

    def _withdraw(self, res: MovementResult, side: str, obj: int, plan: PlanResult,
                  opened: np.ndarray) -> list[float]:
        """Back the open hand off a placed object along the palm's approach axis (a Pa
        posture, a direct movement); if no such posture exists, back off along the
        insertion line to the transport's approach posture."""
        arm = self.arms[side]
        q0, _, _ = self.measured_state(side)
        hand = (float(opened[0]), float(np.mean(opened[1:])))
        obstacles = self.planner.obstacles(self.data, side, self._exclude(side, obj))
        back = None
        for distance in (WITHDRAW_M, 0.5 * WITHDRAW_M):
            back = self.planner.withdraw(side, self.data, q0, hand, obstacles, distance,
                                         RETRACT_S, placed=obj)
            res.subproblems += back.subproblems
            res.plan_cpu_s += back.cpu_s
            if back.success:
                break
        # The fingers stay where the release left each of them: a finger that had no room
        # to open (next to the base plate, say) must not swing open to the plan's mean.
        if back.success:
            self._withdraw_clearance(res, back.min_clearance_m)
            return self._track_phase(side, back.phases[0], keep_hand=True)
        approach = plan.phases[0].thetaf.copy()
        now = np.concatenate([self.data.qpos[arm.qpos], approach[len(arm.qpos):]])
        finger = self.planner.arm(side).variables.index("finger")
        approach[finger] = now[finger] = hand[1]
        retract = self.planner.arm(side).phase("retract", now, approach, None, RETRACT_S)
        ok, clearance, msg = self.planner.verify_phases(
            side, self.planner.without(self.data, {obj}), [retract])
        if not ok:  # the hand stays where it is, open, at the placed object: safe
            res.message = (f"no verified way back from the placed object ({back.message}; "
                           f"{msg})")
            return []
        self._withdraw_clearance(res, clearance)
        return self._track_phase(side, retract, keep_hand=True)

    @staticmethod
    def _withdraw_clearance(res: MovementResult, clearance: float | None) -> None:
        """The movement's planned clearance covers the way back from a placed object too."""
        if clearance is not None and res.min_clearance_m is not None:
            res.min_clearance_m = min(res.min_clearance_m, clearance)

    def _turn(self, obj: int, r0: np.ndarray, r1: np.ndarray) -> float:
        """How far an object turned in the hand [rad]: for objects symmetric about their z
        axis (wheels, nuts, columns, cylinders) the angle of that axis, else the rotation."""
        kind = self.object_kinds.get(obj)
        if kind in ("wheel", "nut", "column", "cylinder", "sphere"):
            return axis_angle_between(r0[:, 2], r1[:, 2]) if kind != "sphere" else 0.0
        return rotation_angle(r0.T @ r1)

    def _grip_command(self, plan: PlanResult, mv: MovementSpec) -> np.ndarray:
        """Finger commands that close the hand: each finger's contact angle plus the squeeze.

        Finger 3 opposes fingers 1 and 2 together, so it gets twice their squeeze: the
        servo forces then balance and the object is not pushed across the table.
        """
        squeeze = math.radians(self.scenario.settings.squeeze_deg if mv.squeeze_deg is None
                               else mv.squeeze_deg)
        angles = np.array(plan.finger_angles or (plan.grip_angle,) * len(names.FINGERS))
        prox = names.fingers(mv.arm)[0][0]
        return np.clip(angles + squeeze * np.array([1.0, 1.0, 2.0]), 0.0,
                       self.model.jnt_range[self.model.joint(prox).id, 1])

    def _finish(self, res: MovementResult, errs: list[float]) -> MovementResult:
        res.t_end = self.data.time
        res.collisions = [c.to_dict() for c in self.monitor.for_movement(res.name)]
        ok = res.plan_success and not res.collisions and not res.message
        if res.grasp_success is not None:
            ok = ok and res.grasp_success
        if res.placement_error_m is not None:
            ok = (
                ok
                and res.placement_error_m <= (STAND_PLACE_M if res.regrasp else MAX_PLACE_M)
                and res.placement_error_deg <= math.degrees(MAX_PLACE_RAD)
            )
        res.success = bool(ok)
        return res

    def _panels(self, mv: MovementSpec, t0: float, phase_ends: list[float], t1: float) -> None:
        """Snapshot times: the end of the movement (fingers closed, object placed); for a
        transport also the end of its approach; extra panels spread over the first part."""
        n = len(mv.panels)
        if n == 0:
            return
        keys = [t1]
        if mv.type == "transport" and len(phase_ends) > 1:
            keys = [phase_ends[0], t1]
        keys = keys[-n:]
        extra = n - len(keys)
        if extra > 0:
            keys = list(np.linspace(t0, keys[0], extra + 2)[1:-1]) + keys
        for t, label in zip(keys, mv.panels, strict=True):
            letter = label.partition(" ")[0]
            self.panels.append((float(t), letter, label))

    # ------------------------------------------------------------------ task geometry

    def _seat_pose(self, mv: MovementSpec, obj: int) -> tuple[np.ndarray, np.ndarray]:
        """Where the object must end up: the slot site's frame (z = object axis), or the
        placement's pose."""
        if mv.name in self._seats:
            pos, rot = self._seats[mv.name]
            return pos.copy(), rot.copy()
        if mv.slot is not None:
            sid = self.model.site(mv.slot).id
            return self.data.site_xpos[sid].copy(), self.data.site_xmat[sid].reshape(3, 3).copy()
        quat = euler_deg_to_quat(mv.euler_deg or (0, 0, 0))
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        return np.asarray(mv.pos, float), rot.reshape(3, 3)

    def _seat_geoms(self, mv: MovementSpec) -> set[int]:
        """Geoms a carried object may touch where it is put down: the base (plate, axle,
        socket) for a slot, the table for a free placement."""
        body = self.model.body("base" if mv.slot is not None else "table").id
        return {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] == body}

    def _resting_geoms(self, obj: int) -> set[int]:
        """Geoms the object rests on or leans against when it is picked up: those it
        touches, and those within ``SUPPORT_GAP`` of it (a squeeze can lift an object a
        fraction of a millimetre off the table, and it still has to be lifted clear)."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        out = set()
        for c in d.contact[: d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if b1 == obj and not self.monitor.is_robot[c.geom2]:
                out.add(int(c.geom2))
            elif b2 == obj and not self.monitor.is_robot[c.geom1]:
                out.add(int(c.geom1))
        own = body_geoms(m, obj)
        for g in range(m.ngeom):
            if (g in out or m.geom_bodyid[g] == obj or self.monitor.is_robot[g]
                    or not (m.geom_contype[g] or m.geom_conaffinity[g])):
                continue
            if geom_gap(m, d, own, [g], SUPPORT_GAP) < SUPPORT_GAP:
                out.add(g)
        return out

    def _wake(self, body: int) -> None:
        """Wake a sleeping body (a negligible force does it): a released weld alone does not."""
        self.data.xfrc_applied[body, 2] = 1e-9
        self._woken = True

    # ------------------------------------------------------------------ whole run

    def run(self, progress=None, keep_going: bool = False) -> RunResult:
        """Run the scenario's movements in order. The first movement that fails stops the
        sequence (the robot stays where that left it: holding what it holds, never moving
        on into an unplanned state) and the rest are reported ``skipped``; with
        ``keep_going`` the rest run anyway, each planned from the state then."""
        results = []
        failed = None
        for k, mv in enumerate(self.scenario.movements):
            self._index = k
            if failed is not None and not keep_going:
                r = MovementResult(mv.name, mv.type, mv.arm, mv.object, self.data.time,
                                   self.data.time, skipped=True,
                                   message=f"skipped: '{failed}' failed")
            else:
                LOG.info("movement %s (%s, %s arm)", mv.name, mv.type, mv.arm)
                r = self.run_movement(mv)
                results += self.inserted
                self.inserted = []
                if not r.success and failed is None:
                    failed = mv.name
            results.append(r)
            if progress is not None:
                progress(r)
        self._index = None
        plan_cpu = sum(r.plan_cpu_s for r in results)
        return RunResult(
            scenario=self.scenario.name,
            success=bool(results)
            and all(r.success for r in results)
            and len(results) >= len(self.scenario.movements),
            movements=results,
            panels=sorted(self.panels),
            recording=self.recording,
            collisions=[c.to_dict() for c in self.monitor.events],
            plan_cpu_s=plan_cpu,
            sim_wall_s=self.sim_wall,
            sim_time_s=float(self.data.time),
        )


def _can_pick(choice: dict) -> bool:
    """Whether some candidate of a grasp choice has a grasp posture (its placement aside): a
    regrasp needs one to pick the piece up, and its spots' search (tens of seconds) is
    pointless without."""
    return any(not c.get("why", "").startswith(("grasp posture", "no finger closure"))
               for c in choice["candidates"])


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """A run of consecutive indices as a slice (cheaper to assign through), else as is."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def _minjerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)
