"""Both arms at once: two movements planned together, checked together, run in one simulation.

A scenario movement with ``with = "<name>"`` starts together with the movement just before
it, of the other arm (see :mod:`aros_sim.scenario`). :func:`run_pair` plans the pair whole
before anything moves:

1. The first movement is planned as usual (the other arm where it stands, an obstacle).
2. The second is planned in the world the first leaves behind: the first arm at its final
   posture, the object it handles where it leaves it (in its hand, or placed). The first
   arm's final posture is then an obstacle of the second's Pa and Pb, like the torso.
3. The two-arm check: both movements sampled at the same times (each arm's :class:`Timeline`
   along its planned steps, with the object it handles), every pair of their collision geoms
   measured by MuJoCo (:func:`planners.verification.clearance_between`). Clear by
   :data:`PAIR_MARGIN`: both start together. Not clear: the second starts later, by the first
   delay (in steps of :data:`DELAY_STEP_S`) that clears; if none does before the first ends,
   or the second could not be planned in that world (step 2), the second runs after the
   first, planned from the state then. The delay and its reason go to ``result.json``.
4. :class:`LockStep` runs both movements' execute steps, each in its own thread that only
   runs while the other waits: whenever both have handed in their next stretch of physics
   steps (a phase, a hold), one loop runs the shorter stretch with both arms' references, and
   hands each its tracking errors once its stretch is done. The simulation is one; the
   contact monitor judges each contact for the movement of the arm it touches.

A request may be one of the two (the partner serves one arm while the other moves): the
partner's hand and the piece it carries are then movers of the two-arm check too, along
their planned path. Two requests never pair, and a request waits for the grasp of a piece
the partner still holds (it lets go only once that grip has closed). A phase planned again
at run time inside a pair (an insertion re-aimed at its approach, a withdraw) is checked
against the other arm's planned motion from then on (:meth:`LockStep.guard`); the arm
waits for the other movement to end if they would meet. No regrasp and no added hand-over
inside a pair (they need the arms).

With ``settings.coordination = false`` (a fault) the second movement is planned as if alone
(the first arm where it stands) and the two-arm check still runs: it reports the collision
and neither movement runs.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from aros_sim import names
from aros_sim.movements.steps import Step
from aros_sim.planning import VERIFY_MARGIN, body_geoms, handover_path, held_spheres
from aros_sim.scenario import MovementSpec
from planners.moving import MovingSpheres
from planners.trajectory import minjerk
from planners.verification import clearance_between

LOG = logging.getLogger(__name__)

PAIR_MARGIN = VERIFY_MARGIN + 0.007  # the two arms' clearance the two-arm check asks [m]
PAIR_DT = 0.02  # the two-arm check's sample interval [s]
DELAY_STEP_S = 0.5  # a second movement's start is put off in steps of this [s]
GRAB_STEPS = ("close",)  # after these steps the hand carries the object it reached for
RELEASE_STEPS = ("release",)  # from these on the hand carries it no longer


@dataclass
class _Span:
    """One step of a timeline: from ``t0`` to ``t1`` [s] (movement time), the ``phase`` it
    tracks or (None) a hold whose hand servo joints go from ``hand0`` to ``hand1``."""

    t0: float
    t1: float
    phase: object | None
    adr: np.ndarray  # qpos addresses the span drives
    hand0: np.ndarray | None = None
    hand1: np.ndarray | None = None
    frozen: int = 0  # a phase run with the fingers kept: its last ``frozen`` joints stay


def _compose(p1, q1, p2, q2) -> tuple[np.ndarray, np.ndarray]:
    """The pose (p1, q1) * (p2, q2)."""
    p, q = np.zeros(3), np.zeros(4)
    mujoco.mju_rotVecQuat(p, np.asarray(p2, float), np.asarray(q1, float))
    mujoco.mju_mulQuat(q, np.asarray(q1, float), np.asarray(q2, float))
    return p + p1, q


def _inverse(p1, q1) -> tuple[np.ndarray, np.ndarray]:
    inv, p = np.zeros(4), np.zeros(3)
    mujoco.mju_negQuat(inv, np.asarray(q1, float))
    mujoco.mju_rotVecQuat(p, -np.asarray(p1, float), inv)
    return p, inv


class _PartnerTrack:
    """The partner's hand, and the object it holds, along a movement's steps (a request's
    fetch and hand-over; the partner stands still in any other movement): one sample per
    physics step where it moves."""

    def __init__(self, ex, steps, obj: int | None) -> None:
        m = ex.model
        self.mocap = int(m.body_mocapid[m.body(names.HUMAN_HAND).id])
        self.active = any(st.partner is not None or st.handover is not None for st in steps)
        if not self.active:
            return
        dt = m.opt.timestep
        hand = (ex.data.mocap_pos[self.mocap].copy(), ex.data.mocap_quat[self.mocap].copy())
        held = obj is not None and ex.human_holds == obj
        piece = None if obj is None else (ex.data.xpos[obj].copy(), ex.data.xquat[obj].copy())
        rel = _compose(*_inverse(*hand), *piece) if held else None
        times, hands, pieces, t = [0.0], [hand], [piece if held else None], 0.0
        for st in steps:
            if st.partner is not None:
                for pos, quat in zip(*st.partner, strict=True):
                    t += dt
                    hand = (pos, quat)
                    if held:
                        piece = _compose(*hand, *rel)
                    times.append(t)
                    hands.append(hand)
                    pieces.append(piece if held else None)
                if obj is not None and st.takes == obj:
                    held, rel = True, _compose(*_inverse(*hand), *piece)
                if obj is not None and st.releases == obj:
                    held = False
                continue
            n = max(1, int(round((st.phase.T if st.phase is not None else st.seconds) / dt)))
            if st.phase is not None and st.handover is not None and held:
                pose, rot, delay = st.handover
                rot0 = np.zeros(9)
                mujoco.mju_quat2Mat(rot0, piece[1])
                ps, qs = handover_path(piece[0], rot0.reshape(3, 3), pose, rot,
                                       (np.arange(n) + 1) / n, delay)
                back = _inverse(*rel)
                for pos, quat in zip(ps, qs, strict=True):
                    t += dt
                    piece = (pos, quat)
                    hand = _compose(*piece, *back)
                    times.append(t)
                    hands.append(hand)
                    pieces.append(piece)
            else:
                t += n * dt
                times.append(t)
                hands.append(hand)
                pieces.append(piece if held else None)
        self.times = np.array(times)
        self.hands, self.pieces = hands, pieces

    def at(self, t: float) -> tuple[tuple, tuple | None]:
        """The hand's pose and the held object's (None: the partner does not hold it)."""
        k = min(int(np.searchsorted(self.times, t)), len(self.times) - 1)
        return self.hands[k], self.pieces[k]


class Timeline:
    """Where one arm, its hand and the object its movement handles are at each moment of a
    planned movement (its steps run back to back from ``delay`` [s] on), for the two-arm
    check: arm and hand joints from the planned phases and holds, the object on its support
    until the hand closes on it, carried rigidly with the palm until a release, then where
    the release leaves it.

    Args:
        ex: The executor (model, arm indices, the state now).
        side: The arm.
        steps: The movement's planned steps (:class:`aros_sim.movements.steps.Step`).
        obj: The object the movement handles (grasps, carries or holds), or None.
        delay: The movement starts this late [s].
    """

    def __init__(self, ex, side: str, steps, obj: int | None, delay: float = 0.0) -> None:
        m, d = ex.model, ex.data
        self.model, self.side, self.obj, self.delay = m, side, obj, delay
        arm = ex.arms[side]
        self.palm = arm.palm_site
        self._scratch = mujoco.MjData(m)
        self._scratch.qpos[:] = d.qpos
        self._scratch.mocap_pos[:] = d.mocap_pos
        self._scratch.mocap_quat[:] = d.mocap_quat
        self._fingers = ex._fingers[side]  # (proximal adr, distal adr, ratio, geoms)
        servo = np.asarray(arm.servo_qpos)
        lo, hi = m.jnt_range[ex.model.actuator_trnid[arm.hand_act, 0]].T
        now = d.qpos.copy()
        self.spans: list[_Span] = []
        t = 0.0
        # when the hand has the object: from the start, once a grasp closes, or never
        grab_end = 0.0 if obj is not None and ex.held.get(side) == obj else np.inf
        release_at = np.inf
        self.partner = _PartnerTrack(ex, steps, obj)
        for step in steps:
            if step.partner is not None:  # the arm holds still while the partner moves
                n = len(step.partner[0])
                span = _Span(t, t + n * ex.model.opt.timestep, None, servo, now[servo].copy(),
                             now[servo].copy())
                t = span.t1
            elif step.phase is not None:
                ph = step.phase
                adr = np.array([m.joint(j).qposadr[0] for j in ph.joints])
                n_hand = ph.hand_a.shape[0]
                span = _Span(t, t + ph.T, ph, adr, frozen=n_hand if step.keep_hand else 0)
                if span.frozen:
                    span.hand0 = now[adr[len(adr) - n_hand:]].copy()
                t += ph.T
                end = ph.sample(np.array([ph.T])).q[0]
                now[adr[:len(adr) - span.frozen]] = end[:len(adr) - span.frozen]
            else:
                hand0 = now[servo].copy()
                hand1 = hand0 if step.hand_to is None else np.clip(step.hand_to, lo, hi)
                span = _Span(t, t + step.seconds, None, servo, hand0, hand1)
                t += step.seconds
                now[servo] = hand1
            if step.name in GRAB_STEPS and grab_end == np.inf:
                grab_end = t
            if step.name in RELEASE_STEPS and release_at == np.inf:
                release_at = span.t0
            self.spans.append(span)
        self.duration = t
        self._ended: dict[int, np.ndarray] = {}  # the joints of phase spans that have ended
        self._qpos0 = d.qpos.copy()
        # The object: where it is (until a grasp closes) / carried / where a release left it.
        self._obj_adr = None
        self._grab, self._release = grab_end, release_at
        if obj is not None:
            self._obj_adr = m.jnt_qposadr[m.body_jntadr[obj]]
            self._obj0 = d.qpos[self._obj_adr:self._obj_adr + 7].copy()
            self._rel = None if grab_end == np.inf else self._relative(grab_end)
            self._placed = None if release_at == np.inf or self._rel is None else \
                self._carried(release_at)

    # -------------------------------------------------------------------- sampling

    def write(self, qpos: np.ndarray, t: float) -> None:
        """Set this arm's arm and hand joints in ``qpos`` to where they are at time ``t`` [s]
        (time of the pair: the movement started ``delay`` earlier)."""
        t = min(max(t - self.delay, 0.0), self.duration)
        if not self.spans:
            return
        k = next((i for i, s in enumerate(self.spans) if t <= s.t1), len(self.spans) - 1)
        for i, s in enumerate(self.spans[:k + 1]):  # earlier spans set what later ones do
            if s.phase is not None and t >= s.t1:  # not drive; a phase that has ended, as
                if i not in self._ended:  # it ended (sampled once)
                    self._ended[i] = self._phase_values(s, s.t1 - s.t0)
                qpos[s.adr] = self._ended[i]
            else:
                self._write_span(qpos, s, min(t, s.t1) - s.t0)

    def _phase_values(self, s: _Span, tau: float) -> np.ndarray:
        """The values phase span ``s`` gives its joints (``s.adr``) ``tau`` [s] into it."""
        q = s.phase.sample(np.array([max(tau, 0.0)])).q[0]
        n = len(s.adr) - s.frozen
        return np.concatenate([q[:n], s.hand0]) if s.frozen else q[:n]

    def _write_span(self, qpos: np.ndarray, s: _Span, tau: float) -> None:
        if s.phase is None:
            u = 1.0 if s.t1 <= s.t0 else float(minjerk(np.array([tau / (s.t1 - s.t0)]))[0])
            qpos[s.adr] = s.hand0 + (s.hand1 - s.hand0) * u
            for prox, dist, ratio, _ in self._fingers:
                qpos[dist] = ratio * qpos[prox]
            return
        qpos[s.adr] = self._phase_values(s, tau)

    def place(self, data: mujoco.MjData, t: float) -> None:
        """Set the object's pose in ``data`` for time ``t`` (``data``'s kinematics current
        for this arm at ``t``)."""
        if self._obj_adr is None:
            return
        t = min(max(t - self.delay, 0.0), self.duration)
        a = self._obj_adr
        if self.partner.active:
            piece = self.partner.at(t)[1]
            if piece is not None:  # in the partner's hand
                data.qpos[a:a + 3], data.qpos[a + 3:a + 7] = piece
                return
        if self._rel is None or t < self._grab:
            data.qpos[a:a + 7] = self._obj0
        elif t >= self._release and self._placed is not None:
            data.qpos[a:a + 7] = self._placed
        else:
            data.qpos[a:a + 7] = self._pose_from_palm(data)

    def write_partner(self, data: mujoco.MjData, t: float) -> None:
        """Set the partner's hand (mocap) in ``data`` for time ``t``, if it moves."""
        if self.partner.active:
            t = min(max(t - self.delay, 0.0), self.duration)
            data.mocap_pos[self.partner.mocap], data.mocap_quat[self.partner.mocap] = \
                self.partner.at(t)[0]

    def _relative(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The object's pose in the palm frame at ``t``, the object where it is now."""
        d = self._scratch
        d.qpos[:] = self._qpos0
        self.write(d.qpos, t + self.delay)
        mujoco.mj_kinematics(self.model, d)
        r = d.site_xmat[self.palm].reshape(3, 3)
        q = self._obj0[3:]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, q)
        return r.T @ (self._obj0[:3] - d.site_xpos[self.palm]), r.T @ rot.reshape(3, 3)

    def _carried(self, t: float) -> np.ndarray:
        d = self._scratch
        d.qpos[:] = self._qpos0
        self.write(d.qpos, t + self.delay)
        mujoco.mj_kinematics(self.model, d)
        return self._pose_from_palm(d)

    def _pose_from_palm(self, data: mujoco.MjData) -> np.ndarray:
        r = data.site_xmat[self.palm].reshape(3, 3)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (r @ self._rel[1]).ravel())
        return np.concatenate([data.site_xpos[self.palm] + r @ self._rel[0], quat])


