"""Pa, the final-posture problem (and Pa1 / Pa2 for placing).

    min_x  sum_k lambda_k (theta0_k - x_k)^2
    s.t.   p_palm(x) + R_palm(x) o = p_target          (3 equalities)
           ||c2||^2 <= delta,  c2 = [R_palm u1 - z_t; w (R_palm u2 - x_t)]
           g_obstacle(spheres(x)) >= 0                  (every sphere, every obstacle)
           g_target(finger spheres(x)) >= 0             (open fingers clear the target)
           g_held(held spheres(x)) >= 0                 (held object clears obstacles)
           joint limits

``x`` holds the arm joints; the hand variables (the paper's ``[spread, finger]``) are
parameters (the hand is open to the grasp, or locked on a held object). ``o``, ``u1``,
``u2`` are a point and two axes in the palm frame (for a grasp: the origin, z and x; for
placing: the held object's origin and axes), see :class:`~planners.targets.PalmTarget`.
``x_t`` (weight ``w`` = 0 or 1) is optional.
"""

from __future__ import annotations

import time

import casadi as ca
import mujoco
import numpy as np

from planners.arm_model import ArmModel
from planners.ik_seed import IkSeed
from planners.nlp import (
    NlpStructure,
    Parameters,
    SubproblemResult,
    combine_tries,
    scene_values,
    with_cpu,
)
from planners.obstacles import N_PARAMS, Obstacle, implicit, softmin
from planners.settings import PlannerSettings
from planners.targets import PalmTarget


def pa_parameters(n: int, n_hand: int) -> tuple[Parameters, tuple[ca.SX, ...]]:
    """The parameters every transcription of Pa starts with, in this order (the solvers
    pack them the same way): theta0, lambdas (n each), the target's position, approach and
    x axis, the palm-frame point and axes, the x-axis weight, delta and the hand
    variables (``n_hand``)."""
    P = Parameters()
    theta0, lam = P.add("theta0", n), P.add("lambdas", n)
    pos_t, z_t, x_t = P.add("position", 3), P.add("approach", 3), P.add("x_axis", 3)
    o, u1, u2 = P.add("point", 3), P.add("approach_palm", 3), P.add("x_axis_palm", 3)
    w_x, delta = P.add("x_weight", 1), P.add("delta", 1)
    return P, (theta0, lam, pos_t, z_t, x_t, o, u1, u2, w_x, delta, P.add("hand", n_hand))


def pa_values(settings: PlannerSettings, n: int, theta0: np.ndarray, target: PalmTarget,
              delta: float | None, hand: np.ndarray) -> dict:
    """Values of :func:`pa_parameters` for one solve (``delta`` None: the settings')."""
    lam = np.ones(n) if settings.lambdas is None else np.asarray(settings.lambdas)[:n]
    xa = np.zeros(3) if target.x_axis is None else target.x_axis
    return dict(theta0=theta0[:n], lambdas=lam, position=target.position,
                approach=target.approach, x_axis=xa,
                x_weight=0.0 if target.x_axis is None else 1.0, point=target.point,
                approach_palm=target.approach_palm, x_axis_palm=target.x_axis_palm,
                delta=settings.delta if delta is None else delta, hand=hand)


