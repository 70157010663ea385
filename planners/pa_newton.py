"""Newton steps on Pa's target rows: a start point for IPOPT at Pa's optimum.

Pa's optimum usually has the orientation row active (``||c2||^2 = delta``), a few joints at
their limits and no obstacle row active. That cone is narrow (delta = 1e-4: 0.01 rad), so
Newton's method on the row itself converges only from within ~0.01 rad of the answer
(IPOPT spends most of its 7-17 iterations from an IK seed getting there). So the
orientation is first pinned by equalities ``e(x) = t``, the palm axes' components on the
target frame's tangent axes (2 rows, 3 with an x axis), which are well conditioned:

1. ``t = 0``: the axes on target (the IK seed is feasible there);
2. ``t`` on the cone's edge in the direction of the multipliers of ``e`` (the objective's
   sensitivity to ``t``), solved again: now within ~1e-3 rad of the answer;
3. Newton's method on Pa's own row ``||c2||^2 = delta`` from there.

Each stage is Newton's method on the KKT conditions of

    min sum lambda_k (theta0_k - x_k)^2   s.t.   palm point = target (3),
                                                 orientation rows,  x_F fixed at limits,

with the joints at their limits as an active set (a step that crosses a limit fixes the
joint there; a limit whose multiplier has the wrong sign at a KKT point is released).
Where the answer clears every obstacle it is a KKT point of Pa: IPOPT, warm-started there
with its multipliers, confirms it: its optimality test passes at iteration 0
(:mod:`planners.final_screened`, :func:`planners.nlp.ipopt_options`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planners.arm_model import ArmModel
from planners.final_posture import pa_parameters
from planners.linalg import ldl_solve

#: Newton iterations per stage before giving up.
MAX_ITER = 20
#: Largest joint step of one iteration [rad] (a Newton step from far away overshoots).
MAX_STEP = 0.4
#: Converged when the target rows are met to this [m] ...
TOL = 1e-10
#: ... and the Lagrangian's gradient over the free joints is this small.
TOL_GRAD = 1e-8
#: Stages 1 and 2 only aim stage 3: they stop at this many times the tolerances, or after
#: a full step shorter than LOOSE_STEP [rad].
LOOSE = 1e5
LOOSE_STEP = 1e-4


@dataclass(frozen=True)
class NewtonStart:
    """The Newton answer: posture, multipliers of the 4 target rows (CasADi's sign: ``+``
    for an active upper bound), of the joint limits, and how it went."""

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    converged: bool
    iterations: int


def kkt_step(hess: ca.SX, a: ca.SX, act: ca.SX, fixed: ca.SX, g: ca.SX, h: ca.SX
              ) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The Newton step ``(dx, nu, pivot)`` of ``H dx + a^T nu = -g, a dx = -act h`` over the
    free joints, by the augmented Lagrangian form ``M = H + rho a_u^T a_u`` (rows of ``a``
    scaled to unit length, ``rho`` large against ``H``) and its Schur complement. ``pivot``
    is positive iff ``M`` is positive definite, i.e. iff ``H`` is positive definite on the
    null space of the active rows: the inertia of a minimum."""
    free = 1 - fixed
    scale = 1 / (ca.sqrt(ca.sum2(a * a)) + 1e-12)
    au = ca.diag(scale) @ a
    hu = scale * act * h
    rho = 1e4 * (1 + ca.mmax(ca.fabs(ca.diag(hess))))
    mm = ca.diag(free) @ hess @ ca.diag(free) + ca.diag(fixed) + rho * au.T @ au
    r = -free * g - rho * au.T @ hu
    sol, pivot = ldl_solve(mm, ca.horzcat(r, au.T))
    minv_r, minv_at = sol[:, 0], sol[:, 1:]
    schur = au @ minv_at + ca.diag(1 - act)
    nu_u, _ = ldl_solve(schur, au @ minv_r + hu)
    dx = minv_r - minv_at @ nu_u
    return dx, scale * nu_u, pivot


def newton_step(hess: Any, jac: Any, act: Any, fixed: Any, gf: Any, h: Any, nu: Any,
                x: Any, lo: Any, hi: Any, kkt: Callable = kkt_step) -> tuple:
    """One iteration's numbers (SX or MX): the step ``dx`` and new multipliers ``nu_new``
    (:func:`kkt_step`, or ``kkt`` with its signature, over the free joints and the active
    rows ``act`` of ``h``, whose Jacobian is ``jac``), the Lagrangian's gradient ``r`` at
    ``nu``, the error ``err`` (below 1 at a KKT point: the rows to ``TOL``, ``r`` over the
    free joints to ``TOL_GRAD``), the ``pivot`` (positive for the inertia of a minimum),
    the ratio test (per joint, the fraction of the step that takes it to its limit) and the
    step's ``cap`` (``MAX_STEP``)."""
    free = 1 - fixed
    # Fixed joints and unused rows drop out: dx_i = 0, nu_i = 0.
    am = ca.diag(act) @ jac @ ca.diag(free)
    dx, nu_new, pivot = kkt(hess, am, act, fixed, gf, h)
    r = gf + jac.T @ (act * nu)  # the Lagrangian's gradient
    err = ca.fmax(ca.mmax(ca.fabs(act * h)) / TOL, ca.mmax(ca.fabs(free * r)) / TOL_GRAD)
    big = 1e30
    ratio = ca.if_else(dx > 0, (hi - x) / ca.fmax(dx, 1e-300),
                       ca.if_else(dx < 0, (lo - x) / ca.fmin(dx, -1e-300), big))
    ratio = fixed * big + free * ratio
    cap = ca.fmin(1, MAX_STEP / ca.fmax(ca.mmax(ca.fabs(dx)), 1e-300))
    return dx, nu_new, r, ratio, err, pivot, cap


