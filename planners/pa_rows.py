"""Newton's method on a screened Pa's KKT conditions, its obstacle rows in an active set.

Where Pa's obstacle-free optimum (:mod:`planners.pa_newton`) collides, Pa's optimum has an
obstacle row active, and IPOPT from an IK seed took 12-40 iterations to it (the Panda-like
arm of ``scripts/bench_any_arm.py`` every time: its reaches go round a box below the
straight line). This takes the obstacle-free optimum to a KKT point of the screened
(relaxed) problem instead, for IPOPT to confirm in its polish mode, as the obstacle-free
one is. Each iteration is a Newton step on

    min f(x)   s.t.   g_i(x) = b_i  for the active rows i,   x_F fixed at their limits,

the active rows being the target rows, the orientation row where its multiplier is
positive, and the obstacle rows the posture violates; ``b_i`` is the row's bound. The
Hessian is the one IPOPT gets (the objective's and the target rows' curvature, not the
obstacle rows': see ``curvature_rows`` in :class:`~planners.nlp.NlpStructure`), so
convergence is linear rather than quadratic (about a decade every one or two
iterations). At a KKT point of the active set, rows whose multiplier has the wrong sign
leave it and the most violated inactive row joins it (a joint limit likewise, as in
:mod:`planners.pa_newton`); a KKT point where nothing changes is the answer.

Any failure (a singular system, no convergence within ``MAX_ITER``, more than
``MAX_CHANGES`` changes of the active set or a return to an active set left before, a
reduced Hessian that stays indefinite) is reported as not converged, and the caller solves
Pa from the seed as before. Measured on ``aros demo``: of the 32 Pa's whose obstacle-free
optimum collides, 9 converge here (about 1 ms each) and 23 fail (3 ms each, mostly where
the orientation row's multiplier is large and the Hessian without the obstacle rows'
curvature is indefinite, or the convergence too slow); on the Panda-like arm every one
converges, in 11-24 iterations.
"""

from __future__ import annotations

import functools
import logging

import casadi as ca
import numpy as np

from planners.nlp import BufferedCall, NlpStructure
from planners.pa_newton import NewtonStart, kkt_step, newton_step

LOG = logging.getLogger(__name__)

#: Newton iterations before giving up.
MAX_ITER = 30
#: The active set is first checked where the KKT conditions hold to this many times their
#: tolerances (a row that joins or leaves then costs fewer iterations).
LOOSE = 1e4
#: Iterations whose reduced Hessian is indefinite before giving up (the obstacle rows'
#: curvature, left out, then matters: the regularised steps crawl).
MAX_INDEFINITE = 4
#: Changes of the active set (rows and joint limits) before giving up.
MAX_CHANGES = 6
#: An inactive row may be violated by this much at an answer (IPOPT's constraint
#: tolerance is tighter; the polish then restores it) [m or 1].
FEASIBLE_TOL = 1e-9


@functools.cache
def _kkt_function(n: int, m: int) -> ca.Function:
    """:func:`~planners.pa_newton.kkt_step` for ``n`` variables and ``m`` rows, in SX."""
    hess, a = ca.SX.sym("hess", n, n), ca.SX.sym("a", m, n)
    act, fixed, g, h = ca.SX.sym("act", m), ca.SX.sym("fixed", n), ca.SX.sym("g", n), \
        ca.SX.sym("h", m)
    return ca.Function("kkt_step", [hess, a, act, fixed, g, h],
                       list(kkt_step(hess, a, act, fixed, g, h)))


