"""What the planner needs to know about one arm and its hand, by model names.

:class:`ArmDescription` is a frozen value built by the caller (robot-specific names live
with the caller, never in :mod:`planners`). :meth:`ArmDescription.from_prefix` builds it
for models that follow the ARoS naming contract (``<prefix>j1..7``, ``<prefix>palm``,
``<prefix>f1_spread`` ...), reading the finger coupling from the model's joint equalities.

Planner variables: the arm joints, then the hand variables ``spread`` and ``finger`` (the
paper's theta8 and theta9 = theta10 = theta11). Each hand joint follows one hand variable
linearly: ``q_joint = gain * variable + offset`` (:class:`HandCoupling`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from planners.errors import InvalidInputError
from planners.kinematics import name_to_id

#: Hand variables, in the order they follow the arm joints in the planner's vector.
HAND_VARIABLES = ("spread", "finger")


@dataclass(frozen=True)
class HandCoupling:
    """``q[joint] = gain * hand_variable[variable] + offset`` [rad]."""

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


@dataclass(frozen=True)
class ArmDescription:
    """Names that describe one arm and hand to the planner.

    Attributes:
        name: A label for messages and statistics (e.g. ``"right"``).
        arm_joints: The arm's hinge joints, base to wrist.
        palm_site: Site whose origin is the palm centre and whose z axis is the approach
            direction of the hand.
        link_sites: Sites along the chain, base to palm (shoulder, elbow, wrist, palm); the
            link spheres of the body model are placed on and between them.
        fingers: The fingers (may be empty for an arm without a hand).
        hand_coupling: How each hand joint follows the hand variables.
    """

    name: str
    arm_joints: tuple[str, ...]
    palm_site: str
    link_sites: tuple[str, ...]
    fingers: tuple[FingerDescription, ...] = ()
    hand_coupling: tuple[HandCoupling, ...] = ()

    def __post_init__(self) -> None:
        bad = [c.variable for c in self.hand_coupling if c.variable not in HAND_VARIABLES]
        if bad:
            raise InvalidInputError(f"hand coupling variable {bad[0]!r} is unknown. "
                                    f"Available: {', '.join(HAND_VARIABLES)}")
        if len(self.link_sites) < 2 or self.link_sites[-1] != self.palm_site:
            raise InvalidInputError("link_sites must hold at least two sites and end at "
                                    f"the palm site {self.palm_site!r}")

    @property
    def hand_joints(self) -> tuple[str, ...]:
        """The hand's model joints, in coupling order."""
        return tuple(c.joint for c in self.hand_coupling)

    @property
    def driven_joints(self) -> tuple[str, ...]:
        """Arm joints then hand joints: the model joints a plan drives."""
        return self.arm_joints + self.hand_joints

    def hand_map(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``q_hand = A @ [spread, finger] + b`` [rad]."""
        a = np.zeros((len(self.hand_coupling), len(HAND_VARIABLES)))
        b = np.zeros(len(self.hand_coupling))
        for i, c in enumerate(self.hand_coupling):
            a[i, HAND_VARIABLES.index(c.variable)] = c.gain
            b[i] = c.offset
        return a, b

    def validate(self, model: mujoco.MjModel) -> None:
        """Raise :class:`~planners.errors.UnknownNameError` for any name the model lacks."""
        for j in self.driven_joints:
            name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, "joint", j)
        for s in set(self.link_sites) | {f.tip_site for f in self.fingers}:
            name_to_id(model, mujoco.mjtObj.mjOBJ_SITE, "site", s)

    @classmethod
    def from_prefix(cls, model: mujoco.MjModel, prefix: str, distal_gain: float = 1 / 3,
                    distal_offset: float = 0.87) -> ArmDescription:
        """Describe the arm named by ``prefix`` under the ARoS naming contract.

        Joints ``{prefix}j1..j7``; sites ``{prefix}shoulder, elbow, wrist, palm`` and
        ``{prefix}f1_tip..f3_tip``; finger joints ``{prefix}f1_spread, f2_spread`` and
        ``{prefix}fK_prox, fK_dist``. A hand is included if ``{prefix}f1_prox`` exists.
        Couplings come from the model's joint equalities where present; otherwise spread
        joints follow ``spread`` with gain 1 and distal joints follow
        ``distal_gain * finger + distal_offset`` [rad].
        """
        arm = tuple(f"{prefix}j{k}" for k in range(1, 8))
        sites = tuple(f"{prefix}{s}" for s in ("shoulder", "elbow", "wrist", "palm"))
        fingers: list[FingerDescription] = []
        coupling: list[HandCoupling] = []
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{prefix}f1_prox") >= 0:
            for s in ("f1_spread", "f2_spread"):
                j = f"{prefix}{s}"
                if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) >= 0:
                    coupling.append(_coupling(model, j, "spread", f"{prefix}f1_spread", 1.0,
                                              0.0))
            for k in (1, 2, 3):
                prox, dist = f"{prefix}f{k}_prox", f"{prefix}f{k}_dist"
                fingers.append(FingerDescription(prox, dist, f"{prefix}f{k}_tip"))
                coupling.append(HandCoupling(prox, "finger", 1.0, 0.0))
                coupling.append(_coupling(model, dist, "finger", prox, distal_gain,
                                          distal_offset))
        desc = cls(prefix.rstrip("_") or prefix, arm, sites[-1], sites, tuple(fingers),
                   tuple(coupling))
        desc.validate(model)
        return desc


def _coupling(model: mujoco.MjModel, joint: str, variable: str, leader: str, gain: float,
              offset: float) -> HandCoupling:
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
