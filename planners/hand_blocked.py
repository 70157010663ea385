"""Pa refused without a solve where the hand itself cannot be put at the target.

Pa pins the palm: its point on the target (3 equalities) and its axes within ``delta`` of
the target's (``||c2||^2 <= delta``), turned freely about the approach axis when the target
has no x axis. The spheres that ride on the hand, those of the palm and of the fingers (the
hand variables are fixed in Pa) and those of a held object, then have nowhere else to go:
wherever the arm is, each lies within ``sqrt(delta) * rho`` of where the exactly pinned
palm puts it (``rho``: its distance from the target point; the tilt that ``delta`` allows
is at most ``2 asin(sqrt(delta) / 2)``), at the turn about the approach axis the posture
has. Where, at every turn, one of them is inside an obstacle that its row keeps it out of,
by more than that bound (times the row's Lipschitz constant), no posture satisfies Pa: the
row is a smooth minimum over its spheres, below each of them.

Turns are sampled (``ROLLS`` of them); a turn between two samples moves a sphere by at most
``pi / ROLLS * rho`` from the nearer one, which the bound adds. Such a Pa costs IPOPT its
iteration limit from every seed (0.1-0.2 s each) where this check costs well under a
millisecond: the insertion postures of a nut held in a top pinch whose fingers meet the
base plate at every turn, a grasp whose open fingers enter the table.

The hand's spheres are found from the kinematics, not from names: the body spheres whose
coordinates in the palm frame do not change with the arm joints.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planners.arm_model import ArmModel
from planners.nlp import BufferedCall
from planners.obstacles import Obstacle, implicit_values
from planners.targets import PalmTarget

#: Turns about the approach axis sampled for a target without an x axis.
ROLLS = 90
#: A Pa is refused only where the best turn's slack is below minus this [m].
BLOCKED_TOL = 1e-4
#: Turns checked together (the first of them nearest theta0's: where Pa can be solved,
#: the first few usually show it).
CHUNK = 6
#: Obstacles further than this beyond the hand's reach from the target point are not
#: checked [m] (their rows hold there).
NEAR = 0.05


class HandBlock:
    """The check of the module docstring for one arm.

    Args:
        arm: The arm model.
        geometry: ``(q, hand) -> (centres, palm_pos, palm_rot)`` of the arm's body spheres
            (3 x k, column-major) and the palm frame.
    """

    def __init__(self, arm: ArmModel, geometry: BufferedCall) -> None:
        self.arm, self._geometry = arm, geometry
        lo, hi = arm.var_lower[:arm.n_arm], arm.var_upper[:arm.n_arm]
        hand = 0.5 * (arm.var_lower[arm.n_arm:] + arm.var_upper[arm.n_arm:])
        mid, sign = 0.5 * (lo + hi), np.where(np.arange(arm.n_arm) % 2, 1.0, -1.0)
        places = [self._local(np.clip(mid + step * sign, lo, hi), hand)
                  for step in (0.0, 0.3, -0.45)]
        moved = np.max([np.abs(p - places[0]).max(axis=1) for p in places[1:]], axis=0)
        #: Body spheres carried by the hand (fixed in the palm frame for fixed hand values).
        self.rigid = np.flatnonzero(moved < 1e-9)

    def _local(self, q: np.ndarray, hand: np.ndarray) -> np.ndarray:  # noqa: D401
        """The body spheres' centres in the palm frame at ``(q, hand)``, (k, 3) [m]."""
        geo, _ = self._geometry(q=q, hand=hand)
        rot = geo["palm_rot"].reshape(3, 3, order="F")
        return (geo["centres"].reshape(-1, 3) - geo["palm_pos"]) @ rot

    def slack(self, theta0: np.ndarray, hand: np.ndarray, target: PalmTarget,
              held: np.ndarray, obstacles: Sequence[Obstacle],
              allowed: Sequence[np.ndarray], radii: np.ndarray, delta: float,
              exponent: float) -> float:
        """The least slack [m], over the rows and their hand-borne spheres, of
        ``g + L * bound`` at the best palm turn: below ``-BLOCKED_TOL`` no posture
        satisfies Pa. The turns are taken nearest theta0's first, a few at a time, and the
        first turn found unblocked ends the search (its slack is returned). ``held``: the
        held object's spheres (palm frame, 4 per sphere); ``allowed``: per obstacle, the
        indices of the spheres its row keeps out (the body spheres, then the held ones);
        ``radii``: those spheres' radii. inf where there is nothing to check."""
        n_body = len(self.arm.spheres)
        held = np.asarray(held, dtype=float).reshape(-1, 4)
        index = np.concatenate([self.rigid, n_body + np.arange(len(held))]).astype(int)
        if not len(index):
            return np.inf
        geo, _ = self._geometry(q=np.asarray(theta0, dtype=float)[:self.arm.n_arm], hand=hand)
        rot = geo["palm_rot"].reshape(3, 3, order="F")
        local = np.vstack([((geo["centres"].reshape(-1, 3) - geo["palm_pos"]) @ rot)[self.rigid],
                           held[:, :3]])
        frames = _palm_frames(target, rot)
        if frames is None:
            return np.inf
        r = np.asarray(radii, dtype=float)[index]
        rho = np.linalg.norm(local - target.point, axis=1)  # from the target point, any turn
        gap = np.sqrt(delta) + (np.pi / ROLLS if len(frames) > 1 else 0.0)
        smallest = float(np.min(radii))
        # Only obstacles that a hand-borne sphere can reach (leaving rows out only makes a
        # refusal rarer): each lies within rho + r of the target point.
        reach = float((rho + r).max()) + NEAR
        column = np.full(n_body + len(held), -1)  # a sphere's place in ``index``
        column[index] = np.arange(len(index))
        rows: dict[str, list[tuple[int, np.ndarray]]] = {}
        near = _distance_bounds(obstacles, target.position) < reach
        for i, o in enumerate(obstacles):
            if not near[i]:
                continue
            keep = np.zeros(len(index), dtype=bool)
            cols = column[np.asarray(allowed[i], dtype=int)]
            keep[cols[cols >= 0]] = True
            if keep.any():
                rows.setdefault(o.kind, []).append((i, keep))
        if not rows:
            return np.inf
        checks = []  # per kind: parameters (m, 15), spheres kept out (m, S), margins (m, S)
        for kind, items in rows.items():
            lip = np.array([1.0 if kind not in ("sphere", "ellipsoid") else
                            1.0 / (float(np.min(obstacles[i].half_sizes)) + smallest)
                            for i, _ in items])
            checks.append((kind, np.array([obstacles[i].params() for i, _ in items]),
                           np.array([keep for _, keep in items]),
                           lip[:, None] * gap * rho[None, :]))
        best = -np.inf
        for k in range(0, len(frames), CHUNK):
            turns = frames[k:k + CHUNK]
            origin = target.position - turns @ target.point  # the palm origins
            pts = (origin[:, None, :] + local @ turns.transpose(0, 2, 1)).reshape(-1, 3)
            least = np.full(len(turns), np.inf)
            for kind, params, keep, margin in checks:
                g = implicit_values(kind, params, pts, np.tile(r, len(turns)), exponent)
                g = g.reshape(len(params), len(turns), -1) + margin[:, None, :]
                least = np.minimum(least, np.where(keep[:, None, :], g, np.inf).min(axis=(0, 2)))
            best = max(best, float(least.max()))
            if best >= -BLOCKED_TOL:
                break
        return best