class RowsNewton:
    """Newton's method on the KKT conditions of one built Pa transcription (``nlp``, fast
    mode: its reverse-mode Jacobian and partial Hessian are reused, not derived again).

    Args:
        nlp: The transcription (``x``: the arm's joints, objective
            ``sum lambda_k (theta0_k - x_k)^2`` with theta0 and lambda the first two
            parameter blocks, as :func:`~planners.final_posture.pa_parameters` packs them).
        lbg, ubg: The rows' bounds (every row has at least one finite bound).
    """

    def __init__(self, nlp: NlpStructure, lbg: np.ndarray, ubg: np.ndarray) -> None:
        n, m = nlp.n, len(lbg)
        self.n, self.m = n, m
        self.lbg, self.ubg = np.asarray(lbg, dtype=float), np.asarray(ubg, dtype=float)
        self.equality = self.lbg == self.ubg
        x, p = ca.MX.sym("x", n), ca.MX.sym("p", nlp.n_params)
        nu, act, fixed = ca.MX.sym("nu", m), ca.MX.sym("act", m), ca.MX.sym("fixed", n)
        reg, bound = ca.MX.sym("reg"), ca.MX.sym("bound", m)
        lo, hi = ca.MX.sym("lo", n), ca.MX.sym("hi", n)
        g, jac = nlp.jac_g_function(x, p)
        hess = ca.densify(nlp.hess_lag_function(x, p, 1.0, nu))  # the upper triangle
        hess = hess + hess.T - ca.diag(ca.diag(hess)) + reg * ca.MX.eye(n)
        theta0, lam = p[:n], p[n:2 * n]
        gf = -2 * lam * (theta0 - x)
        h = g - bound
        dx, nu_new, r, ratio, err, pivot, cap = newton_step(
            hess, ca.densify(jac), act, fixed, gf, h, nu, x, lo, hi, kkt=_kkt_function(n, m))
        fun = ca.Function("pa_rows", [x, p, nu, act, fixed, reg, bound, lo, hi],
                          [ca.vertcat(dx, nu_new, r, ratio, err, pivot, cap, g)],
                          ["x", "p", "nu", "act", "fixed", "reg", "bound", "lo", "hi"],
                          ["out"])
        self._call = BufferedCall(fun)
        self._args = self._call.args
        self._out = self._call.res["out"]

    def _evaluate(self) -> np.ndarray:
        self._call.evaluate()
        return self._out

    def solve(self, x0: np.ndarray, p: np.ndarray, lo: np.ndarray, hi: np.ndarray,
              nu0: np.ndarray) -> NewtonStart:
        """From ``x0`` (clipped to ``[lo, hi]``) with the rows' multipliers ``nu0``
        (CasADi's sign: ``+`` at an upper bound, ``-`` at a lower one; the equality rows'
        and those of a nearby answer's active rows). Rows start active where they are
        equalities, their multiplier is non-zero, or ``x0`` violates them."""
        n, m, a = self.n, self.m, self._args
        lbg, ubg, eq = self.lbg, self.ubg, self.equality
        x = np.clip(np.asarray(x0, dtype=float), lo, hi)
        a["p"][:], a["lo"][:], a["hi"][:] = p, lo, hi
        nu = np.asarray(nu0, dtype=float).copy()
        fixed = (x <= lo) | (x >= hi)
        failed = NewtonStart(x, np.zeros(m), np.zeros(n), False, 0)
        g = self._evaluate_at(x)[3 * n + m + 3:].copy()
        act = eq | (nu != 0) | (g < lbg) | (g > ubg)
        # The bound an active inequality is held at: the finite one, or where both are,
        # the one its multiplier or violation points to.
        upper = np.isfinite(ubg) & (~np.isfinite(lbg) | (nu > 0) | (g > ubg))
        reg, last_reg, changes = 0.0, 0.0, 0
        checked = False  # the active set was checked at a loose KKT point
        seen = {(act.tobytes(), fixed.tobytes())}  # the active sets tried
        indefinite = 0  # iterations whose Hessian had to be regularised
        for it in range(MAX_ITER):
            a["x"][:], a["nu"][:], a["act"][:] = x, nu * act, act
            a["fixed"][:], a["reg"][0] = fixed, reg
            a["bound"][:] = np.where(act, np.where(upper, ubg, lbg), 0.0)
            o = self._evaluate()
            if not np.isfinite(o[:n + m]).all():
                LOG.debug("a singular system at iteration %d", it)
                return failed
            g = o[3 * n + m + 3:]
            kkt = o[3 * n + m] < 1  # a KKT point of this active set
            if kkt or (not checked and o[3 * n + m] < LOOSE):
                lam_x = -o[n + m:2 * n + m] * fixed  # CasADi's sign: grad L + lam_x = 0
                wrong_x = fixed & (((x <= lo) & (lam_x > 0)) | ((x >= hi) & (lam_x < 0)))
                wrong = act & ~eq & np.where(upper, nu < 0, nu > 0)
                slack = np.where(act | eq, 0.0, np.maximum(lbg - g, g - ubg))
                worst = int(slack.argmax())
                if not (wrong_x.any() or wrong.any() or slack[worst] > FEASIBLE_TOL):
                    if kkt:
                        lam = np.where(act, nu, 0.0)
                        return NewtonStart(x.copy(), lam, lam_x, True, it)
                    checked = True  # the set holds near its KKT point: converge it
                else:
                    changes += 1
                    if changes > MAX_CHANGES:
                        LOG.debug("more than %d changes of the active set", MAX_CHANGES)
                        return failed
                    fixed = fixed & ~wrong_x
                    act = act & ~wrong
                    nu[wrong] = 0.0
                    if slack[worst] > FEASIBLE_TOL and not wrong.any():
                        act[worst], upper[worst] = True, bool(g[worst] > ubg[worst])
                    sets = (act.tobytes(), fixed.tobytes())
                    if sets in seen:  # back to an active set left before: a cycle
                        LOG.debug("the active set cycles")
                        return failed
                    seen.add(sets)
                    checked = False
                    continue
            if o[3 * n + m + 1] <= 0 and reg == 0:
                indefinite += 1
                if indefinite > MAX_INDEFINITE:
                    LOG.debug("the reduced Hessian stays indefinite")
                    return failed
            if o[3 * n + m + 1] <= 0 and reg < 1e6:  # not the inertia of a minimum
                # The obstacle rows' curvature, left out, can be large (a pivot of -50 seen
                # on the Panda-like arm): start at the pivot's size, not at 1e-4.
                reg = max(1e-4, last_reg / 3, -o[3 * n + m + 1]) if reg == 0 else 8 * reg
                continue
            last_reg, reg = reg, 0.0
            ratio = o[2 * n + m:3 * n + m]
            j = int(ratio.argmin())
            alpha = min(o[3 * n + m + 2], ratio[j])
            x = np.clip(x + alpha * o[:n], lo, hi)
            nu = nu * act + alpha * (o[n:n + m] - nu * act)
            if ratio[j] <= alpha:  # a joint limit blocked the step: fix the joint there
                fixed = fixed.copy()
                fixed[j] = True
        LOG.debug("no KKT point in %d iterations (%d changes of the active set)", MAX_ITER,
                  changes)
        return failed

    def _evaluate_at(self, x: np.ndarray) -> np.ndarray:
        """One evaluation at ``x`` (no rows active, no step taken)."""
        a = self._args
        a["x"][:], a["nu"][:], a["act"][:], a["fixed"][:] = x, 0.0, 0.0, 1.0
        a["reg"][0], a["bound"][:] = 0.0, 0.0
        return self._evaluate()
