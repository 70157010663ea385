"""Damped-least-squares inverse kinematics that seeds the final-posture NLP (on the
planner's kinematics, which come from the MuJoCo model).

From a start posture it walks the palm to the target position and the palm z (and
optionally x) axis to the target axes, clamping to the joint limits. Several starts
(theta0 first, then a fixed low-discrepancy bank over the joint ranges) give several
candidate seeds, ordered by their distance from theta0: the NLP decides among them.
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np

from planners.arm_model import ArmModel
from planners.linalg import ldl_solve
from planners.nlp import BufferedCall
from planners.targets import PalmTarget

#: A walk whose task error ends below this reaches the target (weighted: metres, and 0.3
#: per unit of axis error).
REACHED = 1e-3


def _primes(count: int) -> list[int]:
    out: list[int] = []
    k = 2
    while len(out) < count:
        if all(k % p for p in out):
            out.append(k)
        k += 1
    return out


def _halton(n: int, dim: int) -> np.ndarray:
    primes = _primes(dim)
    out = np.zeros((n, dim))
    for j, b in enumerate(primes):
        for i in range(n):
            f, r, k = 1.0, 0.0, i + 1
            while k > 0:
                f /= b
                r += f * (k % b)
                k //= b
            out[i, j] = r
    return out


class IkSeed:
    """DLS IK for the palm site of ``arm`` (``model``: the MuJoCo model it comes from)."""

    def __init__(self, model: mujoco.MjModel, arm: ArmModel, bank: int = 12) -> None:
        self.model = model
        self.arm = arm
        self.lower, self.upper = arm.sampling_range(arm.n_arm)
        self.bank = self.lower + _halton(bank, arm.n_arm) * (self.upper - self.lower)
        self._fn: BufferedCall | None = None
        self._step_fn: BufferedCall | None = None

    def _task(self) -> tuple[list[ca.SX], ca.SX, ca.SX]:
        """Symbols ``[q, hand, point, u1, u2]``, the task (9) and its Jacobian (dense)."""
        arm = self.arm
        q, hand = ca.SX.sym("q", arm.n_arm), ca.SX.sym("hand", arm.n_hand)
        pt, u1, u2 = (ca.SX.sym(n, 3) for n in ("point", "u1", "u2"))
        poses = arm.kin.body_poses(arm.model_q(q, hand))
        pos, rot = arm.kin.frame_pose(poses, arm.palm)
        task = ca.vertcat(pos + rot @ pt, rot @ u1, rot @ u2)
        return [q, hand, pt, u1, u2], task, ca.densify(ca.jacobian(task, q))

    def _task_function(self) -> BufferedCall:
        """``(q, hand, point, u1, u2) -> (task, jac)``: the palm point ``point`` (palm frame)
        and axes ``u1``, ``u2`` in the world, stacked (9), and their Jacobian in the arm
        joints (9 x n, dense, column-major), from the planner's own kinematics of the model."""
        if self._fn is None:
            syms, task, jac = self._task()
            self._fn = BufferedCall(ca.Function("ik_task", syms, [task, jac],
                                                ["q", "hand", "point", "u1", "u2"],
                                                ["task", "jac"]))
        return self._fn

    def _step_function(self) -> BufferedCall:
        """One damped-least-squares step as one buffered CasADi call (~4x cheaper than the
        task function plus the step's numpy algebra from Python): ``(q, hand, point, u1,
        u2, want, w, damping, step) -> (q_next, err)``, ``err`` the weighted task error at
        ``q``; the step ``(J^T J + damping^2 I)^-1 J^T e`` (weighted rows; rows of weight 0
        drop out), shortened to ``step`` [rad] and clipped to the joint limits."""
        if self._step_fn is None:
            syms, task, jac = self._task()
            q = syms[0]
            want, w = ca.SX.sym("want", 9), ca.SX.sym("w", 9)
            damping, step = ca.SX.sym("damping"), ca.SX.sym("step")
            err = w * (want - task)
            jw = ca.diag(w) @ jac
            n = q.shape[0]
            dq, _ = ldl_solve(jw.T @ jw + damping**2 * ca.SX.eye(n), jw.T @ err)
            norm = ca.norm_2(dq)
            dq = dq * ca.if_else(norm > step, step / ca.fmax(norm, 1e-300), 1.0)
            q_next = ca.fmin(ca.fmax(q + dq, self.lower), self.upper)
            self._step_fn = BufferedCall(ca.Function(
                "ik_step", [*syms, want, w, damping, step], [q_next, ca.norm_2(err)],
                ["q", "hand", "point", "u1", "u2", "want", "w", "damping", "step"],
                ["q_next", "err"]))
        return self._step_fn

    def solve(self, start: np.ndarray, hand: np.ndarray, target: PalmTarget, iters: int = 60,
              damping: float = 0.05, step: float = 0.3,
              tol: float = 1e-6) -> tuple[np.ndarray, float]:
        """A posture from ``start`` that puts the palm at the target, and its task error
        (weighted: metres, and 0.3 per unit of axis error); stops below ``tol``."""
        q = np.clip(np.array(start, dtype=float), self.lower, self.upper)
        fn = self._step_function()
        args, res = fn.args, fn.res
        args["hand"][:] = hand
        args["point"][:], args["u1"][:] = target.point, target.approach_palm
        args["u2"][:] = target.x_axis_palm
        x_axis = target.x_axis
        args["want"][:] = np.concatenate([target.position, target.approach,
                                          np.zeros(3) if x_axis is None else x_axis])
        # metres vs. unit axes; without an x axis its rows drop out
        args["w"][:] = [1.0] * 3 + [0.3] * 3 + ([0.3] * 3 if x_axis is not None else [0.0] * 3)
        args["damping"][:], args["step"][:] = damping, step
        err_norm = np.inf
        for _ in range(iters):
            args["q"][:] = q
            fn.evaluate()
            err_norm = float(res["err"][0])
            if err_norm < tol:
                break
            q = res["q_next"].copy()
        return q, err_norm

    def candidates(self, theta0: np.ndarray, hand: np.ndarray, target: PalmTarget,
                   count: int = 3, tol: float = REACHED,
                   stop: float = 1e-6) -> list[np.ndarray]:
        """Up to ``count`` seeds: the one from theta0, then bank seeds that reach the
        target (task error < ``tol``), nearest to theta0 first; each walk stops below
        ``stop``."""
        first, _ = self.solve(theta0, hand, target, tol=stop)
        return [first] + self.bank_seeds(theta0, hand, target, count - 1, tol, stop)[0]

    def bank_seeds(self, theta0: np.ndarray, hand: np.ndarray, target: PalmTarget,
                   count: int = 2, tol: float = REACHED, stop: float = 1e-6
                   ) -> tuple[list[np.ndarray], float]:
        """Up to ``count`` bank seeds that reach the target (task error < ``tol``), nearest
        to theta0 first, and the smallest task error of all the bank's walks."""
        found, least = [], np.inf
        for start in self.bank:
            q, err = self.solve(start, hand, target, tol=stop)
            least = min(least, err)
            if err < tol:
                found.append(q)
        found.sort(key=lambda q: float(np.sum((q - theta0) ** 2)))
        return found[:count], least
