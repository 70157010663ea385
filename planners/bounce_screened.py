"""Pb with screened avoidance pairs: the fast setting's transcription of the same problem.

The statement is Pb's (see :mod:`planners.bounce_posture`): ``min sum lambda (theta0 -
thetab)^2`` subject to joint limits, obstacle avoidance and target avoidance with eps(t_i)
at every interior sample t_i. Only its transcription differs. Most (sphere, obstacle,
sample) triples are far apart along the path, so they are left out of the NLP:

1. *Screening*: along the current movement (first the direct one, thetab = theta0) every
   triple allowed by the reach pruning (:meth:`ArmModel.pairs`) is measured numerically
   with a lower bound on the true distance; those closer than ``SCREEN`` [m] (beyond the
   sphere radius and the sample's clearance) become constraint *slots*.
2. *Relaxed solve*: IPOPT solves Pb with the slots only. Leaving constraints out relaxes
   the problem, so its optimum is also optimal for all triples whenever it satisfies them.
3. *Check*: at the solution, every triple left out must clear by ``PAD`` [m] (more than
   the smooth constraints' conservativeness); otherwise the triples closer than ``ADD``
   join the slots and the solve repeats from the last solution. A relaxed solve that
   fails (other than as locally infeasible, see ``INFEASIBLE``), or ``MAX_ROUNDS`` failed
   checks, fall back to the full transcription.

Per sample, the slots' constraint values are aggregated by one smooth minimum (never above
the true minimum, so still conservative), and the joint limits along the trajectory are
exact bounds on thetab (Eq. 1 is affine in each thetab_k, with a positive weight at every
interior sample): Pb keeps N_T - 1 rows, which keeps IPOPT's per-iteration work small. Cold
solves use L-BFGS (fewer CPU seconds than the exact Hessian here); the nearly-direct case
uses warm-start options and Newton steps on the objective's Hessian (the avoidance rows'
curvature only with ``SolverSettings.pb_curvature``).

Row i depends on thetab only through the sample's posture (Eq. 1 at t_i), so the row, its
gradient and its Hessian are SX functions of one sample, differentiated once and mapped
over the samples; IPOPT gets them as its constraint Jacobian and Hessian. A build then
costs one sample's differentiation, and an evaluation one SX sweep per sample
(differentiating the whole NLP in SX cost ~2 s a structure, in MX ~3x the solve time).
The rows' Hessian, about nine tenths of a build (~0.8 s of ~0.9 s on 2 loaded cores), is
built only with ``pb_curvature``, on the first warm solve (warm solves alone use a Hessian).

A slot is a fixed-size block of parameters: a sphere entry (which arm, finger or
held-object sphere, and its inflated radius, see :mod:`planners.slots`) and the obstacle's
15 parameters. The structure therefore depends only on the number of slots per obstacle
kind and sample, rounded up to a few sizes (unused slots face an obstacle 1 km away), so
new poses, held objects and obstacle sets reuse built solvers. A moving sphere
(:mod:`planners.moving`) is a sphere obstacle whose parameters differ per sample: its slots
at t_i carry its position at t_i, in the same ``"sphere"`` slots as a static sphere's.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import replace

import casadi as ca
import numpy as np

from planners.arm_model import ArmModel
from planners.moving import SphereSamples
from planners.nlp import NlpStructure, Parameters, SubproblemResult, summed, whole_call
from planners.obstacles import N_PARAMS, Obstacle, distance_lower_bounds, implicit, softmin
from planners.settings import PlannerSettings
from planners.slots import SphereFrames, far_obstacle, far_point
from planners.trajectory import evaluate, evaluate_casadi

LOG = logging.getLogger(__name__)

#: Triples closer than this along the direct movement become slots [m].
SCREEN = 0.06
#: A triple left out must clear by this much at the solution [m] (> ln(6) / exponent).
PAD = 0.012
#: Triples closer than this at a solution that failed the check join the slots [m].
ADD = 0.04
#: Relaxed solves before falling back to the full transcription.
MAX_ROUNDS = 4
#: Slot counts per kind and sample are rounded up to one of these.
BUCKETS = (2, 4, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256)
#: IPOPT's verdict on a relaxed solve after which the full transcription is not tried. The
#: relaxed problem keeps the full one's demand on every triple it holds and leaves the
#: others out (the rows differ beyond that only by the smooth minima's conservativeness,
#: at most ln(#values) / sharpness); where IPOPT stops at a point of locally least
#: violation that is still infeasible, the full problem has no feasible posture near it
#: either. The verdict is local, and the full transcription would start from the direct
#: movement instead; measured 2026-12-24 over aros demo (toy_vehicle, assembly, bimanual),
#: aros sweep --n 30 --seed 1, --n 20 --seed 4 and --family bimanual --n 20 --seed 5: 5
#: such fallbacks (N_T 20-40, each a denser retry from a sparser answer), none feasible,
#: 14-60 s of CPU each.
INFEASIBLE = "Infeasible_Problem_Detected"
#: Largest constraint violation of the direct movement for which Pb is warm-started there.
NEARLY_DIRECT = 5e-3


class SlotPieces:
    """The SX functions every structure's sample row is assembled from, built once per arm:
    the sphere frames at a posture, and one slot's constraint value per obstacle kind.
    Calling them on SX arguments expands them in place (the same expression as writing
    them out, built in C++ instead of Python: a structure's row costs milliseconds).

    Args:
        frames: The sphere frames.
        exponent: Sharpness of the obstacles' smooth maximum [1/m].
    """

    def __init__(self, frames: SphereFrames, exponent: float) -> None:
        self.frames, self.exponent = frames, exponent
        self._positions: ca.Function | None = None
        self._slots: dict[str, ca.Function] = {}

    def positions(self, q: ca.SX, hand: ca.SX) -> tuple[ca.SX, ca.SX]:
        """``P`` (3 x F) and the palm rotation at posture ``(q, hand)``."""
        if self._positions is None:
            qs, hs = ca.SX.sym("q", q.shape[0]), ca.SX.sym("hand", hand.shape[0])
            pf, _, palm_rot = self.frames.positions(qs, hs)
            self._positions = ca.Function("frames", [qs, hs], [pf, palm_rot])
        return self._positions(q, hand)

    def slot(self, kind: str, pf: ca.SX, palm_rot: ca.SX, slot: ca.SX) -> ca.SX:
        """One slot's constraint value: its entry's centre against its ``kind`` obstacle."""
        if kind not in self._slots:
            fw = self.frames.width
            p, r = ca.SX.sym("pf", *pf.shape), ca.SX.sym("palm_rot", 3, 3)
            sl = ca.SX.sym("slot", slot.shape[0])
            c = self.frames.centres(p, r, sl[:fw])
            self._slots[kind] = ca.Function(f"slot_{kind}", [p, r, sl], [
                implicit(kind, sl[fw:], c, [sl[fw - 1]], self.exponent)])
        return self._slots[kind](pf, palm_rot, slot)


def bucket(n: int) -> int:
    """The slot count that holds ``n`` slots."""
    for b in BUCKETS:
        if n <= b:
            return b
    return int(np.ceil(n / 64) * 64)


class SlotBounceProblem:
    """Pb over slots (see the module docstring), for one structure.

    Args:
        arm: The arm model.
        frames: The sphere frames (entries, see :mod:`planners.slots`).
        nj: Arm + hand variables, or the arm's joints only.
        slots: ``(kind, count)``: slots per sample for each obstacle kind.
        settings: Planner settings.
        n_t: Trajectory samples N_T.
        name: Label for statistics.
        pieces: The arm's :class:`SlotPieces` (None: built here).
    """

    def __init__(self, arm: ArmModel, frames: SphereFrames, nj: int,
                 slots: tuple[tuple[str, int], ...], settings: PlannerSettings, n_t: int,
                 name: str = "Pb", pieces: SlotPieces | None = None) -> None:
        self.arm, self.frames, self.nj, self.slots = arm, frames, nj, slots
        self.pieces = pieces or SlotPieces(frames, settings.body.exponent)
        self.settings, self.n_t = settings, n_t
        self.width = frames.width + N_PARAMS  # entry, obstacle
        self.n_slots = sum(c for _, c in slots)
        n_s = n_t - 1
        per = self.n_slots * self.width
        x = ca.MX.sym("thetab", nj)
        P = Parameters(ca.MX)
        theta0, thetaf = P.add("theta0", nj), P.add("thetaf", nj)
        v0, a0, T = P.add("v0", nj), P.add("a0", nj), P.add("T", 1)
        lam, hand = P.add("lambdas", nj), P.add("hand", arm.n_hand)
        slots_p = ca.reshape(P.add("slots", n_s * per), per, n_s)
        p = P.symbol
        g, jac_g = ca.MX(0, 1), None
        self._hessian: Callable[[], ca.Function] | None = None
        if self.n_slots:  # else nothing to avoid: no rows
            row, grad, sample_hessian = self._sample_rows(per)
            common = ca.vertcat(theta0, thetaf, v0, a0, T, hand)
            taus = ca.DM(np.arange(1, n_t) / n_t).T
            g = row.map(n_s)(x, common, taus, slots_p).T
            g_j, jac = grad.map(n_s)(x, common, taus, slots_p)
            jac_g = ca.Function("jac_g", [x, p], [g_j.T, ca.reshape(jac, nj, n_s).T],
                                ["x", "p"], ["g", "jac_g_x"])

            def hessian() -> ca.Function:
                lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_s)
                h = lam_f * ca.diag(2 * lam)
                if settings.solver.pb_curvature:
                    h += sample_hessian().map("row_hess_sum", "serial", n_s, [], [0])(
                        x, common, taus, slots_p, lam_g.T)
                return ca.Function("hess_lag", [x, p, lam_f, lam_g], [ca.triu(h)],
                                   ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])

            self._hessian = hessian
        self.n_g = g.shape[0]
        self.params = P
        # Cold solves (L-BFGS) need no Hessian: the warm-start structure's is built on the
        # first solve that asks for it.
        self._nlp_args = (name, x, p, ca.sum1(lam * (theta0 - x) ** 2), g, [], n_t,
                          settings.solver, settings.solver.tol_bounce)
        self._jac_g = jac_g
        self._hess_lag: ca.Function | None = None
        self._warm_nlp: NlpStructure | None = None
        self.nlp = NlpStructure(*self._nlp_args, cold_hessian="limited-memory", jac_g=jac_g)

    @property
    def hess_lag(self) -> ca.Function | None:
        """The Hessian of the Lagrangian IPOPT gets in warm solves (the objective's, plus the
        rows' with ``pb_curvature``; None without slots: CasADi's own), built on first use."""
        if self._hess_lag is None and self._hessian is not None:
            self._hess_lag = self._hessian()
        return self._hess_lag

    def solve(self, x0: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
              lbg: np.ndarray, ubg: np.ndarray, warm: bool) -> SubproblemResult:
        """Solve from ``x0``: cold (L-BFGS) or with warm-start options and
        :attr:`hess_lag` (see :func:`~planners.nlp.ipopt_options`)."""
        if not warm:
            return self.nlp.solve(x0, p, lbx, ubx, lbg, ubg, warm=False)
        if self._warm_nlp is None:
            self._warm_nlp = NlpStructure(*self._nlp_args, warm=True, jac_g=self._jac_g,
                                          hess_lag=self.hess_lag)
        return self._warm_nlp.solve(x0, p, lbx, ubx, lbg, ubg, warm=True)

    def _sample_rows(self, per: int
                     ) -> tuple[ca.Function, ca.Function, Callable[[], ca.Function]]:
        """One sample's avoidance row as SX functions of ``(thetab, common, tau, slots)``
        (``common`` = theta0, thetaf, v0, a0, T, hand): the row, the row with its gradient,
        and a builder of its Hessian times a multiplier. Derivatives are generated on this
        one small graph and the functions are mapped over the samples, so a build costs
        about one sample's differentiation and an evaluation one sweep per sample."""
        nj, na = self.nj, self.arm.n_arm
        x, common = ca.SX.sym("thetab", nj), ca.SX.sym("common", 4 * nj + 1 + self.arm.n_hand)
        tau, sl, w = ca.SX.sym("tau"), ca.SX.sym("slots", per), ca.SX.sym("w")
        theta0, thetaf, v0, a0 = (common[k * nj:(k + 1) * nj] for k in range(4))
        T, hand_fixed = common[4 * nj], common[4 * nj + 1:]
        q = evaluate_casadi(tau, theta0, thetaf, x, v0, a0, T, self.settings.tb)[0]
        hand = q[na:na + self.arm.n_hand] if nj > na else hand_fixed
        value = self._sample_function()(q[:na], hand, sl)
        args = [x, common, tau, sl]
        return (ca.Function("row", args, [value]),
                ca.Function("row_grad", args, [value, ca.jacobian(value, x)]),
                lambda: ca.Function("row_hess", [*args, w], [ca.hessian(w * value, x)[0]]))

    def _sample_function(self) -> ca.Function:
        """The avoidance row at one sample: a smooth minimum (conservative, see
        :func:`~planners.obstacles.softmin`) of ``g(slot centre, obstacle, radius)`` over the
        slots; the dummies' values (~1e3) do not count."""
        pieces = self.pieces
        q, hand = ca.SX.sym("q", self.arm.n_arm), ca.SX.sym("hand", self.arm.n_hand)
        slot_p = ca.SX.sym("slots", self.n_slots * self.width)
        pf, palm_rot = pieces.positions(q, hand)
        rows, k = [], 0
        for kind, count in self.slots:
            for _ in range(count):
                rows.append(pieces.slot(kind, pf, palm_rot,
                                        slot_p[k * self.width:(k + 1) * self.width]))
                k += 1
        out = softmin(ca.vertcat(*rows), self.settings.body.sharpness) if rows else ca.SX(0, 1)
        return ca.Function("slots", [q, hand, slot_p], [out])

    def pack_slots(self, chosen: list[dict[str, list[tuple[np.ndarray, np.ndarray]]]]
                   ) -> np.ndarray:
        """Slot parameters from, per sample, ``kind -> [(entry, obstacle params)]``
        (entries with their inflated radius); unused slots face a far obstacle."""
        out = []
        fw = self.frames.n
        for per in chosen:
            for kind, count in self.slots:
                items = per.get(kind, [])
                out.extend(np.concatenate([e, op]) for e, op in items)
                far = far_obstacle(kind)
                dummy = np.zeros(self.width)
                dummy[fw + 3:fw + 6] = far_point(kind, far)
                dummy[self.frames.width:] = far
                out.extend([dummy] * (count - len(items)))
        return np.concatenate(out) if out else np.zeros(0)


class ScreenedBounceSolver:
    """Solves Pb by screening, relaxed solves and checks (see the module docstring).

    Args:
        arm: The arm model.
        settings: Planner settings.
        cache: Built structures, keyed by ``("slots", nj, slots, n_t)``.
    """

    def __init__(self, arm: ArmModel, settings: PlannerSettings, cache: dict) -> None:
        self.arm, self.settings, self.cache = arm, settings, cache
        self.frames = SphereFrames(arm)
        self.pieces = SlotPieces(self.frames, settings.body.exponent)
        self.hand_idx = arm.part_index(("finger",)) + [
            i for i, s in enumerate(arm.spheres) if s.part == "arm"][-2:]

    def _centre_function(self, held: int) -> ca.Function:
        return self.arm.centre_function(held)

    def _structure(self, nj: int, slots: tuple[tuple[str, int], ...],
                   n_t: int) -> SlotBounceProblem:
        key = ("slots", nj, slots, n_t)
        if key not in self.cache:
            self.cache[key] = SlotBounceProblem(self.arm, self.frames, nj, slots,
                                                self.settings, n_t, pieces=self.pieces)
        return self.cache[key]

    @whole_call
    def solve(self, nj: int, n_t: int, theta0: np.ndarray, thetaf: np.ndarray,
              obstacles: Sequence[Obstacle], pairs: tuple[tuple[int, ...], ...],
              target: Obstacle | None = None, hand: np.ndarray | None = None,
              held: np.ndarray | None = None, v0: np.ndarray | None = None,
              a0: np.ndarray | None = None, eps0: float | None = None,
              x0: np.ndarray | None = None,
              fallback: Callable[[np.ndarray | None], SubproblemResult] | None = None,
              moving: SphereSamples | None = None, moving_pairs: tuple[int, ...] = ()
              ) -> SubproblemResult | None:
        """Pb from the direct movement. Arguments as :meth:`BouncePostureProblem.solve`;
        ``pairs``: per obstacle, the spheres the reach pruning keeps; ``fallback(x0)``
        solves the full transcription from ``x0`` (None: the direct movement) when a
        relaxed solve fails (other than as locally infeasible: ``INFEASIBLE``) or the
        checks keep failing (without one, the last relaxed solution is returned, as not
        converged if its checks failed). The statistics add up the iterations of all the
        solves; their CPU and wall time are the whole call's
        (:func:`~planners.nlp.whole_call`). ``x0``: screen along, and start from, that
        bounce posture instead of the direct movement. ``moving``: spheres at the interior
        samples, kept clear of the spheres ``moving_pairs`` (arm and held object indices)
        as sphere obstacles at their sample's position."""
        s, arm = self.settings, self.arm
        nh = 0 if held is None else len(held) // 4
        zeros = np.zeros(nj)
        v0 = zeros if v0 is None else np.asarray(v0, dtype=float)
        a0 = zeros if a0 is None else np.asarray(a0, dtype=float)
        hand = np.zeros(arm.n_hand) if hand is None else np.asarray(hand, dtype=float)
        eps0 = s.target_clearance if eps0 is None else eps0
        lam = np.ones(nj) if s.lambdas is None else np.resize(np.asarray(s.lambdas), nj)
        tau = np.arange(1, n_t) / n_t
        margins = s.body.clearance * np.sin(np.pi * tau)
        radii = np.concatenate([arm.radii, [] if held is None else held[3::4]])
        obs = list(obstacles) + ([target] if target is not None else [])
        allowed = [list(p) for p in pairs] + ([self.hand_idx] if target is not None else [])
        params = [o.params() for o in obs]
        kinds = [o.kind for o in obs]
        n_static = len(obs)
        # Moving spheres follow the static obstacles: sphere obstacles, per-sample params.
        mov_params = moving.params() if moving is not None and moving_pairs else None
        if mov_params is not None:
            kinds += ["sphere"] * moving.n
            allowed += [list(moving_pairs)] * moving.n
        extra = np.zeros((len(kinds), len(tau)))  # eps(t_i) for the target
        if target is not None:
            extra[n_static - 1] = eps0 * (1 - tau)

        def obstacle_params(k: int, i: int) -> np.ndarray:
            """Obstacle ``k``'s parameters at sample ``i``."""
            return params[k] if k < n_static else mov_params[i, k - n_static]

        centre_fn = self._centre_function(nh).map(len(tau))
        held_v = np.zeros(0) if held is None else np.asarray(held, dtype=float)
        entries = self.frames.entries(radii, held_v)

        def clearance(thetab: np.ndarray) -> np.ndarray:
            """(samples, obstacles, spheres): distance lower bound minus inflated radius."""
            q = evaluate(tau * s.T, theta0, thetaf, thetab, v0, a0, s.T, s.tb).q
            hands = q[:, arm.n_arm:arm.n_arm + arm.n_hand].T if nj > arm.n_arm else np.tile(
                hand[:, None], (1, len(tau)))
            c = np.array(centre_fn(q[:, :arm.n_arm].T, hands, held_v))
            pts = c.reshape(3, len(tau), -1).transpose(1, 2, 0)  # (samples, spheres, 3)
            out = np.full((len(tau), len(kinds), pts.shape[1]), np.inf)
            for k, o in enumerate(obs):
                idx = allowed[k]
                if idx:
                    d = distance_lower_bounds(o, pts[:, idx])
                    out[:, k, idx] = d - radii[idx] - margins[:, None] - extra[k][:, None]
            if mov_params is not None:  # moving spheres: exact distances at each t_i
                idx = list(moving_pairs)
                d = moving.distances(pts[:, idx])
                out[:, n_static:, idx] = d - radii[idx] - margins[:, None, None]
            return out

        lo, hi = arm.var_lower[:nj], arm.var_upper[:nj]
        blo, bhi = lo - s.thetab_margin, hi + s.thetab_margin
        arm.movement_bounds(blo, bhi)  # e.g. the paper's theta8 = 0 (the spread)
        # Eq. (1) is affine in each thetab_k with a positive weight at every interior
        # sample, so the joint limits along the trajectory are exactly bounds on thetab.
        base = evaluate(tau * s.T, theta0, thetaf, theta0, v0, a0, s.T, s.tb).q
        beta = evaluate(tau * s.T, theta0, thetaf, theta0 + 1.0, v0, a0, s.T, s.tb).q - base
        with np.errstate(invalid="ignore"):
            blo = np.maximum(blo, theta0 + np.max((lo - base) / beta, axis=0))
            bhi = np.minimum(bhi, theta0 + np.min((hi - base) / beta, axis=0))
        if np.any(blo > bhi) or np.any(np.isnan(blo)) or np.any(np.isnan(bhi)):
            LOG.info("Pb: the joint limits admit no bounce posture; full transcription")
            return fallback(None) if fallback is not None else None
        x = np.clip(theta0 if x0 is None else x0, blo, bhi)
        d = clearance(x)
        sel = d < SCREEN
        tries: list[SubproblemResult] = []
        for rnd in range(MAX_ROUNDS):
            chosen = []
            counts: dict[str, int] = {}
            for i in range(len(tau)):
                per: dict[str, list] = {}
                for k, j in zip(*np.nonzero(sel[i]), strict=True):
                    entry = entries[j].copy()
                    entry[-1] += margins[i] + extra[k, i]
                    per.setdefault(kinds[k], []).append((entry, obstacle_params(k, i)))
                for key, items in per.items():
                    counts[key] = max(counts.get(key, 0), len(items))
                chosen.append(per)
            slots = tuple((kind, bucket(c)) for kind, c in sorted(counts.items()))
            prob = self._structure(nj, slots, n_t)
            p = prob.params.pack(theta0=theta0, thetaf=thetaf, v0=v0, a0=a0, T=s.T,
                                 lambdas=lam, hand=hand, slots=prob.pack_slots(chosen))
            lbg, ubg = np.zeros(prob.n_g), np.full(prob.n_g, np.inf)
            if rnd == 0 and x0 is None:
                direct, viol = prob.nlp.check_point(x, p, blo, bhi, lbg, ubg)
                if direct is not None:  # left-out triples clear by SCREEN > PAD
                    return direct
                res = prob.solve(x, p, blo, bhi, lbg, ubg, warm=viol < NEARLY_DIRECT)
            else:
                res = prob.solve(x, p, blo, bhi, lbg, ubg, warm=False)
            tries.append(res)
            LOG.debug("Pb round %d (%s): %s, %d iterations, %.1f ms, obj %.3g", rnd, slots,
                      res.stats.status, res.stats.iterations, 1e3 * res.stats.cpu_s,
                      res.stats.obj)
            if not res.success:
                if fallback is None or res.stats.status == INFEASIBLE:
                    if fallback is not None:
                        LOG.info("Pb: the relaxed problem is locally infeasible (%.2e); "
                                 "the full one is not tried", res.stats.max_violation)
                    return summed(res, tries)
                LOG.info("Pb: relaxed solve failed (%s), solving the full transcription",
                         res.stats.status)
                tries.append(fallback(None))
                return summed(tries[-1], tries)
            d = clearance(res.x)
            missing = ~sel & (d < PAD)
            if not missing.any():
                return summed(res, tries)
            LOG.debug("Pb round %d: %d left-out triples within %.3f m", rnd,
                      int(missing.sum()), PAD)
            sel |= d < ADD
            x = res.x
        LOG.info("Pb: left-out triples still too close after %d rounds", MAX_ROUNDS)
        if fallback is not None:
            tries.append(fallback(x))
            return summed(tries[-1], tries)
        last = tries[-1]
        return summed(replace(last, stats=replace(last.stats, success=False,
                                                   status="Screening_Not_Converged")), tries)