def pose_pair(model: mujoco.MjModel, qpos0: np.ndarray, timelines: list[Timeline]
              ) -> Callable[[mujoco.MjData, float], None]:
    """``pose(data, t)``: the state at time ``t`` of the pair, everything else as in
    ``qpos0``."""

    def pose(data: mujoco.MjData, t: float) -> None:
        data.qpos[:] = qpos0
        for tl in timelines:
            tl.write(data.qpos, t)
            tl.write_partner(data, t)
        mujoco.mj_kinematics(model, data)
        for tl in timelines:
            tl.place(data, t)

    return pose


def movers(ex, side: str, obj: int | None, partner: bool = False) -> list[int]:
    """The collision geoms of an arm (its links and hand), the object it handles and (a
    request's) the partner's hand."""
    m = ex.model
    bodies = set(ex.planner.arm(side).verifier.arm_bodies)
    if partner:
        bodies |= {b for b in range(m.nbody) if m.body(b).name.startswith(names.HUMAN_HAND)}
    geoms = [g for b in bodies for g in body_geoms(m, b)]
    if obj is not None:
        geoms += body_geoms(m, obj)
    return [g for g in geoms if m.geom_contype[g] or m.geom_conaffinity[g]]


def pair_clearance(ex, first: Timeline, second: Timeline, start: float = 0.0,
                   end: float | None = None) -> tuple[float, tuple]:
    """The two-arm check: the smallest distance between the two arms (and what they
    handle) over the pair's time from ``start`` on (to ``end``, default: both have ended),
    and where (t [s], geom, geom)."""
    if end is None:
        end = max(first.duration + first.delay, second.duration + second.delay)
    times = np.arange(start, max(end, start) + PAIR_DT, PAIR_DT)
    data = mujoco.MjData(ex.model)
    data.mocap_pos[:] = ex.data.mocap_pos
    data.mocap_quat[:] = ex.data.mocap_quat
    pose = pose_pair(ex.model, ex.data.qpos.copy(), [first, second])
    return clearance_between(
        ex.model, data, movers(ex, first.side, first.obj, first.partner.active),
        movers(ex, second.side, second.obj, second.partner.active), pose, times, PAIR_MARGIN)


