"""Independent verification of a plan: true geom distances from MuJoCo.

The plan is sampled densely (``density`` x N_T per phase); at each sample the driven joints
(and a held object's free joint) are set in a private ``MjData``, ``mj_kinematics`` runs,
and ``mj_geomDistance`` measures every pair (robot geom, scene geom) that MuJoCo would let
collide (contype/conaffinity, body excludes) and whose bounding spheres come within range.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from planners.obstacles import geoms_of, subtree_bodies
from planners.plan import Phase, Verification

RANGE = 0.05  # distances beyond this are reported as this [m]
REFINE = 0.02  # samples closer than this to something get neighbours in between [m]
REFINE_STEPS = 8  # extra samples per sample interval around a close sample


def _colliding(model: mujoco.MjModel, bodies: set[int]) -> np.ndarray:
    return np.array(geoms_of(model, bodies), dtype=int)


class PlanVerifier:
    """Checks plans of one arm against everything else in the model.

    Args:
        model: The MuJoCo model.
        arm_root_body: The first moving body of the arm (its subtree is the robot side).
        palm_body: The body that carries the palm site (a held object moves with it).
    """

    def __init__(self, model: mujoco.MjModel, arm_root_body: int, palm_body: int) -> None:
        self.model = model
        self.palm_body = palm_body
        self.data = mujoco.MjData(model)
        self.arm_bodies = subtree_bodies(model, arm_root_body)
        self.robot = _colliding(model, self.arm_bodies)
        excl = {int(s) for s in model.exclude_signature}
        self._excluded = excl

    def _allowed(self, g1: int, g2: int) -> bool:
        m = self.model
        if not ((m.geom_contype[g1] & m.geom_conaffinity[g2])
                or (m.geom_contype[g2] & m.geom_conaffinity[g1])):
            return False
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        if b1 == b2 or int(m.body_parentid[b1]) == b2 or int(m.body_parentid[b2]) == b1:
            return False
        return ((b1 << 16) + b2) not in self._excluded and ((b2 << 16) + b1) not in self._excluded

    def verify(self, data: mujoco.MjData, phases: Sequence[Phase], n_t: int,
               density: int = 10, target_body: int | None = None,
               held_body: int | None = None, contact_window: float = 0.1,
               margin: float = 0.0) -> Verification:
        """Check ``phases`` in the scene state of ``data`` (other bodies where they are now).

        Args:
            target_body: Grasp target; its contact with the robot in the last
                ``contact_window`` fraction of the last phase is the intended one.
            held_body: A held object (free joint) carried rigidly with the palm; its
                contacts with the robot, and with anything in the last ``contact_window``
                of the last phase (the insertion), are intended.
            contact_window: Fraction of the last phase where those contacts are intended.
            margin: The clearance a collision-free plan needs [m] (the target's is 0).
        """
        m, d = self.model, self.data
        d.qpos[:] = data.qpos
        d.mocap_pos[:] = data.mocap_pos
        d.mocap_quat[:] = data.mocap_quat
        mujoco.mj_kinematics(m, d)
        joints = [m.joint(j) for j in phases[0].joints]
        qadr = np.array([j.qposadr[0] for j in joints])
        moving = set(self.arm_bodies)
        held_geoms = np.zeros(0, dtype=int)
        held_rel = None
        if held_body is not None:
            jid = m.body_jntadr[held_body]
            palm_body = self.palm_body
            held_rel = self._relative(held_body, palm_body)
            held_adr = m.jnt_qposadr[jid]
            held_geoms = _colliding(m, {held_body})
            moving.add(held_body)
        target_geoms = set() if target_body is None else set(
            _colliding(m, {target_body}).tolist())
        scene = _colliding(m, set(range(m.nbody)) - moving)
        movers = np.concatenate([self.robot, held_geoms])
        pairs_ok = {(int(a), int(b)) for a in movers for b in scene if self._allowed(a, b)}
        best = [np.inf, ("", 0.0, "", "")]
        tbest = [np.inf]
        ibest = [np.inf]
        fromto = np.zeros(6)
        count = 0

        def check(ph: Phase, t: float, q: np.ndarray, last: bool) -> float:
            """Distances at one sample; returns the nearest (unintended) one."""
            nonlocal count
            d.qpos[qadr] = q
            if held_rel is not None:
                mujoco.mj_kinematics(m, d)
                pos, quat = self._carry(palm_body, held_rel)
                d.qpos[held_adr:held_adr + 3] = pos
                d.qpos[held_adr + 3:held_adr + 7] = quat
            mujoco.mj_kinematics(m, d)
            count += 1
            window = last and t >= (1 - contact_window) * ph.T
            nearest = RANGE
            for g1, g2 in self._near(movers, scene):
                if (g1, g2) not in pairs_ok:
                    continue
                dist = mujoco.mj_geomDistance(m, d, g1, g2, RANGE, fromto)
                if g1 in held_geoms and window:
                    ibest[0] = min(ibest[0], dist)
                    continue
                if g2 in target_geoms:
                    if not window:
                        tbest[0] = min(tbest[0], dist)
                        nearest = min(nearest, dist)
                    continue
                nearest = min(nearest, dist)
                if dist < best[0]:
                    best[:] = [dist, (ph.name, float(t), m.geom(g1).name or f"geom{g1}",
                                      m.geom(g2).name or f"geom{g2}")]
            return nearest

        for k, ph in enumerate(phases):
            last = k == len(phases) - 1
            ts = np.linspace(0.0, ph.T, density * n_t + 1)
            q = ph.sample(ts).q
            near = [check(ph, t, qi, last) for t, qi in zip(ts, q, strict=True)]
            # A fast hand can graze something between two samples: wherever a sample comes
            # within REFINE, check REFINE_STEPS more samples on both sides of it.
            close = [i for i, v in enumerate(near) if v < REFINE]
            if close:
                dt = ts[1] - ts[0]
                fine = np.unique(np.concatenate([
                    ts[i] + dt * np.arange(-REFINE_STEPS + 1, REFINE_STEPS) / REFINE_STEPS
                    for i in close]))
                fine = fine[(fine > 0.0) & (fine < ph.T)]
                fine = np.setdiff1d(fine, ts)
                if len(fine):
                    for t, qi in zip(fine, ph.sample(fine).q, strict=True):
                        check(ph, t, qi, last)
        best, tbest, ibest = tuple(best), tbest[0], ibest[0]
        clearance = min(best[0], RANGE)
        target = None if target_body is None else float(min(tbest, RANGE))
        ok = clearance >= margin and (target is None or target >= 0)
        intended = None if not np.isfinite(ibest) else float(min(ibest, RANGE))
        return Verification(float(clearance), best[1], target, intended, count, bool(ok))

    def _near(self, movers: np.ndarray, scene: np.ndarray) -> list[tuple[int, int]]:
        m, d = self.model, self.data
        pa, pb = d.geom_xpos[movers], d.geom_xpos[scene]
        ra, rb = m.geom_rbound[movers], m.geom_rbound[scene]
        gap = np.linalg.norm(pa[:, None] - pb[None], axis=2) - ra[:, None] - rb[None]
        planes = m.geom_type[scene] == mujoco.mjtGeom.mjGEOM_PLANE
        gap[:, planes] = -1.0
        i, j = np.nonzero(gap < RANGE)
        return [(int(movers[a]), int(scene[b])) for a, b in zip(i, j, strict=True)]

    def _relative(self, body: int, palm_body: int) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        rp = d.xmat[palm_body].reshape(3, 3)
        rb = d.xmat[body].reshape(3, 3)
        return rp.T @ (d.xpos[body] - d.xpos[palm_body]), rp.T @ rb

    def _carry(self, palm_body: int, rel: tuple[np.ndarray, np.ndarray]
               ) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        rp = d.xmat[palm_body].reshape(3, 3)
        rot = rp @ rel[1]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        return d.xpos[palm_body] + rp @ rel[0], quat
