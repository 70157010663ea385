"""Robot-agnostic human-like motion planner (Eq. 1 of Costa e Silva et al., Pa/Pb NLPs, IPOPT).

``planners`` never imports ``aros_sim``: robot names come from the caller through an
:class:`ArmDescription`. Units: metres, radians, seconds.

Public API
----------
- :mod:`planners.trajectory`: Eq. (1). ``evaluate(t, theta0, thetaf, thetab=None, v0, a0, T,
  tb)`` (numpy, vectorised over ``t``) returns ``JointSamples(q, qd, qdd)``;
  ``evaluate_casadi`` is the same formula for CasADi; ``Eq1Trajectory`` holds one movement.
- :class:`ArmDescription` (``from_joints(model, joints, palm_site, hand=None,
  link_sites=None)`` for any MuJoCo arm with six or more hinge or slide joints): arm
  joints, palm site, link sites (or spheres fitted to the collision geoms), and a hand
  (:mod:`planners.hands`: :class:`BarrettLikeHand`, :class:`ParallelJawGripper`,
  :class:`NoHand`; couplings read from joint equalities).
- :class:`ArmPlanner` ``(model, arm, settings=PlannerSettings(), verify=True)``, built once
  and reused. Postures are planner variables ``[arm joints..., hand variables...]``
  (``planner.variables``; ``planner.variables_from_qpos(qpos)`` reads them from a state).
  Methods, each returning a :class:`MovementPlan`:

  - ``reach(q0, palm_target, obstacles, data)``: Pa + Pb to a palm target, any arm;
  - ``request(q0, qf, obstacles, data)``: Pb only, final posture given;
  - ``reach_to_grasp(q0, grasps, target, obstacles, data, target_body)``: Pa + Pb;
  - ``transport(q0, placement, held, obstacles, data, approach_distance=None)``:
    Pa1 + Pa2 + Pb, phases ``approach`` (bounce) and ``insert`` (direct);
  - ``return_home(q0, q_home, obstacles, data)``: Pb to the home posture;
  - ``final_posture(q0, palm_target, obstacles, hand)``: Pa alone (a ``SubproblemResult``);
  - ``phase(name, theta0, thetaf, thetab=None, T=None)``: an Eq. (1) phase (e.g. a direct
    retraction after an insertion).

- :class:`MovementPlan`: ``success``, ``message``, ``phases`` (each a :class:`Phase`:
  ``joints`` it drives (arm + hand model joints), ``theta0``, ``thetaf``, ``thetab`` or
  None, ``T``, ``sample(t)`` -> model joint q, qd, qdd with the finger coupling applied,
  ``with_duration(T)``), ``grip_angle`` and ``closure`` for grasps, ``stats`` (one
  :class:`SubproblemStats` per NLP: N, N_T, M_eq, M_ineq, n_eq, n_ineq, obj, cpu_s,
  iterations, status) and ``verification`` (:class:`Verification`: min clearance and where).
- :mod:`planners.obstacles`: :class:`Obstacle` (box, cylinder, sphere, ellipsoid, plane),
  ``from_geom``, ``from_body`` (merge a body's geoms into one box), ``from_names``; poses
  are read from an ``MjData`` and passed to the NLPs as parameters.
- :class:`MovingSpheres` (:mod:`planners.moving`): spheres along a known motion (``times``,
  ``centres``, ``radii``; ``at(t)`` interpolates), e.g. another arm's plan from
  ``ArmPlanner.sweep(phases)`` (its body spheres, ``ArmPlanner.spheres(x)``). Every
  movement takes ``moving=[...]``: Pb keeps clear of them at each sample time (and is
  solved again with more samples while ``ArmPlanner.moving_gap``, a dense check of the
  spheres, finds them overlapping in between), Pa where they are when its phase ends.
- :mod:`planners.targets`: :class:`Grasp`, :class:`PalmTarget`, :class:`HeldObject`
  (``from_data``, spheres from ``disc_spheres``), :class:`Placement` (``from_site``).
- :class:`FingerClosure` (the closure angle by Newton-Raphson), :class:`PlannerSettings`,
  :class:`SolverSettings` (``mode="fast"``: Pa and Pb screened, Pa with an exact Hessian
  without the avoidance rows' curvature, cold Pb with L-BFGS; or ``"paper"``: L-BFGS, IPOPT
  defaults, full transcription).
- Errors: :class:`PlannerError`, :class:`UnknownNameError`, :class:`InvalidInputError`.
  Unreachable targets and non-converged solves are not errors: ``success=False``.

Example::

    hand = BarrettLikeHand.from_model(model, ["f1_spread", "f2_spread"],
                                      [FingerDescription(f"f{k}_prox", f"f{k}_dist",
                                                         f"f{k}_tip") for k in (1, 2, 3)])
    arm = ArmDescription.from_joints(model, [f"j{k}" for k in range(1, 8)], "palm", hand)
    planner = ArmPlanner(model, arm)
    q0 = planner.variables_from_qpos(data.qpos)
    obstacles = from_names(model, data, ["table_top", "base_plate", "torso"])
    grasp = Grasp(centre=wheel_pos + [0, 0, 0.045], approach=[0, 0, -1], radius=0.02)
    plan = planner.reach_to_grasp(q0, grasp, wheel_obstacle, obstacles, data, "wheel1")
    if plan.success:
        for phase in plan.phases:
            s = phase.with_duration(2.0).sample(np.arange(0, 2.0, 0.002))  # s.q: (m, joints)
"""

from planners.closure import FingerClosure, GraspClosure
from planners.description import ArmDescription
from planners.errors import InvalidInputError, PlannerError, UnknownNameError
from planners.hands import (
    BarrettLikeHand,
    FingerDescription,
    Hand,
    HandCoupling,
    NoHand,
    ParallelJawGripper,
)
from planners.moving import MovingSpheres
from planners.nlp import SubproblemResult, SubproblemStats
from planners.obstacles import Obstacle, from_body, from_geom, from_names
from planners.plan import MovementPlan, Phase, Verification
from planners.planner import ArmPlanner
from planners.settings import BodyModelSettings, PlannerSettings, SolverSettings
from planners.targets import Grasp, HeldObject, PalmTarget, Placement, disc_spheres

__all__ = [
    "ArmDescription", "ArmPlanner", "BarrettLikeHand", "BodyModelSettings", "FingerClosure",
    "FingerDescription", "Grasp", "GraspClosure", "Hand", "HandCoupling", "HeldObject",
    "InvalidInputError", "MovementPlan", "MovingSpheres", "NoHand", "Obstacle", "PalmTarget",
    "ParallelJawGripper", "Phase", "Placement", "PlannerError", "PlannerSettings",
    "SolverSettings", "SubproblemResult", "SubproblemStats", "UnknownNameError", "Verification",
    "disc_spheres", "from_body", "from_geom", "from_names",
]