def world_after(ex, tl: Timeline) -> mujoco.MjData:
    """A copy of the state with ``tl``'s arm, hand and object where its movement leaves them
    (everything else where it is now)."""
    copy = ex.planner.moved(ex.data, {})
    pose_pair(ex.model, ex.data.qpos.copy(), [tl])(copy, tl.delay + tl.duration)
    tl.write_partner(copy, tl.delay + tl.duration)
    mujoco.mj_kinematics(ex.model, copy)
    return copy


def handled(ex, planned) -> int | None:
    """The object a planned movement grasps, carries or keeps in its hand (a request's: the
    one the partner brings)."""
    if planned.obj is not None:
        return planned.obj
    if planned.mv.type == "request":
        named = ex.handover_object(planned.mv)
        if named is not None:
            return ex.model.body(named[0].name).id
    return ex.held.get(planned.side)


# --------------------------------------------------------------------------- lock-step


@dataclass
class _Stretch:
    """Physics steps one arm handed in: its references and hand commands per step."""

    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    hand: np.ndarray | None
    partner: tuple | None
    q_start: np.ndarray
    done: int = 0
    first: int = -1  # the recording's row of its first step
    errs: list[float] | None = None


class _Lane:
    def __init__(self, side: str, job: Callable[[], object]) -> None:
        self.side, self.job = side, job
        self.go = threading.Event()
        self.stretch: _Stretch | None = None
        self.done = False
        self.result = None
        self.error: BaseException | None = None
        self.thread: threading.Thread | None = None


