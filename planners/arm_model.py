"""One arm as the NLPs see it: kinematics, body spheres, limits and the variable map.

Planner variables are ``x = [arm joints, hand variables]`` (nj = arm + hand; the paper's
7 + 2 = 9) or the arm joints alone (hand variables fixed). Model joints follow linearly:
``q_model = [x_arm; A @ hand + b]`` (:meth:`ArmDescription.hand_map`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import mujoco
import numpy as np

from planners.body_model import BodySphere, build_spheres, sphere_centres
from planners.description import ArmDescription
from planners.kinematics import TreeKinematics
from planners.obstacles import Obstacle, obstacle_distance_bound
from planners.settings import BodyModelSettings

#: The bound that stands for "no limit" on an unlimited joint [rad or m]: finite, so that
#: the Newton start's ratio tests and IPOPT's bounds stay numbers, and never reached.
UNLIMITED = 1e3


@dataclass(frozen=True)
class Geometry:
    """Symbolic geometry of one posture: palm frame, sphere centres and radii."""

    palm_pos: Any
    palm_rot: Any
    centres: Any
    radii: np.ndarray


class ArmModel:
    """Kinematics, spheres and joint limits of ``arm`` in ``model``, built once; ``qpos``:
    the model posture that holds the tree's joints the planner does not drive (None:
    ``qpos0``, see :class:`~planners.kinematics.TreeKinematics`)."""

    def __init__(self, model: mujoco.MjModel, arm: ArmDescription,
                 body: BodyModelSettings, qpos: np.ndarray | None = None) -> None:
        arm.validate(model)
        self.arm = arm
        self.kin = TreeKinematics(model, arm.driven_joints, qpos)
        self.spheres: tuple[BodySphere, ...] = build_spheres(self.kin, arm, body)
        self.radii = np.array([s.radius for s in self.spheres])
        self.palm = self.kin.site_frame(arm.palm_site)
        self.n_arm = len(arm.arm_joints)
        self.hand_a, self.hand_b = arm.hand_map()
        self.n_hand = arm.hand.n
        self.has_hand = bool(arm.hand_coupling)
        ids = [model.joint(j).id for j in arm.driven_joints]
        self.model_lower = model.jnt_range[ids, 0].copy()
        self.model_upper = model.jnt_range[ids, 1].copy()
        self.limited = model.jnt_limited[ids].astype(bool)
        self.model_lower[~self.limited] = -UNLIMITED
        self.model_upper[~self.limited] = UNLIMITED
        self.var_lower, self.var_upper = self._variable_limits()
        self.anchor, self.reach = self._reach()
        self.palm_reach = self._palm_reach()
        self._centre_functions: dict[int, ca.Function] = {}

    def _reach(self, samples: int = 256) -> tuple[np.ndarray, np.ndarray]:
        """A world point fixed for the arm (its first link site, or without link sites its
        first joint's anchor, if that never moves, else the tree's base) and, per sphere, a
        bound on its centre's distance from it [m]."""
        n = self.kin.n
        first_frame = (self.kin.site_frame(self.arm.link_sites[0]) if self.arm.link_sites
                       else self.kin.joint_anchor(self.arm.arm_joints[0]))
        fk = self.kin.function([first_frame])
        q = np.random.default_rng(0).uniform(*self.sampling_range(), (samples, n))
        first = np.array([np.array(fk(qi)[0]).ravel() for qi in q])
        anchor = first[0] if np.ptp(first, axis=0).max() < 1e-9 else self.kin.base_pos
        x = ca.SX.sym("q", n)
        centres = sphere_centres(self.kin, self.kin.body_poses(x), self.spheres)
        cf = ca.Function("c", [x], [centres])
        dist = np.max([np.linalg.norm(np.array(cf(qi)) - anchor[:, None], axis=0) for qi in q],
                      axis=0)
        return np.asarray(anchor, dtype=float), 1.05 * dist + 0.02

    def _palm_reach(self, samples: int = 64) -> float:
        """A bound on the palm's distance from :attr:`anchor` over every posture [m]: the
        chain anchor, arm joint anchors, palm (triangle inequality). Exact when each of those
        segments is rigid (a serial chain, one hinge per body: the next anchor is fixed in
        the body of the joint before); infinite (no bound) when sampled postures show one
        that is not."""
        joints = [self.kin.joint_anchor(j) for j in self.arm.arm_joints]
        fk = self.kin.function([*joints, self.palm])
        q = np.random.default_rng(1).uniform(*self.sampling_range(), (samples, self.kin.n))
        lengths = []
        for qi in q:
            pts = np.column_stack([self.anchor, np.array(fk(qi)[0])])
            lengths.append(np.linalg.norm(np.diff(pts, axis=1), axis=0))
        lengths = np.array(lengths)
        if np.ptp(lengths, axis=0).max() > 1e-9:
            return float("inf")
        return float(lengths[0].sum())

    def sampling_range(self, n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Limits of the first ``n`` model joints (default all) to sample postures in: an
        unlimited joint's are [-pi, pi]."""
        n = len(self.model_lower) if n is None else n
        lim = self.limited[:n]
        return (np.where(lim, self.model_lower[:n], -np.pi),
                np.where(lim, self.model_upper[:n], np.pi))

    def _variable_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Limits of ``[arm, hand variables]`` implied by the limits of their model joints."""
        lo, hi = list(self.model_lower[:self.n_arm]), list(self.model_upper[:self.n_arm])
        if self.has_hand:
            hl, hu = self.model_lower[self.n_arm:], self.model_upper[self.n_arm:]
            for v in range(self.hand_a.shape[1]):
                vlo, vhi = -np.inf, np.inf
                for i in np.flatnonzero(self.hand_a[:, v]):
                    a, b = self.hand_a[i, v], self.hand_b[i]
                    bounds = sorted(((hl[i] - b) / a, (hu[i] - b) / a))
                    vlo, vhi = max(vlo, bounds[0]), min(vhi, bounds[1])
                lo.append(vlo)
                hi.append(vhi)
        return np.array(lo), np.array(hi)

    @property
    def n_vars(self) -> int:
        """Size of ``[arm, hand variables]`` (arm only without a hand)."""
        return self.n_arm + (self.n_hand if self.has_hand else 0)

    def movement_bounds(self, lower: np.ndarray, upper: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Bounds ``lower``, ``upper`` on ``[arm, hand variables]`` with the hand variables
        that stay fixed during movements (:attr:`Hand.fixed_in_movement`) pinned, in place
        (the BarrettHand-like hand's spread at 0, the paper's theta8)."""
        if len(lower) > self.n_arm:
            for i, v in self.arm.hand.fixed_in_movement:
                lower[self.n_arm + i] = upper[self.n_arm + i] = v
        return lower, upper

    def model_q(self, x_arm: Any, hand: Any) -> Any:
        """Model joint values for arm values and hand variables."""
        if not self.has_hand:
            return x_arm
        return ca.vertcat(x_arm, ca.DM(self.hand_a) @ hand + ca.DM(self.hand_b))

    def model_q_numeric(self, x: np.ndarray) -> np.ndarray:
        """Model joint values for ``x = [arm, hand variables]``, rows of a (m, n) array too."""
        x = np.atleast_2d(x)
        if not self.has_hand:
            return x[:, :self.n_arm]
        hand = x[:, self.n_arm:self.n_arm + self.n_hand] @ self.hand_a.T + self.hand_b
        return np.hstack([x[:, :self.n_arm], hand])

    def geometry(self, x_arm: Any, hand: Any, held: Any | None = None) -> Geometry:
        """Palm frame and sphere centres; ``held`` (a column ``[c1, r1, c2, r2, ...]`` of
        sphere centres in the palm frame [m] and radii [m]) adds spheres for a held object."""
        poses = self.kin.body_poses(self.model_q(x_arm, hand))
        pos, rot = self.kin.frame_pose(poses, self.palm)
        centres = sphere_centres(self.kin, poses, self.spheres)
        radii: Any = self.radii
        if held is not None and held.shape[0]:
            k = held.shape[0] // 4
            cols = [pos + rot @ held[4 * i:4 * i + 3] for i in range(k)]
            centres = ca.horzcat(centres, *cols)
            radii = list(self.radii) + [held[4 * i + 3] for i in range(k)]
        return Geometry(pos, rot, centres, radii)

    def centre_function(self, held: int = 0) -> ca.Function:
        """``(q, hand, held) -> centres`` (3 x k) of the body spheres and ``held`` held-object
        spheres (``[c1, r1, ...]`` in the palm frame), built once per ``held``."""
        if held not in self._centre_functions:
            q, hand = ca.SX.sym("q", self.n_arm), ca.SX.sym("hand", self.n_hand)
            held_p = ca.SX.sym("held", 4 * held)
            geo = self.geometry(q, hand, held_p if held else None)
            self._centre_functions[held] = ca.Function("centres", [q, hand, held_p],
                                                       [geo.centres])
        return self._centre_functions[held]

    def pairs(self, obstacles: Sequence[Obstacle], idx: Sequence[int] | None = None,
              margin: float = 0.1, extra_radius: float = 0.0) -> tuple[tuple[int, ...], ...]:
        """Per obstacle, the spheres (of ``idx``, default all) that can come within
        ``margin`` [m] of it: the others are left out of the NLP (structural pruning)."""
        idx = range(len(self.spheres)) if idx is None else idx
        out = []
        for o in obstacles:
            d = obstacle_distance_bound(o, self.anchor)
            out.append(tuple(i for i in idx
                             if d <= self.reach[i] + self.radii[i] + extra_radius + margin))
        return tuple(out)

    def part_index(self, parts: tuple[str, ...]) -> list[int]:
        """Indices of the spheres of the given parts."""
        return [i for i, s in enumerate(self.spheres) if s.part in parts]
