"""ARoS's arm description (aros_sim.robot.arm_description): names, couplings read from the
model's equalities; ArmDescription's own checks."""

import mujoco
import numpy as np
import pytest
from test_planner_models import SCENE, aros_like_model

from aros_sim.robot import arm_description
from planners.description import ArmDescription
from planners.errors import InvalidInputError, UnknownNameError
from planners.hands import BarrettLikeHand, HandCoupling


def _models():
    out = [aros_like_model()]
    if SCENE.exists():
        out.append(mujoco.MjModel.from_xml_path(str(SCENE)))
    return out


@pytest.mark.parametrize("model", _models())
def test_arm_description_reads_coupling(model):
    arm = arm_description(model, "left")
    assert arm.arm_joints[0] == "left_j1" and arm.palm_site == "left_palm"
    assert len(arm.fingers) == 3
    a, b = arm.hand_map()
    q = a @ [0.3, 0.9] + b
    byname = dict(zip(arm.hand_joints, q, strict=True))
    # distal = proximal / 3 + phi3 (0.87 rad), spread joints equal (reference, issue 2).
    assert byname["left_f2_dist"] == pytest.approx(0.9 / 3 + 0.87, abs=1e-9)
    assert byname["left_f1_spread"] == byname["left_f2_spread"] == pytest.approx(0.3)
    assert np.count_nonzero(a[:, 1]) == 6


def test_unknown_prefix_lists_names():
    with pytest.raises(UnknownNameError, match="middle_j1"):
        arm_description(aros_like_model(), "middle")


def test_bad_coupling_variable():
    with pytest.raises(InvalidInputError, match="thumb"):
        ArmDescription("x", ("j",), "p", ("s", "p"),
                       BarrettLikeHand((), (HandCoupling("j", "thumb"),)))
