"""Reach: the hand to a pose in space (a point the palm centre goes to, optionally the palm's
orientation), Pa + Pb, then a settle. Without an orientation the palm faces the way from
the shoulder to the point, level (a pointing or reaching-out posture); a hand that holds an
object keeps it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from aros_sim import names
from aros_sim.movements.request import execute  # the same two steps: move, settle
from aros_sim.movements.steps import Planned, Step, accept, arm_scene
from aros_sim.objects import euler_deg_to_quat
from planners.targets import PalmTarget

__all__ = ["execute", "plan", "target"]


def target(ex, mv) -> PalmTarget:
    """The palm target of a reach: at ``mv.pos``; its palm axes from ``mv.euler_deg`` (the
    palm's z axis, the way it faces, and its x axis), or facing level from the shoulder."""
    pos = np.asarray(mv.pos, dtype=float)
    if mv.euler_deg is not None:
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, euler_deg_to_quat(mv.euler_deg))
        rot = rot.reshape(3, 3)
        return PalmTarget(pos, rot[:, 2], rot[:, 0])
    shoulder = ex.data.site_xpos[ex.model.site(names.arm_sites(mv.arm)[0]).id]
    way = pos - shoulder
    way[2] = 0.0
    if np.linalg.norm(way) < 1e-6:
        way = np.array([-1.0, 0.0, 0.0])
    return PalmTarget(pos, way)


def plan(ex, mv, res, chosen=None) -> Planned | None:
    side = mv.arm
    q0, hand0, exclude, obstacles, data = arm_scene(ex, side)
    result = ex.planner.reach(side, data, q0, hand0, target(ex, mv), obstacles,
                              T=mv.duration_s)
    if not accept(ex, side, res, result, exclude):
        return None
    steps = [Step(p.name, p, keep_hand=side in ex.held) for p in result.phases]
    steps.append(Step("settle", seconds=ex.scenario.settings.settle_s))
    return Planned(mv, side, None, result, steps)
