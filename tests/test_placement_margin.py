"""What the robot's spheres miss of its geoms, and a joint at its limit, do not cost a
placement: the grasp choice's seated posture is solved again with the obstacle its check
names grown by the shortfall (as the transport's own plan is, planners' kept-clear
rounds), and a lift that would swing the arm onto another branch is made lower or back
toward the shoulder instead (aros_sim.planning, aros_sim.movements.transport)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from aros_sim import planning, sweep
from aros_sim.execute import Executor, MovementResult
from aros_sim.movements import transport
from aros_sim.movements.choice import choose_grasp
from aros_sim.scenario import MovementSpec
from planners.planner import BRANCH_JUMP, GROW_EXTRA, GROW_MAX

PLATE = "base_plate"


def _planted_seats(monkeypatch, short: float) -> list[np.ndarray]:
    """Every seated check of a grasp choice whose insertion posture (Pa1) was solved with
    the base plate as it is reports the plate ``short`` [m] closer than the margin asks;
    returns the plate's half sizes in each Pa1, in order."""
    final, check = planning.MotionPlanner._placement_cost, planning.MotionPlanner._verification
    sizes: list[np.ndarray] = []
    plate = {}

    def placement_cost(self, side, data, obj, kind, palm, closure, ra, obstacles, seat,
                       slack=0.0):
        plate["as_is"] = next(o for o in obstacles if o.name == PLATE).half_sizes.copy()
        arm = self.arm(side)
        solve = arm.final_posture

        def pa(q0, target, obs=(), *args, name="Pa", **kw):
            if name == "Pa1":
                sizes.append(next(o for o in obs if o.name == PLATE).half_sizes.copy())
            return solve(q0, target, obs, *args, name=name, **kw)

        monkeypatch.setattr(arm, "final_posture", pa)
        try:
            return final(self, side, data, obj, kind, palm, closure, ra, obstacles, seat, slack)
        finally:
            monkeypatch.setattr(arm, "final_posture", solve)

    def verification(self, side, data, phases, held=None, n_t=None, seats=True):
        v = check(self, side, data, phases, held, n_t, seats)
        if phases[0].name != "seated" or not np.array_equal(sizes[-1], plate["as_is"]):
            return v
        return replace(v, min_clearance=self.settings.verify_margin - short,
                       where=("seated", 0.0, "right_f1_dist_link", PLATE),
                       collision_free=False)

    monkeypatch.setattr(planning.MotionPlanner, "_placement_cost", placement_cost)
    monkeypatch.setattr(planning.MotionPlanner, "_verification", verification)
    return sizes


def _grasp(ex: Executor) -> MovementSpec:
    return next(m for m in ex.scenario.movements if m.type == "reach_to_grasp")


def _choice(ex: Executor) -> dict:
    """The right arm's grasp choice, the insertion in view."""
    doc = choose_grasp(ex, _grasp(ex), "right")[1]
    assert doc["placement"] is not None
    return doc


def _scene() -> Executor:
    """A column from the table into its socket in the base plate, by the right arm (the
    grasp choice scores the insertion; the transport lifts it off the table first)."""
    return Executor(sweep.scene("single", 1, 0), workers=1)  # the plants count here


def test_a_seated_posture_a_little_close_to_the_plate_is_solved_again_with_it_grown(
        monkeypatch):
    ex = _scene()
    assert _choice(ex)["chosen"] is not None
    sizes = _planted_seats(monkeypatch, 0.0005)
    doc = _choice(ex)
    assert doc["chosen"] is not None  # not one seated posture passed the planted check
    as_is = sizes[0]
    # each seated posture that fell short was solved once more, with the plate grown by
    # the shortfall and GROW_EXTRA, and the check then passed
    grown = [k for k, s in enumerate(sizes) if not np.allclose(s, as_is)]
    assert grown and all(np.allclose(sizes[k], as_is + 0.0005 + GROW_EXTRA) for k in grown)
    assert all(np.allclose(sizes[k - 1], as_is) for k in grown)


def test_a_seated_posture_through_the_plate_is_refused_without_growing_it(monkeypatch):
    ex = _scene()
    sizes = _planted_seats(monkeypatch, GROW_MAX + 0.002)
    doc = _choice(ex)
    assert doc["chosen"] is None
    assert sizes and all(np.allclose(s, sizes[0]) for s in sizes)
    why = [c["why"] for c in doc["candidates"]
           if c.get("why", "").startswith("insertion posture: verification")]
    said = f"clearance {planning.VERIFY_MARGIN - GROW_MAX - 0.002:.4f} m"
    assert why and all(said in w and PLATE in w for w in why)


def test_a_lift_that_would_swing_the_arm_is_made_lower(monkeypatch):
    ex = _scene()
    mv = replace(_grasp(ex), arm="right")
    assert ex.run_movement(mv).success
    side, obj = mv.arm, ex.model.body(mv.object).id
    q0, _, _ = ex.measured_state(side)
    hand0 = ex.hand_state(side)
    lift, asked = planning.MotionPlanner.lift, []

    def planted(self, side, data, q0, hand0, obstacles, height, T, across=(0.0, 0.0, 0.0)):
        out = lift(self, side, data, q0, hand0, obstacles, height, T, across)
        asked.append((height, np.asarray(across, float)))
        if len(asked) == 1 and out.success:  # straight up: on another branch (planted)
            p = out.phases[0]
            swung = p.thetaf.copy()
            swung[0] += 2 * BRANCH_JUMP
            out.phases = [self.arm(side).phase(p.name, p.theta0, swung, None, p.T)]
        return out

    res = MovementResult("lift", "transport", side, mv.object, 0.0, 0.0)
    # without the plant, straight up is on the branch: one lift is asked for
    phase = transport._lift(ex, res, side, obj, q0, hand0, ex._exclude(side, obj))
    assert phase is not None and np.max(np.abs(phase.thetaf[:len(q0)] - q0)) <= BRANCH_JUMP
    monkeypatch.setattr(planning.MotionPlanner, "lift", planted)
    phase = transport._lift(ex, res, side, obj, q0, hand0, ex._exclude(side, obj))
    assert phase is not None and len(asked) >= 2
    assert np.max(np.abs(phase.thetaf[:len(q0)] - q0)) <= BRANCH_JUMP
    up, toward = transport.LIFTS[len(asked) - 1]
    assert asked[-1][0] == up * transport.LIFT_M
    assert np.isclose(np.linalg.norm(asked[-1][1]), toward * transport.LIFT_M)
