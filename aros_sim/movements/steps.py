"""What a movement module plans: every step it will run, in order, before anything moves.

A :class:`Step` is either a planned arm phase (tracked at the physics rate) or a hold (the arm
still, the hand servos moving to a command). A :class:`Planned` movement holds all of them,
verified; :func:`run` runs a list of steps. A module that must change a step after the state
changed (the object sits differently in the hand than planned) plans and verifies the new one
through the same planner calls and marks it ``replanned``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from aros_sim.planning import PlanResult
from aros_sim.scenario import MovementSpec
from planners.plan import Phase

# A planned step starts where the state is if the arm is within this of its first posture
# [rad]; farther off, the step is planned again from the state (and reported so).
START_TOLERANCE = np.radians(0.5)
# A planned hand command is the one to use if the state's differs by no more than this [rad].
HAND_TOLERANCE = np.radians(1.0)
FINGERS_S = 0.4  # fingers kept through a movement move to its final hand in this [s]


@dataclass
class Step:
    """One step of a movement: a planned ``phase`` of the arm, or (``phase`` None) a hold of
    ``seconds`` with the hand servos moving to ``hand_to`` (None: as they are)."""

    name: str
    phase: Phase | None = None
    seconds: float = 0.0
    hand_to: np.ndarray | None = None
    keep_hand: bool = False  # the fingers keep their commands through the phase
    handover: tuple | None = None  # the partner's pose to bring its object to, and its delay
    replanned: bool = False  # planned again at run time for the state then (and verified)
    # The partner's hand moves along this path (positions, quaternions per physics step)
    # while the robot holds still, and then takes the object ``takes`` (or lets go of the
    # object ``releases``), if any.
    partner: tuple[np.ndarray, np.ndarray] | None = None
    takes: int | None = None
    releases: int | None = None


@dataclass
class Planned:
    """A movement planned whole: its steps, the planner's result behind them and what the
    module needs to run and judge it."""

    mv: MovementSpec
    side: str
    obj: int | None
    plan: PlanResult
    steps: list[Step] = field(default_factory=list)
    support: set[int] = field(default_factory=set)  # geoms a picked-up object rests on
    approach: np.ndarray | None = None  # a transport's approach posture (arm + hand) [rad]
    opened: np.ndarray | None = None  # a transport's planned release command [rad]
    # Only the first steps (a lift) are planned: the rest is planned and verified once they
    # have run, for the state then (reported re-planned).
    deferred: bool = False


def add_cost(res, plan: PlanResult) -> None:
    """Count a planner call's subproblems and CPU time into the movement's result."""
    res.subproblems += plan.subproblems
    res.plan_cpu_s += plan.cpu_s


def run(ex, side: str, steps: list[Step], v0=None, a0=None, after: list[Step] = ()
        ) -> list[float]:
    """Run ``steps`` on the ``side`` arm; ``v0``/``a0`` (measured) start the first phase;
    ``after``: the movement's steps that will run after these (while the other arm moves too,
    a step planned again is checked against it together with everything that follows it).
    Returns the arm's tracking errors, one per physics step [rad]."""
    errs: list[float] = []
    for k, step in enumerate(steps):
        if step.partner is not None:
            errs += ex.partner_moves(side, step.name, step.partner)
            if step.takes is not None:
                ex.partner_takes(step.takes)
            if step.releases is not None:
                ex.partner_lets_go(step.releases)
        elif step.phase is None:
            errs += ex._hold(side, step.name, step.seconds, step.hand_to)
        else:
            first = k == 0
            if step.replanned and ex.lockstep.active():
                ex.lockstep.guard(side, [*steps[k:], *after])  # the other arm moves too
            errs += ex._track_phase(side, step.phase, v0 if first else None,
                                    a0 if first else None, keep_hand=step.keep_hand,
                                    handover=step.handover, replanned=step.replanned)
    return errs


def carried(ex, data: mujoco.MjData, side: str, obj: int | None, x: np.ndarray
            ) -> mujoco.MjData:
    """A copy of ``data`` with the ``side`` arm at the planner posture ``x`` (its hand as in
    ``data``: the fingers stay on a held object) and ``obj`` (if any) carried rigidly with
    the palm: the state a plan leaves behind."""
    m = ex.model
    arm = ex.arms[side]
    copy = ex.planner.moved(data, {})
    palm = arm.palm_site
    if obj is not None:
        r_palm = data.site_xmat[palm].reshape(3, 3)
        rel_pos = r_palm.T @ (data.xpos[obj] - data.site_xpos[palm])
        rel_rot = r_palm.T @ data.xmat[obj].reshape(3, 3)
    copy.qpos[arm.qpos] = x[:len(arm.qpos)]
    mujoco.mj_kinematics(m, copy)
    if obj is not None:
        r_palm = copy.site_xmat[palm].reshape(3, 3)
        pose = {obj: (copy.site_xpos[palm] + r_palm @ rel_pos, r_palm @ rel_rot)}
        copy = ex.planner.moved(copy, pose)
    return copy


