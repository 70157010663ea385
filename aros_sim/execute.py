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
import threading
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim import partner as human
from aros_sim.concurrent import LockStep, PairConflict, PairHalted, run_pair
from aros_sim.control import PDGains, ServoTargets, arm_servos
from aros_sim.movements import MOVEMENTS, choice
from aros_sim.movements.reach_to_grasp import GRASP_MIN_CONTACTS, MAX_DRIFT_M, MAX_DRIFT_RAD
from aros_sim.movements.transport import MAX_PLACE_M, MAX_PLACE_RAD
from aros_sim.objects import (
    euler_deg_to_quat,
)
from aros_sim.planning import (
    OPEN_FINGER,
    VERIFY_MARGIN,
    MotionPlanner,
    PlanResult,
    body_geoms,
    handover_path,
)
from aros_sim.scenario import MovementSpec, ObjectSpec, Scenario
from aros_sim.verdicts import (
    ContactMonitor,
    axis_angle_between,
    geom_gap,
    rotation_angle,
)
from aros_sim.world import check_placement, compile_world, partner_weld
from planners.plan import Phase
from planners.trajectory import Eq1Trajectory, minjerk

LOG = logging.getLogger(__name__)
SETTLE_MAX_S = 1.0  # the objects are given at most this long to come to rest [s]
SETTLE_CHECK_S = 0.02  # ... checked this often [s]
SETTLED_SPEED = 0.002  # ... at rest: every object slower than this [m/s]

RELEASE_OPEN = 0.35  # the most a finger opens from where it stopped to release [rad]
# A releasing finger keeps this far from the scene: the withdraw that follows starts there,
# and is verified with VERIFY_MARGIN [m].
RELEASE_CLEARANCE = VERIFY_MARGIN + 0.0005
SUPPORT_GAP = 0.003  # a surface this close under a grasped object is its support [m]
# A piece stood up for a regrasp need only stand (its axis within MAX_PLACE_RAD of level),
# near its spot: it is taken again from where it is (the next grasp is planned from the
# state then), so its slip in the pinch while it turns (reported) and a settling roll onto
# a flat of its rim are allowed, within this of the spot [m].
STAND_PLACE_M = 0.03
# Phases that are not the movement's own motion (panels mark the ends of the others).
PLAN_SAMPLES = 41  # samples per tracked phase in plan.npz
TRANSFER_S = 3.0  # the carry of a hand-over the plan adds (as the scenarios' carries) [s]
NOT_MOTION = {"lift", "close", "squeeze", "hold grip", "release", "settle", "fingers"}
# The verdicts' bounds (where the movements judge them), for readers of this module.
__all__ = ["GRASP_MIN_CONTACTS", "MAX_DRIFT_M", "MAX_DRIFT_RAD", "MAX_PLACE_M",
           "MAX_PLACE_RAD", "Executor", "MovementResult", "Recording", "RunResult"]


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
    # Two arms at once (a scenario movement's ``with``): the movement this one started with,
    # how much later [s] (None: it ran after it, for the reason ``apart``), and the two-arm
    # check's smallest distance between the arms over the pair [m].
    with_movement: str | None = None
    delay_s: float | None = None
    pair_clearance_m: float | None = None
    apart: str | None = None

    def to_dict(self) -> dict:
        return asdict(self)


_S = mujoco.mjtState
#: What a recording row holds of the state, in mj_getState's order.
RECORDED_STATE = (_S.mjSTATE_TIME | _S.mjSTATE_QPOS | _S.mjSTATE_QVEL | _S.mjSTATE_CTRL
                  | _S.mjSTATE_MOCAP_POS | _S.mjSTATE_MOCAP_QUAT)


