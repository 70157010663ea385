"""Pa with screened avoidance pairs: the fast setting's transcription of the same problem.

The statement is Pa's (see :mod:`planners.final_posture`): the posture nearest theta0 that
puts the palm on its target, with every obstacle row ``softmin_j g(sphere j, obstacle) >=
0`` over the spheres the reach pruning allows. Only its transcription differs:

1. *Screening*: at the start posture (an IK seed) every allowed (sphere, obstacle) pair is
   evaluated numerically (:func:`~planners.obstacles.implicit_values`, the same formula);
   pairs with ``g < SCREEN`` [m] enter the NLP.
2. *Relaxed solve*: each obstacle row keeps only its screened spheres. A smooth minimum
   over fewer values is larger, so this relaxes the full problem, and its optimum is
   optimal for the full problem whenever it is feasible for it.
3. *Check*: at the solution every full row is evaluated numerically; if one is below
   ``-CHECK_TOL``, the pairs with ``g < ADD`` join and the solve repeats from the last
   solution. After ``MAX_ROUNDS`` failed checks the full transcription decides.

Before IPOPT, Newton's method on the target rows (:mod:`planners.pa_newton`) takes the
start posture to the optimum of Pa without its obstacle rows. Where that posture clears
every obstacle (the usual case: Pa's optimum has no obstacle row active), it is a KKT point
of Pa, and the relaxed solve starts there with its multipliers and IPOPT's polish options
(0 iterations, IPOPT's optimality test passing at the start, instead of 7-17 from an IK
seed); screening then happens at that posture.
Where it collides, Newton's method runs again with the obstacle rows screened there in an
active set (:mod:`planners.pa_rows`): its KKT point of the relaxed problem is polished the
same way (0 iterations instead of 12-40 from the seed on the Panda-like test arm, whose
reaches go round a box), and after a failed check the next round starts the same way from
the last answer. Where Newton fails, or IPOPT does not confirm its answer, the solve starts
at the start posture (at the last answer) as before.

A chain of nearby Pa's (e.g. insertion waypoints) may pass the previous answer as
``start``: the first solve then starts at its posture (Newton from there, else its target
rows' multipliers and IPOPT's warm-start options). If that fails, or lands more than
``CHAIN_JUMP`` from the previous answer, a cold start from the same posture follows (it
keeps the answer on the previous one's branch; the nearer answer is kept), and the IK seeds
only if both fail.

Two refusals come before IPOPT searches, where it would only run to its iteration limit
from every seed: no IK walk, from theta0 or the bank's starts, gets within ``FAR`` of the
target (``Seeds_Far_Off``), or the hand itself cannot be at it
(:mod:`planners.hand_blocked`, ``Hand_Blocked``). The second is checked only where IPOPT
is about to search: a Newton answer that holds (and IPOPT's polish of it) proves the hand
can be there, and the check cost a Panda-like arm's Pa 1.9 ms of its ~9.

A relaxed solve that fails moves on to the next IK seed, as the full Pa does; when no seed
succeeds the failure is the answer (a relaxation that is locally infeasible from every
seed leaves the full problem no better start).

The structure is pose-independent (:mod:`planners.slots`): an obstacle *slot* is an
obstacle's 15 parameters plus a fixed number of sphere *entries* whose centre and radius
are parameters. Only the number of slots per obstacle kind and of entries per slot, rounded
up to a few sizes, shape the NLP, so Pa, Pa1, Pa2 and every later target, held object and
obstacle pose reuse a handful of built solvers. The avoidance rows' curvature is left out
of the exact Hessian (see ``curvature_rows`` in :class:`~planners.nlp.NlpStructure`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import replace

import casadi as ca
import numpy as np

from planners.arm_model import ArmModel
from planners.final_posture import pa_parameters, pa_values
from planners.hand_blocked import BLOCKED_TOL, HandBlock
from planners.ik_seed import IkSeed
from planners.nlp import (
    BufferedCall,
    NlpStructure,
    Refusal,
    SubproblemResult,
    combine_tries,
    refused,
    summed,
    whole_call,
)
from planners.obstacles import (
    N_PARAMS,
    Obstacle,
    implicit,
    implicit_values,
    softmin,
    softmin_values,
)
from planners.pa_newton import NewtonStart, TargetNewton
from planners.pa_rows import RowsNewton
from planners.settings import PlannerSettings
from planners.slots import SphereFrames, far_obstacle, far_point, round_up
from planners.targets import PalmTarget

LOG = logging.getLogger(__name__)

#: Pairs with a constraint value below this at the start posture enter the NLP [m].
SCREEN = 0.03
#: Pairs below this at a solution that failed the check join the NLP [m].
ADD = 0.04
#: A full obstacle row may fall this far below 0 at an accepted solution [m] (IPOPT's
#: constraint tolerance is far tighter; the rows left out differ by ~exp(-sharpness SCREEN)).
CHECK_TOL = 1e-6
#: No sphere (arm, hand or held object) is further than this from any joint axis [m]: a
#: posture change dx moves every sphere by less than LEVER * sum |dx_k|.
LEVER = 2.0
#: A chain's warm start that moves a joint further than this from the nearby answer [rad]
#: is solved cold from there too, and the nearer answer kept: IPOPT's warm-start options
#: (small barrier, small pushes) can wander from a start a few centimetres off the target
#: to another branch (3.5 rad of wrist, seen in a sweep), and the cold start stays.
CHAIN_JUMP = 0.5
#: Relaxed solves per seed before the full transcription decides.
MAX_ROUNDS = 3
#: Pa is not tried where every IK walk (from theta0 and from each of the bank's starts)
#: ends further than this from its target (the walks' task error: metres, and 0.3 per
#: unit of axis error): a target far out of the arm's reach, or turned where the wrist
#: cannot take it. IPOPT then runs to its iteration limit from the seeds and fails
#: (0.1-0.2 s each). Measured 2026-12-24 on every Pa of aros sweep --n 30 --seed 1 (1714
#: Pa's, 167 s of CPU): those IPOPT solved although no walk reached the target (within
#: ``ik_seed.REACHED``) had walks ending at most 0.064 off; 294 that failed had every walk
#: over this (31 s). aros demo and aros demo assembly: none solved so; 60 over this (8.4 s
#: of 72 s). Where the walk from theta0 ends further than this but some of the bank's walks
#: reach the target, IPOPT starts from those first: from the far walk's end it ran to its
#: iteration limit (300 iterations, ~0.15 s) before the bank's seed solved at once (aros
#: demo: the grasp postures' CPU 3.5 -> 1.4 s, median 63 -> 13 ms).
FAR = 0.15
#: Obstacle slots per kind, and entries per slot, are rounded up to one of these.
SLOT_BUCKETS = (1, 2, 4, 6, 8, 12, 16, 24, 32)
ENTRY_BUCKETS = (2, 4, 8, 16, 32, 64)


class SlotFinalProblem:
    """Pa over obstacle slots (see the module docstring), for one layout.

    Args:
        arm: The arm model.
        frames: The sphere frames.
        layout: ``(kind, slots, entries)`` per obstacle kind.
        settings: Planner settings.
    """

    def __init__(self, arm: ArmModel, frames: SphereFrames,
                 layout: tuple[tuple[str, int, int], ...], settings: PlannerSettings) -> None:
        self.arm, self.frames, self.layout, self.settings = arm, frames, layout, settings
        n = arm.n_arm
        x = ca.SX.sym("x", n)
        P, (theta0, lam, pos_t, z_t, x_t, o, u1, u2, w_x, delta, hand) = pa_parameters(
            n, arm.n_hand)
        per = [N_PARAMS + e * frames.width for _, _, e in layout]
        slot_p = P.add("slots", sum(s * w for (_, s, _), w in zip(layout, per, strict=True)))
        pf, palm_pos, rot = frames.positions(x, hand)
        c2 = ca.vertcat(rot @ u1 - z_t, w_x * (rot @ u2 - x_t))
        rows = [palm_pos + rot @ o - pos_t, ca.sumsqr(c2) - delta]
        exp, sharp = settings.body.exponent, settings.body.sharpness
        k = 0
        for (kind, slots, entries), width in zip(layout, per, strict=True):
            for _ in range(slots):
                block = slot_p[k:k + width]
                k += width
                ent = ca.reshape(block[N_PARAMS:], frames.width, entries)
                centres = frames.centres(pf, rot, ent)
                radii = [ent[-1, i] for i in range(entries)]
                rows.append(softmin(implicit(kind, block[:N_PARAMS], centres, radii, exp),
                                    sharp))
        g = ca.vertcat(*rows)
        self.n_g = g.shape[0]
        self.params = P
        self.nlp = NlpStructure("Pa", x, P.symbol, ca.sum1(lam * (theta0 - x) ** 2), g,
                                [0, 1, 2], 0, settings.solver, settings.solver.tol_final,
                                curvature_rows=4, reverse_jacobian=True)
        #: The rows' bounds: the target point, the orientation cone, the obstacle rows.
        self.lbg = np.concatenate([np.zeros(3), [-np.inf], np.zeros(self.n_g - 4)])
        self.ubg = np.concatenate([np.zeros(4), np.full(self.n_g - 4, np.inf)])
        self._rows: RowsNewton | None = None

    @property
    def rows_newton(self) -> RowsNewton:
        """Newton's method on this transcription with its rows in an active set (see
        :mod:`planners.pa_rows`), built on first use."""
        if self._rows is None:
            self._rows = RowsNewton(self.nlp, self.lbg, self.ubg)
        return self._rows

    def pack_slots(self, chosen: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]
                   ) -> np.ndarray:
        """Slot parameters from ``kind -> [(obstacle params (15,), entries (e, F + 7))]``;
        unused slots and entries sit 1 km off their obstacle."""
        out = []
        fw = self.frames.n
        for kind, slots, entries in self.layout:
            items = chosen.get(kind, [])
            for i in range(slots):
                op, ent = items[i] if i < len(items) else (far_obstacle(kind), np.zeros(0))
                block = np.zeros((entries, self.frames.width))
                block[:, fw + 3:fw + 6] = far_point(kind, op)
                if len(ent):
                    block[:len(ent)] = ent
                out.extend([op, block.ravel()])
        return np.concatenate(out) if out else np.zeros(0)


class ScreenedFinalSolver:
    """Solves Pa by screening, relaxed solves and checks (see the module docstring).

    Args:
        model: The MuJoCo model (for the IK seeds).
        arm: The arm model.
        settings: Planner settings.
        cache: Built structures, keyed by ``("final_slots", layout)``.
    """

    def __init__(self, model, arm: ArmModel, settings: PlannerSettings,  # noqa: ANN001
                 cache: dict) -> None:
        self.arm, self.settings, self.cache = arm, settings, cache
        self.frames = SphereFrames(arm)
        self.seed = IkSeed(model, arm)
        self.newton = TargetNewton(arm)
        q, hand = ca.SX.sym("q", arm.n_arm), ca.SX.sym("hand", arm.n_hand)
        geo = arm.geometry(q, hand)
        self._geometry = ca.Function("geometry", [q, hand],
                                     [geo.centres, geo.palm_pos, geo.palm_rot],
                                     ["q", "hand"], ["centres", "palm_pos", "palm_rot"])
        self._geometry_call = BufferedCall(self._geometry)
        self.hand_block = HandBlock(arm, self._geometry_call)
        self.finger_idx = arm.part_index(("finger",))

    def structure(self, layout: tuple[tuple[str, int, int], ...]) -> SlotFinalProblem:
        """The built structure for ``layout`` (built on first use)."""
        key = ("final_slots", layout)
        if key not in self.cache:
            self.cache[key] = SlotFinalProblem(self.arm, self.frames, layout, self.settings)
        return self.cache[key]

    @whole_call
    def solve(self, name: str, theta0: np.ndarray, target: PalmTarget, hand: np.ndarray,
              obstacles: Sequence[Obstacle], pairs: tuple[tuple[int, ...], ...],
              target_obstacle: Obstacle | None = None, held: np.ndarray | None = None,
              x0: np.ndarray | None = None, delta: float | None = None,
              fallback: Callable[[np.ndarray], SubproblemResult] | None = None,
              start: SubproblemResult | None = None) -> SubproblemResult:
        """Pa by screening. Arguments as :meth:`FinalPostureProblem.solve`; ``pairs``: per
        obstacle, the spheres the reach pruning keeps (held-object spheres follow the
        arm's); ``fallback(x0)`` solves the full transcription from ``x0`` when the checks
        keep failing. Starts from ``x0``, else from IK seeds (further seeds only while the
        solves fail). ``start``: a Pa answer for a nearby target (e.g. the previous one of a
        chain), tried first from its posture and target-row multipliers with IPOPT's
        warm-start options, then cold from its posture. The statistics add up the
        iterations of every solve; their CPU and wall time are the whole call's
        (:func:`~planners.nlp.whole_call`)."""
        s, arm, n = self.settings, self.arm, self.arm.n_arm
        hand = np.asarray(hand, dtype=float)
        held_v = np.zeros(0) if held is None else np.asarray(held, dtype=float)
        nh = len(held_v) // 4
        common = pa_values(s, n, theta0, target, delta, hand)
        newton_p = self.newton.params.pack(**common)
        obs = list(obstacles) + ([target_obstacle] if target_obstacle is not None else [])
        held_idx = tuple(range(len(arm.spheres), len(arm.spheres) + nh))
        allowed = [np.array(p + held_idx, dtype=int) for p in pairs]
        if target_obstacle is not None:
            allowed.append(np.array(self.finger_idx, dtype=int))
        radii = np.concatenate([arm.radii, held_v[3::4]])
        checked: list[bool] = []

        def unblocked() -> None:
            """The hand-block check (:mod:`planners.hand_blocked`), once, before IPOPT's
            first search (where a Newton answer holds, the hand can be at the target and
            the check is not needed): raises :class:`~planners.nlp.Refusal` where the
            hand cannot be at the target."""
            if checked:
                return
            checked.append(True)
            slack = self.hand_block.slack(theta0, hand, target, held_v, obs, allowed, radii,
                                          common["delta"], s.body.exponent)
            if slack < -BLOCKED_TOL:
                raise Refusal(refused(name, theta0[:n], "Hand_Blocked", -slack))
        params = [o.params() for o in obs]
        lo, hi = arm.var_lower[:n], arm.var_upper[:n]
        entries = self.frames.entries(radii, held_v)
        exp, sharp = s.body.exponent, s.body.sharpness

        by_kind: dict[str, list[int]] = {}
        for i, o in enumerate(obs):
            by_kind.setdefault(o.kind, []).append(i)
        kind_params = {kind: np.array([params[i] for i in idx])
                       for kind, idx in by_kind.items()}

        # A bound on how fast a row changes as a sphere moves [1/1]: box, cylinder and plane
        # rows are 1-Lipschitz distances, sphere and ellipsoid rows scaled by 1/size.
        smallest = min(radii, default=0.0)
        lipschitz = max([1.0] + [1 / (float(np.min(o.half_sizes)) + smallest) for o in obs
                                 if o.kind in ("sphere", "ellipsoid")])

        def values(x: np.ndarray) -> list[np.ndarray]:
            """Per obstacle, ``g`` of its allowed spheres at posture ``x`` (one vectorised
            evaluation per obstacle kind, against every sphere)."""
            geo, _ = self._geometry_call(q=x, hand=hand)
            rot = geo["palm_rot"].reshape(3, 3, order="F")
            pts = np.vstack([geo["centres"].reshape(-1, 3),  # columns of the 3 x k centres
                             geo["palm_pos"] + held_v.reshape(-1, 4)[:, :3] @ rot.T])
            out: list[np.ndarray] = [np.zeros(0)] * len(obs)
            for kind, idx in by_kind.items():
                v = implicit_values(kind, kind_params[kind], pts, radii, exp)
                for row, i in zip(v, idx, strict=True):
                    out[i] = row[allowed[i]]
            return out

        def on_rows_start(sel: list[np.ndarray], x: np.ndarray, lam4: np.ndarray
                          ) -> NewtonStart | None:
            """Newton's method with the screened rows ``sel`` in an active set
            (:mod:`planners.pa_rows`) from ``x`` and the target rows' multipliers ``lam4``:
            its answer, or None where it fails."""
            prob, p = self._pack(obs, params, allowed, sel, entries, common)
            got = prob.rows_newton.solve(x, p, lo, hi,
                                         np.concatenate([lam4, np.zeros(prob.n_g - 4)]))
            if not got.converged:
                LOG.debug("%s: Newton with the obstacle rows failed", name)
            return got if got.converged else None

        def relaxed(start: np.ndarray, warm: SubproblemResult | None = None,
                    with_rows: bool = True) -> SubproblemResult:
            """Screened solves from ``start`` (the first with warm-start options and the
            target rows' multipliers of ``warm``, if given), then the fallback if the checks
            keep failing: the last answer, with the iterations of all rounds.
            Where the obstacle-free optimum collides, the first solve starts at Newton's
            answer with the obstacle rows in (``with_rows``), else at ``start``."""
            x = np.clip(start, lo, hi)
            newton = self.newton.solve(x, newton_p, lo, hi,
                                       None if warm is None else warm.lam_g[:4])
            on_rows = False  # the start is Newton's with obstacle rows active
            if newton.converged:
                gv = values(newton.x)
                rows = [softmin_values(v, sharp) for v in gv if v.size]
                if not rows or min(rows) > 0:  # a KKT point of Pa: start there
                    x, margin = newton.x, min(rows, default=np.inf)
                else:
                    got = on_rows_start([v < SCREEN for v in gv], newton.x, newton.lam_g) \
                        if with_rows else None
                    if got is not None:
                        x, newton, margin, on_rows = got.x, got, 0.0, True
                    else:
                        LOG.debug("%s: the obstacle-free optimum collides (a row at %.2e m); "
                                  "IPOPT from the start", name, min(rows))
                        newton, gv = None, values(x)
            else:
                newton, gv = None, values(x)
            sel = [v < SCREEN for v in gv]
            rounds: list[SubproblemResult] = []
            for rnd in range(MAX_ROUNDS):
                if rnd > 0 and with_rows:  # from the last answer, with the rows that joined
                    got = on_rows_start(sel, x, rounds[-1].lam_g[:4])
                    if got is not None:
                        x, newton, on_rows = got.x, got, True
                prob, p = self._pack(obs, params, allowed, sel, entries, common)
                lbg, ubg = prob.lbg, prob.ubg
                if newton is not None and (rnd == 0 or on_rows):
                    lam_g = newton.lam_g if on_rows else np.concatenate(
                        [newton.lam_g, np.zeros(prob.n_g - 4)])
                    res = prob.nlp.solve(x, p, lo, hi, lbg, ubg, lam_g, newton.lam_x,
                                         warm="polish")
                    if on_rows and not res.success:  # IPOPT does not take it: as before
                        LOG.debug("%s: the polish of Newton's answer with the rows failed "
                                  "(%s); IPOPT from the %s", name, res.stats.status,
                                  "start" if rnd == 0 else "last answer")
                        if rnd == 0:
                            again = relaxed(start, warm, with_rows=False)
                            return summed(again, [res, again])
                        rounds.append(res)
                        unblocked()
                        res = prob.nlp.solve(rounds[-2].x, p, lo, hi, lbg, ubg)
                elif rnd == 0 and warm is not None:  # the target rows' multipliers carry over
                    unblocked()
                    lam_g = np.concatenate([warm.lam_g[:4], np.zeros(prob.n_g - 4)])
                    res = prob.nlp.solve(x, p, lo, hi, lbg, ubg, lam_g, warm.lam_x, warm=True)
                else:
                    unblocked()
                    res = prob.nlp.solve(x, p, lo, hi, lbg, ubg)
                if not res.success:
                    rounds.append(res)
                    return summed(rounds[-1], rounds)
                if rnd == 0 and newton is not None and \
                        margin > lipschitz * LEVER * np.abs(res.x - x).sum():
                    # IPOPT stayed so close to the Newton answer that no row can have lost
                    # its margin there: they all still hold.
                    rows, gv = [], []
                else:
                    gv = values(res.x)
                    rows = [softmin_values(v, sharp) for v in gv if v.size]
                ok = not rows or min(rows) >= -CHECK_TOL
                rounds.append(res)
                if ok:
                    return summed(rounds[-1], rounds)
                LOG.debug("%s round %d: a full obstacle row is %.2e m below 0", name, rnd,
                          min(rows))
                sel = [m | (v < ADD) for m, v in zip(sel, gv, strict=True)]
                x, newton, on_rows = res.x, None, False
            LOG.info("%s: full obstacle rows still violated after %d screened solves", name,
                     MAX_ROUNDS)
            last = rounds[-1]
            rounds[-1] = replace(last, stats=replace(last.stats, success=False,
                                                     status="Screening_Not_Converged"))
            if fallback is not None:
                rounds.append(fallback(x))
            return summed(rounds[-1], rounds)

        tries: list[SubproblemResult] = []
        if start is not None:  # a nearby answer; the IK seeds if it fails from there
            tries.append(relaxed(start.x[:n], start))
            far = tries[-1].success and np.abs(tries[-1].x - start.x[:n]).max() > CHAIN_JUMP
            if not tries[-1].success or far:  # cold from the same posture (no multipliers)
                LOG.debug("%s: warm start %s, a cold start from there", name,
                          "went far" if far else f"failed ({tries[-1].stats.status})")
                tries.append(relaxed(start.x[:n]))
            if tries[-1].success:
                best = combine_tries(tries)
                return replace(best, stats=replace(best.stats, name=name))
            LOG.debug("%s: the nearby answer's posture failed (%s), trying the IK seeds",
                      name, tries[-1].stats.status)
        stop = s.solver.ik_seed_tol
        more = None  # the bank's seeds that reach the target (walked once)
        if x0 is not None:
            starts = [x0]
        else:
            first, err = self.seed.solve(theta0[:n], hand, target, tol=stop)
            starts = [first]
            if err > FAR:  # far off from theta0: does any of the bank's walks get near?
                more, least = self.seed.bank_seeds(theta0[:n], hand, target, stop=stop)
                if least > FAR:
                    tries.append(refused(name, first, "Seeds_Far_Off", min(err, least)))
                    best = combine_tries(tries)
                    return replace(best, stats=replace(best.stats, name=name))
                if more:  # the bank's walks that reach it first, the walk from theta0 last
                    starts, more = [*more, first], []
        k = 0
        while k < len(starts):
            tries.append(relaxed(starts[k]))
            if tries[-1].success:
                break
            if x0 is None and k == 0:
                if more is None:
                    more = self.seed.bank_seeds(theta0[:n], hand, target, stop=stop)[0]
                starts += more
            k += 1
        best = combine_tries(tries)
        return replace(best, stats=replace(best.stats, name=name))

    def _pack(self, obs: list[Obstacle], params: list[np.ndarray], allowed: list[np.ndarray],
              sel: list[np.ndarray], entries: np.ndarray, common: dict
              ) -> tuple[SlotFinalProblem, np.ndarray]:
        """The structure for the selected pairs and its parameter vector."""
        chosen: dict[str, list] = {}
        for i, o in enumerate(obs):
            idx = allowed[i][sel[i]]
            if len(idx):
                chosen.setdefault(o.kind, []).append((params[i], entries[idx]))
        layout = tuple((kind, round_up(len(items), SLOT_BUCKETS),
                        round_up(max(len(e) for _, e in items), ENTRY_BUCKETS))
                       for kind, items in sorted(chosen.items()))
        prob = self.structure(layout)
        return prob, prob.params.pack(**common, slots=prob.pack_slots(chosen))

