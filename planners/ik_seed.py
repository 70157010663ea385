"""Damped-least-squares inverse kinematics (on MuJoCo) that seeds the final-posture NLP.

From a start posture it walks the palm to the target position and the palm z (and
optionally x) axis to the target axes, clamping to the joint limits. Several starts
(theta0 first, then a fixed low-discrepancy bank over the joint ranges) give several
candidate seeds, ordered by their distance from theta0: the NLP decides among them.
"""

from __future__ import annotations

import mujoco
import numpy as np

from planners.arm_model import ArmModel
from planners.targets import PalmTarget


def _halton(n: int, dim: int) -> np.ndarray:
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37][:dim]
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
    """DLS IK for the palm site of ``arm``; a private ``MjData`` is kept for speed."""

    def __init__(self, model: mujoco.MjModel, arm: ArmModel, bank: int = 12) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.arm = arm
        joints = [model.joint(j) for j in arm.arm.driven_joints]
        self.qadr = np.array([j.qposadr[0] for j in joints])
        self.dadr = np.array([j.dofadr[0] for j in joints[:arm.n_arm]])
        self.site = model.site(arm.arm.palm_site).id
        self.lower = np.nan_to_num(arm.var_lower[:arm.n_arm], neginf=-np.pi)
        self.upper = np.nan_to_num(arm.var_upper[:arm.n_arm], posinf=np.pi)
        self.bank = self.lower + _halton(bank, arm.n_arm) * (self.upper - self.lower)
        self._jp = np.zeros((3, model.nv))
        self._jr = np.zeros((3, model.nv))

    def _task(self, q: np.ndarray, hand_q: np.ndarray, target: PalmTarget
              ) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        d.qpos[self.qadr] = np.concatenate([q, hand_q])
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        mujoco.mj_jacSite(self.model, d, self._jp, self._jr, self.site)
        rot = d.site_xmat[self.site].reshape(3, 3)
        jr = self._jr[:, self.dadr]

        def cross(v: np.ndarray) -> np.ndarray:
            return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])

        pt, u1, u2 = rot @ target.point, rot @ target.approach_palm, rot @ target.x_axis_palm
        task = np.concatenate([d.site_xpos[self.site] + pt, u1, u2])
        jac = np.vstack([self._jp[:, self.dadr] - cross(pt) @ jr, -cross(u1) @ jr,
                         -cross(u2) @ jr])
        return task, jac

    def solve(self, start: np.ndarray, hand: np.ndarray, target: PalmTarget, iters: int = 60,
              damping: float = 0.05, step: float = 0.3) -> tuple[np.ndarray, float]:
        """A posture from ``start`` that puts the palm at the target, and its task error."""
        q = np.clip(np.array(start, dtype=float), self.lower, self.upper)
        hand_q = self.arm.model_q_numeric(np.concatenate([q, hand]))[0, self.arm.n_arm:]
        x_axis = target.x_axis
        rows = slice(0, 9) if x_axis is not None else slice(0, 6)
        want = np.concatenate([target.position, target.approach,
                               np.zeros(3) if x_axis is None else x_axis])
        w = np.array([1.0] * 3 + [0.3] * 6)  # metres vs. unit axes
        err_norm = np.inf
        for _ in range(iters):
            task, jac = self._task(q, hand_q, target)
            err = ((want - task) * w)[rows]
            err_norm = float(np.linalg.norm(err))
            if err_norm < 1e-6:
                break
            jw = (jac * w[:, None])[rows]
            dq = jw.T @ np.linalg.solve(jw @ jw.T + damping**2 * np.eye(jw.shape[0]), err)
            norm = np.linalg.norm(dq)
            if norm > step:
                dq *= step / norm
            q = np.clip(q + dq, self.lower, self.upper)
        return q, err_norm

    def candidates(self, theta0: np.ndarray, hand: np.ndarray, target: PalmTarget,
                   count: int = 3, tol: float = 1e-3) -> list[np.ndarray]:
        """Up to ``count`` seeds: the one from theta0, then bank seeds that reach the
        target (task error < ``tol``), nearest to theta0 first."""
        first, _ = self.solve(theta0, hand, target)
        found = []
        for start in self.bank:
            q, err = self.solve(start, hand, target)
            if err < tol:
                found.append(q)
        found.sort(key=lambda q: float(np.sum((q - theta0) ** 2)))
        return [first] + found[:count - 1]
