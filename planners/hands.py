"""Hands the planner can drive: their variables, how model joints follow them, their closure.

A hand contributes ``len(variables)`` planner variables after the arm joints. Each hand joint
of the model follows one of them linearly, ``q_joint = gain * variable + offset``
(:class:`HandCoupling`), so a hand is a linear map ``q_hand = A @ v + b``
(:meth:`Hand.hand_map`) plus what a grasp needs: the variable values that close the hand on
an object (:meth:`Hand.closure_solver`), the open posture of the approach
(:meth:`Hand.open_for`) and the posture locked on a held object (:meth:`Hand.locked`).

Implementations:

- :class:`BarrettLikeHand`: three fingers, variables ``(spread, finger)`` (the paper's
  theta8 and theta9 = theta10 = theta11), distal links coupled to the proximal ones, closure
  by Newton-Raphson on the finger geometry (:class:`~planners.closure.FingerClosure`).
- :class:`ParallelJawGripper`: one or two slide joints, variable ``(jaw,)`` in the joints'
  own unit [m]; the closure is the jaw value whose gap between the pads is the object's
  width.
- :class:`NoHand`: no variables; the arm reaches palm targets only.

Units: ``open_margin`` is in the hand's own units (rad for a finger angle, m for a jaw).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

from planners.closure import FingerClosure, GraspClosure, geom_extent
from planners.errors import InvalidInputError
from planners.kinematics import name_to_id
from planners.obstacles import geoms_of, subtree_bodies

if TYPE_CHECKING:
    from planners.description import ArmDescription
    from planners.targets import HeldObject


@dataclass(frozen=True)
class HandCoupling:
    """``q[joint] = gain * hand_variable[variable] + offset`` [rad or m]."""

    joint: str
    variable: str
    gain: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class FingerDescription:
    """One finger: its flexion joints (proximal, distal) and its fingertip site."""

    proximal_joint: str
    distal_joint: str
    tip_site: str


class ClosureSolver(Protocol):
    """What closes a hand on an object: built once per hand and model."""

    def solve(self, radius: float, grip: str = "precision") -> GraspClosure:
        """Hand variable values per finger closing on an object of half width ``radius``
        [m], and the palm's standoff from the object's centre along the approach axis."""


class Hand(ABC):
    """A hand as the planner sees it (see the module docstring).

    Subclasses set :attr:`variables` and :attr:`coupling`, and say how a grasp closes.
    """

    #: Names of the hand variables, in the planner vector's order after the arm joints.
    variables: tuple[str, ...] = ()
    #: How each model joint of the hand follows the variables.
    coupling: tuple[HandCoupling, ...] = ()
    #: Two-link fingers with tip sites (body spheres along them when link sites are given).
    fingers: tuple[FingerDescription, ...] = ()
    #: Open margin of a reach's final posture when the settings give none [hand units].
    default_open_margin: float = 0.0
    #: Variables held at a fixed value during movements: ``(index, value)`` pairs.
    fixed_in_movement: tuple[tuple[int, float], ...] = ()

    def _check_coupling(self) -> None:
        bad = [c.variable for c in self.coupling if c.variable not in self.variables]
        if bad:
            raise InvalidInputError(f"hand coupling variable {bad[0]!r} is unknown. "
                                    f"Available: {', '.join(self.variables) or '(none)'}")

    @property
    def joints(self) -> tuple[str, ...]:
        """The hand's model joints, in coupling order."""
        return tuple(c.joint for c in self.coupling)

    @property
    def n(self) -> int:
        """Number of hand variables."""
        return len(self.variables)

    @property
    def can_grasp(self) -> bool:
        """Whether :meth:`closure_solver` can close this hand on an object."""
        return self.n > 0

    def hand_map(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``q_hand = A @ variables + b`` [rad or m]."""
        a = np.zeros((len(self.coupling), self.n))
        b = np.zeros(len(self.coupling))
        for i, c in enumerate(self.coupling):
            a[i, self.variables.index(c.variable)] = c.gain
            b[i] = c.offset
        return a, b

    def variables_from_joints(self, q: np.ndarray) -> np.ndarray:
        """Hand variables from the hand joints' values ``q`` (coupling order), by least
        squares on the linear map."""
        a, b = self.hand_map()
        if not self.n:
            return np.zeros(0)
        return np.linalg.lstsq(a, np.asarray(q, dtype=float) - b, rcond=None)[0]

    @abstractmethod
    def closure_solver(self, model: mujoco.MjModel, arm: ArmDescription
                       ) -> ClosureSolver | None:
        """The closure of this hand in ``model`` (None: the hand cannot grasp)."""

    @abstractmethod
    def open_for(self, closure: GraspClosure, margin: float, lower: np.ndarray,
                 upper: np.ndarray) -> np.ndarray:
        """Hand variables at the end of a reach: ``margin`` more open than ``closure``,
        within the variables' limits ``lower``, ``upper``."""

    @abstractmethod
    def grip_value(self, closure: GraspClosure) -> float:
        """The one value that stands for the closed grip (a plan's ``grip_angle``)."""

    @abstractmethod
    def locked(self, held: HeldObject) -> np.ndarray:
        """Hand variables locked on ``held`` (from its ``spread`` and ``finger``)."""


class NoHand(Hand):
    """An arm without a hand (or with one the planner leaves alone)."""

    def closure_solver(self, model: mujoco.MjModel, arm: ArmDescription) -> None:
        return None

    def open_for(self, closure: GraspClosure, margin: float, lower: np.ndarray,
                 upper: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    def grip_value(self, closure: GraspClosure) -> float:
        raise InvalidInputError("an arm without a hand has no grip")

    def locked(self, held: HeldObject) -> np.ndarray:
        return np.zeros(0)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, NoHand)

    def __hash__(self) -> int:
        return hash(NoHand)

    def __repr__(self) -> str:
        return "NoHand()"


@dataclass(frozen=True, eq=True)
class BarrettLikeHand(Hand):
    """Three fingers: spread of fingers 1 and 2, one finger angle for every proximal link,
    distal links coupled to it (the paper's hand).

    Attributes:
        fingers: The fingers (proximal joint, distal joint, tip site).
        coupling: Spread joints follow ``spread``, proximal and distal joints ``finger``.
        default_open_margin: Finger angle the reach leaves open past the closure [rad].
    """

    fingers: tuple[FingerDescription, ...] = ()
    coupling: tuple[HandCoupling, ...] = ()
    default_open_margin: float = 0.35
    variables: tuple[str, ...] = ("spread", "finger")
    #: The paper's theta8 = 0: the spread stays closed during the movement.
    fixed_in_movement: tuple[tuple[int, float], ...] = ((0, 0.0),)

    def __post_init__(self) -> None:
        self._check_coupling()

    @property
    def can_grasp(self) -> bool:
        return bool(self.fingers)

    def variables_from_joints(self, q: np.ndarray) -> np.ndarray:
        """Spread from the first spread joint (0 without one), finger = the mean of the
        proximal angles."""
        byname = dict(zip(self.joints, np.asarray(q, dtype=float), strict=True))
        spread = [byname[c.joint] for c in self.coupling if c.variable == "spread"]
        prox = [byname[f.proximal_joint] for f in self.fingers]
        return np.array([spread[0] if spread else 0.0, float(np.mean(prox))])

    def closure_solver(self, model: mujoco.MjModel, arm: ArmDescription
                       ) -> FingerClosure | None:
        return FingerClosure(model, arm) if self.fingers else None

    def open_for(self, closure: GraspClosure, margin: float, lower: np.ndarray,
                 upper: np.ndarray) -> np.ndarray:
        finger = self.variables.index("finger")
        finger_open = float(np.clip(min(closure.angles) - margin, lower[finger],
                                    upper[finger]))
        return np.array([0.0, finger_open])

    def grip_value(self, closure: GraspClosure) -> float:
        return float(max(closure.angles))

    def locked(self, held: HeldObject) -> np.ndarray:
        return np.array([held.spread, held.finger])

    @classmethod
    def from_model(cls, model: mujoco.MjModel, spread_joints: Sequence[str],
                   fingers: Sequence[FingerDescription], distal_gain: float = 1 / 3,
                   distal_offset: float = 0.87) -> BarrettLikeHand:
        """The hand of ``model`` with these joints: couplings come from the model's joint
        equalities where present (spread joints to the first one, each distal joint to its
        proximal one); otherwise spread joints follow ``spread`` with gain 1 and distal
        joints ``distal_gain * finger + distal_offset`` [rad]."""
        coupling = [coupling_from_model(model, j, "spread", spread_joints[0], 1.0, 0.0)
                    for j in spread_joints]
        for f in fingers:
            coupling.append(HandCoupling(f.proximal_joint, "finger", 1.0, 0.0))
            coupling.append(coupling_from_model(model, f.distal_joint, "finger",
                                                f.proximal_joint, distal_gain, distal_offset))
        return cls(tuple(fingers), tuple(coupling))


@dataclass(frozen=True, eq=True)
class ParallelJawGripper(Hand):
    """One or two slide joints that close two jaws; the variable ``jaw`` is the first
    joint's value [m], the second joint follows it (from a joint equality in the model,
    else with gain 1).

    Attributes:
        coupling: The slide joints following ``jaw``.
        default_open_margin: Jaw travel the reach leaves open past the contact [m].
        depth: How far from the fingertips, towards the palm, the object's centre sits
            [m] (None: half the fingers' length along the approach axis).
    """

    coupling: tuple[HandCoupling, ...] = ()
    default_open_margin: float = 0.02
    depth: float | None = None
    variables: tuple[str, ...] = ("jaw",)

    def __post_init__(self) -> None:
        self._check_coupling()
        if not 1 <= len(self.coupling) <= 2:
            raise InvalidInputError(f"a parallel-jaw gripper has 1 or 2 slide joints, not "
                                    f"{len(self.coupling)}")

    @classmethod
    def from_model(cls, model: mujoco.MjModel, joints: Sequence[str],
                   default_open_margin: float = 0.02,
                   depth: float | None = None) -> ParallelJawGripper:
        """The gripper of ``model`` on these slide joints (the first drives ``jaw``)."""
        for j in joints:
            jid = name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", j)
            if int(model.jnt_type[jid]) != int(mujoco.mjtJoint.mjJNT_SLIDE):
                raise InvalidInputError(f"gripper joint {j!r} is not a slide joint")
        coupling = tuple(coupling_from_model(model, j, "jaw", joints[0], 1.0, 0.0)
                         for j in joints)
        return cls(coupling, default_open_margin, depth)

    def closure_solver(self, model: mujoco.MjModel, arm: ArmDescription) -> JawClosure:
        return JawClosure(model, arm, self)

    def open_for(self, closure: GraspClosure, margin: float, lower: np.ndarray,
                 upper: np.ndarray) -> np.ndarray:
        return np.clip([closure.angles[0] + margin * np.sign(closure.opening)], lower, upper)

    def grip_value(self, closure: GraspClosure) -> float:
        return float(closure.angles[0])

    def locked(self, held: HeldObject) -> np.ndarray:
        return np.array([held.finger])


class JawClosure:
    """The gap between the jaws of a :class:`ParallelJawGripper` as a function of ``jaw``.

    The gap is measured from the collision geoms of the fingers (bodies moved by the slide
    joints; with one joint, the moving finger against the palm-side geoms opposite it),
    projected on the closing axis (the first joint's slide axis), at the model's reference
    pose with the jaw at both ends of its range; slides make it affine in ``jaw``.
    """

    def __init__(self, model: mujoco.MjModel, arm: ArmDescription,
                 hand: ParallelJawGripper) -> None:
        self.model, self.arm, self.hand = model, arm, hand
        j0 = model.joint(hand.coupling[0].joint).id
        if not model.jnt_limited[j0]:
            raise InvalidInputError(f"gripper joint {hand.coupling[0].joint!r} needs a range "
                                    "(its travel from closed to open)")
        lo, hi = model.jnt_range[j0]
        self.range = (float(lo), float(hi))
        (g_lo, z_lo), (g_hi, _) = self._measure(lo), self._measure(hi)
        self.slope = (g_hi - g_lo) / (hi - lo)
        if abs(self.slope) < 1e-9:
            raise InvalidInputError(f"gripper of arm {arm.name!r}: the jaw gap does not "
                                    "change over the joint range")
        self.gap0 = g_lo - self.slope * lo
        self.finger_z = z_lo

    def _measure(self, jaw: float) -> tuple[float, tuple[float, float]]:
        """Gap between the jaws [m] and the fingers' extent along the approach axis (palm
        frame, [m]) with the jaw at ``jaw``."""
        m = self.model
        d = mujoco.MjData(m)
        a, b = self.hand.hand_map()
        for c, q in zip(self.hand.coupling, a @ [jaw] + b, strict=True):
            d.qpos[m.jnt_qposadr[m.joint(c.joint).id]] = q
        mujoco.mj_kinematics(m, d)
        sid = m.site(self.arm.palm_site).id
        rot, origin = d.site_xmat[sid].reshape(3, 3), d.site_xpos[sid]
        j0 = m.joint(self.hand.coupling[0].joint).id
        axis = d.xmat[m.jnt_bodyid[j0]].reshape(3, 3) @ m.jnt_axis[j0]

        def intervals(geoms: list[int], u: np.ndarray) -> np.ndarray:
            out = []
            for g in geoms:
                c = float(u @ (d.geom_xpos[g] - origin))
                e = geom_extent(m, g, d.geom_xmat[g].reshape(3, 3).T @ u)
                out.append((c - e, c + e))
            return np.array(out).reshape(-1, 2)

        sides = [geoms_of(m, subtree_bodies(m, int(m.jnt_bodyid[m.joint(c.joint).id])))
                 for c in self.hand.coupling]
        if len(sides) == 1:  # the fixed jaw: palm-side geoms beyond the axis from the finger
            parent = int(m.body_parentid[m.jnt_bodyid[j0]])
            moving = intervals(sides[0], axis).mean()
            sides.append([g for g in geoms_of(m, {parent})
                          if np.sign(intervals([g], axis).mean()) != np.sign(moving)])
        if not all(sides):
            raise InvalidInputError(f"gripper of arm {self.arm.name!r}: each jaw needs "
                                    "collision geoms")
        i0, i1 = intervals(sides[0], axis), intervals(sides[1], axis)
        if i0.mean() < i1.mean():
            gap = float(i1[:, 0].min() - i0[:, 1].max())
        else:
            gap = float(i0[:, 0].min() - i1[:, 1].max())
        z = intervals(sides[0] + sides[1], rot[:, 2])
        return gap, (float(z[:, 0].min()), float(z[:, 1].max()))

    def solve(self, radius: float, grip: str = "precision") -> GraspClosure:
        """The jaw value whose gap is ``2 radius`` (any grip: the jaws pinch); the palm
        stands off so that the object's centre is ``depth`` inside the fingertips."""
        if not (radius > 0 and np.isfinite(radius)):
            raise InvalidInputError(f"object radius {radius!r} m must be positive and finite")
        jaw = (2 * radius - self.gap0) / self.slope
        lo, hi = self.range
        ok = lo <= jaw <= hi
        z_lo, z_hi = self.finger_z
        depth = 0.5 * (z_hi - z_lo) if self.hand.depth is None else self.hand.depth
        closed = float(np.clip(jaw, lo, hi))
        return GraspClosure((closed,), float(z_hi - depth), bool(ok),
                            (float(2 * radius - self.gap0 - self.slope * closed),),
                            opening=float(np.sign(self.slope)))


def coupling_from_model(model: mujoco.MjModel, joint: str, variable: str, leader: str,
                        gain: float, offset: float) -> HandCoupling:
    """Coupling of ``joint`` to ``leader`` (itself ``= variable``), from a joint equality.

    A MuJoCo joint equality reads ``y - y0 = c0 + c1 (x - x0)`` with ``y0, x0 = qpos0``; only
    linear ones (c2..c4 = 0) are used. Without one, ``gain`` and ``offset`` apply.
    """
    jid = name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", joint)
    lid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, leader)
    if jid == lid:
        return HandCoupling(joint, variable, 1.0, 0.0)
    for e in range(model.neq):
        if int(model.eq_type[e]) != int(mujoco.mjtEq.mjEQ_JOINT):
            continue
        if (model.eq_obj1id[e], model.eq_obj2id[e]) != (jid, lid):
            continue
        c = model.eq_data[e, :5]
        if np.any(np.abs(c[2:]) > 0):
            continue
        y0 = model.qpos0[model.jnt_qposadr[jid]]
        x0 = model.qpos0[model.jnt_qposadr[lid]]
        return HandCoupling(joint, variable, float(c[1]), float(y0 + c[0] - c[1] * x0))
    return HandCoupling(joint, variable, gain, offset)