class Recording:
    """The run at the control rate, in the compiled scene's qpos layout.

    Rows go into preallocated arrays that double when full: a step costs one
    ``mj_getState`` call (time, qpos, qvel, ctrl, mocap poses in one row) and two palm
    copies, no Python lists of arrays. ``time``, ``qpos``, ``qvel``, ``ctrl``, ``err`` (max
    |arm tracking error| [rad]) and ``palm`` ((2, 3) per row: right, left palm [m]) are views
    of the rows recorded so far.
    """

    def __init__(self, palm_sites: tuple[int, int] = (0, 0), capacity: int = 4096) -> None:
        self.palm_sites = tuple(palm_sites)
        self.n = 0
        self._capacity = capacity
        self._state: np.ndarray | None = None  # (rows, state size)
        self._buf: dict[str, np.ndarray] = {}  # views of _state's columns, err, palm
        self._model: mujoco.MjModel | None = None
        self._bound: mujoco.MjData | None = None  # the data whose palm views _palm holds
        self._palm: tuple = ()
        self._end = 0  # rows allocated (add() prepares more when it reaches them)
        self._palm_rows = self._err_rows = np.zeros(0)

    def _grow(self, data: mujoco.MjData) -> None:
        m = self._model = data.model
        old, rows = self._state, self._capacity if self._state is None else 2 * len(self._state)
        self._state = np.zeros((rows, mujoco.mj_stateSize(m, RECORDED_STATE)))
        err, palm = np.zeros(rows), np.zeros((rows, 2, 3))
        if old is not None:
            self._state[:len(old)] = old
            err[:len(old)], palm[:len(old)] = self._buf["err"], self._buf["palm"]
        sizes = {"time": 1, "qpos": m.nq, "qvel": m.nv, "ctrl": m.nu,
                 "mocap_pos": 3 * m.nmocap, "mocap_quat": 4 * m.nmocap}
        shapes = {"time": (), "mocap_pos": (m.nmocap, 3), "mocap_quat": (m.nmocap, 4)}
        start = 0
        self._buf = {"err": err, "palm": palm}
        for key, size in sizes.items():
            cols = self._state[:, start:start + size]
            self._buf[key] = cols.reshape(rows, *shapes.get(key, (size,)))
            start += size
        self._bound = None

    def add(self, data: mujoco.MjData, err: float) -> None:
        i = self.n
        if i == self._end or data is not self._bound:
            self._prepare(data)
        mujoco.mj_getState(self._model, data, self._state[i], RECORDED_STATE)
        palm = self._palm_rows[i]
        palm[0], palm[1] = self._palm
        if err:  # the rows start at zero
            self._err_rows[i] = err
        self.n = i + 1

    def _prepare(self, data: mujoco.MjData) -> None:
        """Room for the next row, and the palm views of ``data`` bound (an MjData attribute
        costs ~1 us, too much for every step)."""
        if self._state is None or self.n == len(self._state):
            self._grow(data)
        self._end = len(self._state)
        self._palm_rows, self._err_rows = self._buf["palm"], self._buf["err"]
        if data is not self._bound:
            self._bound = data
            self._palm = (data.site_xpos[self.palm_sites[0]], data.site_xpos[self.palm_sites[1]])

    def set_err(self, start: int, err: np.ndarray) -> None:
        """Set the tracking errors of the rows from ``start`` on [rad] (a loop that computes
        them after its steps); where both arms moved, the larger one stays."""
        rows = self._buf["err"][start:start + len(err)]
        np.maximum(rows, err, out=rows)

    def _rows(self, key: str) -> np.ndarray:
        if self._state is None:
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
    # Wall time of the stepping loops, the controls' computation included (sim_wall_s is
    # the part inside mj_step) [s].
    loop_wall_s: float = 0.0
    # Simulated seconds the loose objects took to come to rest before the run (unrecorded).
    settle_s: float = 0.0
    # Wall seconds while movements executed: loop_wall_s, the checks between phases and
    # the phases planned again at run time; the rest of the run planned [s].
    exec_wall_s: float = 0.0

    def to_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "success": self.success,
            "settle_s": self.settle_s,
            "movements": [m.to_dict() for m in self.movements],
            "panels": [{"time": t, "letter": k, "caption": c} for t, k, c in self.panels],
            "collisions": self.collisions,
            "plan_cpu_s": self.plan_cpu_s,
            "exec_wall_s": self.exec_wall_s,
            "sim_wall_s": self.sim_wall_s,
            "loop_wall_s": self.loop_wall_s,
            "sim_time_s": self.sim_time_s,
            "realtime_factor": self.sim_time_s / self.sim_wall_s if self.sim_wall_s else None,
        }


def _place_limit(res: MovementResult) -> float:
    """How far from its spot [m] the object may be put down (a regrasp's stand-up: further)."""
    return STAND_PLACE_M if res.regrasp else MAX_PLACE_M


def _misplaced(res: MovementResult) -> bool:
    """The object was put down outside the limits."""
    return res.placement_error_m is not None and (
        res.placement_error_m > _place_limit(res)
        or res.placement_error_deg > math.degrees(MAX_PLACE_RAD))


def failure_reasons(res: MovementResult) -> list[str]:
    """Why a movement that ran failed, by the verdicts that failed it: the grip (contacts,
    the object's drift in the hand) and the placement, each against its limit."""
    out = []
    if res.grasp_success is False:
        if res.grasp_contacts is not None and res.grasp_contacts < GRASP_MIN_CONTACTS:
            out.append(f"the hand holds '{res.object}' by {res.grasp_contacts} contacts "
                       f"(needs {GRASP_MIN_CONTACTS})")
        drift_m, drift_deg = res.grasp_drift_m or 0.0, res.grasp_drift_deg or 0.0
        if drift_m > MAX_DRIFT_M or drift_deg > math.degrees(MAX_DRIFT_RAD):
            out.append(f"'{res.object}' moved {1000 * drift_m:.1f} mm / {drift_deg:.1f} deg in "
                       f"the hand (limits {1000 * MAX_DRIFT_M:.0f} mm / "
                       f"{math.degrees(MAX_DRIFT_RAD):.0f} deg)")
        if not out:
            out.append(f"the hand lost its grip on '{res.object}'")
    if _misplaced(res):
        limit = _place_limit(res)
        out.append(f"'{res.object}' placed {1000 * res.placement_error_m:.1f} mm / "
                   f"{res.placement_error_deg:.1f} deg off (limits {1000 * limit:.0f} mm"
                   f" / {math.degrees(MAX_PLACE_RAD):.0f} deg)")
    if not out and not res.plan_success:
        out.append("planning failed")
    return out


