"""ARoS's arms described once: the planner's :class:`~planners.ArmDescription` and the
controller's :class:`ArmIndex`, both from the ARoS naming contract (:mod:`aros_sim.names`:
``<side>_j1..j7``, ``<side>_palm``, ``<side>_f1_spread``, ``<side>_fK_prox/dist/tip``, the
distal coupling).

Robot facts (joint counts, names) are read from here, never written as literals elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from aros_sim import model as aros_model
from aros_sim import names
from planners.description import ArmDescription
from planners.hands import BarrettLikeHand, FingerDescription, NoHand

#: The BarrettHand-like hand's distal coupling: distal = proximal / 3 + phi3 [rad], used
#: where the model has no joint equality for it (the reference's phi3 = 0.87 rad).
DISTAL_GAIN = 1 / 3
DISTAL_OFFSET = 0.87

#: Where the partner hands an object over by default (its centre), per arm: in front of the
#: shoulder, above the base plate, well inside the hand's reach [m]. A request's ``pos``
#: overrides it.
HANDOVER_PLACE = {"right": (-0.45, 0.25, 1.25), "left": (-0.45, -0.25, 1.25)}
#: The request gesture's final posture (panel A), arm joints 1-7 [deg]: the open hand held
#: out toward the partner, palm centre at (-0.40, +-0.42, 1.10) m, approach (-1, 0, 0.4).
#: Found with the planner's Pa by scripts/request_posture.py.
REQUEST_POSTURE_DEG = {
    "right": (-118.49, -95.0, 103.98, -93.54, -23.97, -51.0, 47.97),
    "left": (118.49, -95.0, -103.98, -93.54, 23.97, -51.0, 132.03),
}


def arm_description(model: mujoco.MjModel, side: str, distal_gain: float = DISTAL_GAIN,
                    distal_offset: float = DISTAL_OFFSET) -> ArmDescription:
    """The planner's description of ARoS's ``side`` arm (any model that follows the naming
    contract: joints ``{side}_j1..j7``, link sites ``{side}_shoulder, elbow, wrist, palm``,
    a BarrettHand-like hand if ``{side}_f1_prox`` exists). Couplings come from the model's
    joint equalities where present (see :meth:`BarrettLikeHand.from_model`).

    Raises :class:`~planners.errors.UnknownNameError` for names the model lacks.
    """
    hand = NoHand()
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{side}_f1_prox") >= 0:
        spread = [j for j in names.spread_joints(side)
                  if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) >= 0]
        fingers = [FingerDescription(*f) for f in names.fingers(side)]
        hand = BarrettLikeHand.from_model(model, spread, fingers, distal_gain, distal_offset)
    sites = names.arm_sites(side)
    desc = ArmDescription(side, names.arm_joints(side), sites[-1], sites, hand)
    desc.validate(model)
    return desc


def arm(model: mujoco.MjModel, side: str) -> tuple[ArmDescription, ArmIndex]:
    """Both descriptions of one arm: the planner's and the controller's."""
    return arm_description(model, side), ArmIndex.build(model, side)


@dataclass(frozen=True)
class ArmIndex:
    """Indices of one arm and hand in a model, resolved once.

    Attributes:
        qpos: qpos addresses of the arm joints (``names.N_ARM_JOINTS``).
        dof: dof addresses of the arm joints.
        hand_qpos: qpos addresses of the hand joints (spread x2, prox/dist x3).
        hand_dof: dof addresses of the hand joints.
        arm_act: actuator ids of the arm motors.
        hand_act: actuator ids of the hand's servos: spread, then one flexion per finger
            (:attr:`spread_act`, :attr:`finger_act`).
        servo_qpos: qpos addresses of the joints the hand's servos drive (``hand_act``'s order,
            read from the actuators' transmissions).
        servo_dof: dof addresses of those joints.
        palm_site: site id of ``<side>_palm``.
        tip_sites: site ids of the three fingertips.
        hand_bodies: body ids of the hand and its finger links.
        finger_bodies: (fingers, links) body ids of each finger's links, proximal first.
        arm_bodies: body ids of the arm's links.
        lower: lower arm joint limits [rad].
        upper: upper arm joint limits [rad].
        torque_limit: arm motor torque limits [N m].
    """

    side: str
    qpos: np.ndarray
    dof: np.ndarray
    hand_qpos: np.ndarray
    hand_dof: np.ndarray
    arm_act: np.ndarray
    hand_act: np.ndarray
    servo_qpos: np.ndarray
    servo_dof: np.ndarray
    palm_site: int
    tip_sites: np.ndarray
    hand_bodies: np.ndarray
    finger_bodies: np.ndarray
    arm_bodies: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    torque_limit: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of arm joints."""
        return len(self.qpos)

    @property
    def spread_act(self) -> int:
        """Actuator id of the spread servo (``names.hand_actuators`` puts it first)."""
        return int(self.hand_act[0])

    @property
    def finger_act(self) -> np.ndarray:
        """Actuator ids of the finger flexion servos, one per finger."""
        return self.hand_act[1:]

    @classmethod
    def build(cls, model: mujoco.MjModel, side: str) -> ArmIndex:
        aros_model.check_side(side)
        name_to_id = aros_model.name_to_id
        J = mujoco.mjtObj.mjOBJ_JOINT
        jids = [name_to_id(model, J, n, "joint") for n in names.arm_joints(side)]
        hids = [name_to_id(model, J, n, "joint") for n in names.hand_joints(side)]
        A = mujoco.mjtObj.mjOBJ_ACTUATOR
        arm_act = [name_to_id(model, A, n, "actuator") for n in names.arm_actuators(side)]
        hand_act = [name_to_id(model, A, n, "actuator") for n in names.hand_actuators(side)]
        S = mujoco.mjtObj.mjOBJ_SITE
        B = mujoco.mjtObj.mjOBJ_BODY
        hand_root = name_to_id(model, B, names.hand_body(side), "body")
        hand_bodies = [b for b in range(model.nbody) if aros_model._descends(model, b, hand_root)]
        arm_bodies = [name_to_id(model, B, n, "body") for n in names.arm_links(side)]
        servo_joints = model.actuator_trnid[hand_act, 0]
        finger_bodies = [[model.jnt_bodyid[name_to_id(model, J, j, "joint")] for j in f[:2]]
                         for f in names.fingers(side)]
        return cls(
            side=side,
            qpos=np.array([model.jnt_qposadr[j] for j in jids]),
            dof=np.array([model.jnt_dofadr[j] for j in jids]),
            hand_qpos=np.array([model.jnt_qposadr[j] for j in hids]),
            hand_dof=np.array([model.jnt_dofadr[j] for j in hids]),
            arm_act=np.array(arm_act),
            hand_act=np.array(hand_act),
            servo_qpos=model.jnt_qposadr[servo_joints].copy(),
            servo_dof=model.jnt_dofadr[servo_joints].copy(),
            palm_site=name_to_id(model, S, names.arm_sites(side)[-1], "site"),
            tip_sites=np.array([name_to_id(model, S, n, "site")
                                for n in names.fingertip_sites(side)]),
            hand_bodies=np.array(hand_bodies),
            finger_bodies=np.array(finger_bodies, dtype=int),
            arm_bodies=np.array(arm_bodies),
            lower=model.jnt_range[jids, 0].copy(),
            upper=model.jnt_range[jids, 1].copy(),
            torque_limit=model.actuator_ctrlrange[arm_act, 1].copy(),
        )