class FinalPostureProblem:
    """Pa for one structure: obstacle kinds, whether a target / a held object is checked.

    Args:
        model: The MuJoCo model (for the IK seeds).
        arm: The arm model.
        obstacle_kinds: Kinds of the obstacles, in order.
        pairs: Per obstacle, the sphere indices checked against it (held-object spheres
            follow the arm's, from index ``len(arm.spheres)``).
        target_kind: Kind of the target object the open fingers must clear, or None.
        held: Number of held-object spheres in the avoidance (0: none).
        settings: Planner settings.
        name: Label for statistics.
    """

    def __init__(self, model: mujoco.MjModel, arm: ArmModel, obstacle_kinds: tuple[str, ...],
                 pairs: tuple[tuple[int, ...], ...], target_kind: str | None, held: int,
                 settings: PlannerSettings, name: str = "Pa") -> None:
        self.arm = arm
        self.kinds = obstacle_kinds
        self.target_kind = target_kind
        self.held = held
        self.settings = settings
        n = arm.n_arm
        x = ca.SX.sym("x", n)
        P, (theta0, lam, pos_t, z_t, x_t, o, u1, u2, w_x, delta, hand) = pa_parameters(
            n, arm.n_hand)
        held_p = P.add("held", 4 * held) if held else None
        tgt = P.add("target", N_PARAMS) if target_kind else None
        obs = [P.add(f"obs{i}", N_PARAMS) for i in range(len(obstacle_kinds))]
        geo = arm.geometry(x, hand, held_p)
        body = geo.centres
        radii = list(geo.radii)
        rot = geo.palm_rot
        c2 = ca.vertcat(rot @ u1 - z_t, w_x * (rot @ u2 - x_t))
        rows = [geo.palm_pos + rot @ o - pos_t, ca.sumsqr(c2) - delta]
        exp, k = settings.body.exponent, settings.body.sharpness
        for kind, op, idx in zip(obstacle_kinds, obs, pairs, strict=True):
            if idx:
                rows.append(softmin(implicit(kind, op, body[:, list(idx)],
                                             [radii[i] for i in idx], exp), k))
        if target_kind:
            idx = arm.part_index(("finger",))
            rows.append(softmin(implicit(target_kind, tgt, body[:, idx],
                                         [radii[i] for i in idx], exp), k))
        g = ca.vertcat(*rows)
        f = ca.sum1(lam * (theta0 - x) ** 2)
        self.params = P
        self.nlp = NlpStructure(name, x, P.symbol, f, g, [0, 1, 2], 0, settings.solver,
                                settings.solver.tol_final, reverse_jacobian=True)
        self.n_g = g.shape[0]
        self.seed = IkSeed(model, arm)

    def solve(self, theta0: np.ndarray, target: PalmTarget, hand: np.ndarray,
              obstacles: list[Obstacle], target_obstacle: Obstacle | None = None,
              held: np.ndarray | None = None, x0: np.ndarray | None = None,
              delta: float | None = None) -> SubproblemResult:
        """Solve Pa from ``x0``, or else from IK seeds (:class:`IkSeed`): the seed from
        theta0 first, further seeds only while the solves fail. The statistics of the
        returned result add up the CPU time and iterations of all the tries."""
        n = self.arm.n_arm
        values = pa_values(self.settings, n, theta0, target, delta, hand)
        values.update(scene_values(obstacles, target_obstacle if self.target_kind else None,
                                   held if self.held else None))
        p = self.params.pack(**values)
        lbg = np.concatenate([np.zeros(3), [-np.inf], np.zeros(self.n_g - 4)])
        ubg = np.concatenate([np.zeros(4), np.full(self.n_g - 4, np.inf)])
        lo, hi = self.arm.var_lower[:n], self.arm.var_upper[:n]
        if x0 is not None:
            return self.nlp.solve(np.clip(x0, lo, hi), p, lo, hi, lbg, ubg)
        stop = self.settings.solver.ik_seed_tol
        t0 = time.process_time()  # the IK seeds' CPU counts in the solves they start
        first, _ = self.seed.solve(theta0[:n], hand, target, tol=stop)
        tries = [with_cpu(self.nlp.solve(first, p, lo, hi, lbg, ubg),
                           time.process_time() - t0)]
        if not tries[0].success:
            t0 = time.process_time()
            seeds = self.seed.candidates(theta0[:n], hand, target, stop=stop)[1:]
            each = (time.process_time() - t0) / max(len(seeds), 1)
            for seed in seeds:
                tries.append(with_cpu(self.nlp.solve(seed, p, lo, hi, lbg, ubg), each))
                if tries[-1].success:
                    break
        return combine_tries(tries)

