"""What the planner needs to know about one arm and its hand, by model names.

:class:`ArmDescription` is a frozen value built by the caller (robot-specific names live
with the caller, never in :mod:`planners`): the arm's joints, its palm site, optionally the
link sites its body spheres sit between, and its :class:`~planners.hands.Hand`.
:meth:`ArmDescription.from_joints` builds one for any MuJoCo arm.

Planner variables: the arm joints, then the hand's variables (for the BarrettHand-like hand
``spread`` and ``finger``, the paper's theta8 and theta9 = theta10 = theta11). Each hand
joint follows one hand variable linearly: ``q_joint = gain * variable + offset``
(:class:`~planners.hands.HandCoupling`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from planners.errors import InvalidInputError
from planners.hands import FingerDescription, Hand, HandCoupling, NoHand
from planners.kinematics import name_to_id

__all__ = ["ArmDescription", "FingerDescription", "HandCoupling"]

#: An arm needs at least this many joints for a palm pose (position and orientation).
MIN_ARM_JOINTS = 6


@dataclass(frozen=True)
class ArmDescription:
    """Names that describe one arm and hand to the planner.

    Attributes:
        name: A label for messages and statistics (e.g. ``"right"``).
        arm_joints: The arm's hinge or slide joints, base to wrist.
        palm_site: Site whose origin is the palm centre and whose z axis is the approach
            direction of the hand.
        link_sites: Sites along the chain, base to palm (e.g. shoulder, elbow, wrist,
            palm); the link spheres of the body model are placed on and between them.
            Empty: the spheres are fitted to the collision geoms of the bodies the joints
            move (:func:`~planners.body_model.fit_spheres`).
        hand: The hand (:class:`~planners.hands.NoHand` for an arm without one).
    """

    name: str
    arm_joints: tuple[str, ...]
    palm_site: str
    link_sites: tuple[str, ...] = ()
    hand: Hand = field(default_factory=NoHand)

    def __post_init__(self) -> None:
        if self.link_sites and (len(self.link_sites) < 2
                                or self.link_sites[-1] != self.palm_site):
            raise InvalidInputError("link_sites must be empty or hold at least two sites "
                                    f"and end at the palm site {self.palm_site!r}")
        if not self.arm_joints:
            raise InvalidInputError(f"arm {self.name!r} has no joints")

    @property
    def fingers(self) -> tuple[FingerDescription, ...]:
        """The hand's two-link fingers (empty for other hands)."""
        return self.hand.fingers

    @property
    def hand_coupling(self) -> tuple[HandCoupling, ...]:
        """How each hand joint follows the hand variables."""
        return self.hand.coupling

    @property
    def hand_variables(self) -> tuple[str, ...]:
        """Names of the hand variables."""
        return self.hand.variables

    @property
    def hand_joints(self) -> tuple[str, ...]:
        """The hand's model joints, in coupling order."""
        return self.hand.joints

    @property
    def driven_joints(self) -> tuple[str, ...]:
        """Arm joints then hand joints: the model joints a plan drives."""
        return self.arm_joints + self.hand_joints

    def hand_map(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``q_hand = A @ hand_variables + b`` [rad or m]."""
        return self.hand.hand_map()

    def validate(self, model: mujoco.MjModel) -> None:
        """Raise :class:`~planners.errors.UnknownNameError` for any name the model lacks."""
        for j in self.driven_joints:
            name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", j)
        for s in set(self.link_sites) | {self.palm_site} | {f.tip_site for f in self.fingers}:
            name_to_id(model, mujoco.mjtObj.mjOBJ_SITE, "site", s)

    @classmethod
    def from_joints(cls, model: mujoco.MjModel, joints: Sequence[str], palm_site: str,
                    hand: Hand | None = None, link_sites: Sequence[str] | None = None,
                    name: str = "arm") -> ArmDescription:
        """Describe any MuJoCo arm: its hinge or slide ``joints`` (base to wrist, at least
        six), its ``palm_site`` (z: approach direction) and ``hand`` (None: no hand).

        With ``link_sites`` omitted the body spheres are fitted to the collision geoms of
        the bodies along the chain (meshes by their bounding boxes).
        """
        joints = tuple(joints)
        if len(joints) < MIN_ARM_JOINTS:
            raise InvalidInputError(f"arm {name!r} has {len(joints)} joints; the planner "
                                    f"needs at least {MIN_ARM_JOINTS} hinge or slide joints")
        allowed = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        for j in joints:
            jid = name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", j)
            if int(model.jnt_type[jid]) not in allowed:
                raise InvalidInputError(f"joint {j!r} is not a hinge or slide joint")
        desc = cls(name, joints, palm_site, tuple(link_sites or ()),
                   NoHand() if hand is None else hand)
        desc.validate(model)
        return desc