class LockStep:
    """Runs one job per arm (a movement's execute steps) in one simulation; see the module
    docstring. While it runs, the executor's :meth:`~aros_sim.execute.Executor._run_steps`
    in a lane's thread hands its steps in here (:meth:`submit`) instead of stepping. Only one
    thread runs at a time: the main thread steps while both lanes wait, a lane runs (its
    Python between stretches) while the main thread waits for it."""

    def __init__(self, ex) -> None:
        self.ex = ex
        self._back = threading.Event()
        self._lanes: dict[int, _Lane] = {}  # thread ident -> lane
        self._stopping = False
        self.halted: str | None = None  # why a lane stopped the pair (see halt)
        self.plans: dict[str, Timeline] = {}  # per arm: its planned movement (see guard)
        self.t0 = 0.0  # the simulation time the pair started [s]

    def active(self) -> bool:
        """Whether the calling thread is one of the lanes."""
        return threading.get_ident() in self._lanes

    def run(self, jobs: dict[str, Callable[[], object]]) -> dict[str, object]:
        """Run ``jobs`` (arm -> callable) to the end; their return values by arm."""
        lanes = [_Lane(side, job) for side, job in jobs.items()]
        self._stopping = False
        self.halted = None
        for lane in lanes:
            lane.thread = threading.Thread(target=self._lane_main, args=(lane,), daemon=True,
                                           name=f"arm-{lane.side}")
            lane.thread.start()
            self._lanes[lane.thread.ident] = lane
        try:
            while True:
                for lane in lanes:  # new, or its stretch has run: on to its next one
                    if not lane.done and (lane.stretch is None or lane.stretch.errs is not None):
                        self._resume(lane)
                live = [lane for lane in lanes if not lane.done]
                if not live:
                    break
                if self.halted is not None:  # one arm stopped: the other stops now too
                    for lane in live:
                        if lane.stretch is not None and lane.stretch.errs is None:
                            lane.stretch.errs = []
                    continue
                self._advance(live)
        finally:
            self._stopping = True
            for lane in lanes:  # a lane still waiting (the loop raised) stops there
                if not lane.done:
                    self._resume(lane)
            self._lanes.clear()
        for lane in lanes:
            if lane.error is not None and not isinstance(lane.error, _Stopped):
                raise lane.error
        return {lane.side: lane.result for lane in lanes}

    def halt(self, why: str) -> None:
        """A lane cannot go on (:class:`PairConflict`): the other lane stops where it is too,
        at once (its next hand-in raises :class:`PairHalted`), so that nothing moves into the
        arm that stopped."""
        self.halted = why

    def others_done(self) -> bool:
        """Whether every lane but the calling one has ended."""
        me = threading.get_ident()
        return all(lane.done for ident, lane in self._lanes.items() if ident != me)

    def guard(self, side: str, steps) -> None:
        """A phase planned again at run time in a lane (``steps[0]``, for the state then,
        verified against the scene as it stands), with the rest of its movement after it
        (``steps[1:]``), is checked against the other arm's planned motion from now on; if
        they would come closer than :data:`PAIR_MARGIN`, the arm holds still (if the other
        arm passes it clear meanwhile) until the other movement has ended and the phase is
        checked against the other arm at rest (:data:`VERIFY_MARGIN`): clear, it runs; else
        :class:`PairConflict` (the arm stays where it is, and the other one stops too)."""
        ex = self.ex
        other = next((tl for s, tl in self.plans.items() if s != side), None)
        if other is None:
            return
        now = ex.data.time - self.t0
        phase = steps[0].phase
        mine = Timeline(ex, side, steps, ex.held.get(side), now)
        clearance, where = pair_clearance(ex, mine, other, start=now)
        if clearance >= PAIR_MARGIN:
            return
        # Holding still is a motion like any other: the other arm (and what the partner
        # brings it) must pass the waiting one clear.
        remaining = max(WAIT_S, other.delay + other.duration - now)
        hold = Timeline(ex, side, [Step("wait", seconds=remaining)], ex.held.get(side), now)
        held_clear, held_where = pair_clearance(ex, hold, other, start=now)
        if held_clear < PAIR_MARGIN:
            raise PairConflict(
                f"{phase.name} (planned again) would pass the other arm at "
                f"{1000 * clearance:.1f} mm ({where[1]} - {where[2]}), and waiting for it, "
                f"at {1000 * held_clear:.1f} mm ({held_where[1]} - {held_where[2]})")
        LOG.info("%s arm: re-planned %s waits for the other arm (%.1f mm at %.2f s)", side,
                 phase.name, 1000 * clearance, where[0])
        while not self.others_done():
            ex._hold(side, "wait", WAIT_S)
        now = ex.data.time - self.t0
        mine = Timeline(ex, side, steps, ex.held.get(side), now)
        clearance, where = pair_clearance(ex, mine, other, start=now)
        if clearance < VERIFY_MARGIN:
            raise PairConflict(f"{phase.name} (planned again) would pass the other arm at "
                               f"{1000 * clearance:.1f} mm ({where[1]} - {where[2]})")

    def _lane_main(self, lane: _Lane) -> None:
        lane.go.wait()
        lane.go.clear()
        try:
            if self._stopping:
                raise _Stopped
            lane.result = lane.job()
        except BaseException as e:  # noqa: BLE001 - handed to the main thread, re-raised
            lane.error = e
        lane.done = True
        self._back.set()

    def _resume(self, lane: _Lane) -> None:
        """Let ``lane`` run until it hands in steps or ends."""
        self._back.clear()
        lane.go.set()
        self._back.wait()

    def submit(self, side: str, q: np.ndarray, qd, qdd, hand, partner) -> list[float]:
        """A lane's stretch of ``len(q)`` steps; returns its tracking errors once it ran."""
        lane = self._lanes[threading.get_ident()]
        ex = self.ex
        lane.stretch = _Stretch(q, qd, qdd, hand, partner,
                                ex.data.qpos[ex.arms[side].qpos].copy())
        self._back.set()
        lane.go.wait()
        lane.go.clear()
        if self._stopping:
            raise _Stopped
        errs = lane.stretch.errs
        lane.stretch = None
        if self.halted is not None:
            raise PairHalted(f"the other arm stopped: {self.halted}")
        return errs

    def _advance(self, live: list[_Lane]) -> None:
        """Run the shortest remaining stretch of the live lanes with both arms' references
        (an arm without one holds ``hold_ref``); hand each finished stretch its errors."""
        ex = self.ex
        t_loop = time.perf_counter()
        n = min(len(lane.stretch.q) - lane.stretch.done for lane in live)
        partners = [lane for lane in live if lane.stretch.partner is not None]
        if len(partners) > 1:
            raise RuntimeError("both arms' steps move the partner's hand at once")
        ref = np.tile(np.concatenate([ex.hold_ref[s] for s in names.SIDES]), (n, 1))
        vel, acc = np.zeros_like(ref), np.zeros_like(ref)
        controls = np.tile(ex._ctrl, (n, 1))
        for s in names.SIDES:
            controls[:, ex._hand_ctrl[s]] = ex.hand_cmd[s]
        partner = None
        for lane in live:
            st, k = lane.stretch, ex._slots[lane.side]
            rows = slice(st.done, st.done + n)
            ref[:, k] = st.q[rows]
            if st.qd is not None:
                vel[:, k] = st.qd[rows]
            if st.qdd is not None:
                acc[:, k] = st.qdd[rows]
            if st.hand is not None:
                controls[:, ex._hand_ctrl[lane.side]] = st.hand[rows]
            if st.partner is not None:
                partner = (st.partner[0], st.partner[1][rows], st.partner[2][rows])
            if st.first < 0:
                st.first = ex.recording.n
        controls[:, ex._arm_ctrl] = ex.servo.targets(ex.data, ref, vel, acc)
        ex._loop(controls, partner)
        for lane in live:
            st = lane.stretch
            st.done += n
            if st.done == len(st.q):
                arm_q = ex.arms[lane.side].qpos
                rows = ex.recording.qpos[st.first:st.first + len(st.q) - 1][:, arm_q]
                errs = np.abs(st.q - np.vstack([st.q_start, rows])).max(axis=1)
                ex.recording.set_err(st.first, errs)
                st.errs = errs.tolist()
        ex.loop_wall += time.perf_counter() - t_loop  # as the executor's own loop counts it