def starts_here(ex, side: str, phase: Phase) -> bool:
    """The arm is at ``phase``'s first posture now (within :data:`START_TOLERANCE`)."""
    q = ex.data.qpos[ex.arms[side].qpos]
    return bool(np.abs(q - phase.theta0[:len(q)]).max() <= START_TOLERANCE)


def check_carried(ex, side: str, result: PlanResult, exclude: set[int]) -> None:
    """A movement planned without the object the hand still holds (a return home after a
    failed transport, run with ``--keep-going``): its phases verified again with the object
    carried in the hand, clear of everything (nothing is seated); ``result`` fails if not."""
    held = ex.held.get(side)
    if held is None or not result.success:
        return
    ok, clearance, msg = ex.planner.verify_phases(
        side, ex.planner.without(ex.data, exclude - {held}), result.phases, held=held,
        seats=False)
    if not ok:
        result.success = False
        result.message = f"with '{ex.model.body(held).name}' in the hand: {msg}"
    elif result.min_clearance_m is not None:
        result.min_clearance_m = min(result.min_clearance_m, clearance)


def fingers_apart(ex, side: str) -> bool:
    """The fingers' commands differ (a release opened each as far as it could): a plan's one
    mean finger is not the hand that runs."""
    return bool(np.ptp(ex.hand_cmd[side][1:]) > HAND_TOLERANCE)


def frozen_hand(ex, phase: Phase, data=None) -> Phase:
    """``phase`` with its hand joints held where they are in ``data`` (default: now), as a
    run that keeps the fingers' commands has them: what its verification must check."""
    data = ex.data if data is None else data
    adr = [ex.model.joint(j).qposadr[0] for j in phase.joints]
    n_hand = phase.hand_a.shape[0]
    now = data.qpos[adr[len(adr) - n_hand:]].copy()
    return replace(phase, hand_a=np.zeros_like(phase.hand_a), hand_b=now)


def keep_fingers(ex, side: str, result: PlanResult, data) -> list[Step] | None:
    """The phases of ``result`` run with the fingers kept where they are, verified so in
    ``data``, then the fingers moved to the plan's final hand once the arm is there; None
    (``result.message`` says why) if the verification fails."""
    frozen = [frozen_hand(ex, p) for p in result.phases]
    ok, clearance, msg = ex.planner.verify_phases(side, data, frozen)
    if not ok:
        result.message = f"with the fingers as released: {msg}"
        return None
    if result.min_clearance_m is not None:
        result.min_clearance_m = min(result.min_clearance_m, clearance)
    last = result.phases[-1]
    cols = ex._hand_columns(last)
    hand_to = last.sample(np.array([last.T])).q[0, cols]
    return [*(Step(p.name, p, keep_hand=True) for p in result.phases),
            Step("fingers", seconds=FINGERS_S, hand_to=hand_to)]


def even_fingers(ex, side: str) -> Step | None:
    """A hold that brings the fingers, each where a release left it, to their mean (the
    planner's one finger) where the arm is, if their swing is clear; else None."""
    target = ex.hand_cmd[side].copy()
    target[1:] = np.mean(target[1:])
    if not ex.finger_swing_clear(side, target):
        return None
    return Step("fingers", seconds=FINGERS_S, hand_to=target)


def run_movement_steps(ex, side: str, steps: list[Step], res) -> tuple[list[float], list[float]]:
    """Run all ``steps`` in order, the first arm phase from the measured rates; returns the
    tracking errors up to the end of the last arm phase (the motion, whose end is
    ``res.t_motion_end``) and after it (the settling) [rad]."""
    last = max((k for k, s in enumerate(steps) if s.phase is not None), default=-1)
    first = next((k for k, s in enumerate(steps) if s.phase is not None), len(steps))
    errs = run(ex, side, steps[:first])
    _, v0, a0 = ex.measured_state(side)
    errs += run(ex, side, steps[first:last + 1], v0, a0)
    res.t_motion_end = ex.data.time
    return errs, run(ex, side, steps[last + 1:])


def arm_scene(ex, side: str) -> tuple:
    """What a movement of the ``side`` arm from where it is plans with: its posture [rad],
    hand (spread, finger), the bodies it leaves out (what it holds, what it just let go),
    the obstacles, and the scene to verify in (without those bodies)."""
    q0, _, _ = ex.measured_state(side)
    exclude = ex._exclude(side, ex.held.get(side))
    return (q0, ex.hand_state(side), exclude, ex.planner.obstacles(ex.data, side, exclude),
            ex.planner.without(ex.data, exclude))


def accept(ex, side: str, res, result: PlanResult, exclude: set[int]) -> bool:
    """Count a plan of the arm from where it is into ``res``, checked again with the object
    the hand still holds (:func:`check_carried`); whether it stands (else ``res.message``
    says why)."""
    add_cost(res, result)
    check_carried(ex, side, result, exclude)
    res.plan_success = result.success
    res.min_clearance_m = result.min_clearance_m
    if not result.success:
        res.message = result.message or "planning failed"
    return result.success