class Executor:
    """Runs a scenario's movements one after another in one simulation."""

    def __init__(self, scenario: Scenario, workers: int = 1) -> None:
        """``workers``: processes a grasp choice scores its candidates in
        (:attr:`aros_sim.planning.MotionPlanner.workers`; the plans are the same)."""
        self.scenario = scenario
        self.spec, self.model = compile_world(scenario)
        # The arms' PD runs inside MuJoCo (servos); the loops feed it per-phase targets.
        gains = PDGains(damping_ff=True)
        arm_servos(self.spec, [j for s in names.SIDES for j in names.arm_joints(s)], gains)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self._ctrl = self.data.ctrl  # a view, bound once: the step loop writes through it
        self._woken = False  # a wake-up force is on (for one step)
        aros_model.reset_home(self.model, self.data)
        check_placement(self.model, self.data, scenario)
        self.arms = {s: aros_model.ArmIndex.build(self.model, s) for s in names.SIDES}
        # Both arms (in names.SIDES order): the servos' targets for a whole stretch of steps.
        drives = [self.arms[s] for s in names.SIDES]
        self.servo = ServoTargets(self.model, drives, gains)
        self._arm_ctrl = np.concatenate([a.arm_act for a in drives])
        n_arm = len(self.arms[names.SIDES[0]].qpos)
        self._slots = {s: slice(n_arm * k, n_arm * (k + 1)) for k, s in enumerate(names.SIDES)}
        self._hand_ctrl = {s: aros_model.as_slice(a.hand_act) for s, a in self.arms.items()}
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
        self.planner.workers = max(1, int(workers))
        self.recording = Recording(
            palm_sites=(self.arms["right"].palm_site, self.arms["left"].palm_site)
        )
        self.held: dict[str, int] = {}  # side -> object body held
        self.released: dict[str, int] = {}  # side -> object just placed (hand may touch it)
        # the welds by which the partner's hand holds objects (see world.partner_weld)
        self.partner_welds = {
            self.model.body(o.name).id: mujoco.mj_name2id(
                self.model, mujoco.mjtObj.mjOBJ_EQUALITY, partner_weld(o))
            for o in scenario.objects}
        self.partner_welds = {b: e for b, e in self.partner_welds.items() if e >= 0}
        # steps the partner's hand moves ahead of a carried piece's path (the weld's lag)
        self.partner_lead = max((human.weld_lag_steps(self.model, e)
                                 for e in self.partner_welds.values()), default=0)
        self.human_holds: int | None = None  # the object the partner holds now
        # pieces the partner fetched: where from (position, rotation), its ready position
        self.partner_fetched: dict[int, tuple[tuple[np.ndarray, np.ndarray], np.ndarray]] = {}
        for o in scenario.objects:
            if o.held_by_human:
                self.human_holds = self.model.body(o.name).id
        self.panels: list[tuple[float, str, str]] = []
        self.last_arm = names.SIDES[0]  # the arm of the last movement run
        self._local = threading.local()  # per thread (an arm's lane of a pair): phase_log
        self.phase_log: list[dict] = []
        self.lockstep = LockStep(self)  # runs two movements at once (see aros_sim.concurrent)
        self.alone = True  # false while a movement is planned to run with another
        self.plan_samples: list[tuple[str, float, Phase]] = []  # (arm, start [s], plan) run
        self.inserted: list[MovementResult] = []  # movements a plan added (a regrasp)
        self.added: set[str] = set()  # names of the movements a regrasp added
        self.transfers: dict[str, str] = {}  # grasp -> the arm its piece is handed to
        self.following: list[MovementResult] = []  # movements a plan added after (a transfer)
        self.then: dict[str, MovementSpec] = {}  # added grasp -> the placement it serves
        self.spots: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # added placement -> pose
        # ... and where the piece it puts down may rest (a stand-up: tipped onto a flat)
        self.rests: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        self.index: int | None = None  # the scenario movement Executor.run is running
        self.robot_bodies = set(aros_model.robot_body_ids(self.model).tolist())
        self.sim_wall = 0.0  # in mj_step [s]
        self.loop_wall = 0.0  # in the stepping loops, mj_step included [s]
        # executing planned movements (their loops, the checks between their phases and
        # what they plan again at run time); the rest of a run is planning [s]
        self.exec_wall = 0.0
        self._exec_depth, self._exec_since, self._exec_lock = 0, 0.0, threading.Lock()
        self._scratch = mujoco.MjData(self.model)
        self._fingers = {s: self._finger_table(s) for s in names.SIDES}
        self.settle_s = self._settle_objects()

    def _settle_objects(self, max_s: float = SETTLE_MAX_S) -> float:
        """Let the scenario's loose objects come to rest where the scenario puts them (a
        piece given a few millimetres above the table drops onto it), the arms holding
        home, before anything is planned: a plan made at the start is made for the world as
        it stays. Unrecorded; the clock starts at 0 after it. Returns the seconds it took."""
        m, d = self.model, self.data
        loose = [m.body(o.name).id for o in self.scenario.objects if not o.held_by_human]
        dofs = [m.jnt_dofadr[m.body_jntadr[b]] for b in loose if m.body_jntnum[b]]
        if not dofs:
            return 0.0
        rows = np.concatenate([np.arange(a, a + 3) for a in dofs])
        home = np.concatenate([self.home[s] for s in names.SIDES])[None, :]
        d.ctrl[self._arm_ctrl] = self.servo.targets(d, home)[0]
        for s in names.SIDES:
            d.ctrl[self._hand_ctrl[s]] = self.hand_cmd[s]
        check = max(1, int(round(SETTLE_CHECK_S / m.opt.timestep)))
        steps = 0
        while steps * m.opt.timestep < max_s:
            mujoco.mj_step(m, d, check)
            steps += check
            if np.abs(d.qvel[rows]).max() < SETTLED_SPEED:
                break
        settled = steps * m.opt.timestep
        d.time = 0.0
        mujoco.mj_forward(m, d)
        LOG.info("objects at rest after %.2f s (not recorded)", settled)
        return settled

    @property
    def phase_log(self) -> list[dict]:
        """The phases run so far in the movement being run (by this thread: each arm of a
        pair has its own)."""
        return self._local.__dict__.setdefault("phase_log", [])

    @phase_log.setter
    def phase_log(self, value: list[dict]) -> None:
        self._local.phase_log = value

    # ------------------------------------------------------------------ stepping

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
        # A held object keeps the grip's per-finger command.
        holding = keep_hand or side in self.held
        partner = None
        if handover is not None:
            mocap = self.model.body_mocapid[self.model.body(names.HUMAN_HAND).id]
            partner = (mocap, *self._partner_path(handover, n_steps))
        n = len(self.arms[side].qpos)
        errs = self._run_steps(side, s.q[:, :n], s.qd[:, :n], s.qdd[:, :n],
                               None if holding else hand, partner)
        if not holding:
            self.hand_cmd[side] = hand[-1].copy()
        self.hold_ref[side] = s.q[-1, :n].copy()
        self._log_phase(phase.name, t_start, replanned=replanned, planned=(side, phase))
        return errs

    def _log_phase(self, name: str, t_start: float, replanned: bool = False,
                   verified: bool = True, planned: tuple[str, Phase] | None = None) -> None:
        """Record a phase that has just run (``result.json``'s ``phases``); ``planned``: the
        arm and the plan it tracked, whose samples go to ``plan.npz`` (:meth:`plan_arrays`)
        and the entry's ``plan`` is their index there."""
        entry = {"name": name, "t_start": float(t_start), "t_end": float(self.data.time),
                 "replanned": replanned, "verified": verified}
        if planned is not None:
            entry["plan"] = len(self.plan_samples)
            self.plan_samples.append((planned[0], float(t_start), planned[1]))
        self.phase_log.append(entry)

    def plan_arrays(self, n: int = PLAN_SAMPLES) -> dict[str, np.ndarray]:
        """``plan.npz``: for every tracked phase ``k`` (a phase's ``plan`` in ``result.json``),
        ``k_time`` (``n`` simulation times over the phase [s]), ``k_qpos`` (the plan's arm
        joint positions then [rad]) and ``k_qposadr`` (their addresses in ``qpos``): the
        motion each phase was planned to be, to hold ``trajectory.npz`` against."""
        out = {}
        for k, (side, t_start, phase) in enumerate(self.plan_samples):
            ts = np.linspace(0.0, phase.T, n)
            arm = self.arms[side]
            out[f"{k}_time"] = t_start + ts
            out[f"{k}_qpos"] = phase.sample(ts).q[:, :len(arm.qpos)]
            out[f"{k}_qposadr"] = np.asarray(arm.qpos)
        return out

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
        hand = None
        if hand_to is not None:
            start = self.hand_cmd[side].copy()
            s = minjerk(np.arange(1, n + 1) / n)
            hand = start + (np.asarray(hand_to, dtype=float) - start) * s[:, None]
        errs = self._run_steps(side, np.tile(self.hold_ref[side], (n, 1)), hand=hand)
        if hand is not None:
            self.hand_cmd[side] = hand[-1].copy()
        self._log_phase(name, t_start)
        return errs

    def _run_steps(self, side: str, q: np.ndarray, qd: np.ndarray | None = None,
                   qdd: np.ndarray | None = None, hand: np.ndarray | None = None,
                   partner: tuple[int, np.ndarray, np.ndarray] | None = None) -> list[float]:
        """``len(q)`` physics steps in one tight loop: the ``side`` arm tracks the rows of
        (q, qd, qdd), the other arm holds ``hold_ref``, the ``side`` hand's servos follow the
        rows of ``hand`` (None: both hands keep ``hand_cmd``), the partner's mocap hand
        ``partner`` (its id, positions, quaternions) moves along its rows. The controls of
        every step are computed before the first (:class:`ServoTargets`); inside the loop
        only MuJoCo runs, and the contact monitor and the recording read each step's
        state. Returns ``side``'s largest arm joint error before each step [rad].

        The partner's hand is commanded :attr:`partner_lead` steps ahead of its rows, so that
        what it carries (by a weld, which lags) follows the planned path."""
        if partner is not None and self.partner_lead:
            partner = (partner[0], *human.lead(partner[1:], self.partner_lead))
        if self.lockstep.active():  # one arm of two moving at once: the pair's loop steps
            return self.lockstep.submit(side, q, qd, qdd, hand, partner)
        t_loop = time.perf_counter()
        n, k = len(q), self._slots[side]
        ref = np.tile(np.concatenate([self.hold_ref[s] for s in names.SIDES]), (n, 1))
        ref[:, k] = q
        vel, acc = np.zeros_like(ref), np.zeros_like(ref)
        if qd is not None:
            vel[:, k] = qd
        if qdd is not None:
            acc[:, k] = qdd
        d = self.data
        controls = np.tile(self._ctrl, (n, 1))
        controls[:, self._arm_ctrl] = self.servo.targets(d, ref, vel, acc)
        for s in names.SIDES:
            controls[:, self._hand_ctrl[s]] = self.hand_cmd[s]
        if hand is not None:
            controls[:, self._hand_ctrl[side]] = hand
        arm_q = self.arms[side].qpos
        q_start = d.qpos[arm_q].copy()
        first = self.recording.n
        self._loop(controls, partner)
        # The error before each step: the reference against the state the step started from.
        before = np.vstack([q_start, self.recording.qpos[first:first + n - 1][:, arm_q]])
        errs = np.abs(q - before).max(axis=1)
        self.recording.set_err(first, errs)
        self.loop_wall += time.perf_counter() - t_loop
        return errs.tolist()

    def _loop(self, controls: np.ndarray, partner: tuple | None) -> None:
        """Step once per row of ``controls`` (each the whole ``ctrl``); nothing but MuJoCo,
        the contact monitor and the recording between the steps."""
        m, d, ctrl = self.model, self.data, self._ctrl
        check, record, step, clock = self.monitor.check, self.recording.add, mujoco.mj_step, \
            time.perf_counter
        mocap_pos, mocap_quat = d.mocap_pos, d.mocap_quat
        physics = 0.0
        for i in range(len(controls)):
            ctrl[:] = controls[i]
            if partner is not None:
                mocap_pos[partner[0]] = partner[1][i]
                mocap_quat[partner[0]] = partner[2][i]
            t0 = clock()
            step(m, d)
            physics += clock() - t0
            if self._woken:  # a wake-up force (_wake) acts for one step: left on, it would
                d.xfrc_applied[:] = 0.0  # keep its body awake (and in collision) for good
                self._woken = False
            check(d)
            record(d, 0.0)
        self.sim_wall += physics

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

    def release_angles(self, side: str, obj: int, data: mujoco.MjData,
                       other_hand: bool = False) -> np.ndarray:
        """Proximal commands that let go of ``obj``: each finger opens from where it stopped
        by the largest step (up to ``RELEASE_OPEN``) whose swing keeps the finger
        ``RELEASE_CLEARANCE`` from everything but the object (or no closer than it is now).
        A finger with no room is relaxed in place: no squeeze, no swing. ``data``: the
        state to release in (now, or the state a plan leaves behind). ``other_hand``: the
        other arm's geoms count too (the hand that has taken the object)."""
        m = self.model
        scratch = self._scratch
        scratch.qpos[:] = data.qpos
        scratch.mocap_pos[:] = data.mocap_pos
        scratch.mocap_quat[:] = data.mocap_quat
        robot = self.monitor.is_robot
        other = set(self.hand_geoms[names.SIDES[1 - names.SIDES.index(side)]].tolist()) \
            if other_hand else set()
        scene = [g for g in range(m.ngeom) if (not robot[g] or g in other)
                 and m.geom_bodyid[g] != obj and (m.geom_contype[g] or m.geom_conaffinity[g])]
        now = self._finger_angles(side, data)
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

    def finger_swing_clear(self, side: str, target: np.ndarray, steps: int = 8) -> bool:
        """Whether the ``side`` fingers can move from where they are to the proximal commands
        ``target`` with the arm still, each keeping ``VERIFY_MARGIN`` from the scene (or no
        closer than it is now)."""
        m, scratch = self.model, self._scratch
        scratch.qpos[:] = self.data.qpos
        scratch.mocap_pos[:] = self.data.mocap_pos
        scratch.mocap_quat[:] = self.data.mocap_quat
        robot = self.monitor.is_robot
        scene = [g for g in range(m.ngeom) if not robot[g]
                 and (m.geom_contype[g] or m.geom_conaffinity[g])]
        for (prox, dist, ratio, geoms), goal in zip(self._fingers[side], target[1:],
                                                    strict=True):
            q_prox, q_dist = self.data.qpos[prox], self.data.qpos[dist]
            mujoco.mj_kinematics(m, scratch)
            need = min(geom_gap(m, scratch, geoms, scene), VERIFY_MARGIN)
            for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
                delta = s * (goal - q_prox)
                scratch.qpos[prox], scratch.qpos[dist] = q_prox + delta, q_dist + delta * ratio
                mujoco.mj_kinematics(m, scratch)
                if geom_gap(m, scratch, geoms, scene) < need:
                    return False
            scratch.qpos[prox], scratch.qpos[dist] = q_prox, q_dist
        return True

    def released_state(self, side: str, data: mujoco.MjData, opened: np.ndarray
                       ) -> mujoco.MjData:
        """A copy of ``data`` with the ``side`` fingers moved to the release command
        ``opened`` (proximal joints there, distal ones following by their coupling): the
        hand a withdraw starts with and keeps."""
        copy = self.planner.moved(data, {})
        for (prox, dist, ratio, _), target in zip(self._fingers[side], opened[1:],
                                                  strict=True):
            delta = copy.qpos[prox] - target
            copy.qpos[prox] = target
            copy.qpos[dist] -= delta * ratio
        mujoco.mj_kinematics(self.model, copy)
        return copy

    def _finger_angles(self, side: str, data: mujoco.MjData | None = None) -> np.ndarray:
        """Measured proximal angles of the three fingers [rad] (where an object stopped them)."""
        joints = self.model.actuator_trnid[self.arms[side].hand_act[1:], 0]
        data = self.data if data is None else data
        return data.qpos[self.model.jnt_qposadr[joints]].copy()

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
        """Plan ``mv`` whole from the state now (every phase it will run, verified), then run
        it and judge it (see :mod:`aros_sim.movements`). Movements the plan needed first (a
        regrasp) are run too and kept in :attr:`inserted`."""
        outer, self.phase_log = self.phase_log, []
        res = self._run_movement(mv)
        res.phases, self.phase_log = self.phase_log, outer
        return res

    def _run_movement(self, mv: MovementSpec) -> MovementResult:
        mv, res, module, planned = self.plan_movement(mv)
        if planned is None:
            return self._finish(res, [])
        res = self.execute_planned(module, planned, res)
        if res.success and mv.name in self.transfers:  # picked up for the other hand
            # the other hand takes it with the grip that held it (a full grip holds best)
            give = MovementSpec("handover", mv.arm, mv.object, res.grip,
                                to=self.transfers.pop(mv.name), name=f"{mv.name} (transfer)",
                                duration_s=max(TRANSFER_S, self.scenario.settings.duration_s))
            self.added.add(give.name)
            self.following.append(self.run_movement(give))
        return res

    def plan_movement(self, mv: MovementSpec) -> tuple:
        """Plan ``mv`` whole from the state now: (the movement with its arm, its result so
        far, its module, its plan or None when planning failed; ``res.message`` says why)."""
        mv, chosen = choice.resolve_arm(self, mv)
        if mv.type == "reach_to_grasp":
            chosen = choice.grasp_for(self, mv, chosen)
        module = MOVEMENTS[mv.type]
        self.monitor.begin(mv.name, self.hand_index(mv.arm))
        res = MovementResult(mv.name, mv.type, mv.arm, mv.object, self.data.time,
                             self.data.time, slot=mv.slot if mv.type == "transport" else None,
                             regrasp=mv.name in self.added)
        self.last_arm = mv.arm
        return mv, res, module, module.plan(self, mv, res, chosen)

    def execute_planned(self, module, planned, res: MovementResult) -> MovementResult:
        """Run a planned movement and judge it."""
        mv = planned.mv
        if mv.arm in self.released and mv.type != "transport":
            self.monitor.allow(self.released[mv.arm], self.hand_index(mv.arm))
        with self._executing():
            return module.execute(self, planned, res)

    @contextmanager
    def _executing(self):  # noqa: ANN202
        """Count the wall time while some movement executes (:attr:`exec_wall`; two at
        once, in their lanes, count once)."""
        with self._exec_lock:
            if self._exec_depth == 0:
                self._exec_since = time.perf_counter()
            self._exec_depth += 1
        try:
            yield
        finally:
            with self._exec_lock:
                self._exec_depth -= 1
                if self._exec_depth == 0:
                    self.exec_wall += time.perf_counter() - self._exec_since

    def run_planned(self, module, planned, res: MovementResult) -> MovementResult:
        """Run a movement planned earlier (a pair's first, run alone after all): its
        contacts and phases are its own."""
        self.monitor.begin(planned.mv.name, self.hand_index(planned.side))
        outer, self.phase_log = self.phase_log, []
        res = self.execute_planned(module, planned, res)
        res.phases, self.phase_log = self.phase_log, outer
        return res

    def execute_lane(self, module, planned, res: MovementResult, delay: float
                     ) -> MovementResult:
        """One arm's movement of two run at once (in its lane, see :class:`LockStep`): after
        ``delay`` [s] holding still, run it; its phases are its own."""
        self.phase_log = []
        res.t_start = self.data.time
        if delay > 0.0:
            self._hold(planned.side, "wait", delay)
        try:
            res = self.execute_planned(module, planned, res)
        except PairConflict as e:  # the arm stays where it is, holding what it holds
            if not isinstance(e, PairHalted):
                self.lockstep.halt(f"'{res.name}': {e}")
            self.hold_ref[planned.side] = self.data.qpos[self.arms[planned.side].qpos].copy()
            res.message = f"stopped: {e}"
            res.plan_success = False
            res.t_motion_end = self.data.time
            res = self._finish(res, [])
        res.phases = self.phase_log
        return res

    @contextmanager
    def state_as(self, data: mujoco.MjData):
        """Plan in ``data`` (a copy of the state with things where they will be) instead of
        the simulation's state; nothing steps meanwhile."""
        live = self.data
        self.data = data
        try:
            yield data
        finally:
            self.data = live

    def skipped(self, mv: MovementSpec, message: str) -> MovementResult:
        """The result of a movement that does not run."""
        return MovementResult(mv.name, mv.type, mv.arm, mv.object, self.data.time,
                              self.data.time, skipped=True, message=message)

    def finish(self, res: MovementResult, errs: list[float]) -> MovementResult:
        """The verdict of a movement (see :meth:`_finish`)."""
        return self._finish(res, errs)

    def take_inserted(self) -> list[MovementResult]:
        """The movements a plan added before its own (a regrasp) since the last call."""
        out, self.inserted = self.inserted, []
        return out

    def take_following(self) -> list[MovementResult]:
        """The movements a plan added after its own (a transfer's hand-over)."""
        out, self.following = self.following, []
        return out

    def expect(self, grasp: MovementSpec, then: MovementSpec) -> None:
        """Say that the transport ``then`` will follow the reach-to-grasp ``grasp`` (for
        movements run one by one, outside the scenario's order): the grasp is then chosen
        with that placement in view."""
        self.then[grasp.name] = then

    def handover_object(self, mv: MovementSpec
                        ) -> tuple[ObjectSpec, str, MovementSpec | None] | None:
        """For a request that names an object, or while the partner holds one: that object,
        the grip the arm's next grasp of it will use (the scenario's, else precision) and that
        grasp (None if the scenario has none); the request is then a hand-over's (see
        :meth:`MotionPlanner.handover_request`). Else None."""
        if mv.type != "request" or (mv.object is None and self.human_holds is None):
            return None
        held = mv.object or self.model.body(self.human_holds).name
        movements = self.scenario.movements
        # a request run outside the scenario's order (an environment's primitive): the
        # scenario's grasp of the object, wherever it is
        later = movements[movements.index(mv) + 1:] if mv in movements else movements
        grasp = next((m for m in later if m.arm == mv.arm and m.type == "reach_to_grasp"
                      and m.object == held), None)
        grip = None if grasp is None else grasp.grip
        return self.scenario.object(held), grip or "precision", grasp

    def partner_takes(self, obj: int) -> None:
        """The partner's hand takes ``obj`` as it is now relative to the hand (its weld)."""
        hand = self.model.body(names.HUMAN_HAND).id
        mujoco.mj_kinematics(self.model, self.data)
        weld = self.partner_welds[obj]
        relpose = human.weld_relpose(self.data, hand, obj)
        self.model.eq_data[weld, :len(relpose)] = relpose
        self.data.eq_active[weld] = 1
        self.human_holds = obj
        self._wake(obj)

    def partner_moves(self, side: str, name: str, path: tuple[np.ndarray, np.ndarray]
                      ) -> list[float]:
        """Phase ``name``: the partner's hand moves along ``path`` (positions, quaternions, one
        per physics step) while the robot holds still; the ``side`` arm's errors."""
        t_start = self.data.time
        mocap = self.model.body_mocapid[self.model.body(names.HUMAN_HAND).id]
        positions, quats = (np.asarray(a, float) for a in path)
        errs = self._run_steps(side, np.tile(self.hold_ref[side], (len(positions), 1)),
                               partner=(mocap, positions, quats))
        self._log_phase(name, t_start)
        return errs

    def _partner_path(self, handover: tuple[np.ndarray, np.ndarray, float], n_steps: int
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The partner's hand (mocap) positions and quaternions, one per step, that carry the
        held object from where it is now to the plan's hand-over pose on its
        :func:`handover_path` (the hand keeps its pose relative to the object: the weld)."""
        m, d = self.model, self.data
        mocap = m.body_mocapid[m.body(names.HUMAN_HAND).id]
        obj = self.human_holds
        r_obj = d.xmat[obj].reshape(3, 3)
        s = (np.arange(n_steps) + 1) / n_steps
        pose, rot, delay = handover
        positions, quats = handover_path(d.xpos[obj], r_obj, pose, rot, s, delay)
        return human.hand_along(positions, quats, d.xpos[obj], r_obj, d.mocap_pos[mocap],
                                d.mocap_quat[mocap])

    def partner_lets_go(self, obj: int) -> None:
        """The partner lets go of ``obj`` if it holds it (the robot's grip has closed)."""
        if self.human_holds == obj and obj in self.partner_welds:
            self.data.eq_active[self.partner_welds[obj]] = 0
            self.human_holds = None
            self._wake(obj)

    def hand_index(self, side: str) -> int:
        """The contact monitor's index of the ``side`` hand."""
        return names.SIDES.index(side)

    @staticmethod
    def planned_clearance(res: MovementResult, clearance: float | None) -> None:
        """A step planned and verified apart (a lift, a withdraw, a re-planned insertion)
        counts into the movement's planned clearance."""
        if clearance is not None:
            res.min_clearance_m = (clearance if res.min_clearance_m is None
                                   else min(res.min_clearance_m, clearance))

    def judge(self, p, res: MovementResult, errs_move: list[float],
              errs_settle: list[float]) -> MovementResult:
        """The verdict of a movement that ran: tracking, panels, contacts (see
        :meth:`_finish`)."""
        res.max_tracking_error_deg = math.degrees(max(errs_move, default=0.0))
        res.rms_tracking_error_deg = math.degrees(
            float(np.sqrt(np.mean(np.square(errs_move)))) if errs_move else 0.0)
        res.settled_tracking_error_deg = math.degrees(errs_settle[-1] if errs_settle else 0.0)
        ends = [e["t_end"] for e in self.phase_log
                if e["name"] not in NOT_MOTION and not e["name"].startswith("partner")]
        self._panels(p.mv, res.t_start, ends, self.data.time)
        return self._finish(res, errs_move)

    def _exclude(self, side: str, *bodies: int | None) -> set[int]:
        """Bodies the ``side`` arm's next plan leaves out: the given ones (the object to
        grasp or carry) and an object that hand has just let go of and is still around."""
        out = {b for b in bodies if b is not None}
        if side in self.released:
            out.add(self.released[side])
        return out

    def hand_gap(self, side: str, obj: int) -> float:
        """Smallest distance between the ``side`` hand's collision geoms and ``obj`` [m]."""
        mujoco.mj_kinematics(self.model, self.data)
        return geom_gap(self.model, self.data, self.hand_geoms[side],
                        body_geoms(self.model, obj))

    def turn(self, obj: int, r0: np.ndarray, r1: np.ndarray) -> float:
        """How far an object turned in the hand [rad]: for objects symmetric about their z
        axis (wheels, nuts, columns, cylinders) the angle of that axis, else the rotation."""
        kind = self.object_kinds.get(obj)
        if kind in ("wheel", "nut", "column", "cylinder", "sphere"):
            return axis_angle_between(r0[:, 2], r1[:, 2]) if kind != "sphere" else 0.0
        return rotation_angle(r0.T @ r1)

    def grip_command(self, plan: PlanResult, mv: MovementSpec) -> np.ndarray:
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
        ok = (res.plan_success and not res.collisions and not res.message
              and res.grasp_success is not False and not _misplaced(res))
        res.success = bool(ok)
        if not ok and not res.message:  # say why (the collisions are listed as they are)
            res.message = "; ".join(failure_reasons(res))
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
        if mv.name in self.spots:
            pos, rot = self.spots[mv.name]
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
        movements = self.scenario.movements
        k = 0
        while k < len(movements):
            mv = movements[k]
            self.index = k
            pair = k + 1 < len(movements) and movements[k + 1].with_ == mv.name
            group = movements[k:k + 2] if pair else (mv,)
            if failed is not None and not keep_going:
                out = [self.skipped(m, f"skipped: '{failed}' failed") for m in group]
            elif pair:
                LOG.info("movements %s and %s at once", mv.name, movements[k + 1].name)
                out = run_pair(self, mv, movements[k + 1])
            else:
                LOG.info("movement %s (%s, %s arm)", mv.name, mv.type, mv.arm)
                r = self.run_movement(mv)
                out = [*self.take_inserted(), r, *self.take_following()]
            if failed is None:  # the first that failed (else one that a failure stopped)
                failed = next((r.name for r in out if not r.success and not r.skipped),
                              next((r.name for r in out if r.skipped), None))
            results += out
            if progress is not None:  # once per scenario movement
                for r in out:
                    if r.name in {m.name for m in group}:
                        progress(r)
            k += len(group)
        self.index = None
        if any(m.with_ is not None or m.type == "handover" for m in movements):
            self.panels = [(t, letter, f"{label}\n{_arms_at(results, t)}")
                           for t, letter, label in self.panels]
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
            exec_wall_s=self.exec_wall,
            sim_wall_s=self.sim_wall,
            loop_wall_s=self.loop_wall,
            sim_time_s=float(self.data.time),
            settle_s=self.settle_s,
        )


def _arms_at(results: list[MovementResult], t: float) -> str:
    """What each arm does at time ``t`` (a panel's caption when both arms work):
    ``"right: <movement>, left: <movement>"`` (``-``: it stands still)."""
    doing = {}
    for r in results:
        if not r.skipped and r.t_start <= t <= r.t_end:
            arms = names.SIDES if r.type == "handover" else (r.arm,)
            for side in arms:
                doing.setdefault(side, r.name)
    return ", ".join(f"{side}: {doing.get(side, '-')}" for side in names.SIDES)