WAIT_S = 0.1  # a lane waiting for the other holds still in steps of this [s]


class PairConflict(Exception):
    """A phase planned again inside a pair cannot run clear of the other arm."""


class PairHalted(PairConflict):
    """The other lane of the pair stopped (a :class:`PairConflict` of its own)."""


class _Stopped(Exception):
    """A lane stopped because the pair's loop ended early (another error is the cause)."""


# --------------------------------------------------------------------------- the pair


def run_pair(ex, first: MovementSpec, second: MovementSpec) -> list:
    """Plan ``first`` and ``second`` (its ``with``) together, check them together and run
    them at once (see the module docstring). Returns their results (and those of movements a
    plan added, a regrasp of the first), in the order they started."""
    results = []
    ex.alone = False  # no regrasp or hand-over added inside a pair (they need the arms)
    try:
        mv_a, res_a, mod_a, plan_a = ex.plan_movement(first)
    finally:
        ex.alone = True
    results += ex.take_inserted()
    if plan_a is None:
        res_b = ex.skipped(second, f"skipped: '{first.name}', which it moves with, failed")
        return [*results, ex.finish(res_a, []), res_b]
    tl_a = Timeline(ex, mv_a.arm, plan_a.steps, handled(ex, plan_a))
    why = _why_apart(ex, plan_a) or _partner_busy(ex, first, second)
    plan_b = res_b = None
    delay = None
    clearance, where = None, None
    spent = 0.0  # the second's planning CPU in this world, every start tried [s]
    coordination = ex.scenario.settings.coordination
    if why is None:
        # Coordinated: the second is planned in the world the first leaves, with the first's
        # motion as moving spheres from the second's start on; started later only if the
        # two-arm check asks it (and planned again for that start). Apart: as if alone.
        world = world_after(ex, tl_a) if coordination else ex.data
        delays = np.arange(0.0, tl_a.duration, DELAY_STEP_S) if coordination else [0.0]
        for d in delays:
            moving = {mv_b_arm(ex, first, second): (moving_of(ex, tl_a, float(d)),)} \
                if coordination else {}
            mv_b, res_b, mod_b, plan_b = _plan_second(ex, second, world, moving)
            spent += res_b.plan_cpu_s
            res_b.plan_cpu_s = spent
            if plan_b is None:
                continue
            if plan_b.deferred:
                why = f"'{second.name}' is planned only up to its lift (the rest once lifted)"
                break
            tl_b = Timeline(ex, mv_b.arm, plan_b.steps, handled(ex, plan_b), float(d))
            clearance, where = pair_clearance(ex, tl_a, tl_b)
            if clearance >= PAIR_MARGIN:
                delay = float(d)
                break
        if plan_b is None and why is None:
            world = f"the world '{first.name}' leaves" if coordination \
                else "the world as it is (coordination off)"
            why = f"'{second.name}' has no plan in {world}: {res_b.message or 'planning failed'}"
    if why is None:
        if delay is None and not coordination:
            res_b.plan_success = False
            res_b.message = (f"two-arm check: clearance {clearance:.4f} m at t = "
                             f"{where[0]:.2f} s between {where[1]} and {where[2]} (planned "
                             f"apart: settings.coordination = false)")
            res_b.pair_clearance_m = clearance
            res_a.message = f"not run: '{second.name}', which moves with it, failed its " \
                            f"two-arm check"
            res_a.skipped = True
            return [*results, ex.finish(res_a, []), ex.finish(res_b, [])]
        if delay is None:
            why = f"no start of '{second.name}' before '{first.name}' ends keeps the arms " \
                  f"{PAIR_MARGIN * 1000:.0f} mm apart (closest {clearance * 1000:.1f} mm " \
                  f"at t = {where[0]:.2f} s, {where[1]} - {where[2]})"
    if why is not None:
        LOG.info("%s runs after %s: %s", second.name, first.name, why)
        results.append(ex.run_planned(mod_a, plan_a, res_a))
        res_b = _after(ex, second, first, why)
        res_b.plan_cpu_s += spent  # its plans for the pair count too
        return [*results, *ex.take_inserted(), res_b]
    res_b.with_movement = first.name
    res_b.delay_s = delay
    res_b.pair_clearance_m = clearance
    res_a.pair_clearance_m = clearance
    LOG.info("%s starts with %s, %.2f s later (two-arm clearance %.1f mm)", second.name,
             first.name, delay, clearance * 1000)
    ex.monitor.pair({ex.hand_index(mv_a.arm): mv_a.name, ex.hand_index(mv_b.arm): mv_b.name})
    ex.lockstep.plans = {mv_a.arm: tl_a, mv_b.arm: tl_b}
    ex.lockstep.t0 = ex.data.time
    try:
        done = ex.lockstep.run({
            mv_a.arm: lambda: ex.execute_lane(mod_a, plan_a, res_a, 0.0),
            mv_b.arm: lambda: ex.execute_lane(mod_b, plan_b, res_b, delay)})
    finally:
        ex.monitor.unpair()
        ex.lockstep.plans = {}
    for res in (done[mv_a.arm], done[mv_b.arm]):
        # an arm whose movement ended first (or stopped) still counts the contacts its arm
        # and what it holds have while the other one moves on
        late = [c.to_dict() for c in ex.monitor.for_movement(res.name)]
        if len(late) > len(res.collisions):
            res.collisions = late
            res.success = False
    return [*results, done[mv_a.arm], done[mv_b.arm]]


