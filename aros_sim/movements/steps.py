"""What a movement module plans: every step it will run, in order, before anything moves.

A :class:`Step` is either a planned arm phase (tracked at the physics rate) or a hold (the arm
still, the hand servos moving to a command). A :class:`Planned` movement holds all of them,
verified; :func:`run` runs a list of steps. A module that must change a step after the state
changed (the object sits differently in the hand than planned) plans and verifies the new one
through the same planner calls and marks it ``replanned``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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


def add_cost(res, plan: PlanResult) -> None:
    """Count a planner call's subproblems and CPU time into the movement's result."""
    res.subproblems += plan.subproblems
    res.plan_cpu_s += plan.cpu_s


def run(ex, side: str, steps: list[Step], v0=None, a0=None) -> list[float]:
    """Run ``steps`` on the ``side`` arm; ``v0``/``a0`` (measured) start the first phase.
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
