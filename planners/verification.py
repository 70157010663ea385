"""Independent verification of a plan: true geom distances from MuJoCo.

The plan is sampled densely (``density`` x N_T per phase); at each sample the driven joints
(and a held object's free joint) are set in a private ``MjData``, ``mj_kinematics`` runs,
and ``mj_geomDistance`` measures every pair (robot geom, scene geom) that MuJoCo would let
collide (contype/conaffinity, body excludes) and whose bounding spheres come within range
(and, for a large scene geom, whose bounding box too: its sphere is loose). The samples go
in chunks of ``CHUNK``: the movers are placed at each, then the pairs are screened for the
whole chunk at once, first against the sphere that holds a mover's centre at all of the
chunk's samples (a pair near at one sample passes it), then per sample as above.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from planners.obstacles import geoms_of, subtree_bodies
from planners.plan import Phase, Verification

RANGE = 0.05  # distances beyond this are reported as this [m]
REFINE = 0.02  # samples closer than this to something get neighbours in between [m]
REFINE_STEPS = 8  # extra samples per sample interval around a close sample
LOOSE = 0.2  # scene geoms with bounding spheres larger than this get a box test too [m]
CHUNK = 16  # samples placed and screened at once
SLACK = 1e-9  # the screen of a chunk's pairs is wider than the per-sample test by this [m]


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
        self._excluded = np.asarray(model.exclude_signature, dtype=np.int64)

    def _allowed(self, g1: np.ndarray, g2: np.ndarray) -> np.ndarray:
        """Which pairs ``(g1[i], g2[i])`` MuJoCo would let collide: contype/conaffinity,
        neither the same body nor parent and child, no ``<exclude>``."""
        m = self.model
        ok = ((m.geom_contype[g1] & m.geom_conaffinity[g2]) != 0) | (
            (m.geom_contype[g2] & m.geom_conaffinity[g1]) != 0)
        b1, b2 = m.geom_bodyid[g1].astype(np.int64), m.geom_bodyid[g2].astype(np.int64)
        ok &= (b1 != b2) & (m.body_parentid[b1] != b2) & (m.body_parentid[b2] != b1)
        return ok & ~np.isin((b1 << 16) + b2, self._excluded) & ~np.isin((b2 << 16) + b1,
                                                                          self._excluded)

    def verify(self, data: mujoco.MjData, phases: Sequence[Phase], n_t: int,
               density: int = 10, target_body: int | None = None,
               held_body: int | None = None, contact_window: float = 0.1,
               margin: float = 0.0, target_window: float = 0.03) -> Verification:
        """Check ``phases`` in the scene state of ``data`` (other bodies where they are now).

        Args:
            target_body: Grasp target; its contact with the robot in the last
                ``target_window`` fraction of the last phase is the intended one. Before
                that the hand keeps ``margin`` from it like from any obstacle, or the
                final posture's own distance to it if that is smaller (a wrap ends with
                the palm a millimetre from the object): a fingertip that skims the top of
                a box on its way down lands on it once tracking lags by a few millimetres.
            held_body: A held object (free joint) carried rigidly with the palm; its
                contacts with the robot, and with anything in the last ``contact_window``
                of the last phase (the insertion), are intended.
            contact_window: Fraction of the last phase where the held object's contacts
                are intended.
            target_window: Fraction of the last phase where the target's are.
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
        movers = np.concatenate([self.robot, held_geoms]).astype(int)
        # Every (mover, scene) pair MuJoCo would let collide, mover-major; at a sample, the
        # pairs whose bounding spheres come within RANGE (planes: always) are measured.
        g1, g2 = (a.ravel() for a in np.meshgrid(movers, scene, indexing="ij"))
        keep = self._allowed(g1, g2)
        g1, g2 = g1[keep], g2[keep]
        reach2 = (m.geom_rbound[g1] + m.geom_rbound[g2] + RANGE) ** 2
        plane = m.geom_type[g2] == mujoco.mjtGeom.mjGEOM_PLANE
        # The scene stands still: its side of the pairs is placed once. A large scene geom's
        # bounding sphere is loose (the table's is 1 m): its pairs are tested against its
        # box too, which leaves out two thirds of the mj_geomDistance calls.
        scene_pos = d.geom_xpos[g2].copy()
        loose = ~plane & (m.geom_rbound[g2] > LOOSE)
        box_rot = d.geom_xmat[g2].reshape(-1, 3, 3).copy()
        box_centre = scene_pos + np.einsum("nij,nj->ni", box_rot, m.geom_aabb[g2, :3])
        box_half = m.geom_aabb[g2, 3:] + (m.geom_rbound[g1] + RANGE)[:, None]
        # Centre distances are taken for every (mover, scene geom), then picked per pair.
        movers_u, mover_of = np.unique(g1, return_inverse=True)
        scene_u, scene_of = np.unique(g2, return_inverse=True)
        scene_u_pos = d.geom_xpos[scene_u].copy()
        is_held = np.isin(g1, held_geoms)
        is_target = np.isin(g2, list(target_geoms))
        best = [np.inf, ("", 0.0, "", "")]
        tbest = [np.inf]
        tfinal = [np.inf]  # the target's distance at the end of the last phase
        ibest = [np.inf]
        fromto = np.zeros(6)
        count = 0

        def poses(qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """The movers' geom positions and orientations at postures ``qs``."""
            pos = np.empty((len(qs), len(movers_u), 3))
            mat = np.empty((len(qs), len(movers_u), 9))
            for s, q in enumerate(qs):
                d.qpos[qadr] = q
                if held_rel is not None:
                    mujoco.mj_kinematics(m, d)
                    hp, hq = self._carry(palm_body, held_rel)
                    d.qpos[held_adr:held_adr + 3] = hp
                    d.qpos[held_adr + 3:held_adr + 7] = hq
                mujoco.mj_kinematics(m, d)
                pos[s] = d.geom_xpos[movers_u]
                mat[s] = d.geom_xmat[movers_u]
            return pos, mat

        reach = np.sqrt(reach2)

        def candidates(pos: np.ndarray) -> np.ndarray:
            """Per sample (rows), which pairs to measure: bounding spheres within RANGE
            (planes always), and for a large scene geom the mover's sphere, grown by RANGE,
            reaching into its box. Only pairs whose scene geom comes within reach of the
            sphere that holds the mover's centre at every sample of ``pos`` are tested per
            sample (a mover within reach at one sample is within reach of that sphere)."""
            centre = 0.5 * (pos.max(axis=0) + pos.min(axis=0))
            swept = np.sqrt(np.einsum("amj,amj->am", pos - centre, pos - centre).max(axis=0))
            gap = centre[mover_of] - scene_u_pos[scene_of]
            within = reach + swept[mover_of] + SLACK
            idx = np.flatnonzero((np.einsum("pj,pj->p", gap, gap) < within * within) | plane)
            diff = pos[:, mover_of[idx]] - scene_u_pos[scene_of[idx]]
            near = np.zeros((len(pos), len(g1)), dtype=bool)
            near[:, idx] = (np.einsum("apj,apj->ap", diff, diff) < reach2[idx]) | plane[idx]
            at = idx[loose[idx]]
            if len(at):
                rel = pos[:, mover_of[at]] - box_centre[at]
                local = np.einsum("nji,anj->ani", box_rot[at], rel)
                near[:, at] &= ~(np.abs(local) > box_half[at]).any(axis=2)
            return near

        def measure(ph: Phase, ts: np.ndarray, qs: np.ndarray, last: bool) -> np.ndarray:
            """Distances at the samples ``ts`` (postures ``qs``) of ``ph``, in chunks of
            CHUNK samples: the movers placed at each by ``mj_kinematics``, the pairs to
            measure picked for the whole chunk at once, then measured sample by sample.
            Returns each sample's nearest (unintended) distance."""
            nonlocal count
            out = np.empty(len(ts))
            for c0 in range(0, len(ts), CHUNK):
                pos, mat = poses(qs[c0:c0 + CHUNK])
                near_all = candidates(pos)
                for s in range(len(pos)):
                    t = float(ts[c0 + s])
                    d.geom_xpos[movers_u] = pos[s]
                    d.geom_xmat[movers_u] = mat[s]
                    out[c0 + s] = sample(ph, t, np.flatnonzero(near_all[s]), last)
            count += len(ts)
            return out

        def sample(ph: Phase, t: float, near: np.ndarray, last: bool) -> float:
            """The pairs ``near`` measured at one sample (the movers placed); returns the
            nearest (unintended) distance."""
            window = last and t >= (1 - contact_window) * ph.T
            twindow = last and t >= (1 - target_window) * ph.T
            end = last and t >= ph.T
            dist = np.array([mujoco.mj_geomDistance(m, d, a, b, RANGE, fromto)
                             for a, b in zip(g1[near].tolist(), g2[near].tolist(), strict=True)])
            counted = np.ones(len(near), dtype=bool)
            if window:  # the held object's contacts are intended now: reported, not counted
                held_now = is_held[near]
                if held_now.any():
                    ibest[0] = min(ibest[0], float(dist[held_now].min()))
                counted &= ~held_now
            nearest = RANGE
            target_now = counted & is_target[near]
            if target_now.any():
                target_dist = float(dist[target_now].min())
                if end:
                    tfinal[0] = min(tfinal[0], target_dist)
                if not twindow:  # the target, touched before its window
                    tbest[0] = min(tbest[0], target_dist)
                    nearest = min(nearest, target_dist)
            others = np.flatnonzero(counted & ~is_target[near])
            if len(others):
                j = others[np.argmin(dist[others])]  # the first of the nearest, as in a loop
                nearest = min(nearest, float(dist[j]))
                if dist[j] < best[0]:
                    a, b = int(g1[near[j]]), int(g2[near[j]])
                    best[:] = [float(dist[j]), (ph.name, float(t), m.geom(a).name or f"geom{a}",
                                                m.geom(b).name or f"geom{b}")]
            return nearest

        for k, ph in enumerate(phases):
            last = k == len(phases) - 1
            ts = np.linspace(0.0, ph.T, density * n_t + 1)
            q = ph.sample(ts).q
            near = measure(ph, ts, q, last)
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
                    measure(ph, fine, ph.sample(fine).q, last)
        best, tbest, ibest = tuple(best), tbest[0], ibest[0]
        clearance = min(best[0], RANGE)
        target = None if target_body is None else float(min(tbest, RANGE))
        target_need = max(0.0, min(margin, tfinal[0]))
        ok = clearance >= margin and (target is None or target >= target_need)
        intended = None if not np.isfinite(ibest) else float(min(ibest, RANGE))
        return Verification(float(clearance), best[1], target, intended, count, bool(ok))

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


def clearance_between(model: mujoco.MjModel, data: mujoco.MjData, geoms_a: Sequence[int],
                      geoms_b: Sequence[int], pose: Callable[[mujoco.MjData, float], None],
                      times: np.ndarray, margin: float = 0.0) -> tuple[float, tuple]:
    """The smallest distance between two sets of moving geoms over ``times``: two arms
    moving at once, each along its own plan, with whatever each carries.

    ``pose(data, t)`` sets ``data``'s ``qpos`` to the state at ``t`` [s] (both movers and
    anything they carry); this function runs ``mj_kinematics`` and measures, with
    ``mj_geomDistance``, every pair (a in ``geoms_a``, b in ``geoms_b``) that MuJoCo would let
    collide and whose bounding spheres come within :data:`RANGE`. Where a sample comes within
    ``max(REFINE, margin)``, :data:`REFINE_STEPS` more samples go on both sides of it.

    Returns (clearance [m], capped at RANGE; ``(t, geom a, geom b)`` of the minimum, names).
    """
    m = model
    a, b = (np.asarray(g, dtype=int) for g in (geoms_a, geoms_b))
    g1, g2 = (x.ravel() for x in np.meshgrid(a, b, indexing="ij"))
    ok = ((m.geom_contype[g1] & m.geom_conaffinity[g2]) != 0) | (
        (m.geom_contype[g2] & m.geom_conaffinity[g1]) != 0)
    g1, g2 = g1[ok], g2[ok]
    reach2 = (m.geom_rbound[g1] + m.geom_rbound[g2] + RANGE) ** 2
    fromto = np.zeros(6)
    best = [RANGE, (0.0, "", "")]

    def at(t: float) -> float:
        pose(data, t)
        mujoco.mj_kinematics(m, data)
        diff = data.geom_xpos[g1] - data.geom_xpos[g2]
        near = np.flatnonzero(np.einsum("ij,ij->i", diff, diff) < reach2)
        nearest = RANGE
        for i in near.tolist():
            dist = mujoco.mj_geomDistance(m, data, int(g1[i]), int(g2[i]), RANGE, fromto)
            if dist < nearest:
                nearest = dist
                if dist < best[0]:
                    best[:] = [dist, (float(t), m.geom(int(g1[i])).name or f"geom{g1[i]}",
                                      m.geom(int(g2[i])).name or f"geom{g2[i]}")]
        return nearest

    times = np.asarray(times, dtype=float)
    near = np.array([at(t) for t in times])
    close = np.flatnonzero(near < max(REFINE, margin))
    if len(close) and len(times) > 1:
        dt = float(np.min(np.diff(times)))
        fine = np.unique(np.concatenate([
            times[i] + dt * np.arange(-REFINE_STEPS + 1, REFINE_STEPS) / REFINE_STEPS
            for i in close]))
        fine = np.setdiff1d(fine[(fine > times[0]) & (fine < times[-1])], times)
        for t in fine:
            at(t)
    return float(best[0]), tuple(best[1])
