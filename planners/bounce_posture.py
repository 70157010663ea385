"""Pb, the bounce-posture problem.

    min_{thetab}  sum_k lambda_k (theta0_k - thetab_k)^2
    s.t. for every interior sample t_i = i T / N_T, i = 1 .. N_T - 1 (theta(t) from Eq. 1):
         joint limits          lower <= theta(t_i) <= upper
         obstacle avoidance    g_obstacle(spheres(theta(t_i)), r + c sin(pi t_i / T)) >= 0
         target avoidance      g_target(hand spheres(theta(t_i)), r + eps(t_i)) >= 0,
                               eps(t_i) = eps0 (1 - t_i / T)
         moving spheres        g_sphere(spheres(theta(t_i)), r + c sin(pi t_i / T)) >= 0,
                               each moving sphere at its position at t_i
         bounds on thetab      joint limits widened by a margin

The end samples are not constrained: theta(0) = theta0 and theta(T) = thetaf do not depend
on thetab (the final posture was checked by Pa). ``thetab = theta0`` is the direct movement,
so ``Obj ~ 0`` when the direct movement is already collision-free. In fast mode that case
is detected before IPOPT runs: thetab = theta0 with Obj = 0 is then the global optimum.

This is the full transcription (every reach-pruned sphere/obstacle pair at every sample),
used by the paper setting and as the fast setting's fallback; the fast setting solves the
same problem by screening (:mod:`planners.bounce_screened`).

nj = arm + hand: ``thetab = [arm, hand variables]`` for reaching (hand variables the hand
keeps fixed during movements, e.g. the BarrettHand-like spread, pinned by their bounds;
the paper's nj = 9); nj = arm: the arm only, the hand locked on a held object (hand
variables are parameters; the paper's nj = 7).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planners.arm_model import ArmModel
from planners.errors import InvalidInputError
from planners.moving import SphereSamples
from planners.nlp import NlpStructure, Parameters, SubproblemResult, scene_values
from planners.obstacles import N_PARAMS, Obstacle, implicit, softmin
from planners.settings import PlannerSettings
from planners.trajectory import evaluate_casadi

#: Largest constraint violation of the direct movement for which Pb is warm-started there.
NEARLY_DIRECT = 5e-3


class BouncePostureProblem:
    """Pb for one structure.

    Args:
        arm: The arm model.
        nj: Arm + hand variables, or the arm's joints only.
        obstacle_kinds: Kinds of the obstacles, in order.
        pairs: Per obstacle, the sphere indices checked against it (held-object spheres
            follow the arm's, from index ``len(arm.spheres)``).
        target_kind: Kind of the target object to avoid with eps(t), or None.
        held: Number of held-object spheres in the avoidance (0: none).
        settings: Planner settings (tb, solver).
        n_t: Trajectory samples N_T (default ``settings.n_t``).
        name: Label for statistics.
        moving: Number of moving spheres M (:mod:`planners.moving`): sphere obstacles
            whose centres and radii are parameters of each sample.
        moving_pairs: The sphere indices checked against every moving sphere.
    """

    def __init__(self, arm: ArmModel, nj: int, obstacle_kinds: tuple[str, ...],
                 pairs: tuple[tuple[int, ...], ...], target_kind: str | None, held: int,
                 settings: PlannerSettings, n_t: int | None = None, name: str = "Pb",
                 moving: int = 0, moving_pairs: tuple[int, ...] = ()) -> None:
        self.arm, self.nj, self.settings = arm, nj, settings
        self.n_t = n_t = n_t or settings.n_t
        self.target_kind, self.held = target_kind, held
        na = arm.n_arm
        x = ca.MX.sym("thetab", nj)
        P = Parameters(ca.MX)
        theta0, thetaf = P.add("theta0", nj), P.add("thetaf", nj)
        v0, a0, T = P.add("v0", nj), P.add("a0", nj), P.add("T", 1)
        lam, hand_fixed, eps0 = P.add("lambdas", nj), P.add("hand", arm.n_hand), P.add("eps0", 1)
        held_p = P.add("held", 4 * held) if held else ca.MX.zeros(0)
        tgt = P.add("target", N_PARAMS) if target_kind else ca.MX.zeros(N_PARAMS)
        obs = [P.add(f"obs{i}", N_PARAMS) for i in range(len(obstacle_kinds))]
        self.moving = moving
        mov = P.add("moving", 4 * moving * (n_t - 1)) if moving else ca.MX.zeros(0)
        clear = self._sample_function(arm, obstacle_kinds, pairs, target_kind, held, settings,
                                      moving, moving_pairs)
        obs_all = ca.vertcat(*obs) if obs else ca.MX.zeros(0)
        rows_joint, rows_obs = [], []
        for i in range(1, n_t):
            tau = i / n_t
            q = evaluate_casadi(tau, theta0, thetaf, x, v0, a0, T, settings.tb)[0]
            rows_joint.append(q)
            hand = q[na:na + arm.n_hand] if nj > na else hand_fixed
            margin = settings.body.clearance * np.sin(np.pi * tau)
            mov_i = mov[4 * moving * (i - 1):4 * moving * i]
            rows_obs.append(clear(q[:na], hand, margin, eps0 * (1 - tau), held_p, tgt, obs_all,
                                  mov_i))
        g = ca.vertcat(*rows_joint, *rows_obs)
        self.n_joint_rows = nj * (n_t - 1)
        self.n_g = g.shape[0]
        f = ca.sum1(lam * (theta0 - x) ** 2)
        self.params = P
        self.nlp = NlpStructure(name, x, P.symbol, f, g, [], n_t, settings.solver,
                                settings.solver.tol_bounce)

    @staticmethod
    def _sample_function(arm: ArmModel, kinds: tuple[str, ...],
                         pairs: tuple[tuple[int, ...], ...], target_kind: str | None,
                         held: int, settings: PlannerSettings, moving: int = 0,
                         moving_pairs: tuple[int, ...] = ()) -> ca.Function:
        """Avoidance rows at one sample as one SX function, called at every t_i: its
        derivatives are generated once, not once per sample. A moving sphere's row is a
        sphere obstacle's, its centre and radius (``mov``: ``[c1, r1, ...]``) those of the
        sample."""
        na = arm.n_arm
        q, hand = ca.SX.sym("q", na), ca.SX.sym("hand", arm.n_hand)
        margin, eps = ca.SX.sym("margin"), ca.SX.sym("eps")
        held_p, tgt = ca.SX.sym("held", 4 * held), ca.SX.sym("target", N_PARAMS)
        obs = ca.SX.sym("obs", N_PARAMS * len(kinds))
        mov = ca.SX.sym("moving", 4 * moving)
        exp, k = settings.body.exponent, settings.body.sharpness
        hand_idx = arm.part_index(("finger",)) + [
            i for i, s in enumerate(arm.spheres) if s.part == "arm"][-2:]
        geo = arm.geometry(q, hand, held_p)
        radii = [r + margin for r in geo.radii]
        rows = []
        for i, (kind, idx) in enumerate(zip(kinds, pairs, strict=True)):
            if idx:
                op = obs[N_PARAMS * i:N_PARAMS * (i + 1)]
                rows.append(softmin(implicit(kind, op, geo.centres[:, list(idx)],
                                             [radii[j] for j in idx], exp), k))
        if target_kind:
            rows.append(softmin(implicit(target_kind, tgt, geo.centres[:, hand_idx],
                                         [radii[j] + eps for j in hand_idx], exp), k))
        if moving_pairs:
            idx = list(moving_pairs)
            for m in range(moving):
                r = mov[4 * m + 3]
                op = ca.vertcat(mov[4 * m:4 * m + 3], ca.DM(np.eye(3).ravel()), r, r, r)
                rows.append(softmin(implicit("sphere", op, geo.centres[:, idx],
                                             [radii[j] for j in idx], exp), k))
        return ca.Function("clear", [q, hand, margin, eps, held_p, tgt, obs, mov],
                           [ca.vertcat(*rows) if rows else ca.SX(0, 1)])

    def solve(self, theta0: np.ndarray, thetaf: np.ndarray, obstacles: list[Obstacle],
              target_obstacle: Obstacle | None = None, hand: np.ndarray | None = None,
              held: np.ndarray | None = None, v0: np.ndarray | None = None,
              a0: np.ndarray | None = None, eps0: float | None = None,
              x0: np.ndarray | None = None,
              moving: SphereSamples | None = None) -> SubproblemResult:
        """Solve Pb; starts from the direct movement (thetab = theta0) unless ``x0``.

        Args:
            theta0, thetaf: Initial and final values of the nj variables [rad].
            hand: Hand variables for nj = arm joints [rad or m].
            v0, a0: Initial velocities [rad/s] and accelerations [rad/s^2].
            eps0: Target clearance at t = 0 [m] (default from the settings).
            moving: The moving spheres at the interior samples (as many as the structure's
                ``moving``).
        """
        s, nj = self.settings, self.nj
        zeros = np.zeros(nj)
        lam = np.ones(nj) if s.lambdas is None else np.resize(np.asarray(s.lambdas), nj)
        values = dict(theta0=theta0, thetaf=thetaf, v0=zeros if v0 is None else v0,
                      a0=zeros if a0 is None else a0, T=s.T, lambdas=lam,
                      hand=np.zeros(self.arm.n_hand) if hand is None else hand,
                      eps0=s.target_clearance if eps0 is None else eps0)
        values.update(scene_values(obstacles, target_obstacle if self.target_kind else None,
                                   held if self.held else None))
        if self.moving:
            if moving is None or moving.centres.shape[:2] != (self.n_t - 1, self.moving):
                got = None if moving is None else moving.centres.shape[:2]
                raise InvalidInputError(f"Pb built for {self.moving} moving spheres at "
                                        f"{self.n_t - 1} samples; got {got}")
            values["moving"] = moving.packed()
        p = self.params.pack(**values)
        lo, hi = self.arm.var_lower[:nj], self.arm.var_upper[:nj]
        nrep = self.n_t - 1
        lbg = np.concatenate([np.tile(lo, nrep), np.zeros(self.n_g - self.n_joint_rows)])
        ubg = np.concatenate([np.tile(hi, nrep), np.full(self.n_g - self.n_joint_rows, np.inf)])
        blo = lo - s.thetab_margin
        bhi = hi + s.thetab_margin
        self.arm.movement_bounds(blo, bhi)  # e.g. the paper's theta8 = 0 (the spread)
        start = np.clip(theta0 if x0 is None else x0, blo, bhi)
        warm = None
        if s.solver.mode == "fast" and x0 is None:
            direct, viol = self.nlp.check_point(start, p, blo, bhi, lbg, ubg)
            if direct is not None:
                return direct
            warm = viol < NEARLY_DIRECT  # the direct movement almost clears: stay near it
        return self.nlp.solve(start, p, blo, bhi, lbg, ubg, warm=warm)