def _palm_frames(target: PalmTarget, near: np.ndarray) -> np.ndarray | None:
    """Palm rotations (K, 3, 3) that put the palm's axes exactly on the target's: one with an
    x axis, ``ROLLS`` turns about the approach axis without, nearest the palm rotation
    ``near`` first; None if the target's axes are not orthonormal (then the check does not
    apply)."""
    u1, z = target.approach_palm, target.approach
    if target.x_axis is not None:
        u2, x = target.x_axis_palm, target.x_axis
        if abs(u1 @ u2) > 1e-9 or abs(z @ x) > 1e-9:
            return None
        a = np.column_stack([u1, u2, np.cross(u1, u2)])
        b = np.column_stack([z, x, np.cross(z, x)])
        return (b @ a.T)[None]
    a = np.column_stack([u1, _normal(u1), np.cross(u1, _normal(u1))])
    e1 = _normal(z)
    e2 = np.cross(z, e1)
    v = near @ a[:, 1]  # where ``near`` turns the palm axis that becomes x
    phi0 = np.arctan2(v @ e2, v @ e1)
    phi = 2 * np.pi * np.arange(ROLLS) / ROLLS
    phi = phi[np.argsort(np.abs(np.angle(np.exp(1j * (phi - phi0)))), kind="stable")]
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    b = np.empty((ROLLS, 3, 3))  # columns: z, the turned x axis, z x it
    b[:, :, 0] = z
    b[:, :, 1] = c * e1 + s * e2
    b[:, :, 2] = c * e2 - s * e1
    return b @ a.T


def _distance_bounds(obstacles: Sequence[Obstacle], point: np.ndarray) -> np.ndarray:
    """:func:`planners.obstacles.obstacle_distance_bound` of every obstacle, vectorised [m]."""
    if not obstacles:
        return np.zeros(0)
    c = np.array([o.position for o in obstacles])
    rot = np.array([o.rotation for o in obstacles])
    half = np.array([o.half_sizes for o in obstacles])
    y = np.einsum("mji,mj->mi", rot, np.asarray(point) - c)  # R^T (p - c)
    box = np.linalg.norm(np.maximum(np.abs(y) - half, 0.0), axis=1)
    plane = np.array([o.kind == "plane" for o in obstacles])
    return np.where(plane, np.maximum(y[:, 2], 0.0), box)


def _normal(v: np.ndarray) -> np.ndarray:
    """A unit vector normal to the unit vector ``v``."""
    w = np.cross(v, [1.0, 0.0, 0.0])
    if np.linalg.norm(w) < 0.1:
        w = np.cross(v, [0.0, 1.0, 0.0])
    return w / np.linalg.norm(w)
