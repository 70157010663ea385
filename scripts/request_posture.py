"""Compute the request gesture's final posture (panel A) once, with the planner's Pa.

The request gesture is a Pb-only movement to a *given* final posture. This script is how
that posture was found: the open hand held out in front of the shoulder toward the partner,
solved as a Pa from the park posture (no obstacles near it). It prints the degrees that
``aros_sim/robot.py`` keeps in ``REQUEST_POSTURE_DEG``.

    python scripts/request_posture.py
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim.robot import arm_description
from planners.arm_model import ArmModel
from planners.final_posture import FinalPostureProblem
from planners.settings import PlannerSettings
from planners.targets import PalmTarget

PALM = {"right": (-0.40, 0.42, 1.10), "left": (-0.40, -0.42, 1.10)}
APPROACH = (-1.0, 0.0, 0.4)  # forward and a little up, toward the partner


def main() -> None:
    model = aros_model.load_scene()
    data = mujoco.MjData(model)
    aros_model.reset_home(model, data)
    settings = PlannerSettings()
    for side in ("right", "left"):
        desc = arm_description(model, side)
        arm = ArmModel(model, desc, settings.body)
        pa = FinalPostureProblem(model, arm, (), (), None, False, settings, "Pa")
        idx = aros_model.ArmIndex.build(model, side)
        q0 = data.qpos[idx.qpos].copy()
        hand = np.array([0.0, math.radians(20.0)])
        res = pa.solve(q0, PalmTarget(np.array(PALM[side]), np.array(APPROACH)), hand, [])
        print(side, res.stats.status, [round(math.degrees(v), 2) for v in res.x])


if __name__ == "__main__":
    main()