class TargetNewton:
    """Newton's method on Pa's target rows for ``arm`` (built once per arm).

    One iteration is one call of a CasADi function that assembles and solves the KKT
    system of the current active set (passed as masks, so that one function serves every
    active set) and does the ratio test; the active-set updates are a few numpy operations.
    Its parameter vector is :func:`~planners.final_posture.pa_parameters`' (the first block
    of every Pa transcription's), packed from the same values, then the tangent axes, ``t``
    and the joint limits.
    """

    def __init__(self, arm: ArmModel) -> None:
        n = self.n = arm.n_arm
        x, nu = ca.SX.sym("x", n), ca.SX.sym("nu", 6)
        fixed, reg = ca.SX.sym("fixed", n), ca.SX.sym("reg")
        P, (theta0, lam, pos_t, z_t, x_t, o, u1, u2, w_x, delta, hand) = pa_parameters(
            n, arm.n_hand)
        self.params = P
        self._pa = P.symbol.shape[0]
        self._slices = {k: P.index(k) for k in ("approach", "x_axis", "x_weight", "delta")}
        b1, b2, t = ca.SX.sym("b1", 3), ca.SX.sym("b2", 3), ca.SX.sym("t", 3)
        lo, hi = ca.SX.sym("lo", n), ca.SX.sym("hi", n)
        poses = arm.kin.body_poses(arm.model_q(x, hand))
        palm_pos, rot = arm.kin.frame_pose(poses, arm.palm)
        a, b = rot @ u1, rot @ u2
        e = ca.vertcat(ca.dot(a, b1), ca.dot(a, b2), w_x * ca.dot(b, b2))
        c2 = ca.vertcat(a - z_t, w_x * (b - x_t))
        # mode 0: the orientation pinned, e(x) = t; mode 1: Pa's row ||c2||^2 = delta.
        mode = ca.SX.sym("mode")
        h = ca.vertcat(palm_pos + rot @ o - pos_t,
                       (1 - mode) * (e - t) + mode * ca.vertcat(ca.sumsqr(c2) - delta, 0, 0))
        f = ca.sum1(lam * (theta0 - x) ** 2)
        act = ca.vertcat(1, 1, 1, 1, 1 - mode, (1 - mode) * w_x)
        jac, gf = ca.jacobian(h, x), ca.gradient(f, x)
        hess = ca.hessian(f + ca.dot(act * nu, h), x)[0] + reg * ca.SX.eye(n)
        dx, nu_new, r, ratio, err, pivot, cap = newton_step(hess, jac, act, fixed, gf, h, nu,
                                                            x, lo, hi)
        gc = ca.gradient(ca.sumsqr(c2), x)
        # Pa's orientation multiplier: mu grad ||c2||^2 = J_e^T kappa (least squares).
        kappa = ca.jacobian(e, x).T @ nu[3:6]
        mu = (1 - mode) * ca.dot(kappa, gc) / (ca.sumsqr(gc) + 1e-300) + mode * nu[3]
        out = ca.vertcat(dx, nu_new, r, ratio, err, pivot, cap,
                         ca.sumsqr(c2), mu)
        fun = ca.Function("pa_newton", [ca.vertcat(x, nu, fixed, reg),
                                        ca.vertcat(P.symbol, b1, b2, t, lo, hi, mode)], [out])
        # CasADi's buffer interface: a call costs ~1 us instead of ~80 us from Python.
        self._buf, self._eval = fun.buffer()
        self._z = np.zeros(2 * n + 7)
        self._p = np.zeros(self._pa + 10 + 2 * n)
        self._out = np.zeros(out.shape[0])
        self._buf.set_arg(0, memoryview(self._z))
        self._buf.set_arg(1, memoryview(self._p))
        self._buf.set_res(0, memoryview(self._out))

    def _newton(self, x: np.ndarray, fixed: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                keep_nu: bool = False, loose: float = 1.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        """One stage: ``(x, fixed, outputs at the KKT point, iterations)``, or None;
        ``loose`` scales the tolerances."""
        n, z, o = self.n, self._z, self._out
        if not keep_nu:
            z[n:n + 6] = 0.0
        reg, last_reg = 0.0, 0.0
        for it in range(MAX_ITER):
            z[:n], z[n + 6:2 * n + 6], z[2 * n + 6] = x, fixed, reg
            self._eval()
            if not np.isfinite(o[:n + 6]).all():  # the step or the multipliers of a
                return None  # singular system: no start from here; IPOPT from the seed
            if o[3 * n + 6] < loose:  # KKT point of this active set
                lam_x = -o[n + 6:2 * n + 6] * fixed  # CasADi's sign: grad L + lam_x = 0
                wrong = fixed & (((x <= lo) & (lam_x > 0)) | ((x >= hi) & (lam_x < 0)))
                if not wrong.any():
                    return x, fixed, o.copy(), it
                fixed = fixed & ~wrong  # release and iterate again
                continue
            if o[3 * n + 7] <= 0 and reg < 1e6:  # not the inertia of a minimum: regularise
                reg = max(1e-4, last_reg / 3) if reg == 0 else 8 * reg
                continue
            last_reg, reg = reg, 0.0
            ratio = o[2 * n + 6:3 * n + 6]
            j = int(ratio.argmin())
            alpha = min(o[3 * n + 8], ratio[j])
            x = np.clip(x + alpha * o[:n], lo, hi)
            z[n:n + 6] += alpha * (o[n:n + 6] - z[n:n + 6])
            if ratio[j] <= alpha:  # a joint limit blocked the step: fix the joint there
                fixed = fixed.copy()
                fixed[j] = True
            elif loose > 1 and alpha == 1 and np.abs(o[:n]).max() < LOOSE_STEP:
                return x, fixed, o.copy(), it + 1  # a loose stage: close enough, no check
        return None

    def solve(self, x0: np.ndarray, p: np.ndarray, lo: np.ndarray, hi: np.ndarray,
              lam0: np.ndarray | None = None) -> NewtonStart:
        """From ``x0`` (clipped to ``[lo, hi]``), with Pa's parameter values ``p`` (a
        transcription's whole parameter vector will do: the Pa block comes first).
        ``lam0``: the target rows' multipliers of a nearby answer at ``x0``; with its
        orientation row active, Newton runs on Pa's row at once (stage 3)."""
        n, sl, pa = self.n, self._slices, self._pa
        pv = self._p
        pv[:pa] = p[:pa]
        z_t = pv[sl["approach"]]
        full = pv[sl["x_weight"]][0] > 0
        delta = float(pv[sl["delta"]][0])
        if full:
            b1 = pv[sl["x_axis"]].copy()
        else:  # any axis normal to the approach
            b1 = np.cross(z_t, [1.0, 0, 0] if abs(z_t[0]) < 0.9 else [0, 1.0, 0])
        b1 /= np.linalg.norm(b1)
        # ||c2||^2 ~ t^T W t for small tilts t (e1: about b2, e2: about b1, e3: about z).
        w = np.array([2.0, 1.0, 1.0]) if full else np.array([1.0, 1.0, 0.0])
        pv[pa:pa + 6] = np.concatenate([b1, np.cross(z_t, b1)])
        pv[pa + 9:pa + 9 + n], pv[pa + 9 + n:pa + 9 + 2 * n] = lo, hi
        pv[-1] = 0.0
        x = np.clip(np.asarray(x0, dtype=float), lo, hi)
        fixed = (x <= lo) | (x >= hi)
        failed = NewtonStart(x, np.zeros(4), np.zeros(n), False, 0)
        near = active = lam0 is not None and lam0[3] > 0
        if near:  # a nearby answer's orientation row is active: stage 3 at once
            self._z[n:n + 6] = np.concatenate([lam0[:4], [0.0, 0.0]])
            total = 0
        else:
            pv[pa + 6:pa + 9] = 0.0  # stage 1: the axes on target
            got = self._newton(x, fixed, lo, hi, loose=LOOSE)
            if got is None:
                return failed
            x, fixed, out, total = got
            kappa = self._z[n + 3:n + 6] * (w > 0)
            active = np.abs(kappa).max() > 1e-12
        if active:
            if not near:
                # Stage 2: the tilt on the cone's edge along kappa (the objective falls
                # fastest there), ||c2||^2 ~ t^T W t.
                dirn = kappa / np.where(w > 0, w, 1.0)
                pv[pa + 6:pa + 9] = np.sqrt(delta) * dirn / np.sqrt(dirn @ (w * dirn))
                got = self._newton(x, fixed, lo, hi, loose=LOOSE)
                if got is None:
                    return failed
                x, fixed, out, its = got
                total += its
                self._z[n + 3] = out[3 * n + 10]  # Pa's orientation multiplier
                self._z[n + 4:n + 6] = 0.0
            pv[-1] = 1.0  # stage 3: Pa's own row
            got = self._newton(x, fixed, lo, hi, keep_nu=True)
            if got is None:
                return failed
            x, fixed, out, its = got
            total += its
        lam_x = -out[n + 6:2 * n + 6] * fixed
        nu = self._z[n:n + 6]
        mu = float(out[3 * n + 10]) if active else 0.0
        if mu < 0:  # the orientation row would rather be inactive: leave it to IPOPT
            return failed
        if not (np.all(np.isfinite(x)) and np.isfinite(mu)):  # a singular KKT system
            return failed
        return NewtonStart(x.copy(), np.concatenate([nu[:3], [mu]]), lam_x, True, total)