def mv_b_arm(ex, first: MovementSpec, second: MovementSpec) -> str:
    """The arm of the second movement of a pair (the scenario gives it, or the other)."""
    return second.arm if second.arm in names.SIDES else \
        names.SIDES[1 - names.SIDES.index(first.arm)]


def _plan_second(ex, second: MovementSpec, world, moving: dict):
    """Plan the pair's second movement in ``world``, around ``moving`` (arm -> moving
    spheres); no regrasp (it would move the arm now)."""
    ex.alone = False
    ex.index += 1
    ex.planner.moving = moving
    try:
        with ex.state_as(world):
            return ex.plan_movement(second)
    finally:
        ex.planner.moving = {}
        ex.alone = True
        ex.index -= 1


MOVING_DT = 0.05  # the first arm's spheres are handed to the second's planner this often [s]


def moving_of(ex, tl: Timeline, delay: float) -> MovingSpheres:
    """The first movement of a pair as moving spheres for the second's planner: its arm's
    body-model spheres (links, fingers) and those of the object it handles (on its support,
    carried, or where it is put), at times measured from the second's start, which is
    ``delay`` [s] after the first's."""
    m = ex.model
    planner = ex.planner.arm(tl.side)
    times = np.arange(0.0, tl.duration + tl.delay + MOVING_DT, MOVING_DT)
    data = mujoco.MjData(m)
    data.mocap_pos[:] = ex.data.mocap_pos
    data.mocap_quat[:] = ex.data.mocap_quat
    pose = pose_pair(m, ex.data.qpos.copy(), [tl])
    obj_spheres = None
    if tl.obj is not None:
        obj_spheres = held_spheres(m, tl.obj, ex.object_kinds.get(tl.obj, "box"))
    centres, radii = [], None
    for t in times:
        pose(data, t)
        mujoco.mj_kinematics(m, data)
        c, r = planner.spheres(planner.variables_from_qpos(data.qpos))
        if obj_spheres is not None:
            rot = data.xmat[tl.obj].reshape(3, 3)
            c = np.vstack([c, data.xpos[tl.obj] + obj_spheres[:, :3] @ rot.T])
            r = np.concatenate([r, obj_spheres[:, 3]])
        centres.append(c)
        radii = r
    keep = times - delay >= -MOVING_DT  # from the second's start on (its t = 0)
    first = max(int(np.argmax(keep)) - 1, 0) if keep.any() else len(times) - 1
    t_rel = times[first:] - delay
    return MovingSpheres(f"{tl.side} arm", t_rel, np.array(centres[first:]), radii,
                         tuple(movers(ex, tl.side, tl.obj)))


def _partner_busy(ex, first: MovementSpec, second: MovementSpec) -> str | None:
    """Why a request cannot run with the other movement, or None: the partner serves one
    arm at a time, and holds a piece it hands over until the grasp of it has closed."""
    request = next((m for m in (first, second) if m.type == "request"), None)
    if request is None:
        return None
    other = second if request is first else first
    held = ex.human_holds
    if held is not None and other.type == "reach_to_grasp" \
            and ex.model.body(other.object).id == held:
        return (f"the partner holds '{other.object}' until '{other.name}' has closed on it, "
                f"and only then serves '{request.name}'")
    if held is not None and request is second:
        return f"the partner still holds '{ex.model.body(held).name}'"
    return None


def _why_apart(ex, planned) -> str | None:
    """Why the first movement's plan cannot have a second one moving with it, or None."""
    if planned.deferred:
        return f"'{planned.mv.name}' is planned only up to its lift (the rest once lifted)"
    return None


def _after(ex, second: MovementSpec, first: MovementSpec, why: str):
    """``second`` run after ``first``, planned from the state then; the reason kept."""
    res = ex.run_movement(second)
    res.with_movement = first.name
    res.delay_s = None
    res.apart = why
    return res
