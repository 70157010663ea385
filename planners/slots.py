"""Pose-independent avoidance slots shared by the screened Pa and Pb transcriptions.

A screened NLP holds only the (sphere, obstacle) pairs that are near; to reuse its built
solver for other poses, which sphere a pair uses must be a parameter, not structure. An
*entry* ``(w, u, d, r)`` places a sphere centre at ``P(x) w + R_palm(x) u + d`` with
radius ``r``: ``P`` (3 x F) holds points of the bodies the spheres sit on, so ``w`` (a few
non-zero weights) picks any arm or finger sphere, and ``w`` on the palm frame with ``u``
(in the palm frame) a held-object sphere; ``d`` moves an unused entry 1 km off its
obstacle. Sizes are rounded up (:func:`round_up`) so that few structures serve many poses.

The cost of an entry (and of its derivatives, the most of a screened NLP's evaluations) is
proportional to F. A point fixed to a body is an affine combination of any affinely
independent points of that body (a rigid motion keeps affine combinations), so each body
needs at most 4 columns, however many sphere ends it carries: the columns are, per body, the
sphere ends (the palm frame first) that are affinely independent of the earlier ones, and
the other ends are combinations of them (fitted spheres on the capsules and boxes of a
Panda-like arm: 35 ends, 27 columns).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from planners.arm_model import ArmModel

#: An unused entry sits this far from its obstacle [m].
FAR = 1e3


def round_up(n: int, buckets: Sequence[int]) -> int:
    """The smallest of ``buckets`` that holds ``n`` (multiples of the largest beyond)."""
    for b in buckets:
        if n <= b:
            return b
    return int(np.ceil(n / buckets[-1]) * buckets[-1])


#: A sphere end within this of the affine hull of its body's columns is a combination of
#: them [m] ...
AFFINE_TOL = 1e-9
#: ... whose weights are at most this large (else a new column: a nearly degenerate set of
#: columns would amplify rounding errors).
MAX_WEIGHT = 100.0


class SphereFrames:
    """The body points the arm's spheres are placed from and the entry rows of the spheres.

    Attributes:
        frames: The columns of ``P``, the palm frame first: per body, the sphere ends that
            are affinely independent of that body's earlier ones (see the module docstring).
        weights: Sphere ``j`` is ``P @ weights[j]``, shape (spheres, F).
    """

    def __init__(self, arm: ArmModel) -> None:
        self.arm = arm
        self.frames = []
        # Per distinct sphere end: its weights over the columns (sparse, by column index).
        ends: dict[tuple, dict[int, float]] = {}
        columns: dict[int, list[int]] = {}  # body -> its columns

        def key(f) -> tuple:  # noqa: ANN001
            return f.body, tuple(np.round(f.offset, 12)), tuple(np.round(f.rotation, 12).ravel())

        for f in [arm.palm] + [f for sp in arm.spheres for f in (sp.a, sp.b)]:
            k = key(f)
            if k in ends:
                continue
            cols = columns.setdefault(f.body, [])
            w = self._combination(f.offset, [self.frames[c].offset for c in cols])
            if w is None:  # affinely independent of the body's columns: a new column
                cols.append(len(self.frames))
                ends[k] = {len(self.frames): 1.0}
                self.frames.append(f)
            else:
                ends[k] = {c: float(v) for c, v in zip(cols, w, strict=True) if v != 0.0}
        self.weights = np.zeros((len(arm.spheres), len(self.frames)))
        for j, sp in enumerate(arm.spheres):
            for c, v in ends[key(sp.a)].items():
                self.weights[j, c] += (1 - sp.s) * v
            for c, v in ends[key(sp.b)].items():
                self.weights[j, c] += sp.s * v

    @staticmethod
    def _combination(point: np.ndarray, basis: list[np.ndarray]) -> np.ndarray | None:
        """Weights ``w`` (summing to 1) with ``sum w_i basis_i = point``, or None if the
        point is not in the basis points' affine hull."""
        if not basis:
            return None
        a = np.vstack([np.array(basis, dtype=float).T, np.ones(len(basis))])
        b = np.concatenate([np.asarray(point, dtype=float), [1.0]])
        w = np.linalg.lstsq(a, b, rcond=None)[0]
        if np.linalg.norm(a[:3] @ w - b[:3]) > AFFINE_TOL or abs(w.sum() - 1) > AFFINE_TOL \
                or np.abs(w).max() > MAX_WEIGHT:
            return None
        return w

    @property
    def n(self) -> int:
        """Number of frames F."""
        return len(self.frames)

    @property
    def width(self) -> int:
        """Length of an entry ``(w, u, d, r)``."""
        return self.n + 7

    def entries(self, radii: np.ndarray, held: np.ndarray) -> np.ndarray:
        """Entry rows (spheres, F + 7) of the arm's spheres and then the held object's
        (``held`` = ``[c1, r1, ...]`` in the palm frame), radii ``radii`` [m]."""
        na = len(self.arm.spheres)
        out = np.zeros((len(radii), self.width))
        out[:na, :self.n] = self.weights
        out[na:, 0] = 1.0  # the palm frame
        out[na:, self.n:self.n + 3] = np.asarray(held, dtype=float).reshape(-1, 4)[:, :3]
        out[:, -1] = radii
        return out

    def positions(self, x_arm: Any, hand: Any) -> tuple[Any, Any, Any]:
        """Symbolic ``P`` (3 x F), palm position and palm rotation at a posture."""
        kin = self.arm.kin
        poses = kin.body_poses(self.arm.model_q(x_arm, hand))
        palm_pos, palm_rot = kin.frame_pose(poses, self.arm.palm)
        return ca.horzcat(*[kin.frame_pose(poses, f)[0] for f in self.frames]), palm_pos, \
            palm_rot

    def centres(self, pf: Any, palm_rot: Any, ent: Any) -> Any:
        """Centres (3 x e) of entries ``ent`` (F + 7 rows, one column per entry)."""
        n = self.n
        return pf @ ent[:n, :] + palm_rot @ ent[n:n + 3, :] + ent[n + 3:n + 6, :]


def far_point(kind: str, obstacle: np.ndarray) -> np.ndarray:
    """A point 1 km off the obstacle with parameters ``obstacle`` (above a plane)."""
    axis = obstacle[3:12].reshape(3, 3)[:, 2] if kind == "plane" else np.array([1.0, 0, 0])
    return obstacle[:3] + FAR * axis


def far_obstacle(kind: str) -> np.ndarray:
    """Parameters of an obstacle 1 km from the robot, for unused slots."""
    return np.concatenate([[FAR, 0.0, -FAR if kind == "plane" else 0.0], np.eye(3).ravel(),
                           np.full(3, 0.1)])
