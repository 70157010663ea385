"""A wheel or nut stood up on its rim rests where the regrasp predicts: let go turned between
two flats (as the hand's free turn sets it down), it tips about its lowest corner onto the
nearest flat (:func:`aros_sim.regrasp.rest_on_rim`), in MuJoCo too."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from aros_sim import model as aros_model
from aros_sim import names
from aros_sim.movements.choice import STAND_RADIUS, STAND_SIDES, stand_rest, stand_rests
from aros_sim.objects import NUT_CIRCUMRADIUS, NUT_THICKNESS, WHEEL_RADIUS, WHEEL_THICKNESS
from aros_sim.planning import UP
from aros_sim.regrasp import rest_on_rim, stand_spots
from aros_sim.scenario import default_scenario
from aros_sim.world import compile_world

APOTHEM = {"nut": NUT_CIRCUMRADIUS * math.cos(math.pi / 6), "wheel": WHEEL_RADIUS}
THICKNESS = {"nut": NUT_THICKNESS, "wheel": WHEEL_THICKNESS}


def _turned(rot: np.ndarray, deg: float) -> np.ndarray:
    """``rot`` turned by ``deg`` about its own z axis."""
    quat, out = np.zeros(4), np.zeros(9)
    mujoco.mju_axisAngle2Quat(quat, rot[:, 2], math.radians(deg))
    mujoco.mju_quat2Mat(out, quat)
    return out.reshape(3, 3) @ rot


def _standing(axis_deg: float, turn_deg: float) -> np.ndarray:
    """A frame with z level (``axis_deg`` from world x) and x ``turn_deg`` from straight
    down."""
    a = math.radians(axis_deg)
    axis = np.array([math.cos(a), math.sin(a), 0.0])
    return _turned(np.column_stack([-UP, np.cross(axis, -UP), axis]), turn_deg)


@pytest.mark.parametrize("kind", ["nut", "wheel"])
@pytest.mark.parametrize("turn", [0.0, 5.0, 14.0, 29.0, 31.0, 47.0])
def test_rest_on_rim_tips_about_the_lowest_corner_onto_the_nearest_flat(kind, turn) -> None:
    sides, corner = STAND_SIDES[kind], STAND_RADIUS[kind]
    step = 360.0 / sides
    rot = _standing(30.0, turn)
    centre = np.array([0.1, -0.2, 0.9 + corner + 0.004])
    pos, out = rest_on_rim(centre, rot, corner, sides, 0.9)
    np.testing.assert_allclose(out[:, 2], rot[:, 2], atol=1e-12)  # the axis stays level
    assert pos @ UP == pytest.approx(0.9 + APOTHEM[kind], abs=1e-9)  # on a flat
    # a flat's normal straight down: x is, after turning by the nearest whole flat
    back = (turn + 0.5 * step) % step - 0.5 * step  # the turn from the nearest flat
    np.testing.assert_allclose(_turned(out, back), rot, atol=1e-9)
    # it rolled about its lowest corner: that corner is where it was when it touched
    low = min(range(sides), key=lambda k: float(rot @ _corner(k, step, corner) @ UP))
    touched = centre - (float((centre + rot @ _corner(low, step, corner)) @ UP) - 0.9) * UP
    np.testing.assert_allclose(pos + out @ _corner(low, step, corner),
                               touched + rot @ _corner(low, step, corner), atol=1e-9)


def _corner(k: int, step: float, radius: float) -> np.ndarray:
    a = math.radians((k + 0.5) * step)
    return radius * np.array([math.cos(a), math.sin(a), 0.0])


@pytest.mark.parametrize(("kind", "body", "turns"), [("nut", "nut1", (5.0, 20.0, 35.0, 50.0)),
                                                     ("wheel", "wheel2", (4.0, 11.0))])
def test_a_piece_let_go_on_its_rim_rests_where_predicted_in_physics(kind, body, turns) -> None:
    # Set down 2 mm over the table's edge turned between two flats and let go: MuJoCo's
    # answer is the prediction's, not the spot's (the nut rolls up to 25 mm off it).
    s = default_scenario()
    _, m = compile_world(s)
    d = mujoco.MjData(m)
    aros_model.reset_home(m, d)
    mujoco.mj_forward(m, d)
    obj = m.body(body).id
    robot = {b for b in range(m.nbody) if m.body(b).rootid != m.body(obj).rootid
             and m.body_jntnum[b] == 0 and m.body(b).name.startswith(("right", "left"))}
    shoulder = d.site_xpos[m.site(names.arm_sites("right")[0]).id]
    spot = next(stand_spots(m, d, obj, STAND_RADIUS[kind], 0.5 * THICKNESS[kind], robot,
                            shoulder))
    adr = m.jnt_qposadr[m.body_jntadr[obj]]
    moved = []
    for turn in turns:
        rot = _turned(spot[1], turn)
        aros_model.reset_home(m, d)
        d.qpos[adr:adr + 3] = spot[0]
        mujoco.mju_mat2Quat(d.qpos[adr + 3:adr + 7], rot.ravel())
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        for _ in range(int(1.5 / m.opt.timestep)):
            mujoco.mj_step(m, d)
        pos, out = stand_rest(kind, spot, spot[0], rot)
        assert np.linalg.norm(d.xpos[obj] - pos) < 0.002, (kind, turn)
        cos = (np.trace(out.T @ d.xmat[obj].reshape(3, 3)) - 1.0) / 2.0
        assert math.degrees(math.acos(min(1.0, cos))) < 1.0, (kind, turn)
        moved.append(np.linalg.norm(d.xpos[obj] - spot[0]))
    assert max(moved) > 0.008  # the spot itself would have been centimetres off


@pytest.mark.parametrize("kind", ["nut", "wheel"])
def test_set_down_all_but_on_a_corner_it_may_rest_on_either_flat(kind) -> None:
    sides, corner = STAND_SIDES[kind], STAND_RADIUS[kind]
    step = 360.0 / sides
    spot_rot = _standing(0.0, 0.0)
    spot = (np.array([0.0, 0.0, 0.9 + corner + 0.002]), spot_rot)
    assert len(stand_rests(kind, spot, spot[0], spot_rot)) == 1  # a flat down: it stays
    assert len(stand_rests(kind, spot, spot[0], _turned(spot_rot, 0.3 * step))) == 1
    near = _turned(spot_rot, 0.5 * step - 1.0)  # 1 deg short of balancing on a corner
    (a, ra), (b, rb) = stand_rests(kind, spot, spot[0], near)
    side = spot_rot[:, 1]  # along the edge, where the ring rolls
    assert (a - spot[0]) @ side * ((b - spot[0]) @ side) < 0  # one either side of the corner
    assert a @ UP == pytest.approx(b @ UP) == pytest.approx(0.9 + APOTHEM[kind])
    for rot in (ra, rb):  # each with a flat down
        assert max(float(-(rot @ np.array([math.cos(t), math.sin(t), 0.0])) @ UP)
                   for t in np.radians(step * np.arange(sides))) == pytest.approx(1.0)


def test_the_choice_after_a_stand_up_skips_only_what_the_solver_failed_at_that_rest() -> None:
    # The grasp choice at the predicted rest: one served, two postures had no answer, one
    # failed only the clearance the prediction spares, one was not scored. Taken again with
    # the piece 6 mm from that rest, only the two without an answer are skipped; tipped
    # onto the other flat (30 deg turned) or 25 mm off, none is.
    from types import SimpleNamespace

    from aros_sim.movements.choice import _failed_at_rest

    planned = {"candidates": [
        {"name": "a", "feasible": True},
        {"name": "b", "why": "grasp posture: Maximum_Iterations_Exceeded", "unsolved": True},
        {"name": "c", "why": "insertion posture: Infeasible_Problem_Detected", "unsolved": True},
        {"name": "d", "why": "insertion posture: clearance 0.0011 m"},
        {"name": "e", "why": "not scored: its grasp alone costs more than the best"},
        {"name": "f", "why": "no finger closure", "unsolved": True},
    ]}
    centre, rot = np.array([-0.5, 0.3, 0.95]), _turned(np.eye(3), 20.0)

    def lying(pos, r):
        return SimpleNamespace(data=SimpleNamespace(xpos=np.array([pos]),
                                                    xmat=np.array([r.ravel()])))

    skip = _failed_at_rest(lying(centre + [0.006, 0, 0], rot), 0, (centre, rot), planned)
    assert set(skip) == {"b", "c", "f"}
    assert skip["b"].startswith("not tried: ") and "Maximum_Iterations_Exceeded" in skip["b"]
    assert _failed_at_rest(lying(centre, _turned(rot, 30.0)), 0, (centre, rot), planned) == {}
    assert _failed_at_rest(lying(centre + [0, 0.025, 0], rot), 0, (centre, rot), planned) == {}
