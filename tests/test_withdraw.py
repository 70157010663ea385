"""The way back from a placed object (aros_sim.movements.transport._withdraw): of the ways
tried in turn, the first that verifies is taken, and the ones that did not leave no failure
behind."""

from __future__ import annotations

import numpy as np
import pytest

from aros_sim.execute import Executor, MovementResult
from aros_sim.movements import transport
from aros_sim.planning import PlanResult
from aros_sim.scenario import parse_scenario

SCENE = {
    "objects": [{"name": "red_column", "kind": "column", "pos": [-0.855, 0.645, 0.950],
                 "euler_deg": [90, 0, 0]}],
    "movements": [{"type": "reach_to_grasp", "arm": "left", "object": "red_column"}],
}


def test_a_withdraw_that_verifies_after_one_that_did_not_leaves_no_failure() -> None:
    """The way back from a placed object: the palm backed along its axis fails its check
    (planted: the check refuses every 'withdraw' phase), the retract to the approach posture
    passes; the step is the retract and the movement carries no message of the way that
    failed (it used to, and the transport then failed although the retract ran)."""

    ex = Executor(parse_scenario(SCENE, "withdraw"))
    side, obj = "left", ex.model.body("red_column").id
    planner = ex.planner.arm(side)
    x = np.concatenate([ex.home[side], [0.0, 0.5]])
    checked = []

    def shift(*args, **kwargs):
        return PlanResult(success=True, phases=[planner.phase("withdraw", x, x, None, 1.0)])

    def verify(side_, data, phases, **kwargs):
        checked.append(phases[0].name)
        if phases[0].name == "withdraw":
            return False, -0.137, "verification: clearance -0.1370 m (left_palm - torso)"
        return True, 0.02, ""

    ex.planner.shift, ex.planner.verify_phases = shift, verify
    res = MovementResult(name="place", type="transport", arm=side, object="red_column",
                         t_start=0.0, t_end=0.0)
    step = transport._withdraw(ex, res, side, obj, ex.data, ex.hand_cmd[side], x)
    assert checked == ["withdraw", "withdraw", "retract"]
    assert step is not None and step.phase.name == "retract"
    assert res.message == ""
    assert res.min_clearance_m == pytest.approx(0.02)
